"""The unresolved gas's explicit convection and viscous stress (``convection``,
``viscous_stress``, ``wall_slip``): the kernel against a plain per-face loop of its
definition on a grid with every kind of boundary; plane Poiseuille flow against the
parabola at three resolutions; a uniform flow stays uniform (periodic, and between an
inlet and an outlet); a sine of the transverse velocity advected (upwind: its exact
discrete decay; van Leer: bounded, and a step keeps its place); a decaying shear wave;
the stability check; the options off give what the step gave before they existed."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from test_staggered import SHAPE, _gas

from granflow.fields.grid import CellGrid
from granflow_gas.staggered import FaceBoundary, StaggeredGas
from granflow_gas.staggered_kernels import momentum_terms

DATA = Path(__file__).parent / "data"


# --------------------------------------------------------------------------- the oracle
def _oracle(gas: StaggeredGas, eps: np.ndarray, scheme: str, viscous: bool,
            free_slip: bool, dt: float) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The explicit force and its diagonal weight face by face, from the definitions:
    the control volume of a face is the halves of the cells beside it; through its sides
    along the face's axis the gas moves with the mean of the two faces' eps u, across
    it with the mean over the cells beside the face of their faces' eps u; it carries
    the upwind face's velocity (van Leer: plus half the limiter psi(r) = (r + |r|) / (1
    + |r|) of the downwind difference). A wall beside: no-slip velocity 0 half a cell
    away (free-slip: no flux); an outlet: the face's own velocity, no viscous flux; an
    inlet: velocity 0 half a cell away where its patch covers a cell beside the face's
    place on it, a wall on the rest of that face. Van Leer's correction is Sweby's, times 1 - C
    (C = |eps u| dt / (eps h) at the side, eps the two faces' mean)."""
    g = gas.grid
    n = g.shape
    h = g.spacing
    u = gas.face_velocity
    rho, mu = gas.density, gas.viscosity

    def cells_beside(a, idx):
        i = idx[a]
        if g.periodic[a] and i in (0, n[a]):
            layers = [(n[a] - 1, 0.5), (0, 0.5)]
        elif i == 0:
            layers = [(0, 1.0)]
        elif i == n[a]:
            layers = [(n[a] - 1, 1.0)]
        else:
            layers = [(i - 1, 0.5), (i, 0.5)]
        out = []
        for layer, w in layers:
            c = list(idx)
            c[a] = layer
            out.append((tuple(c), w))
        return out

    def face_eps(a, idx):
        return sum(w * eps[c] for c, w in cells_beside(a, idx))

    def flux(a, idx):
        return face_eps(a, idx) * u[a][idx]

    def neighbour(a, idx, d, offset):
        idx = list(idx)
        if g.periodic[a] and idx[a] == n[a]:
            idx[a] = 0
        j = idx[d] + offset
        if g.periodic[d]:
            j %= n[d]
        elif j < 0 or j > (n[d] if d == a else n[d] - 1):
            boundary = gas.boundaries[d][0 if offset < 0 else 1]
            if boundary.kind == "inlet" and boundary.mask is not None:
                # the inlet where its patch covers a cell beside the face's place on the
                # boundary, a wall on the rest of that face
                spots = []
                for b in (b for b in range(3) if b != d):
                    if b == a:
                        cells = {(idx[a] - 1) % n[a], idx[a] % n[a]} if g.periodic[a] \
                            else {max(idx[a] - 1, 0), min(idx[a], n[a] - 1)}
                    else:
                        cells = {idx[b]}
                    spots.append(cells)
                covered = any(boundary.mask[p, q] for p in spots[0] for q in spots[1])
                return "inlet" if covered else "wall"
            return {"wall": "wall", "outlet": "open", "inlet": "inlet"}[boundary.kind]
        idx[d] = j
        idx = tuple(idx)
        if d != a and gas._fixed[a][idx] and gas._given_flux[a][idx] == 0.0:
            return "wall"
        return idx

    def value(slot, own):
        if isinstance(slot, tuple):
            return u_a[slot]
        return own if slot == "open" else 0.0

    force, diagonal = [], []
    for a in range(3):
        u_a = u[a]
        f_out = np.zeros(u_a.shape)
        d_out = np.zeros(u_a.shape)
        for idx in np.ndindex(*u_a.shape):
            if gas._fixed[a][idx]:
                continue
            own = u_a[idx]
            conv = outflow = visc = weight = 0.0
            for d in range(3):
                if g.periodic[d] and n[d] == 1:
                    continue    # nothing varies along d, and its weight would be false
                for side in (-1, 1):
                    near = neighbour(a, idx, d, side)
                    if d == a:
                        F = (0.5 * (flux(a, idx) + flux(a, near)) if isinstance(near, tuple)
                             else flux(a, idx))
                    else:
                        F = 0.0
                        for c, w in cells_beside(a, idx):
                            face = list(c)
                            face[d] += 1 if side > 0 else 0
                            F += w * flux(d, tuple(face))
                    if side > 0:
                        up, down, far = ((idx, near, neighbour(a, idx, d, -1)) if F >= 0
                                         else (near, idx, neighbour(a, idx, d, 2)))
                    else:
                        up, down, far = ((near, idx, neighbour(a, idx, d, -2)) if F >= 0
                                         else (idx, near, neighbour(a, idx, d, 1)))
                    phi = value(up, own)
                    if (scheme == "van_leer" and isinstance(up, tuple)
                            and isinstance(down, tuple) and isinstance(far, tuple)):
                        dd = u_a[down] - phi
                        if dd != 0.0:
                            r = (phi - u_a[far]) / dd
                            courant = abs(F) * dt / (0.5 * (face_eps(a, idx)
                                                            + face_eps(a, near)) * h[d])
                            phi += 0.5 * (r + abs(r)) / (1 + abs(r)) * max(1 - courant, 0.0) * dd
                    if scheme != "none":
                        conv += side * F * phi / h[d]
                        outflow += max(side * F, 0.0) / h[d]
                    if not viscous:
                        continue
                    if isinstance(near, tuple):
                        e = 0.5 * (face_eps(a, idx) + face_eps(a, near))
                        visc += e * (u_a[near] - own) / h[d] ** 2
                        weight += e / h[d] ** 2
                    elif near == "inlet" or (near == "wall" and not free_slip):
                        visc += face_eps(a, idx) * (0.0 - own) / (0.5 * h[d]) / h[d]
                        weight += face_eps(a, idx) / (0.5 * h[d]) / h[d]
            f_out[idx] = mu * visc - rho * conv
            d_out[idx] = rho * outflow + mu * weight
        force.append(f_out)
        diagonal.append(d_out)
    return force, diagonal


