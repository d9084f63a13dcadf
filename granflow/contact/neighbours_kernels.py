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

Where every particle is of one level and the box around them holds few cells per
particle (:data:`DENSE_CELLS_PER_PARTICLE`), a dense grid replaces the hash table: the
cells are numbered with z fastest, so the half stencil is a few runs of consecutive
cells (the own cell's particles before this one, the cell above, the three cells at
y + 1, the three rows of three at x + 1) whose particles lie one after the other in the
binned copies, with no hash, no bucket shared by other cells and no test of the cell;
the rows are searched in cell order (neighbouring rows read the same runs) and put into
the CSR by particle index afterwards. Each pair is listed in the row of the same
particle as by the hashed search.
On the dense P2 clump bed a build took 7.9 against 15.2 ms, on its loose start 3.7
against 13.8 ms (one core, loaded machine).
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


# ----------------------------------------------------------------------------- dense grid

#: a dense grid is used where the particles' bounding box has at most this many cells a
#: particle (plus a thousand); beyond that (a few particles in a large domain) the hash
#: table keeps memory at O(N)
DENSE_CELLS_PER_PARTICLE = 4


@numba.njit(cache=True)
def bin_dense(n, pos, radius, body, flags, lo, h, nx, ny, nz):
    """Counting sort of the particles into the cells of a dense grid (z fastest):
    ``cell_start`` (cells + 1), and in that order the particle index, its cell, position
    and radius, body and flags."""
    ncell = nx * ny * nz
    cell_of = np.empty(n, np.int64)
    cell_start = np.zeros(ncell + 1, np.int64)
    for i in range(n):
        cx = min(max(int(np.floor((pos[i, 0] - lo[0]) / h)), 0), nx - 1)
        cy = min(max(int(np.floor((pos[i, 1] - lo[1]) / h)), 0), ny - 1)
        cz = min(max(int(np.floor((pos[i, 2] - lo[2]) / h)), 0), nz - 1)
        c = (cx * ny + cy) * nz + cz
        cell_of[i] = c
        cell_start[c + 1] += 1
    for c in range(ncell):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:-1].copy()
    items = np.empty(n, np.int64)
    item_cell = np.empty(n, np.int64)
    item_xyzr = np.empty((n, 4), np.float64)
    item_body = np.empty(n, np.int64)
    item_flags = np.empty(n, np.uint8)
    for i in range(n):
        c = cell_of[i]
        t = fill[c]
        fill[c] += 1
        items[t] = i
        item_cell[t] = c
        for k in range(3):
            item_xyzr[t, k] = pos[i, k]
        item_xyzr[t, 3] = radius[i]
        item_body[t] = body[i]
        item_flags[t] = flags[i]
    return cell_start, items, item_cell, item_xyzr, item_body, item_flags


