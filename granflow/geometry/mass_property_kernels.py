"""Numba kernel of the mass properties of a sphere union (column quadrature)."""

import math

import numba
import numpy as np


@numba.njit(cache=True, parallel=True)
def union_column_moments(centres, radii, x0, y0, h, nx, ny, bin_lo, bin_h, bnx, bny,
                         bin_start, bin_items):
    """Volume moments of the union of spheres by column quadrature.

    The (x, y) plane is cut into ``nx * ny`` square columns of side ``h`` from
    (x0, y0); along each column's centre line the union of the spheres' chords is a set
    of z intervals, merged exactly, so the z integrals of 1, z and z^2 are exact and only
    the (x, y) integration is the midpoint rule. Spheres are looked up in a coarse (x, y)
    bin grid (``bin_start`` / ``bin_items`` in CSR form, every sphere listed in each bin
    its disc's bounding square touches).

    Returns (10,): [V, Sx, Sy, Sz, Sxx, Syy, Szz, Sxy, Sxz, Syz] with
    ``S_ab = integral of a b dV`` over the union.
    """
    partial = np.zeros((nx, 10))
    max_per_bin = 0
    for k in range(bin_start.shape[0] - 1):
        max_per_bin = max(max_per_bin, bin_start[k + 1] - bin_start[k])
    for ix in numba.prange(nx):
        lo_z = np.empty(max_per_bin)
        hi_z = np.empty(max_per_bin)
        x = x0 + (ix + 0.5) * h
        acc = np.zeros(10)
        bx = int((x - bin_lo[0]) / bin_h)
        if bx < 0 or bx >= bnx:
            continue
        for iy in range(ny):
            y = y0 + (iy + 0.5) * h
            by = int((y - bin_lo[1]) / bin_h)
            if by < 0 or by >= bny:
                continue
            cell = bx * bny + by
            m = 0
            for t in range(bin_start[cell], bin_start[cell + 1]):
                j = bin_items[t]
                dx = x - centres[j, 0]
                dy = y - centres[j, 1]
                w2 = radii[j] ** 2 - dx * dx - dy * dy
                if w2 > 0.0:
                    w = math.sqrt(w2)
                    a = centres[j, 2] - w
                    # insertion sort by lower end
                    p = m
                    while p > 0 and lo_z[p - 1] > a:
                        lo_z[p] = lo_z[p - 1]
                        hi_z[p] = hi_z[p - 1]
                        p -= 1
                    lo_z[p] = a
                    hi_z[p] = centres[j, 2] + w
                    m += 1
            if m == 0:
                continue
            length = 0.0
            z1 = 0.0
            z2 = 0.0
            a = lo_z[0]
            bb = hi_z[0]
            for p in range(1, m + 1):
                if p < m and lo_z[p] <= bb:
                    if hi_z[p] > bb:
                        bb = hi_z[p]
                    continue
                length += bb - a
                z1 += 0.5 * (bb * bb - a * a)
                z2 += (bb * bb * bb - a * a * a) / 3.0
                if p < m:
                    a = lo_z[p]
                    bb = hi_z[p]
            acc[0] += length
            acc[1] += x * length
            acc[2] += y * length
            acc[3] += z1
            acc[4] += x * x * length
            acc[5] += y * y * length
            acc[6] += z2
            acc[7] += x * y * length
            acc[8] += x * z1
            acc[9] += y * z1
        for c in range(10):
            partial[ix, c] = acc[c] * h * h
    out = np.zeros(10)
    for ix in range(nx):
        for c in range(10):
            out[c] += partial[ix, c]
    return out
