"""The ``sector`` wall: the two cut planes of a sector (pie-slice) domain::

    walls:
      - type: sector
        name: cuts
        material: cut_plane          # frictionless cut planes: a material whose pairs have
                                     # friction 0 (interactions)
        axis_point: [0, 0, 0]
        axis: [0, 0, 1]
        reference: [1, 0, 0]         # azimuth 0 (default: x projected normal to the axis)
        start_angle: 0.0             # [deg] azimuth of the first plane
        angle: 45.0                  # [deg] opening, in (0, 180)
        apex_radius: 0.0025          # optional fillet of the apex edge [m] (002 model:
                                     # "a round arc of 5 mm diameter")
      - {type: cone, ...}            # the outer (furnace) wall: the kernel's cylinder,
                                     # cone or mesh walls, with their own material

The two planes are half-planes from the axis outward at azimuth ``start_angle`` and
``start_angle + angle``; the particles live between them. One wall has one material;
to give the two planes different materials (friction), use two ``plane`` walls through
the axis instead: for a sector from azimuth a0 to a1 about +z through the origin, plane
1 has ``point: [0, 0, 0]``, ``normal: [-sin a0, cos a0, 0]`` and plane 2 ``normal:
[sin a1, -cos a1, 0]`` (both pointing into the sector). For an opening <= 90 degrees the
infinite planes are exact for every particle inside the sector; beyond that (and with a
fillet) the ``sector`` wall is exact and the planes are not.

Geometry, in the plane normal to the axis with the bisector as X (the sector is
``|phi| <= angle/2``): plane k has unit direction ``e_k = (cos h, -/+ sin h)`` from the
apex (h = angle/2) and inward normal ``n_k``; a particle's centre P has foot parameter
``s_k = P . e_k`` and signed distance ``d_k = P . n_k``. Plane k contacts when
``s_k >= s_t`` and ``d_k < r`` (normal n_k, overlap r - d_k). Without a fillet,
``s_t = 0`` and a particle whose foot falls behind the apex (only possible for openings
over 90 degrees) touches the apex edge (distance |P|). With ``apex_radius`` a, the apex
is filled by a circular arc of radius a tangent to both planes: its centre C lies on the
bisector at ``a / sin h``, the tangent points at ``s_t = a / tan h``; a particle with
``s_1 < s_t`` and ``s_2 < s_t`` contacts the arc from inside with distance
``a - |P - C|``. Primitives: 0 plane 1, 1 plane 2, 2 the apex (edge or arc).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import numba
import numpy as np
from pydantic import Field, model_validator

from granflow.interfaces import PluginConfig
from granflow.plugin.fields import Direction, Finite, NonNegative, Vec3

from ._walls import BufferWall, emit, move_point, rigid_motion, rotate_frame
from .outlet import default_u_axis


@numba.njit(cache=True)
def _sector_geometry(pos, i, a, e, b1, b2):
    """Axial coordinate t and in-plane (X, Y) of particle i."""
    dx = pos[i, 0] - a[0]
    dy = pos[i, 1] - a[1]
    dz = pos[i, 2] - a[2]
    t = dx * e[0] + dy * e[1] + dz * e[2]
    X = dx * b1[0] + dy * b1[1] + dz * b1[2]
    Y = dx * b2[0] + dy * b2[1] + dz * b2[2]
    return t, X, Y


@numba.njit(cache=True)
def sector_kernel(n, pos, radius, a, e, b1, b2, half, apex, wall, material, prim0, motion, k,
                  out):
    pa, wa, ma, pra, nrm, ova, pt, wv, wo = out  # once, outside the loops
    ch = math.cos(half)
    sh = math.sin(half)
    st = apex / math.tan(half) if apex > 0.0 else 0.0
    cx = apex / sh
    for i in range(n):
        r = radius[i]
        t, X, Y = _sector_geometry(pos, i, a, e, b1, b2)
        s1 = X * ch - Y * sh
        s2 = X * ch + Y * sh
        d1 = X * sh + Y * ch
        d2 = X * sh - Y * ch
        # base point on the axis
        ox = a[0] + t * e[0]
        oy = a[1] + t * e[1]
        oz = a[2] + t * e[2]
        for side in range(2):
            s = s1 if side == 0 else s2
            d = d1 if side == 0 else d2
            if s >= st and d < r:
                # normal n_k in 3-D: (sh, +/-ch) in (b1, b2)
                sy = ch if side == 0 else -ch
                nx = sh * b1[0] + sy * b2[0]
                ny = sh * b1[1] + sy * b2[1]
                nz = sh * b1[2] + sy * b2[2]
                k = emit(k, pa, wa, ma, pra, nrm, ova, pt, wv, wo, i, wall, material,
                         prim0 + side, nx, ny, nz, r - d, pos[i, 0] - d * nx,
                         pos[i, 1] - d * ny, pos[i, 2] - d * nz, motion)
        if apex > 0.0:
            if s1 < st and s2 < st:
                DX = X - cx
                DY = Y
                dist = math.sqrt(DX * DX + DY * DY)
                overlap = r - (apex - dist)
                if overlap > 0.0 and dist > 0.0:
                    ux = -DX / dist
                    uy = -DY / dist
                    nx = ux * b1[0] + uy * b2[0]
                    ny = ux * b1[1] + uy * b2[1]
                    nz = ux * b1[2] + uy * b2[2]
                    qX = cx + apex * DX / dist
                    qY = apex * DY / dist
                    k = emit(k, pa, wa, ma, pra, nrm, ova, pt, wv, wo, i, wall, material,
                             prim0 + 2, nx, ny, nz, overlap, ox + qX * b1[0] + qY * b2[0],
                             oy + qX * b1[1] + qY * b2[1], oz + qX * b1[2] + qY * b2[2],
                             motion)
        elif s1 < 0.0 or s2 < 0.0:
            rho = math.sqrt(X * X + Y * Y)
            if rho < r and rho > 0.0:
                ux = X / rho
                uy = Y / rho
                nx = ux * b1[0] + uy * b2[0]
                ny = ux * b1[1] + uy * b2[1]
                nz = ux * b1[2] + uy * b2[2]
                k = emit(k, pa, wa, ma, pra, nrm, ova, pt, wv, wo, i, wall, material,
                         prim0 + 2, nx, ny, nz, r - rho, ox, oy, oz, motion)
    return k


@numba.njit(cache=True)
def sector_signed_distance(points, a, e, b1, b2, half, apex, out):
    ch = math.cos(half)
    sh = math.sin(half)
    st = apex / math.tan(half) if apex > 0.0 else 0.0
    cx = apex / sh
    for i in range(points.shape[0]):
        t, X, Y = _sector_geometry(points, i, a, e, b1, b2)
        s1 = X * ch - Y * sh
        s2 = X * ch + Y * sh
        best = math.inf
        if s1 >= st:
            best = min(best, X * sh + Y * ch)
        if s2 >= st:
            best = min(best, X * sh - Y * ch)
        if apex > 0.0 and s1 < st and s2 < st:
            best = min(best, apex - math.sqrt((X - cx) ** 2 + Y * Y))
        elif apex == 0.0 and (s1 < 0.0 or s2 < 0.0):
            inside = (X * sh + Y * ch >= 0.0) and (X * sh - Y * ch >= 0.0)
            rho = math.sqrt(X * X + Y * Y)
            best = min(best, rho if inside else -rho)
        out[i] = best


class SectorWall(BufferWall):
    summary = "the two cut planes of a sector domain (optional apex fillet)"

    class Config(PluginConfig):
        type: Literal["sector"] = "sector"
        name: str = Field(description="wall name (unique; operations refer to it)")
        material: str = Field(description="material name (a key of `materials`)")
        axis_point: Vec3 = Field((0.0, 0.0, 0.0), description="a point on the axis the two "
                                 "planes meet at [m]")
        axis: Direction = Field((0.0, 0.0, 1.0), description="axis direction (normalised "
                                "on input)")
        reference: Direction | None = Field(None, description="azimuth 0 direction, not "
                                            "parallel to the axis (default: x projected "
                                            "normal to the axis)")
        start_angle: Finite = Field(0.0, description="azimuth of the first plane [deg]")
        angle: float = Field(description="opening angle between the planes [deg], in "
                             "(0, 180)")
        apex_radius: NonNegative = Field(0.0, description="apex fillet radius [m]")

        @model_validator(mode="after")
        def _check(self) -> SectorWall.Config:
            if not (0.0 < self.angle < 180.0):
                raise ValueError(f"angle {self.angle} is not in (0, 180) degrees")
            if self.reference is not None:
                if abs(float(np.dot(self.reference, self.axis))) > 1.0 - 1e-9:
                    raise ValueError("reference is parallel to the axis")
            return self

    def __init__(self, config: Config, study_dir: Path) -> None:
        super().__init__(config, study_dir)
        e = np.array(config.axis, dtype=np.float64)
        if config.reference is not None:
            ref = np.array(config.reference, dtype=np.float64)
            ref = ref - (ref @ e) * e
            ref /= np.linalg.norm(ref)
        else:
            ref = default_u_axis(e)
        side = np.cross(e, ref)
        mid = math.radians(config.start_angle + 0.5 * config.angle)
        self._a = np.array(config.axis_point, dtype=np.float64)
        self._e = e
        self._b1 = math.cos(mid) * ref + math.sin(mid) * side
        self._b2 = np.cross(e, self._b1)
        self._half = math.radians(0.5 * config.angle)
        self._apex = float(config.apex_radius)

    @property
    def n_primitives(self) -> int:
        return 3

    def _run(self, n, pos, radius, start, out):
        return sector_kernel(n, pos, radius, self._a, self._e, self._b1, self._b2, self._half,
                             self._apex, self.index, self.material_index,
                             self.primitive_offset, self.motion, start, out)

    def describe(self) -> str:
        cfg, num = self.config, self.number_text
        half = self._half
        # the two planes' directions from the axis (at angle -/+ half from the bisector)
        first = math.cos(half) * self._b1 - math.sin(half) * self._b2
        second = math.cos(half) * self._b1 + math.sin(half) * self._b2
        fillet = (f", apex rounded with radius {num(self._apex)} m" if self._apex > 0
                  else "")
        return (f"{self.describe_head()}: two half-planes from the axis "
                f"{self.vector_text(self._e)} through {self.vector_text(self._a)} m, at "
                f"azimuth {num(cfg.start_angle)} deg (towards {self.vector_text(first)}) and "
                f"{num(cfg.start_angle + cfg.angle)} deg (towards "
                f"{self.vector_text(second)}){fillet}; particles between them, within the "
                f"{num(cfg.angle)} deg opening")

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        p = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
        out = np.empty(len(p))
        sector_signed_distance(p, self._a, self._e, self._b1, self._b2, self._half,
                               self._apex, out)
        return out

    def move(self, displacement, rotation=None, origin=None) -> None:
        rot, o, d = rigid_motion(displacement, rotation, origin)
        self._a = move_point(self._a, rot, o, d)
        if rotation is not None:
            e, b1 = rotate_frame([self._e, self._b1], rot)
            b1 = b1 - (b1 @ e) * e  # keep the frame orthonormal over many moves
            self._e, self._b1 = e, np.ascontiguousarray(b1 / np.linalg.norm(b1))
            self._b2 = np.ascontiguousarray(np.cross(self._e, self._b1))