@pytest.mark.parametrize(("scheme", "viscous", "free_slip"), [
    ("upwind", False, False), ("van_leer", False, False), ("none", True, False),
    ("none", True, True), ("van_leer", True, False), ("upwind", True, True)])
def test_kernel_against_a_face_by_face_oracle(scheme, viscous, free_slip):
    """On the 3 x 2 x 4 grid with an outlet, a wall, a periodic axis, a masked inlet, a
    second outlet and a closed cell, random velocities and void fractions: the kernel's
    force and diagonal weight are the oracle's to 1e-12 (relative to the largest; the
    sums run in another order)."""
    gas = StaggeredGas(_gas().grid, 1.2, 0.3, "A", np.zeros(3), _gas().boundaries,
                       face_velocity=_gas().face_velocity, convection=scheme,
                       viscous_stress=viscous, free_slip=free_slip)
    eps = 0.4 + 0.5 * np.random.default_rng(3).random(SHAPE)
    dt = 0.005  # Courant numbers 0.01-1.5: the correction's 1 - C, and none above 1
    expected_force, expected_diagonal = _oracle(gas, eps, scheme, viscous, free_slip, dt)
    to_faces = gas._to_faces_all
    face_u = gas._face_velocity_all()
    eps_faces = to_faces @ eps.ravel()
    force, diagonal = momentum_terms(
        gas._face_axis, gas._free_all, face_u, eps_faces * face_u, eps_faces,
        gas._stencil, gas._edge_faces, gas._edge_weight, gas._edge_count,
        gas.grid.spacing, gas.density,
        gas.viscosity, gas._scheme, viscous, free_slip, dt, gas._flat_axis)
    for got, want in ((force, expected_force), (diagonal, expected_diagonal)):
        want_all = np.concatenate([w.ravel() for w in want])
        assert np.abs(want_all).max() > 0
        np.testing.assert_allclose(got, want_all, rtol=0,
                                   atol=1e-12 * np.abs(want_all).max())


