"""The porous-bed gas model: the cell solid volumes (kernel against a sampling oracle and
exact cases), the Darcy-Forchheimer / Ergun solve against Ergun's equation (exact for
uniform and layered beds), its mass conservation, and the ``porous_bed_flow`` analysis on
a frozen random bed."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from pydantic import ValidationError

import granflow_gas.porous_solver as porous_solver
from granflow.interfaces import ParticleView
from granflow_gas import PorousBedFlow
from granflow_gas.porous_grid import cell_fields
from granflow_gas.porous_solver import PorousSolver, ergun_pressure_drop

AIR = {"density": 1.204, "viscosity": 1.81e-5}


def view_of(position: np.ndarray, radius: np.ndarray, density: float = 2500.0
            ) -> ParticleView:
    n = len(radius)
    mass = density * 4.0 / 3.0 * np.pi * radius**3
    zeros = np.zeros((n, 3))
    return ParticleView(time=0.0, step=0, ids=np.arange(n), position=position,
                        velocity=zeros, angular_velocity=zeros, radius=radius, mass=mass,
                        material=np.zeros(n, np.int32), material_names=("glass",),
                        density=np.array([density]))


def random_bed(n: int, radius: float, lower, upper, seed: int = 3) -> np.ndarray:
    """Centres of ``n`` spheres placed at random without overlap inside the box."""
    rng = np.random.default_rng(seed)
    lo = np.asarray(lower) + radius
    hi = np.asarray(upper) - radius
    centres: list[np.ndarray] = []
    while len(centres) < n:
        p = lo + rng.random(3) * (hi - lo)
        if not centres or np.min(np.linalg.norm(np.array(centres) - p, axis=1)) >= 2 * radius:
            centres.append(p)
    return np.array(centres)


# ----------------------------------------------------------------------------- volumes


def sampled_cell_volumes(position, radius, lower, spacing, shape, per_axis=60):
    """Oracle: solid volume per cell by counting sample points on a fine lattice."""
    out = np.zeros(shape)
    for idx in np.ndindex(*shape):
        lo = np.asarray(lower) + np.asarray(idx) * spacing
        t = (np.arange(per_axis) + 0.5) / per_axis
        pts = np.stack(np.meshgrid(*[lo[a] + spacing[a] * t for a in range(3)],
                                   indexing="ij"), axis=-1).reshape(-1, 3)
        inside = np.zeros(len(pts), bool)
        for p, r in zip(position, radius, strict=True):
            inside |= np.sum((pts - p) ** 2, axis=1) <= r * r
        out[idx] = inside.mean() * np.prod(spacing)
    return out


def test_cell_volumes_against_sampling_oracle():
    """Two spheres cut by several cells: the kernel against point sampling (60^3 points a
    cell: the sampling error is a few 1e-3 of a cell's solid, so 1 % of the sphere
    volume bounds it) and, summed, against the exact sphere volumes (1e-12)."""
    position = np.array([[0.013, 0.011, 0.017], [0.031, 0.027, 0.012]])
    radius = np.array([0.008, 0.006])
    lower, spacing, shape = np.zeros(3), np.full(3, 0.01), (4, 4, 3)
    void, _ = cell_fields(position, radius, lower, spacing, shape)
    kernel = (1.0 - void) * np.prod(spacing)
    oracle = sampled_cell_volumes(position, radius, lower, spacing, shape)
    assert np.abs(kernel - oracle).max() < 0.01 * 4 / 3 * np.pi * radius.max() ** 3
    assert kernel.sum() == pytest.approx((4 / 3 * np.pi * radius**3).sum(), rel=1e-12)


def test_cell_volumes_exact_cases():
    """A sphere centred on a corner shared by eight cells leaves an eighth in each; the
    Sauter diameter of a cell with one size is that diameter."""
    r = 0.004
    void, diameter = cell_fields(np.array([[0.01, 0.01, 0.01]]), np.array([r]),
                                 np.zeros(3), np.full(3, 0.01), (2, 2, 2))
    eighth = 4 / 3 * np.pi * r**3 / 8 / 1e-6
    np.testing.assert_allclose(1.0 - void, eighth, rtol=1e-12)
    np.testing.assert_allclose(diameter, 2 * r, rtol=1e-12)


# ----------------------------------------------------------------------------- solver


@pytest.mark.parametrize("velocity", [1e-3, 2.0])   # particle Re 0.13 and 270
def test_uniform_bed_gives_ergun_exactly(velocity):
    """A uniform bed: the solve is Ergun's equation, viscous and inertial (1e-10)."""
    shape, h = (3, 4, 10), 0.01
    eps, d = 0.4, 0.005
    res = PorousSolver((h, h, h)).solve(np.full(shape, eps), np.full(shape, d), velocity,
                                        **AIR)
    expected = ergun_pressure_drop(10 * h, eps, d, velocity, **AIR)
    assert res.converged and res.picard_iterations <= 3
    assert res.pressure_drop == pytest.approx(expected, rel=1e-10)
    np.testing.assert_allclose(res.velocity[..., 2], velocity, rtol=1e-10)
    np.testing.assert_allclose(res.velocity[..., :2], 0.0, atol=1e-12 * velocity)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_layered_bed_adds_its_layers(axis):
    """Layers across the flow in series: the pressure drop is the sum of Ergun's over the
    layers (1e-10), along any axis."""
    n = 8
    eps_layers = np.linspace(0.35, 0.6, n)
    d_layers = np.linspace(0.003, 0.006, n)
    shape = [2, 3, 4]
    shape[axis] = n
    bshape = [1, 1, 1]
    bshape[axis] = n
    eps = np.broadcast_to(eps_layers.reshape(bshape), shape).copy()
    d = np.broadcast_to(d_layers.reshape(bshape), shape).copy()
    h = np.array([0.01, 0.012, 0.009])
    u = 0.8
    res = PorousSolver(h, axis=axis).solve(eps, d, u, **AIR)
    expected = sum(ergun_pressure_drop(h[axis], e, dd, u, **AIR)
                   for e, dd in zip(eps_layers, d_layers, strict=True))
    assert res.pressure_drop == pytest.approx(expected, rel=1e-10)


