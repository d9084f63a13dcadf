"""Numba kernels of the neighbour search (orchestrated by :mod:`granflow.contact.neighbours`).

Particles are sorted into size levels (radius doubling from the smallest); every level
has its own grid of cells of side ``2 r_max(level) + skin``, stored in a hash table so
that memory stays O(N) however fine the smallest particles are. A pair (i, j) is found
exactly once: by the particle of the lower level, searching the 27 cells around it in
the partner's level grid (a fine particle next to a coarse one therefore costs 27 cell
visits, not the (R/r)^3 of a single grid); within a level, by the particle whose cell
comes first in (x, y, z) order, searching its own cell (partners of lower index) and
the 13 cells after it -- half the candidates of a 27-cell search and no index test on
most of them (a build of dense P1 measured 23 -> 16.5 ms on one core).
"""

from __future__ import annotations

import numba
import numpy as np

from granflow.engine.integrate_kernels import PARALLEL_PARTICLES, displacement_sq

_P1, _P2, _P3 = 73856093, 19349663, 83492791

#: cell offsets around a cell: all 27, and the own cell followed by the 13 that come after
#: it in (x, y, z) order (of two neighbouring cells, exactly one is after the other)
_FULL_STENCIL = np.array([(dx, dy, dz) for dx in (-1, 0, 1) for dy in (-1, 0, 1)
                          for dz in (-1, 0, 1)], np.int64)
_HALF_STENCIL = np.array([(0, 0, 0)] + [tuple(o) for o in _FULL_STENCIL
                                        if tuple(o) > (0, 0, 0)], np.int64)


@numba.njit(cache=True, inline="always")
def _bucket(cx: int, cy: int, cz: int, size: int) -> int:
    h = (cx * _P1) ^ (cy * _P2) ^ (cz * _P3)
    return h & (size - 1)  # size is a power of two


@numba.njit(cache=True)
def bin_particles(n, pos, radius, body, flags, level, n_levels, lo, cell_size, table_size,
                  table_offset):
    """The particles of each hash bucket (CSR: ``bucket_start``, ``items``) and, in the
    same bucket order, what the search reads of each candidate: its cell coordinates in
    its level grid, position and radius, body and flags. A search visits a bucket's
    candidates as one contiguous run of these copies instead of reading five arrays at
    random particle indices (a build of the dense P2 clump bed: 2-3x faster)."""
    cell = np.empty((n, 3), np.int64)
    total = table_offset[n_levels]
    counts = np.zeros(total + 1, np.int64)
    bucket_of = np.empty(n, np.int64)
    for i in range(n):
        L = level[i]
        h = cell_size[L]
        cx = int(np.floor((pos[i, 0] - lo[0]) / h))
        cy = int(np.floor((pos[i, 1] - lo[1]) / h))
        cz = int(np.floor((pos[i, 2] - lo[2]) / h))
        cell[i, 0] = cx
        cell[i, 1] = cy
        cell[i, 2] = cz
        b = table_offset[L] + _bucket(cx, cy, cz, table_size[L])
        bucket_of[i] = b
        counts[b + 1] += 1
    for b in range(total):
        counts[b + 1] += counts[b]
    bucket_start = counts.copy()
    fill = counts[:-1].copy()
    items = np.empty(n, np.int64)
    item_cell = np.empty((n, 3), np.int64)
    item_xyzr = np.empty((n, 4), np.float64)
    item_body = np.empty(n, np.int64)
    item_flags = np.empty(n, np.uint8)
    for i in range(n):
        b = bucket_of[i]
        t = fill[b]
        fill[b] += 1
        items[t] = i
        for c in range(3):
            item_cell[t, c] = cell[i, c]
            item_xyzr[t, c] = pos[i, c]
        item_xyzr[t, 3] = radius[i]
        item_body[t] = body[i]
        item_flags[t] = flags[i]
    return bucket_start, items, item_cell, item_xyzr, item_body, item_flags