# --------------------------------------------------------------------------- test scenes
def _box(shape, size, periodic, boundaries=None, rho=1.0, mu=1.0, gravity=(0.0, 0.0, 0.0),
         **options) -> StaggeredGas:
    grid = CellGrid((0.0, 0.0, 0.0), size, shape, periodic=periodic)
    sides = [[FaceBoundary("periodic")] * 2 if periodic[a]
             else [FaceBoundary("wall"), FaceBoundary("wall")] for a in range(3)]
    for a, pair in (boundaries or {}).items():
        sides[a] = pair
    return StaggeredGas(grid, rho, mu, "A", np.asarray(gravity, float), sides, **options)


def _advance(gas: StaggeredGas, dt: float, steps: int) -> None:
    """``steps`` steps of gas alone (void fraction 1, no particles)."""
    shape = gas.grid.shape
    eps = np.ones(shape)
    k = np.zeros(shape)
    source = np.zeros(shape + (3,))
    for _ in range(steps):
        gas.step(dt, eps, eps, k, source)


def _poiseuille_error(cells: int, wall_slip_free: bool = False) -> tuple[float, float]:
    """Plane Poiseuille flow between walls at y = 0 and H = 1, driven by a body force
    rho g_x = G = 8 (centre-line speed 1 for mu = 1), x and z periodic one cell: run
    from rest to steady state (the slowest mode's decay e^-pi^2 nu t, to 1e-10: t =
    2.35 H^2/nu), return the largest deviation of u_x from the parabola G y (H - y) / (2
    mu) over the centre-line speed, and the largest deviation from the discrete
    solution, the parabola plus G h^2 / (8 mu) (a second difference is exact on a
    parabola; the wall half a cell away, velocity 0 by the mirror ghost -u, adds that
    constant)."""
    gas = _box((1, cells, 1), (1.0, 1.0, 1.0), (True, False, True), gravity=(8.0, 0, 0),
               viscous_stress=True)
    h = 1.0 / cells
    dt = 0.3 * h * h    # stability number 0.3 x 3 (the walls' side; x, z one periodic cell)
    _advance(gas, dt, int(math.ceil(2.35 / dt)))
    y = gas.grid.centres(1)
    exact = 4.0 * y * (1.0 - y)
    u = gas.face_velocity[0][0, :, 0]
    return float(np.abs(u - exact).max()), float(np.abs(u - exact - h * h).max())


@pytest.mark.parametrize("cells", [8, 16])
def test_plane_poiseuille_reaches_the_parabola(cells):
    """Between no-slip walls the steady profile is the parabola plus (h/H)^2 of the
    centre-line speed, everywhere (to 1e-8: what is left of the start): the error
    against the parabola is 1/N^2, 1.56e-2 at 8 cells and 3.9e-3 at 16 (second
    order); 32 cells, 9.8e-4, is the validation test below."""
    error, discrete = _poiseuille_error(cells)
    assert discrete < 1e-8
    assert error == pytest.approx(1.0 / cells**2, rel=1e-6)


@pytest.mark.validation
def test_plane_poiseuille_at_32_cells():
    error, discrete = _poiseuille_error(32)
    assert discrete < 1e-8
    assert error == pytest.approx(1.0 / 32**2, rel=1e-6)


