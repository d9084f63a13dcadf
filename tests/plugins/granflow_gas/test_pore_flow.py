"""The pore-resolved gas model: voxelisation and the effective-void sweep (kernels
against numpy oracles), connected components, the MDCT estimate (Natsui et al. Eqs.
29-38 on cases worked by hand), the MAC solve against Poiseuille flow between plates and
in a tube (error against resolution), its mass conservation, the Navier-Stokes iteration,
and the ``pore_flow`` analysis."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError
from scipy import ndimage
from test_porous_bed import random_bed, view_of

import granflow_gas.pore_stokes as pore_stokes
from granflow_gas import PoreFlow
from granflow_gas.pore_analysis import voxelise
from granflow_gas.pore_stokes import MacSystem
from granflow_gas.pore_voids import connected_effective, mdct, sweep_effective

MU = 1.81e-5


# ----------------------------------------------------------------------------- voxels


def test_voxelise_against_brute_force():
    """Every voxel centre tested against every sphere (the oracle) gives the kernel's
    mask, for spheres cut by the grid's faces too; sphere_centre marks the voxels that
    hold a centre."""
    rng = np.random.default_rng(11)
    pos = rng.random((25, 3)) * [0.02, 0.015, 0.03] - 0.002
    rad = 0.001 + 0.003 * rng.random(25)
    lower, h, shape = np.array([-0.001, 0.0, 0.0005]), 0.0007, (28, 22, 40)
    centres = lower + h * (np.stack(np.meshgrid(*[np.arange(n) for n in shape],
                                                indexing="ij"), axis=-1) + 0.5)
    oracle = np.zeros(shape, bool)
    for p, r in zip(pos, rad, strict=True):
        oracle |= np.sum((centres - p) ** 2, axis=-1) <= r * r
    np.testing.assert_array_equal(voxelise(pos, rad, lower, h, shape), oracle)
    held = np.zeros(shape, bool)
    idx = np.floor((pos - lower) / h).astype(int)
    ok = np.all((idx >= 0) & (idx < shape), axis=1)
    held[tuple(idx[ok].T)] = True
    np.testing.assert_array_equal(voxelise(pos, rad, lower, h, shape, "sphere_centre"), held)


def test_lattice_filled_body_is_not_closed_by_either_rule():
    """A body of touching sub-spheres on a cubic lattice of spacing a (5 x 5 x 5): under
    cell_centre at h = a/4 half its voxels are gas and a gas path crosses it; under
    sphere_centre at h = a/2 one voxel in eight is solid (the documented limitation)."""
    a = 0.004
    g = (np.arange(5) + 0.5) * a
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    solid = voxelise(pos, np.full(len(pos), a / 2), np.zeros(3), a / 4, (20, 20, 20))
    assert (~solid).mean() == pytest.approx(0.5, abs=1e-12)
    labels, _ = ndimage.label(~solid, structure=ndimage.generate_binary_structure(3, 1))
    assert set(labels[:, :, 0].ravel()) & set(labels[:, :, -1].ravel()) - {0}
    centres = voxelise(pos, np.full(len(pos), a / 2), np.zeros(3), a / 2, (10, 10, 10),
                       "sphere_centre")
    assert centres.mean() == pytest.approx(1 / 8, abs=1e-12)


def test_sweep_against_layer_oracle():
    """Eqs. 27-28 layer by layer with numpy (a 3 x 3 maximum filter of the layer below)
    against the kernel, on a random medium."""
    rng = np.random.default_rng(5)
    fluid = rng.random((17, 13, 30)) < 0.55
    oracle = np.zeros_like(fluid)
    oracle[:, :, 0] = fluid[:, :, 0]
    for k in range(1, fluid.shape[2]):
        below = ndimage.maximum_filter(oracle[:, :, k - 1], size=3, mode="constant")
        oracle[:, :, k] = fluid[:, :, k] & below
    np.testing.assert_array_equal(sweep_effective(fluid), oracle)


def test_sweep_and_connected_components_differ_where_the_path_turns():
    """A channel up from the inlet, sideways under a roof, and up again to the outlet,
    beside a closed pocket: connected components find the whole channel effective and the
    pocket not; the upward sweep loses the channel one voxel after it turns sideways."""
    fluid = np.zeros((8, 1, 8), bool)
    fluid[0, 0, 0:4] = True          # up
    fluid[0:7, 0, 3] = True          # sideways along layer 3
    fluid[6, 0, 3:8] = True          # up to the outlet
    fluid[3, 0, 6] = True            # a closed pocket
    conn = connected_effective(fluid)
    np.testing.assert_array_equal(conn, fluid & ~((np.arange(8)[:, None, None] == 3)
                                                  & (np.arange(8)[None, None, :] == 6)))
    swept = sweep_effective(fluid)
    assert swept[0, 0, 3] and swept[1, 0, 3] and not swept[2, 0, 3]
    assert not swept[6, 0, 7]


def test_mdct_by_hand():
    """An open square duct of n x n voxels: D_h = n lc, u = u0 and Eq. 38 is Hagen-
    Poiseuille's 32 mu u lc / D_h^2 per layer. A 3 x 3 layer with a solid centre: 8
    effective voxels, 12 wall sides + 4 sides of the solid, D_h = 4 * 8 / 16 lc."""
    lc, u0 = 0.001, 0.1
    duct = mdct(np.ones((5, 5, 3), bool), np.ones((5, 5, 3), bool), lc, u0, MU)
    np.testing.assert_allclose(duct["hydraulic_diameter"], 5 * lc, rtol=1e-14)
    np.testing.assert_allclose(duct["pressure_drop"], 32 * MU * u0 * lc / (5 * lc) ** 2,
                               rtol=1e-14)
    fluid = np.ones((3, 3, 1), bool)
    fluid[1, 1, 0] = False
    ring = mdct(fluid, fluid, lc, u0, MU)
    assert ring["n_void"][0] == 8 and ring["wetted_perimeter"][0] == pytest.approx(16 * lc)
    dh = 4 * 8 * lc**2 / (16 * lc)
    assert ring["hydraulic_diameter"][0] == pytest.approx(dh, rel=1e-14)
    assert ring["pressure_drop"][0] == pytest.approx(32 * lc * MU * u0 * 9 / (dh**2 * 8),
                                                     rel=1e-14)
    # no effective voxel in a layer: the layer blocks the flow
    closed = mdct(fluid, np.zeros_like(fluid), lc, u0, MU)
    assert closed["pressure_drop"][0] == np.inf


# ----------------------------------------------------------------------------- Poiseuille


@pytest.mark.parametrize("n", [4, 8, 16, 32])
def test_plates_poiseuille(n):
    """Pressure-driven flow between plates (n voxels across, free slip on the other side
    walls). The MAC solution is the parabola lifted by h^2/4 (the no-slip wall half a
    voxel from the first velocity, by the mirror ghost): profile within G h^2/(8 mu) of
    Poiseuille's, flow rate high by exactly 2/n^2 (12.5 % at 4, 0.78 % at 16, 0.20 % at
    32: second order)."""
    gap, dp, length = 1e-3, 2.0, 3
    h = gap / n
    res = MacSystem(np.ones((n, 1, length), bool), h, MU, inlet_pressure=dp,
                    side_walls=(True, False)).solve()
    grad = dp / (length * h)
    y = (np.arange(n) + 0.5) * h
    exact = grad / (2 * MU) * y * (gap - y)
    profile = res.velocity[2][:, 0, 1]
    np.testing.assert_allclose(profile, exact + grad * h * h / (8 * MU), rtol=1e-10)
    q_exact = gap**3 * grad / (12 * MU) * h
    assert res.flow_rate / q_exact - 1 == pytest.approx(2 / n**2, abs=1e-9)
    assert res.pressure_drop == dp and res.mass_error < 1e-12


# the tube's flow rate error against resolution (voxels across the diameter): the staircase
# wall makes it first order and irregular; measured with this test's set-up
TUBE_ERRORS = {8: 0.0949, 12: -0.0354, 16: 0.0616, 24: -0.0313, 32: 0.0105, 48: -0.0138}


@pytest.mark.parametrize("n", sorted(TUBE_ERRORS))
def test_tube_poiseuille(n):
    """Pressure-driven flow in a voxelised circular tube (n voxels across): the flow
    rate against Hagen-Poiseuille's pi D^4 dp / (128 mu L). The staircase wall's error is
    first order and irregular, its sign following whether the staircase holds more or
    less than the circle's area (+9.5, -3.5, +6.2, -3.1, +1.05, -1.4 % at 8, 12, 16, 24,
    32, 48 voxels; -0.01 % at 64); the test holds each to its measured value (1e-3) and
    asks 2 % from 32 voxels on."""
    diameter, dp, length = 1e-3, 1.0, 2
    h = diameter / n
    x = (np.arange(n) + 0.5) * h - diameter / 2
    X, Y = np.meshgrid(x, x, indexing="ij")
    fluid = np.repeat((X**2 + Y**2 <= diameter**2 / 4)[:, :, None], length, axis=2)
    res = MacSystem(fluid, h, MU, inlet_pressure=dp).solve()
    exact = np.pi * diameter**4 * dp / (128 * MU * length * h)
    error = res.flow_rate / exact - 1
    assert error == pytest.approx(TUBE_ERRORS[n], abs=1e-3)
    if n >= 32:
        assert abs(error) < 0.02
    assert res.mass_error < 1e-9


# ----------------------------------------------------------------------------- beds


def bed_fluid(n_voxels: int = 14, seed: int = 2) -> tuple[np.ndarray, float]:
    side = 0.01
    pos = random_bed(40, 0.0012, [0, 0, 0], [side] * 3, seed=seed)
    h = side / n_voxels
    solid = voxelise(pos, np.full(40, 0.0012), np.zeros(3), h, (n_voxels,) * 3)
    return ~solid, h


def test_random_bed_conserves_mass_and_iterative_matches_direct(monkeypatch):
    """Stokes flow through a random bed with a velocity inlet: every voxel's net flow is
    zero (1e-10 of the inlet flow) and the outflow is the inlet's; the GMRES path with the
    block AMG preconditioner gives the direct solve's pressure drop (1e-7)."""
    fluid, h = bed_fluid(10)
    monkeypatch.setattr(pore_stokes, "DIRECT_LIMIT", 10**9)
    direct = MacSystem(fluid, h, MU, inlet_velocity=0.01).solve()
    assert direct.residual < 1e-12 and direct.mass_error < 1e-10
    assert direct.superficial_velocity == pytest.approx(0.01, rel=1e-10)
    monkeypatch.setattr(pore_stokes, "DIRECT_LIMIT", 0)
    iterative = MacSystem(fluid, h, MU, inlet_velocity=0.01).solve()
    assert iterative.iterations > 0 and iterative.residual < 1e-8
    assert iterative.mass_error < 1e-8
    assert iterative.pressure_drop == pytest.approx(direct.pressure_drop, rel=1e-7)


