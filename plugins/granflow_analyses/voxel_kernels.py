"""Numba kernel of the voxel phase map: the exact volume of each sphere in each voxel of a
regular grid (:mod:`granflow_analyses.voxels` is the analysis; the disc areas are those of
:mod:`granflow_analyses.volumes`).

A sphere's volume in a voxel follows from its **corner volumes** by inclusion-exclusion:
with ``F(X, Y, Z)`` the volume of the sphere where ``x <= X, y <= Y, z <= Z``,

    V([x0, x1) x [y0, y1) x [z0, z1)) = sum over the 8 corners of +-F (the sign: minus for
                                         each lower bound taken)

so each sphere needs ``F`` only at the grid nodes its bounding box reaches, not a
separate integral per voxel. ``F(X, Y, Z)`` is the integral over height ``u`` (relative to
the centre) up to ``Z`` of the exact area of the disc of radius ``rho(u) = sqrt(R^2 -
u^2)`` in the quadrant ``x <= X, y <= Y`` (:func:`granflow_analyses.volumes.quadrant_area`),
by Gauss-Legendre quadrature on the pieces between the heights where the disc reaches the
lines ``x = X``, ``y = Y`` or their corner (``rho = |X - c_x|``, ``|Y - c_y|``, their
hypotenuse), in the polar angle with the smoothstep change of variable of
:func:`granflow_analyses.volumes.clipped_slab_volume`; one pass over the heights gives
``F`` at every ``Z`` of a node column. A node beyond the sphere on x or y makes the
quadrant a half plane or the whole disc (exact when both are: the cap ``V(a, b)``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .volumes import _cap_volume, polar_node, polar_piece, quadrant_area


@numba.njit(cache=True)
def _column_corner_volumes(R, dx, dy, heights, gt, gw, out):
    """``out[k]`` = volume of the sphere of radius ``R`` about 0 with ``x <= dx``, ``y <=
    dy`` and height ``u <= heights[k]`` (ascending, within [-R, R])."""
    nh = heights.shape[0]
    if dx <= -R or dy <= -R:
        for k in range(nh):
            out[k] = 0.0
        return
    if dx >= R and dy >= R:
        for k in range(nh):
            out[k] = _cap_volume(R, -R, heights[k])
        return
    # kinks of the quadrant area over height: the disc reaching x = dx, y = dy, or the
    # corner; both signs (below and above the equator)
    kinks = np.empty(6)
    nk = 0
    for d in (abs(dx), abs(dy), math.hypot(dx, dy)):
        if d < R:
            b = math.sqrt(R * R - d * d)
            kinks[nk] = -b
            kinks[nk + 1] = b
            nk += 2
    kinks = np.sort(kinks[:nk])
    acc = 0.0
    lo = -R
    j = 0
    for k in range(nh):
        target = heights[k]
        while lo < target:
            hi = target
            while j < nk and kinks[j] <= lo:
                j += 1
            if j < nk and kinks[j] < hi:
                hi = kinks[j]
            th0, span = polar_piece(lo, hi, R)
            piece = 0.0
            for g in range(gt.shape[0]):
                rho, dth = polar_node(th0, span, R, gt[g])
                piece += gw[g] * dth * rho * quadrant_area(rho, dx, dy)
            acc += piece
            lo = hi
        out[k] = acc


@numba.njit(cache=True)
def voxel_solid_volumes(position, radius, weight, group, n_groups, lower, size, shape,
                        gt, gw):
    """Solid volume [m^3] per voxel and group, (nx, ny, nz, n_groups).

    The grid starts at ``lower`` (3,) with voxels of ``size`` (3,) [m], ``shape`` (3,)
    voxels along x, y, z. Sphere i adds ``weight[i]`` times its volume in each voxel to
    group ``group[i]``."""
    nx, ny, nz = shape[0], shape[1], shape[2]
    out = np.zeros((nx, ny, nz, n_groups))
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
        na, nb, nc = ia1 - ia0 + 2, ib1 - ib0 + 2, ic1 - ic0 + 2   # nodes
        heights = np.empty(nc)
        for c in range(nc):
            heights[c] = min(max(lower[2] + (ic0 + c) * size[2] - cz, -R), R)
        corner = np.empty((na, nb, nc))
        for a in range(na):
            dx = lower[0] + (ia0 + a) * size[0] - cx
            for b in range(nb):
                dy = lower[1] + (ib0 + b) * size[1] - cy
                _column_corner_volumes(R, dx, dy, heights, gt, gw, corner[a, b])
        g = group[i]
        w = weight[i]
        for a in range(na - 1):
            for b in range(nb - 1):
                for c in range(nc - 1):
                    v = (corner[a + 1, b + 1, c + 1] - corner[a, b + 1, c + 1]
                         - corner[a + 1, b, c + 1] + corner[a, b, c + 1]
                         - corner[a + 1, b + 1, c] + corner[a, b + 1, c]
                         + corner[a + 1, b, c] - corner[a, b, c])
                    if v > 0.0:
                        out[ia0 + a, ib0 + b, ic0 + c, g] += w * v
    return out