def test_nonuniform_bed_conserves_mass_and_amg_matches_direct(monkeypatch):
    """A bed whose void fraction varies at random: every cell's net flow is zero (1e-9 of
    the inlet flow) and the residual is below the tolerance; the AMG-preconditioned path
    gives the direct path's answer (1e-7), and a second solve on the same solver reuses
    the first hierarchy and starts from the first solution."""
    rng = np.random.default_rng(7)
    shape = (6, 5, 12)
    eps = 0.35 + 0.3 * rng.random(shape)
    d = np.full(shape, 0.004)
    direct = PorousSolver((0.01, 0.01, 0.01), tolerance=1e-10).solve(eps, d, 1.5, **AIR)
    assert direct.converged and direct.residual < 1e-10
    assert direct.mass_error < 1e-9
    monkeypatch.setattr(porous_solver, "DIRECT_LIMIT", 0)
    solver = PorousSolver((0.01, 0.01, 0.01), tolerance=1e-10)
    amg = solver.solve(eps, d, 1.5, **AIR)
    assert amg.pressure_drop == pytest.approx(direct.pressure_drop, rel=1e-7)
    assert amg.mass_error < 1e-7
    moved = solver.solve(eps * (1 + 1e-3), d, 1.5, **AIR)
    assert solver.hierarchy_builds == 1
    # started from the last solution: fewer Picard steps
    assert moved.converged and moved.picard_iterations < amg.picard_iterations