@numba.njit(cache=True, inline="always")
def _search_row(i, pos, radius, body, flags, level, n_levels, lo, cell_size, table_size,
                table_offset, bucket_start, items, item_cell, item_xyzr, item_body,
                item_flags, skin, n_real, origin, out, start, write, limit):
    """Count (and, if ``write``, store from ``out[start]``, at most ``limit`` of them)
    the partners row i finds.

    Indices from ``n_real`` on are periodic ghosts (images of ``origin[g - n_real]``):
    two ghosts never pair, and a particle pairs with a ghost only when its index is below
    the ghost's original, so each pair across a periodic face is listed once.
    """
    found = 0
    Li = level[i]
    xi = pos[i, 0]
    yi = pos[i, 1]
    zi = pos[i, 2]
    ri = radius[i]
    bi = body[i]
    fixed_i = flags[i] & 1
    for L in range(Li, n_levels):
        h = cell_size[L]
        if table_size[L] == 0:
            continue
        cx = int(np.floor((xi - lo[0]) / h))
        cy = int(np.floor((yi - lo[1]) / h))
        cz = int(np.floor((zi - lo[2]) / h))
        # own level: the own cell (partners of lower index) and the 13 cells after it,
        # so each pair of cells is searched from one side only; a coarser level: all 27
        same_level = L == Li
        stencil = _HALF_STENCIL if same_level else _FULL_STENCIL
        for q in range(stencil.shape[0]):
            qx = cx + stencil[q, 0]
            qy = cy + stencil[q, 1]
            qz = cz + stencil[q, 2]
            own_cell = same_level and q == 0
            b = table_offset[L] + _bucket(qx, qy, qz, table_size[L])
            for t in range(bucket_start[b], bucket_start[b + 1]):
                # a hash bucket may hold other cells: keep only this cell
                if item_cell[t, 0] != qx or item_cell[t, 1] != qy or item_cell[t, 2] != qz:
                    continue
                j = items[t]
                if own_cell and j >= i:
                    continue
                if i >= n_real:
                    if j >= n_real or j >= origin[i - n_real]:
                        continue
                elif j >= n_real and i >= origin[j - n_real]:
                    continue
                if bi >= 0 and item_body[t] == bi:
                    continue  # no contacts within a rigid body
                if fixed_i and (item_flags[t] & 1):
                    continue  # two frozen particles never need a force
                ddx = xi - item_xyzr[t, 0]
                ddy = yi - item_xyzr[t, 1]
                ddz = zi - item_xyzr[t, 2]
                reach = ri + item_xyzr[t, 3] + skin
                if ddx * ddx + ddy * ddy + ddz * ddz < reach * reach:
                    if write and found < limit:
                        out[start + found] = j
                    found += 1
    return found


@numba.njit(cache=True, parallel=True)
def build_pairs(n, pos, radius, body, flags, level, n_levels, lo, cell_size, table_size,
                table_offset, bucket_start, items, item_cell, item_xyzr, item_body,
                item_flags, skin, n_real, origin):
    """CSR neighbour list: partners of row i are col[row_start[i]:row_start[i+1]]."""
    counts = np.zeros(n + 1, np.int64)
    dummy = np.empty(0, np.int64)
    for i in numba.prange(n):
        counts[i + 1] = _search_row(i, pos, radius, body, flags, level, n_levels, lo,
                                    cell_size, table_size, table_offset, bucket_start,
                                    items, item_cell, item_xyzr, item_body, item_flags,
                                    skin, n_real, origin, dummy, 0, False, 0)
    for i in range(n):
        counts[i + 1] += counts[i]
    col = np.empty(counts[n], np.int64)
    for i in numba.prange(n):
        _search_row(i, pos, radius, body, flags, level, n_levels, lo, cell_size,
                    table_size, table_offset, bucket_start, items, item_cell, item_xyzr,
                    item_body, item_flags, skin, n_real, origin, col, counts[i], True,
                    counts[i + 1] - counts[i])
    return counts, col


@numba.njit(cache=True)
def build_pairs_one_pass(n, pos, radius, body, flags, level, n_levels, lo, cell_size,
                         table_size, table_offset, bucket_start, items, item_cell, item_xyzr,
                         item_body, item_flags, skin, n_real, origin, capacity):
    """:func:`build_pairs` on one thread in one search instead of two (count, then
    write): rows are written into a buffer of ``capacity`` pairs that doubles when a row
    does not fit (that row is searched again). The search is most of a build's cost, so
    this halves it where no second thread would share the two passes."""
    counts = np.zeros(n + 1, np.int64)
    col = np.empty(max(capacity, 16), np.int64)
    for i in range(n):
        start = counts[i]
        room = col.shape[0] - start
        found = _search_row(i, pos, radius, body, flags, level, n_levels, lo, cell_size,
                            table_size, table_offset, bucket_start, items, item_cell,
                            item_xyzr, item_body, item_flags, skin, n_real, origin, col,
                            start, True, room)
        if found > room:
            grown = np.empty(max(2 * col.shape[0], start + found), np.int64)
            grown[:start] = col[:start]
            col = grown
            _search_row(i, pos, radius, body, flags, level, n_levels, lo, cell_size,
                        table_size, table_offset, bucket_start, items, item_cell, item_xyzr,
                        item_body, item_flags, skin, n_real, origin, col, start, True, found)
        counts[i + 1] = start + found
    return counts, col[: counts[n]].copy()


