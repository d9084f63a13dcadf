"""The unresolved gas's pressure equation, solved once per CFD step.

The matrix (:mod:`granflow_gas.staggered`) is symmetric positive definite and changes
little from one CFD step to the next: its pattern is fixed by the grid, the walls and the
boundaries, its coefficients move with the void fraction and the drag. So it is solved by
preconditioned conjugate gradients, warm-started from the last pressure, with a
preconditioner built once and kept while it works: the exact factorisation (scipy's
SuperLU) of an earlier matrix on grids up to ``DIRECT_CELLS`` cells, where it is cheap
and converges in a few iterations; pyamg's smoothed-aggregation hierarchy on larger ones,
where a factorisation costs seconds and fills memory. When the kept preconditioner needs
more than ``REBUILD_ITERATIONS`` iterations (or twice what it took when fresh, whichever
is more), it is rebuilt from the present matrix and the iteration goes on from where it
stopped.

Measured on the reduced slot of ``benchmarks/gas_coupling.py`` (800 cells): a V-cycle of
pyamg costs about four times a triangular solve with SuperLU factors there, so the small
grids of the studies take the factorisation.

Why not ``scipy.sparse.linalg.cg`` (``x0``, ``M``, ``rtol``, ``maxiter``, ``callback``
would do the same job): on 53 successive pressure systems of that slot (3,100 steps), solved in
turn with the same keep-and-rebuild rule, scipy's took 0.50-0.56 ms a solve against
0.42-0.44 ms here (three runs in one process, loaded 2-core machine; 6.7 iterations a
solve in both), the difference being its operator wrappers and per-iteration calls on a
grid this small. The loop here stays, and the step's results stay bit for bit what
they were (the fluidisation validation is sensitive to them at the 1e-12 level).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:   # scipy.sparse is imported by the solve that uses it, not at start-up
    import scipy.sparse as sp

#: grids up to this many cells precondition with an exact factorisation, larger ones AMG
DIRECT_CELLS = 20_000
#: iterations with a kept preconditioner before it is rebuilt from the present matrix
REBUILD_ITERATIONS = 8
#: iterations with a fresh preconditioner before the solve is given up
MAX_ITERATIONS = 500
#: the residual the solve ends at, relative to the right-hand side's
RELATIVE_TOLERANCE = 1e-12


class PressureSolver:
    """Conjugate gradients with a kept preconditioner; counts what it did in
    ``iterations`` (the last solve's) and ``rebuilds`` (over the run)."""

    def __init__(self, direct_cells: int = DIRECT_CELLS,
                 rtol: float = RELATIVE_TOLERANCE) -> None:
        self.direct_cells = direct_cells
        self.rtol = rtol
        self.preconditioner = None
        self.iterations = 0
        self.rebuilds = 0
        #: iterations the last fresh preconditioner took
        self.fresh_iterations = 0

    def rebuild(self, matrix: sp.csr_matrix) -> None:
        """A preconditioner from ``matrix``: its factors, or an AMG hierarchy."""
        self.rebuilds += 1
        if matrix.shape[0] <= self.direct_cells:
            import scipy.sparse.linalg as spla

            try:
                factors = spla.splu(matrix.tocsc(), permc_spec="MMD_AT_PLUS_A")
            except RuntimeError as err:  # "Factor is exactly singular"
                raise RuntimeError(
                    "gas: the pressure equation is singular (a pocket of open cells with "
                    "no outlet and no inlet to set its pressure?)") from err
            self.preconditioner = factors.solve
        else:
            # reproducible (pyamg draws from numpy's global generator otherwise), and
            # imported here: most runs never build a hierarchy
            from .pore_amg import csr_levels, smoothed_aggregation

            hierarchy = csr_levels(smoothed_aggregation(matrix, symmetry="symmetric"))
            self.preconditioner = hierarchy.aspreconditioner(cycle="V").matvec

    def solve(self, matrix: sp.csr_matrix, rhs: np.ndarray, guess: np.ndarray) -> np.ndarray:
        """``x`` with ``|matrix x - rhs| <= rtol |rhs|``, starting from ``guess``."""
        fresh = self.preconditioner is None
        if fresh:
            self.rebuild(matrix)
        target = self.rtol * float(np.linalg.norm(rhs))
        if target == 0.0:
            self.iterations = 0
            return np.zeros_like(rhs)
        # a kept preconditioner may take REBUILD_ITERATIONS, or twice what a fresh one
        # took (an AMG cycle needs a dozen iterations however fresh)
        allowed = MAX_ITERATIONS if fresh else max(REBUILD_ITERATIONS,
                                                   2 * self.fresh_iterations)
        x, done, used = conjugate_gradients(matrix, rhs, guess, self.preconditioner,
                                            target, allowed)
        if fresh:
            self.fresh_iterations = used
        if not done and not fresh:
            self.rebuild(matrix)
            x, done, more = conjugate_gradients(matrix, rhs, x, self.preconditioner,
                                                target, MAX_ITERATIONS)
            self.fresh_iterations = more
            used += more
        self.iterations = used
        if not done:
            raise RuntimeError(f"gas: the pressure equation did not converge in {used} "
                               f"conjugate-gradient iterations")
        return x


def conjugate_gradients(matrix: sp.csr_matrix, rhs: np.ndarray, guess: np.ndarray,
                        preconditioner, target: float, max_iterations: int,
                        norms: list[float] | None = None,
                        start_residual: np.ndarray | None = None
                        ) -> tuple[np.ndarray, bool, int]:
    """Preconditioned conjugate gradients from ``guess`` until the residual's norm is at
    most ``target``: (x, converged, iterations). ``norms``, if given, gets the initial
    and the last residual's norm appended; ``start_residual``, if given, is ``rhs -
    matrix @ guess`` already computed by the caller (the solve overwrites it)."""
    x = np.array(guess, dtype=np.float64)
    r = rhs - matrix @ x if start_residual is None else start_residual
    norm = math.sqrt(float(r @ r))
    if norms is not None:
        norms.append(norm)
    if norm <= target:
        if norms is not None:
            norms.append(norm)
        return x, True, 0
    z = preconditioner(r)
    d = z.copy()
    rz = float(r @ z)
    for it in range(1, max_iterations + 1):
        q = matrix @ d
        alpha = rz / float(d @ q)
        x += alpha * d
        r -= alpha * q
        norm = math.sqrt(float(r @ r))
        if norm <= target:
            if norms is not None:
                norms.append(norm)
            return x, True, it
        z = preconditioner(r)
        rz_new = float(r @ z)
        d *= rz_new / rz
        d += z
        rz = rz_new
    if norms is not None:
        norms.append(norm)
    return x, False, max_iterations