def test_amg_path_with_solid_cells_and_a_flat_grid_matches_direct(monkeypatch):
    """The solver's own smoothed-aggregation hierarchy (``porous_hierarchy``) on beds with
    a fifth of the cells solid (rows of the identity in the matrix, aggregated with
    nothing) and on a grid one cell thick, the flow along x and z: the same pressure drop
    as the direct solve (1e-8; both stop at a nonlinear residual of 1e-10) and every
    cell's net flow zero to 1e-8 of the inlet flow."""
    rng = np.random.default_rng(21)
    for shape, axis in (((12, 12, 20), 2), ((30, 1, 40), 0)):
        eps = 0.35 + 0.1 * rng.random(shape)
        eps[rng.random(shape) < 0.2] = 0.0
        d = np.full(shape, 0.004)
        direct = PorousSolver((0.006,) * 3, axis=axis, tolerance=1e-10).solve(
            eps, d, 0.5, **AIR)
        monkeypatch.setattr(porous_solver, "DIRECT_LIMIT", 0)
        solver = PorousSolver((0.006,) * 3, axis=axis, tolerance=1e-10)
        amg = solver.solve(eps, d, 0.5, **AIR)
        monkeypatch.undo()
        assert len(solver._hierarchy.levels) > 2
        assert amg.converged and amg.mass_error < 1e-8
        assert amg.pressure_drop == pytest.approx(direct.pressure_drop, rel=1e-8)


def test_anderson_steps_reach_the_relaxed_picard_solution_sooner(monkeypatch):
    """The accelerated iteration has the plain relaxed Picard iteration's fixed point: on
    a random bed at particle Re ~ 400 both stop at 1e-10, their pressure drops agree to
    1e-9 (both are within their residual of the solution) and Anderson needs fewer
    steps."""
    rng = np.random.default_rng(12)
    shape = (6, 5, 12)
    eps = 0.35 + 0.3 * rng.random(shape)
    d = np.full(shape, 0.004)
    accelerated = PorousSolver((0.01,) * 3, tolerance=1e-10).solve(eps, d, 1.5, **AIR)
    monkeypatch.setattr(porous_solver, "ANDERSON_DEPTH", 0)
    picard = PorousSolver((0.01,) * 3, tolerance=1e-10).solve(eps, d, 1.5, **AIR)
    assert accelerated.converged and picard.converged
    assert accelerated.pressure_drop == pytest.approx(picard.pressure_drop, rel=1e-9)
    assert accelerated.picard_iterations < picard.picard_iterations


def test_matrix_against_a_face_by_face_assembly():
    """The matrix a step fills (the numba kernel writing into the grid's fixed CSR
    pattern) against a cell-by-cell loop of its definition: between two cells taking
    part the conductance area / (h R_f), R_f = mean(alpha) mu + mean(beta) rho mean(s);
    on an outlet cell's diagonal area / (h/2 R) of its own; 1 on a cell taking no part
    (solid, or a pocket the solid closes off from the outlet). Summation order differs
    on the diagonal only: 1e-13."""
    rng = np.random.default_rng(4)
    shape = (3, 4, 5)
    eps = 0.35 + 0.3 * rng.random(shape)
    eps[1, 0, 0] = eps[0, 1, 0] = eps[0, 0, 1] = 0.0   # (0, 0, 0): a closed pocket
    eps[2, 2, 2:4] = 0.0
    d = 0.003 + 0.002 * rng.random(shape)
    h = np.array([0.01, 0.012, 0.009])
    rho, mu = AIR["density"], AIR["viscosity"]
    solver = PorousSolver(h)
    solver._pattern = porous_solver._GridPattern.build(shape)
    bed = solver._bed(eps, d, 0.7, rho, mu, 150.0, 1.75)
    speed = np.where(bed.active.ravel(), 0.2 + rng.random(eps.size), 0.0)
    A, _ = solver._matrix(bed, speed)

    alpha, beta = porous_solver.ergun_coefficients(eps, d)
    index = np.arange(eps.size).reshape(shape)
    s = speed.reshape(shape)
    area = [h[1] * h[2], h[0] * h[2], h[0] * h[1]]
    oracle = np.zeros((eps.size, eps.size))
    for c in np.ndindex(*shape):
        i = index[c]
        if not bed.active[c]:
            oracle[i, i] = 1.0
            continue
        for ax in range(3):
            nb = list(c)
            nb[ax] += 1
            nb = tuple(nb)
            if nb[ax] < shape[ax] and bed.active[nb]:
                j = index[nb]
                r = (0.5 * (alpha[c] + alpha[nb]) * mu
                     + 0.5 * (beta[c] + beta[nb]) * rho * 0.5 * (s[c] + s[nb]))
                g = area[ax] / (h[ax] * r)
                oracle[i, j] -= g
                oracle[j, i] -= g
                oracle[i, i] += g
                oracle[j, j] += g
        if c[2] == shape[2] - 1:
            oracle[i, i] += area[2] / (0.5 * h[2] * (alpha[c] * mu + beta[c] * rho * s[c]))
    assert not bed.active[0, 0, 0] and not bed.active[2, 2, 2]
    np.testing.assert_allclose(A.toarray(), oracle, rtol=1e-13, atol=0.0)