@pytest.mark.parametrize("scheme", ["upwind", "van_leer"])
def test_a_channel_flow_develops_from_a_uniform_inlet(scheme):
    """Gas enters a channel of height H = 1 and length 4 H at a uniform U = 5 m/s
    between no-slip walls (nu = 1: Re = U H / nu = 5), 8 cells across, and leaves at an
    outlet: in the steady state (3 viscous times) the velocity from x = 3 H on is the
    developed discrete profile A (y (H - y) + h^2 / 4) whose mean is U (A = U / (H^2 / 6 +
    h^2 / 3)), to 1e-6 of its peak, and the pressure gradient there is 12 mu U / (H^2 (1 +
    2 / N^2)) to 1e-4 (the rest of the entrance region's decay): the inlet, the outlet,
    the convection and the viscous stress together."""
    cells = 8
    inlet = FaceBoundary("inlet", velocity=5.0, mask=np.ones((cells, 1), bool))
    gas = _box((4 * cells, cells, 1), (4.0, 1.0, 1.0 / cells), (False, False, True),
               boundaries={0: [inlet, FaceBoundary("outlet", pressure=0.0)]},
               convection=scheme, viscous_stress=True)
    h = 1.0 / cells
    dt = 0.8 / (5.0 / h**2 + 5.0 / h)   # stability number 0.8 beside the walls
    _advance(gas, dt, int(3.0 / dt))
    assert gas.stability_number < 1.0
    y = gas.grid.centres(1)
    a = 5.0 / (1.0 / 6.0 + h * h / 3.0)
    developed = a * (y * (1.0 - y) + h * h / 4.0)
    u = gas.face_velocity[0][3 * cells:, :, 0]
    np.testing.assert_allclose(u, np.broadcast_to(developed, u.shape), rtol=0,
                               atol=1e-6 * developed.max())
    p = gas.pressure[3 * cells:, :, 0].mean(axis=1)
    gradient = -np.diff(p) / h
    np.testing.assert_allclose(gradient, 12.0 * 5.0 / (1.0 + 2.0 / cells**2), rtol=1e-4)


def test_free_slip_walls_let_a_body_force_accelerate_a_plug():
    """Free-slip walls take no shear: the channel's gas accelerates as one, u = g t on
    every face (to rounding)."""
    gas = _box((1, 8, 1), (1.0, 1.0, 1.0), (True, False, True), gravity=(8.0, 0, 0),
               viscous_stress=True, free_slip=True)
    _advance(gas, 0.004, 50)
    np.testing.assert_allclose(gas.face_velocity[0], 8.0 * 0.004 * 50, rtol=1e-12)


@pytest.mark.parametrize("scheme", ["upwind", "van_leer"])
def test_uniform_flow_stays_uniform(scheme):
    """Fully periodic, an oblique uniform flow; and x from an inlet to an outlet, y
    between free-slip walls, z periodic, the viscous stress on as well: after 20 steps
    at stability numbers 0.18 and 0.25 every free face has the velocity it started with, to
    1e-12 (the inlet's free stream reaches the outlet unchanged)."""
    gas = _box((5, 4, 3), (0.5, 0.4, 0.3), (True, True, True), rho=1.2, mu=1.8e-5,
               convection=scheme, viscous_stress=True)
    oblique = (1.0, 0.5, -0.3)
    for a in range(3):
        gas.face_velocity[a][...] = oblique[a]
    _advance(gas, 0.01, 20)
    for a in range(3):
        np.testing.assert_allclose(gas.face_velocity[a], oblique[a], rtol=1e-12)
    assert gas.stability_number == pytest.approx(
        0.01 * (1.0 + 0.5 + 0.3) / 0.1
        + 0.01 * 1.8e-5 / 1.2 * 2 * 3 / 0.01, rel=1e-12)
    inlet = FaceBoundary("inlet", velocity=2.0, mask=np.ones((4, 3), bool))
    gas = _box((6, 4, 3), (0.6, 0.4, 0.3), (False, False, True), rho=1.2, mu=1.8e-5,
               boundaries={0: [inlet, FaceBoundary("outlet", pressure=0.0)]},
               convection=scheme, viscous_stress=True, free_slip=True)
    gas.face_velocity[0][...] = 2.0
    _advance(gas, 0.0125, 20)
    np.testing.assert_allclose(gas.face_velocity[0], 2.0, rtol=1e-12)
    for a in (1, 2):
        np.testing.assert_allclose(gas.face_velocity[a], 0.0, rtol=0, atol=1e-12)