@numba.njit(cache=True, inline="always")
def _dense_row(t, nx, ny, nz, cell_start, items, item_cell, item_xyzr, item_body,
               item_flags, skin, n_real, origin, out, start, write, limit):
    """Count (and, if ``write``, store from ``out[start]``, at most ``limit``) the
    partners of the particle at binned position ``t`` in the runs of its half stencil;
    the rules for periodic ghosts are those of :func:`_search_row`. The candidate test is
    written out here and there on purpose: as one inlined helper taking the binned arrays
    it measured 7x slower (a dense build of P2 4.4 -> 29.6 ms, one thread)."""
    i = items[t]
    c = item_cell[t]
    cz = c % nz
    cy = (c // nz) % ny
    cx = c // (nz * ny)
    xi = item_xyzr[t, 0]
    yi = item_xyzr[t, 1]
    zi = item_xyzr[t, 2]
    ri = item_xyzr[t, 3]
    bi = item_body[t]
    fixed_i = item_flags[t] & 1
    found = 0
    for run in range(6):
        # the own cell's particles before this one (as the hashed search: partners of
        # lower index), then (dx, dy, first dz, last dz): the cell above; y + 1;
        # x + 1, y - 1..1
        if run == 0:
            u0 = cell_start[c]
            u1 = t
        else:
            if run == 1:
                qx, qy, z0, z1 = cx, cy, cz + 1, cz + 1
            elif run == 2:
                qx, qy, z0, z1 = cx, cy + 1, cz - 1, cz + 1
            else:
                qx, qy, z0, z1 = cx + 1, cy + run - 4, cz - 1, cz + 1
            if qx >= nx or qy < 0 or qy >= ny:
                continue
            z0 = max(z0, 0)
            z1 = min(z1, nz - 1)
            if z0 > z1:
                continue
            base = (qx * ny + qy) * nz
            u0 = cell_start[base + z0]
            u1 = cell_start[base + z1 + 1]
        for u in range(u0, u1):
            j = items[u]
            if i >= n_real:
                if j >= n_real or j >= origin[i - n_real]:
                    continue
            elif j >= n_real and i >= origin[j - n_real]:
                continue
            if bi >= 0 and item_body[u] == bi:
                continue  # no contacts within a rigid body
            if fixed_i and (item_flags[u] & 1):
                continue  # two frozen particles never need a force
            ddx = xi - item_xyzr[u, 0]
            ddy = yi - item_xyzr[u, 1]
            ddz = zi - item_xyzr[u, 2]
            reach = ri + item_xyzr[u, 3] + skin
            if ddx * ddx + ddy * ddy + ddz * ddz < reach * reach:
                if write and found < limit:
                    out[start + found] = j
                found += 1
    return found


@numba.njit(cache=True, parallel=True)
def dense_pairs(n, nx, ny, nz, cell_start, items, item_cell, item_xyzr, item_body,
                item_flags, skin, n_real, origin):
    """CSR neighbour list from the dense grid on all threads: a count, then a write."""
    counts = np.zeros(n + 1, np.int64)
    dummy = np.empty(0, np.int64)
    for t in numba.prange(n):
        counts[items[t] + 1] = _dense_row(t, nx, ny, nz, cell_start, items, item_cell,
                                          item_xyzr, item_body, item_flags, skin, n_real,
                                          origin, dummy, 0, False, 0)
    for i in range(n):
        counts[i + 1] += counts[i]
    col = np.empty(counts[n], np.int64)
    for t in numba.prange(n):
        i = items[t]
        _dense_row(t, nx, ny, nz, cell_start, items, item_cell, item_xyzr, item_body,
                   item_flags, skin, n_real, origin, col, counts[i], True,
                   counts[i + 1] - counts[i])
    return counts, col


@numba.njit(cache=True)
def dense_pairs_one_pass(n, nx, ny, nz, cell_start, items, item_cell, item_xyzr, item_body,
                         item_flags, skin, n_real, origin, capacity):
    """:func:`dense_pairs` on one thread in one search: the rows, in binned order, go
    into a buffer that doubles when a row does not fit (that row is searched again),
    then into the CSR by particle index."""
    found_at = np.empty(n + 1, np.int64)
    buf = np.empty(max(capacity, 16), np.int64)
    m = 0
    for t in range(n):
        found_at[t] = m
        room = buf.shape[0] - m
        found = _dense_row(t, nx, ny, nz, cell_start, items, item_cell, item_xyzr, item_body,
                           item_flags, skin, n_real, origin, buf, m, True, room)
        if found > room:
            grown = np.empty(max(2 * buf.shape[0], m + found), np.int64)
            grown[:m] = buf[:m]
            buf = grown
            _dense_row(t, nx, ny, nz, cell_start, items, item_cell, item_xyzr, item_body,
                       item_flags, skin, n_real, origin, buf, m, True, found)
        m += found
    found_at[n] = m
    counts = np.zeros(n + 1, np.int64)
    for t in range(n):
        counts[items[t] + 1] = found_at[t + 1] - found_at[t]
    for i in range(n):
        counts[i + 1] += counts[i]
    col = np.empty(m, np.int64)
    for t in range(n):
        k = counts[items[t]]
        for q in range(found_at[t], found_at[t + 1]):
            col[k] = buf[q]
            k += 1
    return counts, col