def test_pattern_against_scipy_assembly():
    """The 7-point CSR pattern built in numba equals scipy's conversion of the (row,
    column) pairs of every face both ways and the diagonal, on a grid with one axis of one
    cell: the same ``indptr`` and ``indices``, exactly."""
    for shape in ((3, 4, 5), (1, 3, 4), (2, 1, 6)):
        pattern = porous_solver._GridPattern.build(shape)
        index = np.arange(int(np.prod(shape))).reshape(shape)
        rows, cols = [index.ravel()], [index.ravel()]
        for ax in range(3):
            lo = index[tuple(slice(0, -1) if a == ax else slice(None) for a in range(3))]
            hi = index[tuple(slice(1, None) if a == ax else slice(None) for a in range(3))]
            rows += [lo.ravel(), hi.ravel()]
            cols += [hi.ravel(), lo.ravel()]
        rows, cols = np.concatenate(rows), np.concatenate(cols)
        oracle = sp.csr_matrix((np.ones(rows.size), (rows, cols)), shape=(index.size,) * 2)
        oracle.sort_indices()
        np.testing.assert_array_equal(pattern.indptr, oracle.indptr)
        np.testing.assert_array_equal(pattern.indices, oracle.indices)


def test_speed_kernel_against_the_numpy_velocity():
    """The numba pass giving each cell's speed for the next Picard step against the
    norm of the numpy cell velocity (the mean of each axis's two face fluxes, outlet and
    inlet faces included, 0 where a cell takes no part), on a bed with solid cells and a
    closed pocket, the flow along x: equal to 1e-15."""
    rng = np.random.default_rng(5)
    shape = (5, 4, 3)
    eps = 0.35 + 0.3 * rng.random(shape)
    eps[2, 1:3, :] = 0.0
    eps[1, 0, 0] = eps[0, 1, 0] = eps[0, 0, 1] = 0.0
    d = np.full(shape, 0.004)
    solver = PorousSolver((0.01, 0.012, 0.009), axis=0)
    moved = np.transpose(eps, solver.order)
    solver._pattern = porous_solver._GridPattern.build(moved.shape)
    bed = solver._bed(moved, np.transpose(d, solver.order), 0.7, AIR["density"],
                      AIR["viscosity"], 150.0, 1.75)
    speed = np.where(bed.active.ravel(), 0.2 + rng.random(eps.size), 0.0)
    _, g = solver._matrix(bed, speed)
    p = np.where(bed.active.ravel(), rng.random(eps.size), 0.0)
    oracle = np.linalg.norm(solver._cell_velocity(p, bed, g, speed), axis=1)
    assert np.count_nonzero(oracle) < oracle.size      # cells taking no part are in it
    np.testing.assert_allclose(solver._speeds(p, bed, g, speed), oracle, rtol=1e-15,
                               atol=1e-15 * oracle.max())


