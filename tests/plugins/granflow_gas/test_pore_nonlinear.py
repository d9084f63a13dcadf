"""The pore-resolved Navier-Stokes iteration's accelerations: Anderson mixing of the
relaxed Picard map (against its defining least-squares problem, and on an affine map,
where with as many differences as unknowns it is exact after that many steps: Walker & Ni
2011 show it equivalent to GMRES there) and the inexact linear solves (each Picard step's
GMRES stopped at a fraction of the current nonlinear residual). The accelerated iteration
reaches the plain relaxed Picard iteration's solution to the stopping tolerance, in fewer
steps, and a cut-short solve still says so."""

from __future__ import annotations

import numpy as np
import pytest
from test_pore_convection import full_residual, random_faces, unknown_vector
from test_pore_flow import MU, bed_fluid

import granflow_gas.pore_stokes as pore_stokes
from granflow_gas.pore_stokes import AndersonMixing, MacSystem

RHO = 1.204


def affine_map(n: int, seed: int):
    """``G(x) = M x + c`` with ``M`` of spectral radius 0.9 (a contraction, slowly: the
    relaxed plain iteration gains 1.4 digits in 50 steps), and its fixed point."""
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    m = q @ np.diag(np.linspace(-0.9, 0.9, n)) @ q.T
    c = rng.normal(size=n)
    return (lambda x: m @ x + c), np.linalg.solve(np.eye(n) - m, c)


def test_anderson_step_against_its_least_squares_problem():
    """One step with a history of three: ``x + w f - (dX + w dF) gamma`` with ``gamma``
    the least-squares solution of ``dF gamma = f`` (numpy's lstsq on the n x m matrix,
    the oracle), to 1e-10 relative."""
    rng = np.random.default_rng(3)
    n, w = 40, 0.7
    xs = [rng.normal(size=n) for _ in range(4)]
    fs = [rng.normal(size=n) for _ in range(4)]
    mixing = AndersonMixing(depth=3, relaxation=w)
    for x, f in zip(xs, fs, strict=True):
        got = mixing.next_iterate(x, f)
    dx = np.stack([xs[i + 1] - xs[i] for i in range(3)], axis=1)
    df = np.stack([fs[i + 1] - fs[i] for i in range(3)], axis=1)
    gamma = np.linalg.lstsq(df, fs[-1], rcond=None)[0]
    expected = xs[-1] + w * fs[-1] - (dx + w * df) @ gamma
    np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-12)


def test_anderson_keeps_affine_constraints_and_depth_zero_is_relaxed_picard():
    """The iterates' weights sum to one: a linear constraint ``a . y = 1`` that every
    map value ``y = x + f`` meets holds at each combination (to 1e-12). With depth 0
    the step is the relaxed one, ``x + w f``, exactly."""
    rng = np.random.default_rng(5)
    n, w = 30, 0.7
    a = rng.normal(size=n)
    mixing = AndersonMixing(depth=4, relaxation=w)
    x = rng.normal(size=n)
    x += (1.0 - a @ x) / (a @ a) * a              # a . x = 1
    for _ in range(8):
        y = rng.normal(size=n)
        y += (1.0 - a @ y) / (a @ a) * a          # a . y = 1
        x = mixing.next_iterate(x, y - x)
        assert a @ x == pytest.approx(1.0, abs=1e-12)
    plain = AndersonMixing(depth=0, relaxation=w)
    x, f = rng.normal(size=n), rng.normal(size=n)
    plain.next_iterate(rng.normal(size=n), rng.normal(size=n))
    np.testing.assert_array_equal(plain.next_iterate(x, f), x + w * f)


def test_anderson_solves_an_affine_map_in_as_many_steps_as_unknowns():
    """On ``G(x) = M x + c`` in 8 unknowns with a history of 8, Anderson's iterate after
    9 steps is the fixed point to 1e-8 (exact arithmetic: exact; GMRES on ``I - M`` in 8
    dimensions), while the relaxed plain iteration, the same 9 steps, is still 0.1 or
    more away (contraction 1 - 0.7 (1 - 0.9) = 0.93 along the slowest direction). After
    ``clear`` the next step is the relaxed plain one again."""
    n, w = 8, 0.7
    g, fixed = affine_map(n, seed=1)
    x0 = np.zeros(n)
    mixing, x, plain = AndersonMixing(depth=n, relaxation=w), x0.copy(), x0.copy()
    for _ in range(n + 1):
        x = mixing.next_iterate(x, g(x) - x)
        plain = plain + w * (g(plain) - plain)
    start = np.linalg.norm(fixed - x0)
    assert np.linalg.norm(x - fixed) < 1e-8 * start
    assert np.linalg.norm(plain - fixed) > 0.1 * start
    mixing.clear()
    np.testing.assert_array_equal(mixing.next_iterate(x0, g(x0) - x0), w * g(x0))


