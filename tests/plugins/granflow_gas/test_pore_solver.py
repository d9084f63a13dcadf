"""The pore-flow linear solver: the right-preconditioned GMRES against a dense solve (the
oracle), through restarts and at its iteration limit, and the phase clocks of a solve."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from test_pore_flow import MU, bed_fluid

import granflow_gas.pore_stokes as pore_stokes
from granflow_gas.pore_amg import csr_levels, smoothed_aggregation
from granflow_gas.pore_stokes import MacSystem, right_preconditioned_gmres


def nonsymmetric_system(size: int = 120, seed: int = 3):
    """A diagonally dominant non-symmetric matrix (GMRES converges on it, but in more
    than a few steps: its eigenvalues spread over a disc) and a right-hand side."""
    rng = np.random.default_rng(seed)
    matrix = np.diag(2.0 + rng.random(size)) + rng.standard_normal((size, size)) / np.sqrt(
        size)
    return matrix, rng.standard_normal(size)


@pytest.mark.parametrize("restart", [200, 7])
def test_gmres_matches_dense_solve(restart):
    """With and without restarts (7 vectors: several cycles), the correction solves the
    system to the asked residual (1e-10 of the right-hand side, checked on the true
    residual) and so matches ``numpy.linalg.solve`` to 1e-8 (the condition number is
    about 10); a Jacobi preconditioner leaves the answer unchanged."""
    matrix, rhs = nonsymmetric_system()
    exact = np.linalg.solve(matrix, rhs)
    target = 1e-10 * np.linalg.norm(rhs)
    inv_diag = 1.0 / np.diag(matrix)
    for precondition in (lambda v: v.copy(), lambda v: inv_diag * v):
        z, iterations, met = right_preconditioned_gmres(
            lambda v: matrix @ v, precondition, rhs, target, restart, 1000)
        assert met
        assert np.linalg.norm(rhs - matrix @ z) <= target
        assert 7 < iterations < 120
        np.testing.assert_allclose(z, exact, rtol=0, atol=1e-8 * np.abs(exact).max())


def test_gmres_reports_the_iteration_limit():
    """Stopped at its limit before the residual is met, it says so (``met`` False) and
    has taken exactly the steps allowed."""
    matrix, rhs = nonsymmetric_system()
    z, iterations, met = right_preconditioned_gmres(
        lambda v: matrix @ v, lambda v: v.copy(), rhs, 1e-14 * np.linalg.norm(rhs), 5, 12)
    assert not met and iterations == 12
    assert np.linalg.norm(rhs - matrix @ z) < np.linalg.norm(rhs)


def test_csr_levels_keep_the_hierarchy():
    """The hierarchy with its levels in CSR has the same entries, and a V-cycle with it
    gives the BSR hierarchy's result to rounding (1e-12)."""
    import pyamg

    laplacian = sp.csr_matrix(pyamg.gallery.poisson((12, 12, 12)))
    bsr = smoothed_aggregation(laplacian)
    csr = csr_levels(smoothed_aggregation(laplacian))
    assert any(level.A.format == "bsr" for level in bsr.levels)
    assert all(level.A.format == "csr" for level in csr.levels)
    for a, b in zip(bsr.levels, csr.levels, strict=True):
        assert abs(a.A - b.A).max() == 0.0
    r = np.random.default_rng(1).random(laplacian.shape[0])
    np.testing.assert_allclose(csr.aspreconditioner() @ r, bsr.aspreconditioner() @ r,
                               rtol=1e-12, atol=0)


@pytest.mark.parametrize("inlet", ["velocity", "pressure"])
@pytest.mark.parametrize("walls", [(True, True), (False, True)])
def test_viscous_operator_is_symmetric(inlet, walls):
    """The Stokes momentum matrix is exactly symmetric (the solver relies on it to pick
    symmetric smoothed aggregation without testing): through a bed with either inlet and
    with no-slip and free-slip side walls."""
    fluid, h = bed_fluid(10)
    given = {"inlet_velocity": 0.01} if inlet == "velocity" else {"inlet_pressure": 1.0}
    A, _ = MacSystem(fluid, h, MU, side_walls=walls, **given).viscous_blocks()
    assert A.shape[0] > 1000
    assert abs(A - A.T).max() == 0.0


def test_solve_reports_its_phases(monkeypatch):
    """The iterative path reports the CPU seconds of assembly, set-up and GMRES (each
    positive, their sum within the process's CPU time of the solve); the direct path's
    set-up is the factorisation and it has no GMRES time."""
    import time

    fluid, h = bed_fluid(10)
    monkeypatch.setattr(pore_stokes, "DIRECT_LIMIT", 0)
    clock = time.process_time()
    result = MacSystem(fluid, h, MU, inlet_velocity=0.01).solve()
    spent = time.process_time() - clock
    phases = result.phase_cpu_seconds
    assert set(phases) == {"assembly", "setup", "krylov"}
    assert all(v > 0.0 for v in phases.values())
    assert sum(phases.values()) <= spent
    monkeypatch.setattr(pore_stokes, "DIRECT_LIMIT", 10**9)
    direct = MacSystem(fluid, h, MU, inlet_velocity=0.01).solve()
    assert direct.phase_cpu_seconds["krylov"] == 0.0
    assert direct.phase_cpu_seconds["setup"] > 0.0