def test_iterative_solve_is_bit_reproducible(monkeypatch):
    """The GMRES path twice on the same bed, with numpy's global generator drawn from in
    between, gives the same bits (pyamg's set-up draws a start vector from that generator;
    it is seeded while the hierarchy is built), and the caller's generator is left where
    it was."""
    fluid, h = bed_fluid(10)
    monkeypatch.setattr(pore_stokes, "DIRECT_LIMIT", 0)
    first = MacSystem(fluid, h, MU, inlet_velocity=0.01).solve()
    np.random.seed(7)  # noqa: NPY002 (the generator pyamg draws from)
    np.random.rand(5)  # noqa: NPY002
    state = np.random.get_state()[1].copy()  # noqa: NPY002
    second = MacSystem(fluid, h, MU, inlet_velocity=0.01).solve()
    np.testing.assert_array_equal(np.random.get_state()[1], state)  # noqa: NPY002
    assert second.pressure_drop == first.pressure_drop
    for a, b in zip(first.velocity, second.velocity, strict=True):
        np.testing.assert_array_equal(a, b)


def test_navier_stokes_reduces_to_stokes():
    """Fully developed flow between plates has no convective term: Navier-Stokes gives
    Poiseuille's flow at any density (1e-10). Through a bed (spheres of 2.4 mm) the
    inertial correction is first order in the particle Reynolds number (as Ergun's term
    is; 1.0e-3 at Re 0.016 was measured): below 1e-3 at Re 0.0016; at Re 16 it raises the
    pressure drop by more than 5 %, and the converged iterate (relative residual below
    the default 1e-6) holds the pressure drop of a solve to 1e-11 to 1e-6 (the last
    step's change measures nothing of that: a Newton step from 5e-5 ends at 1e-9)."""
    n = 8
    h = 1e-3 / n
    fluid = np.ones((n, 1, 4), bool)
    stokes = MacSystem(fluid, h, MU, inlet_pressure=1.0, side_walls=(True, False)).solve()
    ns = MacSystem(fluid, h, MU, inlet_pressure=1.0, side_walls=(True, False)).solve(
        density=1000.0)
    assert ns.flow_rate == pytest.approx(stokes.flow_rate, rel=1e-10)
    fluid, h = bed_fluid(10)
    slow = MacSystem(fluid, h, MU, inlet_velocity=1e-5)
    s0, s1 = slow.solve(), slow.solve(density=1.2)
    assert s1.pressure_drop == pytest.approx(s0.pressure_drop, rel=1e-3)
    fast = MacSystem(fluid, h, MU, inlet_velocity=0.1)
    f0, f1 = fast.solve(), fast.solve(density=1.2)
    assert f1.picard_iterations > 2 and f1.mass_error < 1e-9
    assert f1.pressure_drop > 1.05 * f0.pressure_drop
    assert f0.converged and f0.picard_change == 0.0
    assert f1.converged and f1.residual <= 1e-6
    tight = fast.solve(density=1.2, picard_tolerance=1e-11)
    assert tight.converged and tight.residual <= 1e-11
    assert f1.pressure_drop == pytest.approx(tight.pressure_drop, rel=1e-6)