def _advected_sine(scheme: str, cells: int, steps: int, courant: float,
                   profile) -> tuple[StaggeredGas, np.ndarray]:
    """u_y(x) carried by a uniform u_x = 1 along a periodic x of length 1 (y and z
    periodic, one cell): the transverse velocity moves with the flow (div u = 0, so no
    pressure acts)."""
    gas = _box((cells, 1, 1), (1.0, 0.1, 0.1), (True, True, True), convection=scheme)
    x = gas.grid.centres(0)
    gas.face_velocity[0][...] = 1.0
    start = profile(x)
    gas.face_velocity[1][...] = start[:, None, None]
    _advance(gas, courant / cells, steps)
    return gas, start


def test_upwind_convection_decays_a_sine_as_its_discrete_form():
    """Upwind at Courant number C carries each Fourier mode by the factor 1 - C (1 -
    e^{-ikh}) a step (at C = 1/2 it is cos(kh/2) e^{-ikh/2}: no phase error): after one
    period (N / C steps) the sine is back in place times cos(kh/2)^(N/C), 0.734 for 32
    cells (to 1e-10)."""
    cells, courant = 32, 0.5
    steps = int(cells / courant)
    gas, start = _advected_sine("upwind", cells, steps, courant,
                                lambda x: np.sin(2 * np.pi * x))
    kh = 2 * np.pi / cells
    factor = abs(1 - courant * (1 - np.exp(-1j * kh))) ** steps
    assert factor == pytest.approx(math.cos(kh / 2) ** steps, rel=1e-12)
    assert 0.73 < factor < 0.74
    np.testing.assert_allclose(gas.face_velocity[1][:, 0, 0], factor * start, rtol=0,
                               atol=1e-10)
    np.testing.assert_allclose(gas.face_velocity[0], 1.0, rtol=1e-12)


def test_van_leer_converges_faster_and_bounds_a_step():
    """A sine after one period at C = 1/2, largest error against its start: upwind 0.264
    and 0.143 at 32 and 64 cells (first order), van Leer 0.048 and 0.018 (above first
    order: the limiter clips the extrema, so not quite second); van Leer below upwind's
    error by 5 x at 32 cells and converging faster. A velocity step (0 to 1 over half
    the box) after 0.25 of a period: nowhere above 1 or below 0 (TVD, to rounding), its
    mean kept (conservation, to 1e-13), and its front (where it crosses 1/2) within one
    cell of x0 + U t."""
    errors = {}
    for scheme in ("upwind", "van_leer"):
        for cells in (32, 64):
            gas, start = _advected_sine(scheme, cells, 2 * cells, 0.5,
                                        lambda x: np.sin(2 * np.pi * x))
            errors[scheme, cells] = np.abs(gas.face_velocity[1][:, 0, 0] - start).max()
    assert errors["van_leer", 32] < 0.2 * errors["upwind", 32]
    upwind_order = math.log2(errors["upwind", 32] / errors["upwind", 64])
    limited_order = math.log2(errors["van_leer", 32] / errors["van_leer", 64])
    assert 0.8 < upwind_order < 1.0
    assert limited_order > 1.3
    cells, courant = 32, 0.5
    steps = int(cells / courant)
    gas, start = _advected_sine("van_leer", cells, steps // 4, courant,
                                lambda x: ((x > 0.25) & (x < 0.75)).astype(float))
    v = gas.face_velocity[1][:, 0, 0]
    assert v.max() <= 1.0 + 1e-14 and v.min() >= -1e-14
    assert v.mean() == pytest.approx(start.mean(), rel=1e-13)
    x = gas.grid.centres(0)
    rising = np.flatnonzero((v[:-1] < 0.5) & (v[1:] >= 0.5))[0]
    crossing = x[rising] + (0.5 - v[rising]) / (v[rising + 1] - v[rising]) / cells
    assert abs(crossing - (0.25 + 0.25)) < 1.0 / cells


