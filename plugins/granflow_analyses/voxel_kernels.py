"""Numba kernel of the voxel phase map: the exact volume of each sphere in each voxel of a
regular grid (:mod:`granflow_analyses.voxels` is the analysis; the sphere-slab volumes are
those of :mod:`granflow_analyses.volumes`).

A voxel ``[x_a, x_a+1) x [y_b, y_b+1) x [z_c, z_c+1)`` is a slab of the column of voxels
above the rectangle ``[x_a, x_a+1) x [y_b, y_b+1)``, so a sphere's volume in it is the
sphere-slab volume of :func:`granflow_analyses.volumes.clipped_slab_volume` with that
rectangle (exact ``V(a, b)`` when the sphere's horizontal extent lies inside the
rectangle). Each sphere visits only the voxels its bounding box reaches.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .volumes import _cap_volume, _signed_sorted, clipped_slab_volume


@numba.njit(cache=True)
def voxel_solid_volumes(position, radius, weight, group, n_groups, lower, size, shape,
                        gt, gw):
    """Solid volume [m^3] per voxel and group, (nx, ny, nz, n_groups).

    The grid starts at ``lower`` (3,) with voxels of ``size`` (3,) [m], ``shape`` (3,)
    voxels along x, y, z. Sphere i adds ``weight[i]`` times its volume in each voxel to
    group ``group[i]``."""
    nx, ny, nz = shape[0], shape[1], shape[2]
    out = np.zeros((nx, ny, nz, n_groups))
    breaks = np.empty(8)
    for i in range(position.shape[0]):
        R = radius[i]
        cx, cy, cz = position[i, 0], position[i, 1], position[i, 2]
        # voxel index ranges the sphere's bounding box reaches (clipped to the grid)
        ia0 = max(int(math.floor((cx - R - lower[0]) / size[0])), 0)
        ia1 = min(int(math.floor((cx + R - lower[0]) / size[0])), nx - 1)
        ib0 = max(int(math.floor((cy - R - lower[1]) / size[1])), 0)
        ib1 = min(int(math.floor((cy + R - lower[1]) / size[1])), ny - 1)
        ic0 = max(int(math.floor((cz - R - lower[2]) / size[2])), 0)
        ic1 = min(int(math.floor((cz + R - lower[2]) / size[2])), nz - 1)
        if ia0 > ia1 or ib0 > ib1 or ic0 > ic1:
            continue
        g = group[i]
        w = weight[i]
        for a in range(ia0, ia1 + 1):
            x0 = lower[0] + a * size[0]
            x1 = lower[0] + (a + 1) * size[0]
            for b in range(ib0, ib1 + 1):
                y0 = lower[1] + b * size[1]
                y1 = lower[1] + (b + 1) * size[1]
                inside = cx - R >= x0 and cx + R <= x1 and cy - R >= y0 and cy + R <= y1
                nb = 0
                if not inside:
                    # heights (relative to the centre) where the disc reaches a side or a
                    # corner of the rectangle: kinks of the disc's area inside it
                    for d in (cx - x0, x1 - cx, cy - y0, y1 - cy,
                              math.hypot(cx - x0, cy - y0), math.hypot(cx - x0, cy - y1),
                              math.hypot(cx - x1, cy - y0), math.hypot(cx - x1, cy - y1)):
                        if abs(d) < R:
                            breaks[nb] = math.sqrt(R * R - d * d)
                            nb += 1
                bs = _signed_sorted(breaks, nb)
                for c in range(ic0, ic1 + 1):
                    z0 = lower[2] + c * size[2]
                    z1 = lower[2] + (c + 1) * size[2]
                    lo = max(z0, cz - R) - cz
                    hi = min(z1, cz + R) - cz
                    if hi <= lo:
                        continue
                    if inside:
                        v = _cap_volume(R, lo, hi)
                    else:
                        v = clipped_slab_volume(R, cx, cy, lo, hi, x0, x1, y0, y1, bs, gt,
                                                gw)
                    out[a, b, c, g] += w * v
    return out
