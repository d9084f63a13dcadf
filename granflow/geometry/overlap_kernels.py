"""Finding the sphere pairs that may overlap, for placing particles: the insertions'
overlap check (``granflow_insertion.common.first_overlap``), :func:`granflow.geometry.
placement.clear_of` and the lattice's neighbour vectors.

A hashed cell grid: the spheres of the second set sorted by the number of the cell
(side: the largest radius of each set summed) their centre falls in; each sphere of the
first set looks in its own and the 26 neighbouring cells by binary search of the sorted
numbers. What these imported scipy's k-d tree for (0.38 s of a CLI start), in a kernel
loaded from numba's cache instead.
"""

from __future__ import annotations

import numba
import numpy as np

#: the grid's cell numbers are int64: at most this many cells along each axis
MAX_CELLS_PER_AXIS = 1 << 20


@numba.njit(cache=True)
def _cell_numbers(pos, lo, inv_cell, dims):
    n = pos.shape[0]
    keys = np.empty(n, np.int64)
    for k in range(n):
        cx = min(int((pos[k, 0] - lo[0]) * inv_cell), dims[0] - 1)
        cy = min(int((pos[k, 1] - lo[1]) * inv_cell), dims[1] - 1)
        cz = min(int((pos[k, 2] - lo[2]) * inv_cell), dims[2] - 1)
        keys[k] = cx + dims[0] * (cy + dims[1] * cz)
    return keys


@numba.njit(cache=True)
def near_pairs(pa, ra, pb, rb, same):
    """``(i, j)`` rows of every pair with ``|pa_i - pb_j| < ra_i + rb_j``: a superset of
    the overlapping ones. ``same``: ``pa`` and ``pb`` are one set, and only ``i < j`` is
    listed. Pairs come ordered by ``i``, then by cell and sorted position of ``j``."""
    na, nb = pa.shape[0], pb.shape[0]
    if na == 0 or nb == 0:
        return np.empty((0, 2), np.int64)
    cell = ra.max() + rb.max()
    lo = np.empty(3)
    dims = np.empty(3, np.int64)
    width = cell   # at least `cell` wide: wider along an axis whose count is capped
    for d in range(3):
        lo[d] = min(pa[:, d].min(), pb[:, d].min())
        span = max(pa[:, d].max(), pb[:, d].max()) - lo[d]
        dims[d] = min(int(span / cell) + 1, MAX_CELLS_PER_AXIS)
        width = max(width, span / dims[d])
    inv_cell = 1.0 / width
    keys_b = _cell_numbers(pb, lo, inv_cell, dims)
    order = np.argsort(keys_b, kind="mergesort")
    sorted_keys = keys_b[order]
    keys_a = _cell_numbers(pa, lo, inv_cell, dims)
    found = np.empty((max(16, na), 2), np.int64)
    count = 0
    for i in range(na):
        key = keys_a[i]
        cz = key // (dims[0] * dims[1])
        cy = (key // dims[0]) % dims[1]
        cx = key % dims[0]
        for dz in range(-1, 2):
            z = cz + dz
            if z < 0 or z >= dims[2]:
                continue
            for dy in range(-1, 2):
                y = cy + dy
                if y < 0 or y >= dims[1]:
                    continue
                for dx in range(-1, 2):
                    x = cx + dx
                    if x < 0 or x >= dims[0]:
                        continue
                    want = x + dims[0] * (y + dims[1] * z)
                    t = np.searchsorted(sorted_keys, want)
                    while t < nb and sorted_keys[t] == want:
                        j = order[t]
                        t += 1
                        if same and j <= i:
                            continue
                        ex = pa[i, 0] - pb[j, 0]
                        ey = pa[i, 1] - pb[j, 1]
                        ez = pa[i, 2] - pb[j, 2]
                        rsum = ra[i] + rb[j]
                        if ex * ex + ey * ey + ez * ez < rsum * rsum:
                            if count == found.shape[0]:
                                grown = np.empty((2 * count, 2), np.int64)
                                grown[:count] = found
                                found = grown
                            found[count, 0] = i
                            found[count, 1] = j
                            count += 1
    return found[:count].copy()