def test_a_shear_wave_decays_at_the_viscous_rate():
    """u_x = sin(k y), fully periodic, the viscous stress and van Leer convection on
    (the wave has no convection: u_x does not vary along x): each step multiplies it by
    1 - nu dt (4/h^2) sin^2(kh/2) (to 1e-12), and after nu k^2 t = 1 it is within 1.5 %
    of exp(-nu k^2 t) (16 cells a wavelength: the second difference's rate is low by
    (kh)^2/12 = 1.3 %)."""
    cells = 16
    mu, rho = 0.01, 1.0
    gas = _box((1, cells, 1), (0.1, 1.0, 0.1), (True, True, True), rho=rho, mu=mu,
               convection="van_leer", viscous_stress=True)
    k = 2 * np.pi
    y = gas.grid.centres(1)
    gas.face_velocity[0][...] = np.sin(k * y)[None, :, None]
    h = 1.0 / cells
    nu = mu / rho
    steps = 200
    dt = 1.0 / (nu * k * k) / steps
    _advance(gas, dt, steps)
    u = gas.face_velocity[0][0, :, 0]
    discrete = (1 - nu * dt * 4 / h**2 * np.sin(k * h / 2) ** 2) ** steps
    np.testing.assert_allclose(u, discrete * np.sin(k * y), rtol=0, atol=1e-12)
    assert discrete == pytest.approx(math.exp(-1.0), rel=0.015)


def test_options_off_give_the_step_before_the_terms_existed():
    """Three steps on the grid of every boundary kind, Model A and B, with the options
    off, against what the code before them gave (written then, commit 481595a, by the
    same steps: ``data/staggered_three_steps.json``, floats in hex): the kernels'
    arithmetic is the same, so the velocities and pressures agree to the last bits of
    the solver's dot products (1e-13; on the machine that wrote the file, bit for
    bit)."""
    reference = json.loads((DATA / "staggered_three_steps.json").read_text())
    for model in ("A", "B"):
        gas = _gas(model)
        assert not gas.has_momentum_terms
        rng = np.random.default_rng(21)
        eps = 0.4 + 0.1 * rng.random(SHAPE)
        for _ in range(3):
            eps1 = eps + 0.01 * rng.random(SHAPE)
            gas.step(2e-3, eps, eps1, 1e3 * rng.random(SHAPE),
                     rng.normal(size=SHAPE + (3,)))
            eps = eps1
        ref = reference[model]
        np.testing.assert_allclose(gas.pressure.ravel(),
                                   [float.fromhex(x) for x in ref["pressure"]],
                                   rtol=1e-13)
        for u, values in zip(gas.face_velocity, ref["face_velocity"], strict=True):
            np.testing.assert_allclose(u.ravel(), [float.fromhex(x) for x in values],
                                       rtol=1e-13, atol=1e-15)


# --------------------------------------------------------------------------- in a study
def _column(tmp_path, steps=60, **options):
    from test_unresolved import COLUMN_WALL, _column_gas, _lattice_bed, _sim

    return _sim(tmp_path, _lattice_bed(4), _column_gas("B", inlet=0.5, **options),
                walls=COLUMN_WALL, steps=steps)


def test_options_absent_or_off_run_the_same(tmp_path):
    """A free bed in an up-flow, 60 steps: the study without the new fields and with
    them off (convection none, viscous_stress false) give the same particles and gas,
    bit for bit; with them on, another gas."""
    runs = []
    for options in ({}, {"convection": "none", "viscous_stress": False},
                     {"convection": "van_leer", "viscous_stress": True}):
        sim = _column(tmp_path, **options)
        sim.run()
        runs.append((sim.state.position[: sim.state.n].copy(),
                     sim.fluid_solver.grid["gas_velocity"].copy()))
    for got, want in zip(runs[1], runs[0], strict=True):
        np.testing.assert_array_equal(got, want)
    assert not np.array_equal(runs[2][1], runs[0][1])


