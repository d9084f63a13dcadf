"""Numba kernels of the pore-resolved gas model: voxelising spheres and the upward sweep
of Natsui et al.'s effective-void rule.

Voxels are cubes of side ``h`` from the grid's ``lower`` corner; voxel ``(i, j, k)`` has
its centre at ``lower + h (i + 1/2, j + 1/2, k + 1/2)``.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def voxelise_centres_inside(position, radius, lower, h, shape):
    """Solid mask (bool, ``shape``): a voxel is solid when its centre lies inside (or on)
    a sphere."""
    nx, ny, nz = shape[0], shape[1], shape[2]
    solid = np.zeros((nx, ny, nz), dtype=np.bool_)
    for s in range(position.shape[0]):
        R = radius[s]
        cx, cy, cz = position[s, 0], position[s, 1], position[s, 2]
        # voxels whose centre may lie within R of the sphere's centre
        i0 = max(int(math.ceil((cx - R - lower[0]) / h - 0.5)), 0)
        i1 = min(int(math.floor((cx + R - lower[0]) / h - 0.5)), nx - 1)
        j0 = max(int(math.ceil((cy - R - lower[1]) / h - 0.5)), 0)
        j1 = min(int(math.floor((cy + R - lower[1]) / h - 0.5)), ny - 1)
        k0 = max(int(math.ceil((cz - R - lower[2]) / h - 0.5)), 0)
        k1 = min(int(math.floor((cz + R - lower[2]) / h - 0.5)), nz - 1)
        r2 = R * R
        for i in range(i0, i1 + 1):
            dx = lower[0] + (i + 0.5) * h - cx
            for j in range(j0, j1 + 1):
                dy = lower[1] + (j + 0.5) * h - cy
                dxy = dx * dx + dy * dy
                if dxy > r2:
                    continue
                for k in range(k0, k1 + 1):
                    dz = lower[2] + (k + 0.5) * h - cz
                    if dxy + dz * dz <= r2:
                        solid[i, j, k] = True
    return solid


@numba.njit(cache=True)
def voxelise_sphere_centres(position, lower, h, shape):
    """Solid mask (bool, ``shape``): a voxel is solid when it holds a sphere's centre (the
    rule of Natsui et al. for bodies filled with sub-spheres on a lattice of the voxel
    size). A centre on a voxel face goes to the voxel above it."""
    nx, ny, nz = shape[0], shape[1], shape[2]
    solid = np.zeros((nx, ny, nz), dtype=np.bool_)
    for s in range(position.shape[0]):
        i = int(math.floor((position[s, 0] - lower[0]) / h))
        j = int(math.floor((position[s, 1] - lower[1]) / h))
        k = int(math.floor((position[s, 2] - lower[2]) / h))
        if 0 <= i < nx and 0 <= j < ny and 0 <= k < nz:
            solid[i, j, k] = True
    return solid


@numba.njit(cache=True)
def effective_void_sweep(fluid):
    """Natsui et al.'s Eqs. (27)-(28), flow along the last axis: a fluid voxel of the
    first layer is effective; a fluid voxel of a later layer is effective when any of the
    3 x 3 voxels below it (itself and its eight lateral neighbours, one layer down) is."""
    nx, ny, nz = fluid.shape
    eff = np.zeros((nx, ny, nz), dtype=np.bool_)
    for i in range(nx):
        for j in range(ny):
            eff[i, j, 0] = fluid[i, j, 0]
    for k in range(1, nz):
        for i in range(nx):
            for j in range(ny):
                if not fluid[i, j, k]:
                    continue
                found = False
                for a in range(max(i - 1, 0), min(i + 2, nx)):
                    for b in range(max(j - 1, 0), min(j + 2, ny)):
                        if eff[a, b, k - 1]:
                            found = True
                eff[i, j, k] = found
    return eff
