"""Numba kernels of the particle <-> grid mapping (orchestration in
:mod:`granflow.fields.mapping`).

A particle's mapping is a short list of (cell, weight) pairs whose weights sum to one:
one cell of weight 1 for the centroid mapping, the fraction of the sphere's volume in
each cell for the divided mapping (at most eight cells: the divided mapping needs cells
at least one diameter wide). The same weights serve three purposes, which keeps the
transfers consistent with each other: the solid volume a particle puts into each cell
(``deposit`` of its volume), the gas values at the particle (``gather``: the weighted mean
of its cells), and the reaction of the fluid force deposited in the gas (``deposit`` of
minus the force), so that what the particles receive the gas loses, to rounding.

Cells are numbered ``(ix * ny + iy) * nz + iz``. Along a periodic axis a position is
wrapped into the grid; along another, a centre outside the grid is an error the caller
reports (``-1`` cells), and the part of a sphere beyond the grid's face (a sphere pressed
into a wall there) is counted in the cell at the face.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_jit = numba.njit(cache=True, nogil=True)

#: slots per particle in the divided mapping (2 x 2 x 2 cells at most)
MAX_CELLS = 8


@_jit
def _axis_index(x, lower, inv_h, n, periodic):
    """Cell index along one axis, or -1 outside a non-periodic grid."""
    i = int(math.floor((x - lower) * inv_h))
    if periodic:
        i %= n
        if i < 0:
            i += n
    elif i < 0 or i >= n:
        return -1
    return i


@_jit
def centroid_cells(n, pos, lower, inv_h, shape, periodic, cells):
    """``cells[i]``: the cell holding particle i's centre (-1: outside the grid).
    Returns how many particles are outside."""
    outside = 0
    for i in range(n):
        ix = _axis_index(pos[i, 0], lower[0], inv_h[0], shape[0], periodic[0])
        iy = _axis_index(pos[i, 1], lower[1], inv_h[1], shape[1], periodic[1])
        iz = _axis_index(pos[i, 2], lower[2], inv_h[2], shape[2], periodic[2])
        if ix < 0 or iy < 0 or iz < 0:
            cells[i] = -1
            outside += 1
        else:
            cells[i] = (ix * shape[1] + iy) * shape[2] + iz
    return outside


@_jit
def _span(x, r, lower, h, n, periodic):
    """Along one axis, the cells a sphere at ``x`` of radius ``r`` covers, given that it
    covers at most two: (first cell, second cell or -1, the split in unit-ball
    coordinates). Beyond a non-periodic end the sphere counts in the end cell."""
    lo = int(math.floor((x - r - lower) / h))
    hi = int(math.floor((x + r - lower) / h))
    if hi == lo:
        second = -1
    else:
        second = hi
    split = ((lower + hi * h) - x) / r
    if periodic:
        lo %= n
        if second >= 0:
            second %= n
    else:
        if lo < 0:
            lo = 0
            if second == 0:
                second = -1
        if second >= n:
            second = -1
        if lo >= n:
            lo = n - 1
    return lo, second, split


@_jit
def divided_cells(n, pos, radius, unit_points, sorted_coords, pair_counts, lower, inv_h,
                  shape, periodic, cells, weights):
    """``cells[i, :]``, ``weights[i, :]``: the cells particle i's sphere lies in and the
    fraction of its volume in each, from equal-volume sample points ``unit_points`` (k, 3)
    of the unit ball scaled by the radius (unused slots: cell -1, weight 0). Cells must be
    at least a diameter wide, so that a sphere covers at most two cells along each axis:
    each sample point is then sorted into one of at most eight cells by three comparisons
    with the splitting faces. The counts come without the sort where the sphere is cut
    along one or two axes (most spheres): along one axis, the points at or above the
    split are those above its rank in ``sorted_coords[a]`` (the points' coordinates,
    sorted); along two, ``pair_counts[p, i, j]`` holds how many points rank at least i
    along the pair's first axis and j along its second (:func:`sample_point_tables`);
    the counts are the same as the sort's. The part of a sphere beyond a non-periodic
    face of the grid (pressed into a wall there) counts in the cell at the face. Returns
    how many particles have their centre outside the grid (their rows are -1)."""
    k = unit_points.shape[0]
    m = cells.shape[1]
    outside = 0
    share = 1.0 / k
    first = np.empty(3, np.int64)
    second = np.empty(3, np.int64)
    split = np.empty(3)
    counts = np.zeros(8, np.int64)
    cut_axes = np.empty(3, np.int64)
    rank = np.empty(3, np.int64)
    for i in range(n):
        for s in range(m):
            cells[i, s] = -1
            weights[i, s] = 0.0
        if (_axis_index(pos[i, 0], lower[0], inv_h[0], shape[0], periodic[0]) < 0
                or _axis_index(pos[i, 1], lower[1], inv_h[1], shape[1], periodic[1]) < 0
                or _axis_index(pos[i, 2], lower[2], inv_h[2], shape[2], periodic[2]) < 0):
            outside += 1
            continue
        for a in range(3):
            first[a], second[a], split[a] = _span(pos[i, a], radius[i], lower[a],
                                                  1.0 / inv_h[a], shape[a], periodic[a])
        for c in range(8):
            counts[c] = 0
        n_cut = 0
        for a in range(3):
            # a periodic axis one cell long puts both sides in the same cell: not a cut
            if second[a] >= 0 and second[a] != first[a]:
                cut_axes[n_cut] = a
                # points at or above the split along a: those from its rank on
                rank[n_cut] = np.searchsorted(sorted_coords[a], split[a])
                n_cut += 1
        if n_cut == 0:
            counts[0] = k
        elif n_cut == 1:
            counts[1 << cut_axes[0]] = k - rank[0]
            counts[0] = rank[0]
        elif n_cut == 2:
            a, b = cut_axes[0], cut_axes[1]
            both = pair_counts[a + b - 1, rank[0], rank[1]]  # pairs (0,1), (0,2), (1,2)
            counts[(1 << a) | (1 << b)] = both
            counts[1 << a] = k - rank[0] - both
            counts[1 << b] = k - rank[1] - both
            counts[0] = k - both - counts[1 << a] - counts[1 << b]
        else:
            for q in range(k):
                code = 0
                for a in range(3):
                    if unit_points[q, a] >= split[a]:
                        code |= 1 << a
                counts[code] += 1
        used = 0
        for code in range(8):
            if counts[code] == 0:
                continue
            ix = second[0] if code & 1 else first[0]
            iy = second[1] if code & 2 else first[1]
            iz = second[2] if code & 4 else first[2]
            c = (ix * shape[1] + iy) * shape[2] + iz
            slot = used
            for t in range(used):  # a periodic axis one cell long meets its cell twice
                if cells[i, t] == c:
                    slot = t
                    break
            if slot == used:
                cells[i, used] = c
                used += 1
            weights[i, slot] += counts[code] * share
    return outside


@_jit
def deposit(n, cells, weights, values, out):
    """``out[c, :] += weights[i, s] * values[i, :]`` over every particle's slots: a
    particle quantity (its volume, minus the force on it) shared out to its cells.
    Serial, so the sums are the same in every run."""
    m = cells.shape[1]
    w = values.shape[1]
    for i in range(n):
        for s in range(m):
            c = cells[i, s]
            if c < 0:
                continue
            for j in range(w):
                out[c, j] += weights[i, s] * values[i, j]


@_jit
def gather(n, cells, weights, cell_values, out):
    """``out[i, :] = sum_s weights[i, s] * cell_values[cells[i, s], :]``: cell values at
    each particle, with the weights of its deposit."""
    m = cells.shape[1]
    w = cell_values.shape[1]
    for i in range(n):
        for j in range(w):
            out[i, j] = 0.0
        for s in range(m):
            c = cells[i, s]
            if c < 0:
                continue
            for j in range(w):
                out[i, j] += weights[i, s] * cell_values[c, j]


def unit_ball_points(shells: int = 10, per_shell: int = 60) -> np.ndarray:
    """Equal-volume sample points of the unit ball: ``shells`` spherical shells of equal
    volume, each with ``per_shell`` points at the shell's volume-median radius along a
    Fibonacci spiral of directions (rotated from shell to shell so no two shells line up).
    Every point stands for the same volume, so a particle's weights are counts / k."""
    points = []
    golden = math.pi * (3.0 - math.sqrt(5.0))
    for s in range(shells):
        r = ((s + 0.5) / shells) ** (1.0 / 3.0)
        for j in range(per_shell):
            z = 1.0 - (2.0 * j + 1.0) / per_shell
            rho = math.sqrt(1.0 - z * z)
            phi = golden * j + 2.0 * math.pi * s / shells / per_shell * 7.0
            points.append((r * rho * math.cos(phi), r * rho * math.sin(phi), r * z))
    return np.ascontiguousarray(np.array(points, dtype=np.float64))