@pytest.mark.parametrize(("options", "match"), [
    ({"wall_slip": "free_slip"}, "wall_slip: 'free_slip' sets the walls of the viscous "
                                 "stress, which is off; set viscous_stress: true"),
    ({"convection": "quick"}, "convection.*'none', 'upwind' or 'van_leer'"),
    ({"viscous_stress": "sometimes"}, "viscous_stress"),
])
def test_bad_options_are_refused(tmp_path, options, match):
    from granflow.io.study import StudyError

    with pytest.raises(StudyError, match=match):
        _column(tmp_path, **options)


def test_the_stability_number_is_reported_and_an_unstable_step_stops_the_run(tmp_path):
    """A CFD step of 0.01 s with 1 cm cells and a 2 m/s inlet: the stability number at
    the inlet speed, 2 (+ the viscous 3 nu dt sum 1/h^2 = 0.0068), is reported with a
    warning and the advice; the run stops at the second CFD step (the first starts from
    rest), when the free gas above the bed moves at 2 m/s, with an InstabilityError
    that says so."""
    from test_unresolved import COLUMN_WALL, _column_gas, _lattice_bed, _sim

    from granflow.engine.guard import InstabilityError

    gas = _column_gas("B", inlet=2.0, coupling_interval=100, convection="upwind",
                      viscous_stress=True)
    sim = _sim(tmp_path, _lattice_bed(1), gas, walls=COLUMN_WALL, steps=300)
    text = "\n".join(sim.messages)
    assert ("gas: explicit convection upwind and viscous stress (no-slip walls): "
            "stability number 2.00675 at the inlet speed 2 m/s in free gas") in text
    assert "lower gas.coupling_interval to 49 or less" in text
    with pytest.raises(InstabilityError, match=r"stability number 2(\.\d+)? > 1 on the face "
                                               r"normal to z at \(0\.01, 0\.01, 0\.0\d+\) m; "
                                               r"lower gas.coupling_interval to \d+ or less"):
        sim.run()
    assert sim.step_count == 99  # stopped inside step 100, the second coupling step


@pytest.mark.parametrize("model", ["A", "B"])
def test_a_step_with_the_terms_adds_their_force_to_the_face_equation(model):
    """A step with van Leer convection and the viscous stress on, against the
    axis-by-axis numpy form of the step (``test_staggered``) with the oracle's force
    added to each face's right-hand side: the pressure equation's right-hand side to
    1e-12, its matrix bit for bit (the terms are explicit: they leave it alone), and the
    velocities that follow from the solved pressure to 1e-12."""
    from test_staggered import _gradient_oracle, _pressure_system_oracle, _step_axis_by_axis

    base = _gas(model)
    gas = StaggeredGas(base.grid, base.density, 0.3, model, base.gravity, base.boundaries,
                       face_velocity=base.face_velocity, convection="van_leer",
                       viscous_stress=True)
    gas.pressure = base.pressure
    rng = np.random.default_rng(5)
    eps0 = 0.4 + 0.1 * rng.random(SHAPE)
    eps1 = eps0 + 0.01 * rng.random(SHAPE)
    k_cell = 1e3 * rng.random(SHAPE)
    source = rng.normal(size=SHAPE + (3,))
    dt = 2e-3
    force, _ = _oracle(gas, eps0, "van_leer", True, False, dt)
    expected = [(coef, b + force[a].ravel(), c, free, given)
                for a, (coef, b, c, free, given) in enumerate(
                    _step_axis_by_axis(gas, dt, eps0, eps1, k_cell, source))]
    data, rhs = _pressure_system_oracle(gas, dt, eps0, eps1, expected)
    gas.step(dt, eps0, eps1, k_cell, source)
    np.testing.assert_array_equal(gas._matrix.data, data)
    residual = np.linalg.norm(gas._matrix @ gas.pressure.ravel() - rhs)
    assert residual <= 1e-10 * np.linalg.norm(rhs)
    for a, (coef, b, c, free, given_u) in enumerate(expected):
        grad = _gradient_oracle(gas, a).ravel()
        u = free * ((b - c * grad) / coef) + (1.0 - free) * given_u
        np.testing.assert_allclose(gas.face_velocity[a].ravel(), u, rtol=1e-12, atol=1e-12)