def test_anderson_kernel_against_the_numpy_form():
    """The Anderson step's one-pass combination against the numpy expression it replaces,
    ``max(s + w f - sum_k gamma_k (ds_k + w df_k), 0)``, bit for bit, for 1 to 5
    history entries, negative results clipped to 0."""
    from granflow_gas.porous_kernels import anderson_combination

    rng = np.random.default_rng(9)
    n, w = 1000, 0.7
    speed, f = rng.random(n), rng.normal(size=n)
    for m in range(1, 6):
        ds = [rng.normal(size=n) for _ in range(m)]
        df = [rng.normal(size=n) for _ in range(m)]
        gamma = rng.normal(size=m)
        step = w * f
        for k in range(m):
            step -= gamma[k] * (ds[k] + w * df[k])
        oracle = np.maximum(speed + step, 0.0)
        got = np.empty(n)
        anderson_combination(speed, f, w, gamma, tuple(ds), tuple(df), got)
        assert 0 < np.count_nonzero(oracle) < n
        np.testing.assert_array_equal(got, oracle)


def test_closed_bed_is_refused():
    eps = np.full((2, 2, 4), 0.4)
    eps[:, :, 2] = 0.0
    with pytest.raises(ValueError, match="impermeable"):
        PorousSolver((0.01,) * 3).solve(eps, np.full(eps.shape, 0.004), 1.0, **AIR)


# ----------------------------------------------------------------------------- analysis


def analysis(**over) -> PorousBedFlow:
    cfg = {"type": "porous_bed_flow", "region": {"lower": [0, 0, 0],
                                                 "upper": [0.03, 0.03, 0.06]},
           "cells": [3, 3, 6], "superficial_velocity": 0.005, "gas": AIR} | over
    return PorousBedFlow(PorousBedFlow.Config(**cfg))


def test_random_bed_against_ergun_in_the_viscous_regime():
    """A frozen random bed (300 spheres of 4 mm, void fraction ~0.77, cells 2.5
    diameters): the solved pressure drop against Ergun's with the void fraction and the
    Sauter diameter measured on the same bed, at particle Reynolds number ~1. The cells'
    void fractions scatter about the mean, and Ergun's (1 - eps)^2 / eps^3 is convex, so
    the solve gives a little more than the mean bed: within 15 %."""
    pos = random_bed(300, 0.002, [0, 0, 0], [0.03, 0.03, 0.06])
    a = analysis()
    view = view_of(pos, np.full(300, 0.002))
    a.declare(view)
    rec = a.compute(view)
    assert 0.7 < rec["mean_void_fraction"] < 0.85
    assert rec["sauter_diameter"] == pytest.approx(0.004, rel=1e-9)
    assert rec["pressure_drop"] == pytest.approx(rec["ergun_pressure_drop"], rel=0.15)
    assert rec["mass_error"] < 1e-9 and rec["recomputed"] == 1
    # the same bed again: not solved again
    again = a.compute(view)
    assert again["recomputed"] == 0 and again["pressure_drop"] == rec["pressure_drop"]
    # the profile falls from inlet to outlet
    assert np.all(np.diff(rec["layer_pressure"]) < 0)


def test_impermeable_bed_records_an_infinite_pressure_drop():
    """A column of three cells whose middle one lies wholly inside a sphere (radius
    beyond the cell's half-diagonal): void fraction 0 there closes the only path, and the
    record says so (infinite pressure drop) rather than failing the run."""
    a = analysis(cells=[1, 1, 3], region={"lower": [0, 0, 0], "upper": [0.01, 0.01, 0.03]})
    view = view_of(np.array([[0.005, 0.005, 0.015]]), np.array([0.0088]))
    a.declare(view)
    rec = a.compute(view)
    assert rec["mean_void_fraction"] < 1
    assert rec["pressure_drop"] == np.inf and np.isnan(rec["residual"])


@pytest.mark.parametrize(("over", "message"), [
    ({"cells": [3, 0, 6]}, "cells.1"),
    ({"superficial_velocity": -1.0}, "superficial_velocity"),
    ({"gas": {"density": 1.2, "viscosity": 0.0}}, "gas.viscosity"),
    ({"axis": "w"}, "axis"),
])
def test_bad_input_names_the_field(over, message):
    with pytest.raises(ValidationError, match=message):
        analysis(**over)