def test_navier_stokes_stopped_before_its_tolerance_says_so():
    """A Picard iteration cut short is flagged, with its last change above the
    tolerance, rather than passed off as the steady state."""
    fluid, h = bed_fluid(10)
    cut = MacSystem(fluid, h, MU, inlet_velocity=0.1).solve(density=1.2, max_picard=2)
    assert cut.picard_iterations == 2 and not cut.converged
    assert cut.picard_change > 1e-6


def test_closed_bed_is_refused():
    fluid = np.ones((3, 3, 5), bool)
    fluid[:, :, 2] = False
    with pytest.raises(ValueError, match="no gas path"):
        MacSystem(fluid, 1e-3, MU, inlet_velocity=0.1)


# ----------------------------------------------------------------------------- analysis


def test_pore_flow_analysis_record():
    """The analysis on a view of a random bed: the solved and the MDCT pressure drops are
    positive, the outflow is the inlet's, effective + ineffective = all voids for both
    classifications, and the same bed again is not solved again."""
    pos = random_bed(40, 0.0012, [0, 0, 0], [0.01] * 3, seed=2)
    cfg = PoreFlow.Config(type="pore_flow", region={"lower": [0, 0, 0],
                                                    "upper": [0.01] * 3},
                          voxel_size=0.01 / 12, superficial_velocity=0.01)
    a = PoreFlow(cfg)
    view = view_of(pos, np.full(40, 0.0012))
    decl = a.declare(view)
    rec = a.compute(view)
    names = {v.name for v in decl.variables}
    assert set(rec) <= names and len(rec["layer_pressure"]) == 12 + 4
    assert rec["pressure_drop"] > 0 and rec["mdct_pressure_drop"] > 0
    assert rec["superficial_velocity"] == pytest.approx(0.01, rel=1e-9)
    for prefix in ("", "sweep_"):
        assert (rec[prefix + "effective_void_fraction"]
                + rec[prefix + "ineffective_void_fraction"]) == pytest.approx(
                    rec["void_fraction"], rel=1e-12)
    assert rec["sweep_effective_void_fraction"] <= rec["effective_void_fraction"]
    assert rec["mass_error"] < 1e-9 and rec["recomputed"] == 1
    assert rec["converged"] == 1 and rec["picard_change"] == 0.0
    assert a.compute(view)["recomputed"] == 0