@numba.njit(cache=True, inline="always")
def _find(row_start, col, i, j):
    for k in range(row_start[i], row_start[i + 1]):
        if col[k] == j:
            return k
    return -1


@numba.njit(cache=True, parallel=True)
def match_pairs(n, old_start, old_col, new_start, new_col):
    """For each new pair, the old pair it continues (-1 if new) and the sign (+1 same
    orientation, -1 when the pair is now found from the other particle)."""
    m = new_col.shape[0]
    src = np.full(m, -1, np.int64)
    sign = np.ones(m, np.float64)
    n_old = old_start.shape[0] - 1
    for i in numba.prange(n):
        for k in range(new_start[i], new_start[i + 1]):
            j = new_col[k]
            if i < n_old:
                s = _find(old_start, old_col, i, j)
                if s >= 0:
                    src[k] = s
                    continue
            if j < n_old:
                s = _find(old_start, old_col, j, i)
                if s >= 0:
                    src[k] = s
                    sign[k] = -1.0
    return src, sign


@numba.njit(cache=True)
def carry_history(src, sign, swap, old_hist, new_hist):
    """new_hist[k, c] = old_hist[src[k], c], times ``swap[c]`` where ``sign[k]`` is -1
    (the pair is now found from the other particle), zero where src is -1.

    ``swap`` (width,) holds each column's multiplier for a swapped pair: -1 negate, +1
    keep, 0 reset (a reset column is set to +0.0 exactly, whatever it held). Selects, not
    branches: a negated column is ``-1.0 * old``, bit for bit what a sign did before.
    """
    w = new_hist.shape[1]
    for k in range(src.shape[0]):
        s = src[k]
        if s < 0:
            for c in range(w):
                new_hist[k, c] = 0.0
        else:
            flipped = sign[k] < 0.0
            for c in range(w):
                f = swap[c] if flipped else 1.0
                v = f * old_hist[s, c]
                new_hist[k, c] = v if f != 0.0 else 0.0


@numba.njit(cache=True)
def reindex_pairs(old_start, old_col, new_index, n_new):
    """Rewrite a CSR pair list after particles were removed and compacted. Returns the new
    CSR and, per kept pair, its position in the old list (to carry history)."""
    n_old = old_start.shape[0] - 1
    counts = np.zeros(n_new + 1, np.int64)
    for i in range(n_old):
        ni = new_index[i]
        if ni < 0:
            continue
        for k in range(old_start[i], old_start[i + 1]):
            if new_index[old_col[k]] >= 0:
                counts[ni + 1] += 1
    for i in range(n_new):
        counts[i + 1] += counts[i]
    col = np.empty(counts[n_new], np.int64)
    src = np.empty(counts[n_new], np.int64)
    fill = counts[:-1].copy()
    for i in range(n_old):
        ni = new_index[i]
        if ni < 0:
            continue
        for k in range(old_start[i], old_start[i + 1]):
            nj = new_index[old_col[k]]
            if nj >= 0:
                col[fill[ni]] = nj
                src[fill[ni]] = k
                fill[ni] += 1
    return counts, col, src


@numba.njit(inline="always")
def _max_displacement_sq(n, pos, pos_at_build):
    best = 0.0
    for i in numba.prange(n):
        best = max(best, displacement_sq(i, pos, pos_at_build))
    return best


@numba.njit(cache=True)
def _max_displacement_sq_serial(n, pos, pos_at_build):
    return _max_displacement_sq(n, pos, pos_at_build)


@numba.njit(cache=True, parallel=True)
def _max_displacement_sq_parallel(n, pos, pos_at_build):
    return _max_displacement_sq(n, pos, pos_at_build)


def max_displacement_sq(n, pos, pos_at_build):
    """Largest squared displacement since the last build (threaded for large n only, as
    the integrator's passes: see granflow.engine.integrate_kernels.PARALLEL_PARTICLES)."""
    threaded = n >= PARALLEL_PARTICLES and numba.get_num_threads() > 1
    fn = _max_displacement_sq_parallel if threaded else _max_displacement_sq_serial
    return fn(n, pos, pos_at_build)
