"""The pore-resolved solve's convection: the operator against a plain-Python oracle
(upwind, and central and QUICK by deferred correction), its order of accuracy on a smooth
field (first order upwind, second order central and QUICK), and the Picard iteration at
particle Reynolds numbers up to 100 (converged on the residual of the full nonlinear
equations, the record honest when it is cut short)."""

from __future__ import annotations

import numpy as np
import pytest
from test_pore_flow import MU, bed_fluid

from granflow_gas.pore_stokes import CONVECTION_SCHEMES, MacSystem


def unknown_vector(system: MacSystem, faces) -> np.ndarray:
    u = np.zeros(system.n_velocity)
    for c in range(3):
        u[system.num[c][system.act[c]]] = faces[c][system.act[c]]
    return u


def random_faces(system: MacSystem, seed: int):
    """A random field on the face unknowns (zero elsewhere, the given inflow at a
    velocity inlet), mostly along +z as through a bed."""
    rng = np.random.default_rng(seed)
    faces = []
    for c in range(3):
        f = np.zeros(system.face_shape[c])
        f[system.act[c]] = rng.normal(0.3 if c == 2 else 0.0, 0.2, int(system.act[c].sum()))
        faces.append(f)
    if system.velocity_inlet:
        faces[2][:, :, 0] = system.known_inlet
    return tuple(faces)


def oracle_side_velocity(system, faces, c, d, s, f):
    """The advecting velocity through side s (along d) of face f's control volume."""
    if d == c:
        b = list(f)
        b[c] += s
        if 0 <= b[c] < system.face_shape[c][c]:
            return 0.5 * (faces[c][f] + faces[c][tuple(b)])
        return faces[c][f] if c == 2 else 0.5 * faces[c][f]
    total = 0.0
    for shift in (-1, 0):
        e = list(f)
        e[c] += shift
        e[d] += 1 if s > 0 else 0
        if all(0 <= e[a] < system.face_shape[d][a] for a in range(3)):
            total += 0.5 * faces[d][tuple(e)]
    return total


def van_leer_increment(rise: float, step: float) -> float:
    """van Leer's limited slope times the cell: psi(r) step with r = rise / step and
    psi(r) = (r + |r|) / (1 + |r|): the harmonic mean 2 rise step / (rise + step) of two
    slopes of one sign, 0 at an extremum."""
    if step == 0.0:
        return 0.0
    r = rise / step
    return (r + abs(r)) / (1.0 + abs(r)) * step


def oracle_convection(system: MacSystem, faces, density: float, scheme: str) -> np.ndarray:
    """The scaled convective term of every face unknown, face by face and side by side:
    sum over the sides of (outward flux) x (transported value)."""
    scale = density * system.h / system.mu
    result = np.zeros(system.n_velocity)
    for c in range(3):
        shape = system.face_shape[c]
        for f in zip(*np.nonzero(system.act[c]), strict=True):
            f = tuple(int(i) for i in f)
            total = 0.0
            for d in range(3):
                for s in (-1, 1):
                    out = s * oracle_side_velocity(system, faces, c, d, s, f)
                    g = list(f)
                    g[d] += s
                    g = tuple(g)
                    inside = 0 <= g[d] < shape[d]
                    here = faces[c][f]
                    if inside and system.act[c][g]:
                        upwind = here if out > 0 else faces[c][g]
                        value = upwind
                        if scheme != "upwind":
                            value = 0.5 * (here + faces[c][g])
                        if scheme in ("quick", "van_leer"):
                            far = list(f if out > 0 else g)
                            far[d] += -s if out > 0 else s
                            far = tuple(far)
                            downwind = faces[c][g] if out > 0 else here
                            has_far = 0 <= far[d] < shape[d] and system.act[c][far]
                            if scheme == "quick" and has_far:
                                value = 0.75 * upwind + 0.375 * downwind \
                                    - 0.125 * faces[c][far]
                            elif scheme == "van_leer":
                                value = upwind
                                if has_far:
                                    value += 0.5 * van_leer_increment(
                                        upwind - faces[c][far], downwind - upwind)
                    elif (c == 2 and d == 2 and s < 0 and system.velocity_inlet
                          and g[2] == 0):
                        value = here if out > 0 else system.known_inlet[f[0], f[1]]
                    elif not inside and c == 2 and d == 2:
                        value = here                # the same velocity beyond
                    else:
                        value = here if out > 0 else 0.0   # a solid, or a wall
                    total += out * value
            result[system.num[c][f]] = scale * total
    return result


