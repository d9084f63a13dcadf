"""Voxels of a bed, its effective and ineffective voids, and the multi-diameter circular
tube (MDCT) estimate of its pressure drop (Natsui et al., Chem. Eng. J. 2019, Eqs. 24-38).

Arrays are ``(n_x', n_y', n_z')`` with the flow axis last (``k'`` in the paper's
notation, flow to +); ``fluid`` is True in gas voxels, ``lc`` the voxel side [m].

**Effective voids.** Natsui et al. (Eqs. 27-28) sweep upward: the first layer's gas
voxels are effective (their buffer zone), and a gas voxel is effective when one of the
3 x 3 voxels below it is (:func:`granflow_gas.pore_kernels.effective_void_sweep`). The
sweep never turns sideways or down, so gas reached only around an obstacle counts as
ineffective. The generalisation by connected components (:func:`connected_effective`):
a gas voxel is effective when its face-connected gas component reaches both the inlet
layer and the outlet layer, i.e. when gas can pass through it from inlet to outlet by any
path. Void fractions: effective / ineffective gas voxels over all voxels.

**MDCT** (Eqs. 24-38). Per layer ``k'``, the effective voxels form the flow area
``A = n_void lc^2`` (29-30) and the wetted perimeter ``L`` is ``lc`` for every side a
solid voxel shares with an effective one in that layer (31-33; the side walls of the
domain count as solid, as the walls of the paper's box of wall particles did); the
hydraulic diameter is ``D_h = 4 A / L`` (25, 34). The gas moves through the effective
voids at ``u = u0 n_x n_y / n_void`` (36-37); with the laminar friction factor
``lambda = 64 / Re'``, ``Re' = rho u D_h / mu`` (35), Darcy-Weisbach (24) over one layer
(``l = lc``) gives (38)

    dP(k') = 32 lc mu u0 n_x n_y / (D_h(k')^2 n_void(k'))                     [Pa]

and the bed's estimate is the sum over the layers. A layer without effective voxels
blocks the flow (``dP = inf``); one without wetted perimeter (no solid) adds nothing.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from .pore_kernels import effective_void_sweep

#: face connectivity in 3-D: gas passes between voxels through their faces only
FACE_CONNECTIVITY = ndimage.generate_binary_structure(3, 1)


def sweep_effective(fluid: np.ndarray) -> np.ndarray:
    """Effective voxels by Natsui et al.'s upward sweep (Eqs. 27-28)."""
    return effective_void_sweep(np.ascontiguousarray(fluid, dtype=np.bool_))


def connected_effective(fluid: np.ndarray) -> np.ndarray:
    """Effective voxels by connected components: the gas components (face-connected)
    that touch both the first and the last layer."""
    labels, _ = ndimage.label(fluid, structure=FACE_CONNECTIVITY)
    first = np.unique(labels[:, :, 0])
    last = np.unique(labels[:, :, -1])
    through = np.intersect1d(first[first > 0], last[last > 0])
    return np.isin(labels, through)


def mdct(fluid: np.ndarray, effective: np.ndarray, lc: float, u0: float,
         viscosity: float) -> dict[str, np.ndarray]:
    """The MDCT estimate per layer: ``n_void``, ``flow_area`` [m^2], ``wetted_perimeter``
    [m], ``hydraulic_diameter`` [m], ``velocity`` [m/s] and ``pressure_drop`` [Pa]
    (Eqs. 29-38; see the module docstring)."""
    nx, ny, _ = fluid.shape
    solid = ~np.asarray(fluid, dtype=bool)
    eff = np.asarray(effective, dtype=bool)
    n_void = eff.sum(axis=(0, 1)).astype(np.int64)
    # each solid voxel's sides shared with effective voxels (Eq. 33); the side walls are
    # solid beyond the domain's edge
    pad_solid = np.pad(solid, ((1, 1), (1, 1), (0, 0)), constant_values=True)
    pad_eff = np.pad(eff, ((1, 1), (1, 1), (0, 0)), constant_values=False)
    sides = np.zeros(fluid.shape[2], dtype=np.int64)
    for axis in (0, 1):
        a = pad_solid[:-1, :, :] if axis == 0 else pad_solid[:, :-1, :]
        b = pad_eff[1:, :, :] if axis == 0 else pad_eff[:, 1:, :]
        c = pad_eff[:-1, :, :] if axis == 0 else pad_eff[:, :-1, :]
        d = pad_solid[1:, :, :] if axis == 0 else pad_solid[:, 1:, :]
        sides += (a & b).sum(axis=(0, 1)) + (c & d).sum(axis=(0, 1))
    area = n_void * lc * lc
    perimeter = sides * lc
    with np.errstate(divide="ignore", invalid="ignore"):
        dh = np.where(perimeter > 0, 4.0 * area / perimeter, np.inf)
        velocity = np.where(n_void > 0, u0 * nx * ny / n_void, np.inf)
        dp = np.where(n_void > 0, 32.0 * lc * viscosity * u0 * nx * ny
                      / (dh * dh * np.maximum(n_void, 1)), np.inf)
    return {"n_void": n_void, "flow_area": area, "wetted_perimeter": perimeter,
            "hydraulic_diameter": dh, "velocity": velocity, "pressure_drop": dp}