@pytest.mark.parametrize("scheme", ["upwind", "central", "quick"])
@pytest.mark.parametrize("inlet", ["velocity", "pressure"])
def test_convection_jacobian_against_finite_differences(inlet, scheme):
    """``C + W`` (the Picard matrix and the Jacobian block) times a random direction
    against the central difference of the convection ``N(u) = C(u) u - rhs(u)`` (both
    assembled by ``convection_block``, the deferred correction of central and QUICK
    included) on a random field over the 40-sphere bed at 6 voxels a side (velocity and
    pressure inlets): 1e-7 of the largest entry (the difference's truncation and rounding
    at a step of 1e-7 are ~1e-9; a random field has no side with a flux near zero, where
    the upwind switch would flip). The Picard matrix alone misses by 30 % or more there,
    and so (central, QUICK) does the upwind Jacobian."""
    fluid, h = bed_fluid(6)
    system = MacSystem(fluid, h, MU, **({"inlet_velocity": 0.3} if inlet == "velocity"
                                         else {"inlet_pressure": 1.0}))
    faces = random_faces(system, 3)
    u = unknown_vector(system, faces)

    def convection(v):
        field = []
        for c in range(3):
            f = faces[c].copy()
            f[system.act[c]] = v[system.num[c][system.act[c]]]
            field.append(f)
        C, rhs = system.convection_block(tuple(field), RHO, scheme)
        return C @ v - rhs

    C, _ = system.convection_block(faces, RHO, scheme)
    W = system.convection_jacobian_block(faces, RHO, scheme)
    direction = np.random.default_rng(1).normal(size=len(u))
    step = 1e-7
    difference = (convection(u + step * direction)
                  - convection(u - step * direction)) / (2 * step)
    product = (C + W) @ direction
    scale = float(np.abs(product).max())
    assert np.abs(product - difference).max() < 1e-7 * scale
    assert np.abs(C @ direction - difference).max() > 0.3 * scale
    if scheme != "upwind":
        upwind_part = (C + system.convection_jacobian_block(faces, RHO, "upwind")) \
            @ direction
        assert np.abs(upwind_part - difference).max() > 0.3 * scale


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"anderson_depth": -1}, "anderson_depth -1 is not an integer >= 0"),
    ({"anderson_depth": 2.5}, "anderson_depth 2.5 is not an integer >= 0"),
    ({"forcing": 0.0}, r"forcing 0.0 is not in \(0, 1\)"),
    ({"forcing": 1.0}, r"forcing 1.0 is not in \(0, 1\)"),
    ({"newton": "yes"}, "newton 'yes' is not True or False"),
])
def test_bad_acceleration_settings_are_refused(kwargs, message):
    fluid, h = bed_fluid(6)
    with pytest.raises(ValueError, match=message):
        MacSystem(fluid, h, MU, inlet_velocity=0.1).solve(density=RHO, **kwargs)


def test_accelerated_iteration_reaches_the_plain_picard_solution(monkeypatch):
    """The 40-sphere bed at Re_p 40 with QUICK on the GMRES path: Anderson mixing with
    inexact linear solves (the defaults) and the plain relaxed Picard iteration with
    every linear solve to 1e-9 both stop at the nonlinear residual 1e-8 (confirmed by an
    independent assembly at the result); their velocities agree to 1e-6 of the largest
    and their pressure drops to 1e-6 (the residual's tolerance, over the conditioning of
    the steady equations); the accelerated one takes fewer than two thirds of the
    steps and fewer GMRES iterations, and its mass error stays below 1e-8 of the inflow
    (each linear solve is inexact, the last ones to 1e-10 of |b|)."""
    monkeypatch.setattr(pore_stokes, "DIRECT_LIMIT", 0)
    fluid, h = bed_fluid(10)
    u = 40 * MU / (RHO * 0.0024)
    system = MacSystem(fluid, h, MU, inlet_velocity=u)
    fast = system.solve(density=RHO, picard_tolerance=1e-8, max_picard=200)
    plain = system.solve(density=RHO, picard_tolerance=1e-8, max_picard=200,
                         anderson_depth=0, forcing=None, newton=False)
    assert fast.converged and plain.converged
    assert fast.newton_steps >= 1 and plain.newton_steps == 0
    for res in (fast, plain):
        assert full_residual(system, res, RHO, "quick") == pytest.approx(res.residual,
                                                                          rel=1e-6)
        assert res.residual <= 1e-8
    top = max(float(np.abs(v).max()) for v in plain.velocity)
    for a, b in zip(fast.velocity, plain.velocity, strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-6 * top)
    assert fast.pressure_drop == pytest.approx(plain.pressure_drop, rel=1e-6)
    assert fast.picard_iterations < 2 * plain.picard_iterations / 3
    assert fast.iterations < plain.iterations
    assert fast.mass_error < 1e-8
    assert len(fast.picard_residuals) == fast.picard_iterations