@pytest.mark.parametrize("scheme", CONVECTION_SCHEMES)
@pytest.mark.parametrize("inlet", ["velocity", "pressure"])
def test_convection_operator_against_oracle(scheme, inlet):
    """Matrix times the unknowns minus the right-hand side (the deferred correction
    included) is the oracle's sum over the control volumes' sides, to rounding (1e-12 of
    the largest term), on a 6 x 5 x 7 grid with solid voxels, for a random field."""
    fluid = np.ones((6, 5, 7), bool)
    fluid[2, 2, 2:4] = False
    fluid[4, 1, 5] = False
    fluid[0, 3, 1] = False
    kwargs = {"inlet_velocity": 0.2} if inlet == "velocity" else {"inlet_pressure": 1.0}
    system = MacSystem(fluid, 1e-3, MU, **kwargs)
    faces = random_faces(system, seed=4)
    C, rhs = system.convection_block(faces, 1.2, scheme)
    got = C @ unknown_vector(system, faces) - rhs
    expected = oracle_convection(system, faces, 1.2, scheme)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12 * np.abs(expected).max())


def smooth_field(x, y, z):
    """A smooth velocity field with a mean flow (so upwinding matters), period 1 m."""
    t = 2 * np.pi
    return (1.0 + 0.3 * np.sin(t * y + 1.0) * np.cos(t * z),
            0.5 + 0.4 * np.sin(t * x) * np.sin(t * z + 0.5),
            0.8 + 0.3 * np.cos(t * x + 0.3) * np.sin(t * y))


def divergence_of_flux(c, x, y, z, delta=1e-5):
    """sum_d d(u_d u_c)/dx_d of the smooth field, by central differences of step 1e-5 m
    (error ~1e-9, far below the discretisation errors measured)."""
    total = 0.0
    point = [x, y, z]
    for d in range(3):
        hi, lo = list(point), list(point)
        hi[d] = hi[d] + delta
        lo[d] = lo[d] - delta
        uh, ul = smooth_field(*hi), smooth_field(*lo)
        total += (uh[d] * uh[c] - ul[d] * ul[c]) / (2 * delta)
    return total


def truncation_error(scheme: str, n: int) -> float:
    """Largest error of the discrete div(u u) on the smooth field, over the face unknowns
    three voxels or more from every boundary of an open n^3 box of side 1 m."""
    h = 1.0 / n
    system = MacSystem(np.ones((n, n, n), bool), h, 1.0, inlet_pressure=1.0)
    faces, where = [], []
    for c in range(3):
        idx = np.indices(system.face_shape[c]).astype(float)
        pos = [(idx[a] + (0.0 if a == c else 0.5)) * h for a in range(3)]
        faces.append(smooth_field(*pos)[c] * system.act[c])
        interior = np.all([(idx[a] >= 3) & (idx[a] <= system.face_shape[c][a] - 4)
                           for a in range(3)], axis=0)
        where.append((interior & system.act[c], pos))
    C, rhs = system.convection_block(tuple(faces), 1.0, scheme)
    discrete = (C @ unknown_vector(system, faces) - rhs) / h**2   # scale = rho h / mu = h
    worst = 0.0
    for c in range(3):
        mask, pos = where[c]
        rows = system.num[c][mask]
        exact = divergence_of_flux(c, *(p[mask] for p in pos))
        worst = max(worst, float(np.abs(discrete[rows] - exact).max()))
    return worst