def sample_point_tables(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For :func:`divided_cells`: each axis's sorted coordinates of the sample points (3,
    k), and for each pair of axes (0,1), (0,2), (1,2) the counts ``[i, j]`` of points whose
    rank is at least i along the first axis and j along the second (3, k + 1, k + 1)."""
    k = points.shape[0]
    order = np.argsort(points, axis=0, kind="stable")
    ranks = np.empty((k, 3), np.int64)
    for a in range(3):
        ranks[order[:, a], a] = np.arange(k)
    sorted_coords = np.ascontiguousarray(np.take_along_axis(points, order, axis=0).T)
    # the smallest integer type that holds k (int16 for the 600 points: 2.2 MB, not 8.7,
    # for a table divided_cells reads once per sphere, after the DEM steps evicted it)
    dtype = np.int16 if k <= np.iinfo(np.int16).max else np.int64
    pair_counts = np.zeros((3, k + 1, k + 1), dtype)
    for p, (a, b) in enumerate(((0, 1), (0, 2), (1, 2))):
        hits = np.zeros((k + 1, k + 1), np.int64)
        np.add.at(hits, (ranks[:, a], ranks[:, b]), 1)
        pair_counts[p] = hits[::-1, ::-1].cumsum(axis=0).cumsum(axis=1)[::-1, ::-1]
    return sorted_coords, pair_counts


@_jit
def diffuse(f, open_cell, kappa, periodic, steps):
    """``steps`` explicit diffusion steps of cell values ``f`` (nx, ny, nz, w) in place:
    across each face between two open cells a flux ``kappa[a] (f_lower - f_upper)``;
    none across walls, closed cells or non-periodic grid faces, so sums are kept."""
    _diffusion_steps(f, np.zeros_like(f), open_cell, kappa, periodic, steps)


@_jit
def _diffusion_steps(f, change, open_cell, kappa, periodic, steps):
    """:func:`diffuse` with its work array ``change`` (the shape of ``f``) given. Each
    axis has its own loop over the faces (lower cell ``(i, j, m)`` in that order, the
    wrapped face of a periodic axis last), so every cell's changes add up in the same
    order whatever the axis."""
    nx, ny, nz, w = f.shape
    for _ in range(steps):
        change[...] = 0.0
        if nx > 1:
            k = kappa[0]
            last = nx if periodic[0] else nx - 1
            for i in range(last):
                ui = i + 1 if i + 1 < nx else 0
                for j in range(ny):
                    for m in range(nz):
                        if open_cell[i, j, m] and open_cell[ui, j, m]:
                            for c in range(w):
                                flux = k * (f[i, j, m, c] - f[ui, j, m, c])
                                change[i, j, m, c] -= flux
                                change[ui, j, m, c] += flux
        if ny > 1:
            k = kappa[1]
            last = ny if periodic[1] else ny - 1
            for i in range(nx):
                for j in range(last):
                    uj = j + 1 if j + 1 < ny else 0
                    for m in range(nz):
                        if open_cell[i, j, m] and open_cell[i, uj, m]:
                            for c in range(w):
                                flux = k * (f[i, j, m, c] - f[i, uj, m, c])
                                change[i, j, m, c] -= flux
                                change[i, uj, m, c] += flux
        if nz > 1:
            k = kappa[2]
            last = nz if periodic[2] else nz - 1
            for i in range(nx):
                for j in range(ny):
                    for m in range(last):
                        um = m + 1 if m + 1 < nz else 0
                        if open_cell[i, j, m] and open_cell[i, j, um]:
                            for c in range(w):
                                flux = k * (f[i, j, m, c] - f[i, j, um, c])
                                change[i, j, m, c] -= flux
                                change[i, j, um, c] += flux
        f += change


@_jit
def _deposit_and_smooth(n, cells, weights, values, added, change, open_cell, open_fraction,
                        kappa, periodic, steps):
    """``added`` (nx, ny, nz, w): the particle values deposited on zeroed cells, then
    ``steps`` diffusion steps (none for ``steps`` 0) between the open cells (open
    fraction > 0; ``open_cell`` is its work array)."""
    nx, ny, nz, w = added.shape
    flat = added.reshape((nx * ny * nz, w))
    flat[...] = 0.0
    deposit(n, cells, weights, values, flat)
    if steps > 0:
        for i in range(nx):
            for j in range(ny):
                for m in range(nz):
                    open_cell[i, j, m] = open_fraction[i, j, m] > 0.0
        _diffusion_steps(added, change, open_cell, kappa, periodic, steps)
    return flat


@_jit
def deposit_smoothed(n, cells, weights, values, added, change, open_cell, open_fraction,
                     kappa, periodic, steps, out):
    """``out[c, :] +=`` the particle values ``values`` (n, w) deposited with the weights
    and diffused in ``steps`` steps (:func:`diffuse`; none for ``steps`` 0), in one pass
    with the work arrays ``added``, ``change`` (nx, ny, nz, w) and ``open_cell`` (nx, ny,
    nz): the operations of :func:`deposit` on zeros, :func:`diffuse` and the sum, in
    their order."""
    flat = _deposit_and_smooth(n, cells, weights, values, added, change, open_cell,
                               open_fraction, kappa, periodic, steps)
    for c in range(flat.shape[0]):
        for j in range(flat.shape[1]):
            out[c, j] += flat[c, j]


@_jit
def void_fractions(solid, open_fraction, cell_volume, min_void_fraction, eps):
    """``eps[c]`` = 1 - solid[c] / (open_fraction[c] cell_volume) over the flat cells,
    1 where no part of the cell is open, raised to ``min_void_fraction`` where below it.
    Returns how many cells were raised."""
    clipped = 0
    for c in range(eps.shape[0]):
        open_volume = open_fraction[c] * cell_volume
        value = 1.0
        if open_volume > 0.0:
            value = 1.0 - solid[c] / open_volume
        if value < min_void_fraction:
            value = min_void_fraction
            clipped += 1
        eps[c] = value
    return clipped


@_jit
def mapped_void_fraction(n, cells, weights, volume, added, change, open_cell, open_fraction,
                         kappa, periodic, steps, cell_volume, min_void_fraction, eps):
    """The particles' volumes ``volume`` (n, 1) deposited and diffused
    (:func:`deposit_smoothed`) and the cells' void fractions from them
    (:func:`void_fractions`) into ``eps`` (n_cells) in one pass. Returns how many cells
    were raised to ``min_void_fraction``."""
    solid = _deposit_and_smooth(n, cells, weights, volume, added, change, open_cell,
                                open_fraction, kappa, periodic, steps)
    return void_fractions(solid[:, 0], open_fraction.reshape(open_fraction.size), cell_volume,
                          min_void_fraction, eps)