def test_clogged_bed_records_an_infinite_pressure_drop():
    """A slab of spheres closing the whole cross-section: no gas path, so the record says
    the bed is clogged (infinite pressure drop, no flow) rather than failing the run."""
    x = (np.arange(10) + 0.5) * 0.001
    X, Y = np.meshgrid(x, x, indexing="ij")
    pos = np.column_stack([X.ravel(), Y.ravel(), np.full(100, 0.005)])
    cfg = PoreFlow.Config(type="pore_flow", region={"lower": [0, 0, 0],
                                                    "upper": [0.01] * 3},
                          voxel_size=0.001, superficial_velocity=0.01)
    a = PoreFlow(cfg)
    view = view_of(pos, np.full(100, 0.0008))
    a.declare(view)
    rec = a.compute(view)
    assert rec["pressure_drop"] == np.inf and rec["mdct_pressure_drop"] == np.inf
    assert rec["superficial_velocity"] == 0.0 and rec["effective_void_fraction"] == 0.0
    assert rec["converged"] == 0


@pytest.mark.parametrize(("over", "message"), [
    ({"voxel_size": 0.003}, "not a whole number of cells"),
    ({"buffer": [-1, 2]}, "buffer"),
    ({"superficial_velocity": 0.0}, "superficial_velocity"),
])
def test_bad_input_names_the_field(over, message):
    cfg = {"type": "pore_flow", "region": {"lower": [0, 0, 0], "upper": [0.01] * 3},
           "voxel_size": 0.001, "superficial_velocity": 0.01} | over
    with pytest.raises((ValidationError, ValueError), match=message):
        PoreFlow(PoreFlow.Config(**cfg))