@pytest.mark.parametrize(("scheme", "order"), [("upwind", 1), ("central", 2),
                                                ("quick", 2), ("van_leer", 1)])
def test_convection_order_of_accuracy(scheme, order):
    """On a smooth field the discrete div(u u) converges as h (upwind: the numerical
    viscosity |u| h / 2) or h^2 (central, QUICK). Halving h from 1/12 to 1/24 divided
    the largest error by 1.91 (upwind), 3.91 (central) and 4.82 (QUICK: its side value is
    third order, the flux through the side second, so its order is 2 with a third-order
    part still visible; 4.48 from 1/24 to 1/48) and 2.01 (van Leer: its limiter falls
    back to upwind at every extremum of the transported velocity, so the largest error
    is first order; 2.13 from 1/24 to 1/48): the observed order log2(ratio) is held to
    [order - 0.2, order + 0.5], and the second-order schemes are at least 5 times more
    accurate than upwind at 1/24."""
    coarse, fine = truncation_error(scheme, 12), truncation_error(scheme, 24)
    assert order - 0.2 <= np.log2(coarse / fine) <= order + 0.5
    if order == 2:
        assert fine < truncation_error("upwind", 24) / 5


@pytest.mark.parametrize("scheme", CONVECTION_SCHEMES)
def test_plates_have_no_convection_in_any_scheme(scheme):
    """Fully developed flow between plates: the convective term vanishes, so every
    scheme gives Poiseuille's (Stokes) flow rate at any density (1e-10)."""
    n = 8
    h = 1e-3 / n
    fluid = np.ones((n, 1, 4), bool)
    stokes = MacSystem(fluid, h, MU, inlet_pressure=1.0, side_walls=(True, False)).solve()
    ns = MacSystem(fluid, h, MU, inlet_pressure=1.0, side_walls=(True, False)).solve(
        density=1000.0, convection=scheme)
    assert ns.flow_rate == pytest.approx(stokes.flow_rate, rel=1e-10)
    assert ns.converged and ns.convection == scheme


def full_residual(system: MacSystem, result, density: float, scheme: str) -> float:
    """The relative residual of the nonlinear equations at a solution, assembled here
    from the blocks (not the solver's own number)."""
    import scipy.sparse as sp

    A, rhs_u = system.viscous_blocks()
    G, D, rhs_m, rhs_c = system.pressure_blocks()
    C, rhs_conv = system.convection_block(result.velocity, density, scheme)
    K = sp.bmat([[A + C, G], [D, None]], format="csr")
    b = np.concatenate([rhs_u + rhs_m + rhs_conv, rhs_c])
    p = result.pressure[system.cell] * system.h / system.mu
    x = np.concatenate([unknown_vector(system, result.velocity), p])
    return float(np.linalg.norm(K @ x - b) / np.linalg.norm(b))


@pytest.mark.parametrize(("scheme", "reynolds"), [("upwind", 100), ("van_leer", 100),
                                                   ("quick", 60), ("central", 40)])
def test_picard_converges_at_high_reynolds(scheme, reynolds):
    """The 40-sphere bed (spheres of 2.4 mm, 10 voxels a side: 2.4 voxels a diameter) at
    particle Reynolds numbers rho u d / mu up to 100: the under-relaxed Picard iteration
    (0.7) meets its tolerance (1e-6) on the residual of the full nonlinear equations,
    which an independent assembly at the result confirms; mass is conserved (1e-9) and
    the pressure drop is above Stokes's (by 2x from Re 40 on). Measured: upwind 64
    solves at Re 100, van Leer 41, QUICK 44 at Re 60, central 76 at Re 40; QUICK at Re
    100 and central at Re 60 (cell Reynolds numbers u h / nu of 40 and 25) did not
    converge in 100 (a limit cycle; the record says so, below)."""
    fluid, h = bed_fluid(10)
    u = reynolds * MU / (1.204 * 0.0024)
    system = MacSystem(fluid, h, MU, inlet_velocity=u)
    stokes = system.solve()
    ns = system.solve(density=1.204, convection=scheme, max_picard=100)
    assert ns.converged and ns.residual <= 1e-6
    assert full_residual(system, ns, 1.204, scheme) == pytest.approx(ns.residual,
                                                                      rel=1e-6)
    assert ns.mass_error < 1e-9
    assert ns.pressure_drop > 2 * stokes.pressure_drop


