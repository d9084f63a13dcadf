"""The unresolved gas's pressure solver: conjugate gradients with a kept preconditioner
(factors or AMG) against a direct solve, its rebuilds, and its refusal of a singular
equation."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from granflow_gas.pressure_solver import PressureSolver


def _laplacian(nx: int, ny: int, rng: np.random.Generator, spread: float) -> sp.csr_matrix:
    """A 2-D five-point operator with random face conductances in [1, 1 + spread] and a
    fixed value along one edge (as an outlet): symmetric positive definite."""
    index = np.arange(nx * ny).reshape(nx, ny)
    rows, cols, vals = [], [], []
    for lo, hi in ((index[:-1, :], index[1:, :]), (index[:, :-1], index[:, 1:])):
        g = 1.0 + spread * rng.random(lo.size)
        for r, c, v in ((lo, lo, g), (hi, hi, g), (lo, hi, -g), (hi, lo, -g)):
            rows.append(r.ravel())
            cols.append(c.ravel())
            vals.append(v)
    edge = index[:, -1].ravel()
    rows.append(edge)
    cols.append(edge)
    vals.append(np.full(edge.size, 2.0))
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(nx * ny, nx * ny))


@pytest.mark.parametrize("direct_cells", [10_000, 0])  # factors; AMG
def test_solves_match_a_direct_solve_and_the_preconditioner_is_kept(direct_cells):
    rng = np.random.default_rng(3)
    solver = PressureSolver(direct_cells=direct_cells)
    guess = np.zeros(40 * 30)
    base = _laplacian(40, 30, np.random.default_rng(0), 0.2)
    for step in range(4):  # the coefficients drift by 0.1 % from step to step
        drift = sp.diags(1.0 + 0.001 * np.random.default_rng(10 + step).random(base.shape[0]))
        matrix = (drift @ base @ drift).tocsr()
        rhs = rng.normal(size=matrix.shape[0])
        x = solver.solve(matrix, rhs, guess)
        exact = spla.spsolve(matrix.tocsc(), rhs)
        assert np.linalg.norm(matrix @ x - rhs) <= 1e-12 * np.linalg.norm(rhs) * 1.0001
        np.testing.assert_allclose(x, exact, rtol=0, atol=1e-8 * np.abs(exact).max())
        guess = x
    assert solver.rebuilds < 4  # kept across steps


def test_a_stale_preconditioner_is_rebuilt():
    """Coefficients that changed by a factor of up to 100 need more than the allowed
    iterations with the old factors: the solver rebuilds and still converges."""
    solver = PressureSolver()
    first = _laplacian(30, 30, np.random.default_rng(1), 0.0)
    solver.solve(first, np.ones(900), np.zeros(900))
    changed = _laplacian(30, 30, np.random.default_rng(2), 99.0)
    rhs = np.random.default_rng(5).normal(size=900)
    x = solver.solve(changed, rhs, np.zeros(900))
    assert solver.rebuilds == 2
    np.testing.assert_allclose(changed @ x, rhs, rtol=0, atol=1e-10 * np.abs(rhs).max())


def test_a_singular_equation_is_refused():
    matrix = sp.csr_matrix(np.array([[1.0, -1.0], [-1.0, 1.0]]))
    with pytest.raises(RuntimeError, match="pressure equation is singular"):
        PressureSolver().solve(matrix, np.array([1.0, -1.0]), np.zeros(2))


def test_an_amg_solve_is_the_same_whatever_the_global_generator_holds():
    """pyamg draws its smoother's spectral-radius estimate from numpy's global generator:
    a hierarchy built from whatever state it holds gives iterates that differ in the last
    digits, and a resumed run would not repeat the one it continues. The solve is bit
    for bit the same after any seed, and the caller's generator is left as it was."""
    matrix = _laplacian(60, 50, np.random.default_rng(0), 0.5)
    rhs = np.random.default_rng(1).normal(size=matrix.shape[0])
    answers = []
    for seed in (1, 2):
        np.random.seed(seed)  # noqa: NPY002
        state = np.random.get_state()[1].copy()  # noqa: NPY002
        answers.append(PressureSolver(direct_cells=0).solve(matrix, rhs,
                                                            np.zeros_like(rhs)))
        np.testing.assert_array_equal(np.random.get_state()[1], state)  # noqa: NPY002
    np.testing.assert_array_equal(answers[0], answers[1])
