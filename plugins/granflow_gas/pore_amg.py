"""Smoothed-aggregation AMG hierarchies (pyamg) that come out the same on every run.

pyamg estimates the spectral radius that weights its prolongation smoother by a few
Arnoldi/Lanczos steps from a start vector drawn from numpy's *global* random generator
(``numpy.random.rand``; pyamg's own docs say so in ``aggregation/smooth.py``). The
hierarchy, and so every iterate of a solve it preconditions, then differs between runs in
the last digits (about 1e-14 relative in the pore-flow solution). Here the hierarchy is
built with the global generator seeded by a fixed value, and the caller's generator state
is put back afterwards, so the set-up is reproducible bit for bit and nothing else that
draws from the global generator is disturbed.

The momentum matrix of a Navier-Stokes (Oseen) step is not symmetric (upwind convection):
it gets smoothed aggregation in its nonsymmetric mode, and where a fresh V-cycle of that
stalls, pyamg's approximate-ideal-restriction AMG (AIR; Manteuffel, Ruge & Southworth
2018, SIAM J. Sci. Comput. 40, A4105), built for advection-dominated matrices, dearer
to set up and to apply.

Smoothed aggregation hands its coarse levels over as BSR matrices of 1 x 1 blocks (the
tentative prolongation is built blockwise); pyamg's BSR Gauss-Seidel and matrix-vector
product run several times slower per stored entry than the CSR ones on the same entries.
:func:`csr_levels` converts a hierarchy's matrices to CSR once after set-up.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import scipy.sparse as sp

#: seed of numpy's global generator while a hierarchy is built
AMG_SEED = 20190101


def smoothed_aggregation(matrix: sp.spmatrix,
                         symmetry: Literal["symmetric", "nonsymmetric"] = "symmetric"):
    """``pyamg.smoothed_aggregation_solver(matrix, symmetry=symmetry)``, reproducible."""
    import pyamg

    # the legacy global generator on purpose: it is the one pyamg draws from
    saved = np.random.get_state()  # noqa: NPY002
    try:
        np.random.seed(AMG_SEED)  # noqa: NPY002
        return pyamg.smoothed_aggregation_solver(matrix, symmetry=symmetry)
    finally:
        np.random.set_state(saved)  # noqa: NPY002


def csr_levels(hierarchy):
    """The hierarchy with every level's ``A``, ``P`` and ``R`` of 1 x 1 blocks in CSR
    (the same entries; pyamg's relaxation and cycling take either format). On the
    pore-flow Stokes system of 2.6e5 voxels one preconditioner application (a V-cycle on
    the momentum block, two on the pressure Laplacian) went from 0.23 s to 0.11 s."""
    for level in hierarchy.levels:
        for name in ("A", "P", "R"):
            matrix = getattr(level, name, None)
            if matrix is not None and matrix.format == "bsr" and matrix.blocksize == (1, 1):
                setattr(level, name, matrix.tocsr())
    return hierarchy


def advection_amg(matrix: sp.spmatrix):
    """``pyamg.air_solver(matrix)`` (its set-up draws no random numbers), for the
    non-symmetric momentum matrix with convection where smoothed aggregation stalls.
    Smoothed aggregation in its ``nonsymmetric`` mode once let GMRES stall (no
    convergence in 2000 iterations) at the seventh Picard step at a particle Reynolds
    number of 20 on the dense bed of ``benchmarks/gas_frozen_bed.py --resolution 8``,
    where AIR took 5-40 iterations (the solver's later changes, inexact solves and kept
    hierarchies, have not seen it again: that case now converges with smoothed
    aggregation in 16 solves and 273 iterations)."""
    import pyamg

    return pyamg.air_solver(sp.csr_matrix(matrix))