def test_cut_short_is_flagged_with_its_residual():
    """Stopped after three linear solves at Re 100: not converged, and the residual
    recorded is the nonlinear one at the state returned (above the tolerance), as
    an independent assembly there gives it."""
    fluid, h = bed_fluid(10)
    u = 100 * MU / (1.204 * 0.0024)
    system = MacSystem(fluid, h, MU, inlet_velocity=u)
    cut = system.solve(density=1.204, convection="quick", max_picard=3)
    assert cut.picard_iterations == 3 and not cut.converged
    assert cut.residual > 1e-6 and cut.picard_change > 1e-6
    assert full_residual(system, cut, 1.204, "quick") == pytest.approx(cut.residual,
                                                                        rel=1e-6)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"convection": "second_order"}, "convection scheme 'second_order' is not one of "
                                     "upwind, central, quick"),
    ({"relaxation": 0.0}, r"relaxation 0.0 is not in \(0, 1\]"),
    ({"relaxation": 1.5}, r"relaxation 1.5 is not in \(0, 1\]"),
])
def test_bad_scheme_or_relaxation_is_refused(kwargs, message):
    fluid, h = bed_fluid(6)
    with pytest.raises(ValueError, match=message):
        MacSystem(fluid, h, MU, inlet_velocity=0.1).solve(density=1.2, **kwargs)


def test_iterative_navier_stokes_matches_direct_and_repeats(monkeypatch):
    """The GMRES path of a Navier-Stokes solve (AIR multigrid on the momentum matrix with
    convection, the hierarchies kept from step to step while GMRES converges with them in
    1.5 times the iterations it took when they were built) at Re 20 on the 40-sphere bed:
    the direct path's pressure drop (1e-6, both converged to a residual of 1e-8), fewer
    set-ups than Picard steps, and the same bits when solved again."""
    import granflow_gas.pore_stokes as pore_stokes

    fluid, h = bed_fluid(10)
    u = 20 * MU / (1.204 * 0.0024)
    direct = MacSystem(fluid, h, MU, inlet_velocity=u).solve(
        density=1.204, picard_tolerance=1e-8, max_picard=100)
    monkeypatch.setattr(pore_stokes, "DIRECT_LIMIT", 0)
    first, again = (MacSystem(fluid, h, MU, inlet_velocity=u).solve(
        density=1.204, picard_tolerance=1e-8, max_picard=100) for _ in range(2))
    assert direct.converged and first.converged and first.iterations > 0
    assert 2 <= first.hierarchy_builds < first.picard_iterations
    assert direct.hierarchy_builds == 0
    assert first.pressure_drop == pytest.approx(direct.pressure_drop, rel=1e-6)
    assert again.pressure_drop == first.pressure_drop
    for a, b in zip(first.velocity, again.velocity, strict=True):
        np.testing.assert_array_equal(a, b)


def test_analysis_passes_the_scheme_and_names_bad_values():
    """``pore_flow`` with ``navier_stokes``: the scheme reaches the solve (upwind and
    QUICK records differ, both converged); a scheme or relaxation out of range is refused
    naming the field."""
    from pydantic import ValidationError
    from test_porous_bed import random_bed, view_of

    from granflow_gas import PoreFlow

    pos = random_bed(40, 0.0012, [0, 0, 0], [0.01] * 3, seed=2)
    base = {"type": "pore_flow", "region": {"lower": [0, 0, 0], "upper": [0.01] * 3},
            "voxel_size": 0.001, "superficial_velocity": 0.05, "navier_stokes": True}
    records = {}
    for scheme in ("upwind", "quick"):
        analysis = PoreFlow(PoreFlow.Config(**base, convection=scheme))
        view = view_of(pos, np.full(40, 0.0012))
        analysis.declare(view)
        records[scheme] = analysis.compute(view)
        assert records[scheme]["converged"] == 1
        assert records[scheme]["residual"] <= 1e-6
    assert records["quick"]["pressure_drop"] != pytest.approx(
        records["upwind"]["pressure_drop"], rel=1e-3)
    with pytest.raises(ValidationError, match="convection"):
        PoreFlow.Config(**base, convection="second_order")
    with pytest.raises(ValidationError, match="relaxation"):
        PoreFlow.Config(**base, relaxation=0.0)