def test_accelerated_iteration_cut_short_is_flagged():
    """Anderson-mixed steps stopped after four linear solves at Re_p 100 (QUICK): not
    converged, with the nonlinear residual of the state returned (an independent
    assembly's), above the tolerance."""
    fluid, h = bed_fluid(10)
    u = 100 * MU / (RHO * 0.0024)
    system = MacSystem(fluid, h, MU, inlet_velocity=u)
    seen = []
    cut = system.solve(density=RHO, convection="quick", max_picard=4,
                       progress=lambda *args: seen.append(args))
    assert cut.picard_iterations == 4 and not cut.converged
    # the progress callback saw each nonlinear residual as it came, with the solves and
    # GMRES iterations so far
    assert [r for _, r, _ in seen] == cut.picard_residuals
    assert [k for k, _, _ in seen] == list(range(1, len(seen) + 1))
    assert seen[-1][2] <= cut.iterations
    assert cut.residual > 1e-6
    assert full_residual(system, cut, RHO, "quick") == pytest.approx(cut.residual,
                                                                      rel=1e-6)
    assert cut.picard_residuals[-1] == cut.residual


def usual_and_changed(monkeypatch, setting: str, value):
    """The 40-sphere bed at Re_p 40 (QUICK, on the GMRES path) solved to the residual
    1e-8 as usual, and again with ``pore_stokes.<setting>`` set to ``value``:
    ``(system, usual, changed)``."""
    monkeypatch.setattr(pore_stokes, "DIRECT_LIMIT", 0)
    fluid, h = bed_fluid(10)
    system = MacSystem(fluid, h, MU, inlet_velocity=40 * MU / (RHO * 0.0024))
    usual = system.solve(density=RHO, picard_tolerance=1e-8)
    monkeypatch.setattr(pore_stokes, setting, value)
    changed = system.solve(density=RHO, picard_tolerance=1e-8, max_picard=200)
    assert usual.converged and changed.converged
    assert full_residual(system, changed, RHO, "quick") == pytest.approx(
        changed.residual, rel=1e-6)
    assert changed.pressure_drop == pytest.approx(usual.pressure_drop, rel=1e-6)
    return system, usual, changed


def test_stalled_smoothed_aggregation_falls_back_to_air(monkeypatch):
    """The convective momentum matrices get smoothed aggregation; a fresh V-cycle whose
    GMRES does not converge within ``SA_STALL_ITERATIONS`` is replaced by AIR for the
    rest of the solve, which goes on from where it stopped. Forced here by a limit of one
    iteration: the solve still converges (residual 1e-8, confirmed by an independent
    assembly), says it used AIR, and gives the smoothed-aggregation solve's pressure drop
    to 1e-6."""
    _, usual, fallen = usual_and_changed(monkeypatch, "SA_STALL_ITERATIONS", 1)
    assert usual.convective_multigrid == "sa" and fallen.convective_multigrid == "air"
    assert fallen.mass_error < 1e-8


def test_a_step_that_raises_the_residual_is_shortened(monkeypatch):
    """A Picard step whose iterate would raise the nonlinear residual more than
    ``RESIDUAL_GROWTH`` times is halved (up to ``BACKTRACKS`` times). With the bound
    at 0.5 (every step that does not halve the residual is shortened) the iteration
    shortens steps, still converges (residual 1e-8, confirmed by an independent
    assembly) and gives the usual solve's pressure drop to 1e-6."""
    _, usual, cautious = usual_and_changed(monkeypatch, "RESIDUAL_GROWTH", 0.5)
    assert usual.backtracks == 0 and cautious.backtracks > 0


def test_a_capped_newton_solve_is_tried_and_the_iteration_goes_on(monkeypatch):
    """A Newton step's GMRES is capped (``NEWTON_MAX_ITERATIONS``): past the cap its
    correction so far is tried for descent, and Picard steps go on where it gives none.
    Capped at 2 iterations here, the iteration still converges (residual 1e-8) to the
    uncapped solve's pressure drop (1e-6), in more linear solves."""
    _, usual, capped = usual_and_changed(monkeypatch, "NEWTON_MAX_ITERATIONS", 2)
    assert usual.newton_steps >= 1 and max(usual.step_iterations[-usual.newton_steps:]) > 2
    assert capped.picard_iterations > usual.picard_iterations
