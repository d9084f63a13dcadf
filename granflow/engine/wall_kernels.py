"""Numba kernels of the wall-contact stage's bookkeeping (granflow.engine.forces).

Each step a static wall checks only its candidates (the particles near it at the last
neighbour build): their positions and radii are gathered into buffers the wall's
``detect`` reads, and the contacts it finds are mapped back to particle indices. On P1's
dense bed (2,514 candidates, 2,200 contacts) numpy's row indexing ``position[cand]`` took
44 us a step, ``np.take`` 12 us; these loops take a few.
"""

from __future__ import annotations

import numba


@numba.njit(cache=True, nogil=True)
def gather_candidates(cand, position, radius, out_position, out_radius):
    """out_position[k] = position[cand[k]], out_radius[k] = radius[cand[k]]."""
    for k in range(cand.shape[0]):
        i = cand[k]
        out_position[k, 0] = position[i, 0]
        out_position[k, 1] = position[i, 1]
        out_position[k, 2] = position[i, 2]
        out_radius[k] = radius[i]


@numba.njit(cache=True, nogil=True)
def to_particle_index(particle, start, end, cand):
    """particle[start:end] from candidate numbers to particle indices (cand[...])."""
    for k in range(start, end):
        particle[k] = cand[particle[k]]