def test_analysis_says_what_its_solve_is_doing():
    """A solve of minutes inside a run says where it is: ``pore_flow`` passes a line per
    nonlinear residual to the view's ``busy`` (the CLI shows it), and with nobody
    listening (``busy`` None) computes the same record."""
    from test_porous_bed import random_bed, view_of

    from granflow_gas import PoreFlow

    pos = random_bed(40, 0.0012, [0, 0, 0], [0.01] * 3, seed=2)
    config = PoreFlow.Config(type="pore_flow", region={"lower": [0, 0, 0],
                                                         "upper": [0.01] * 3},
                             voxel_size=0.001, superficial_velocity=0.05,
                             navier_stokes=True)
    lines: list[str] = []
    records = []
    for busy in (lines.append, None):
        analysis = PoreFlow(config)
        view = view_of(pos, np.full(40, 0.0012))
        view.busy = busy
        analysis.declare(view)
        records.append(analysis.compute(view))
    # what it is set to solve, then a line per nonlinear residual
    assert len(lines) == 1 + records[0]["picard_iterations"]
    assert lines[0].startswith("pore_flow: Navier-Stokes on ") and "unknowns)" in lines[0]
    assert "linear solve 1," in lines[1] and "(to 1e-06)" in lines[-1]
    assert records[0]["pressure_drop"] == records[1]["pressure_drop"]
    assert analysis.notes == []  # converged: nothing to tell
    # stopped short of its tolerance: a note for the user, beside the record's flag
    short = PoreFlow(config.model_copy(update={"max_picard": 3}))
    view = view_of(pos, np.full(40, 0.0012))
    short.declare(view)
    assert short.compute(view)["converged"] == 0
    assert len(short.notes) == 1 and "stopped at the residual" in short.notes[0]
    assert "after 3 linear solves" in short.notes[0] and "max_picard (now 3)" in short.notes[0]


def test_upwind_numerical_viscosity_raises_the_pressure_drop():
    """Through the 40-sphere bed at Re 20 the first-order upwind solution has the higher
    pressure drop (its numerical viscosity |u| h / 2 acts like extra viscosity growing
    with the velocity), the second-order ones agree with each other more closely than
    with upwind, and at Re 0.002, where convection is negligible, every scheme gives
    Stokes's (1e-3; the correction is first order in Re on this bed, 1.3e-3 at Re 0.02).
    Measured at Re 20: upwind 0.4145 Pa, QUICK 0.4024, central 0.3956."""
    fluid, h = bed_fluid(10)
    fast = MacSystem(fluid, h, MU, inlet_velocity=20 * MU / (1.204 * 0.0024))
    dp = {s: fast.solve(density=1.204, convection=s, max_picard=100).pressure_drop
          for s in ("upwind", "quick", "central")}
    assert dp["upwind"] > 1.02 * dp["quick"] and dp["upwind"] > 1.02 * dp["central"]
    assert abs(dp["quick"] - dp["central"]) < abs(dp["upwind"] - dp["quick"])
    slow = MacSystem(fluid, h, MU, inlet_velocity=0.002 * MU / (1.204 * 0.0024))
    stokes = slow.solve().pressure_drop
    for s in ("upwind", "quick", "central"):
        assert slow.solve(density=1.204, convection=s).pressure_drop == pytest.approx(
            stokes, rel=1e-3)
