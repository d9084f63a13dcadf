"""Walls made of infinite planes: ``plane`` and the axis-aligned ``box`` container."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import numba
import numpy as np
from pydantic import Field, ValidationInfo, field_validator

from granflow.interfaces import PluginConfig

from ._common import (
    KernelWall,
    RecordedPose,
    Vec3,
    check_direction,
    check_vector,
    emit,
    move_points,
    perpendicular,
    rigid_motion,
    rotate_unit,
)
from .surfaces import Domain, Mesh, box_faces, plane_patch


@numba.njit(cache=True)
def planes_kernel(n, pos, radius, points, normals, open_box, wall, material, prim0, motion,
                  k, out):
    """Contacts of the first ``n`` spheres with the half-spaces behind each plane.

    Plane f passes through ``points[f]`` with unit ``normals[f]`` pointing to the particle
    side; its local primitive id is f. The distance is signed, so a sphere whose centre has
    crossed the plane is still pushed back (overlap > radius).

    ``open_box`` (3,): the edge lengths of an open-top box whose five faces (-x, +x, -y,
    +y, -z) the planes are, else empty. A centre inside the box's volume gets the plane
    contacts (exact there: each foot lies on its face); one outside it meets the faces as
    finite rectangles (:func:`_outside_open_box`).
    """
    pa, wa, ma, pra, nrm, ova, pt, wv, wo = out  # once, outside the loops
    m = points.shape[0]
    finite = open_box.shape[0] == 3
    for i in range(n):
        r = radius[i]
        cx = pos[i, 0]
        cy = pos[i, 1]
        cz = pos[i, 2]
        if finite:
            inside = True
            for f in range(m):
                d = ((cx - points[f, 0]) * normals[f, 0] + (cy - points[f, 1]) * normals[f, 1]
                     + (cz - points[f, 2]) * normals[f, 2])
                if d < 0.0 or (f == 4 and d > open_box[2]):
                    inside = False
            if not inside:
                k = _outside_open_box(i, r, cx, cy, cz, points, normals, open_box, wall,
                                      material, prim0, motion, k, pa, wa, ma, pra, nrm, ova,
                                      pt, wv, wo)
                continue
        for f in range(m):
            nx = normals[f, 0]
            ny = normals[f, 1]
            nz = normals[f, 2]
            d = (cx - points[f, 0]) * nx + (cy - points[f, 1]) * ny + (cz - points[f, 2]) * nz
            overlap = r - d
            if overlap > 0.0:
                # written out here rather than through emit(): the call, even inlined,
                # measured ten times slower per contact than these plain stores
                if k < pa.shape[0]:
                    px = cx - d * nx
                    py = cy - d * ny
                    pz = cz - d * nz
                    pa[k] = i
                    wa[k] = wall
                    ma[k] = material
                    pra[k] = prim0 + f
                    nrm[k, 0] = nx
                    nrm[k, 1] = ny
                    nrm[k, 2] = nz
                    ova[k] = overlap
                    pt[k, 0] = px
                    pt[k, 1] = py
                    pt[k, 2] = pz
                    rx = px - motion[6]
                    ry = py - motion[7]
                    rz = pz - motion[8]
                    wv[k, 0] = motion[0] + motion[4] * rz - motion[5] * ry
                    wv[k, 1] = motion[1] + motion[5] * rx - motion[3] * rz
                    wv[k, 2] = motion[2] + motion[3] * ry - motion[4] * rx
                    wo[k, 0] = motion[3]
                    wo[k, 1] = motion[4]
                    wo[k, 2] = motion[5]
                k += 1
    return k


@numba.njit(cache=True)
def _on_face(q, f, sizes, tol):
    """Does the box-frame point ``q`` lie on face ``f`` (0..4: -x, +x, -y, +y, -z)?"""
    axis = f // 2
    level = 0.0 if f % 2 == 0 else sizes[axis]
    if abs(q[axis] - level) > tol:
        return False
    for a in range(3):
        if a != axis and (q[a] < -tol or q[a] > sizes[a] + tol):
            return False
    return True


@numba.njit(cache=True)
def _outside_open_box(i, r, cx, cy, cz, points, normals, sizes, wall, material, prim0,
                      motion, k, pa, wa, ma, pra, nrm, ova, pt, wv, wo):
    """Contacts of sphere ``i``, its centre outside the volume of an open-top box (above
    the rim, or outside the box after leaving over it), with the five faces as finite
    rectangles met from either side: the closest point of each face and the normal from
    it to the centre; nearest first, a contact whose closest point lies on a face already
    taken (an edge or corner point two faces share) is dropped, so a sphere on the rim or
    at an outside edge gets one contact, as on a mesh. Returns the next contact index."""
    lo = points[0]   # the lower corner (face -x passes through it)
    tol = 1e-12 * (sizes[0] + sizes[1] + sizes[2])
    # box-frame coordinates of the centre along the inward normals of faces 0, 2, 4
    u = np.zeros(3)
    for a in range(3):
        u[a] = ((cx - lo[0]) * normals[2 * a, 0] + (cy - lo[1]) * normals[2 * a, 1]
                + (cz - lo[2]) * normals[2 * a, 2])
    q = np.zeros((5, 3))
    dist = np.zeros(5)
    order = np.zeros(5, np.int64)
    m = 0
    for f in range(5):
        axis = f // 2
        for a in range(3):
            q[f, a] = min(max(u[a], 0.0), sizes[a])
        q[f, axis] = 0.0 if f % 2 == 0 else sizes[axis]
        dd = 0.0
        for a in range(3):
            dd += (u[a] - q[f, a]) ** 2
        dist[f] = math.sqrt(dd)
        if r - dist[f] > 0.0:
            # insertion sort, nearest first (ties: the lower face id)
            y = m
            while y > 0 and dist[order[y - 1]] > dist[f]:
                order[y] = order[y - 1]
                y -= 1
            order[y] = f
            m += 1
    taken = np.zeros(5, np.bool_)
    for x in range(m):
        f = order[x]
        shared = False
        for g in range(5):
            if taken[g] and _on_face(q[f], g, sizes, tol):
                shared = True
        taken[f] = not shared
    for f in range(5):  # (written in face order, as every wall writes its contacts)
        if not taken[f]:
            continue
        # the point and the normal in world coordinates
        px, py, pz = lo[0], lo[1], lo[2]
        dx = dy = dz = 0.0
        for a in range(3):
            ex, ey, ez = normals[2 * a, 0], normals[2 * a, 1], normals[2 * a, 2]
            px += q[f, a] * ex
            py += q[f, a] * ey
            pz += q[f, a] * ez
            w = u[a] - q[f, a]
            dx += w * ex
            dy += w * ey
            dz += w * ez
        if dist[f] > tol:
            nx, ny, nz = dx / dist[f], dy / dist[f], dz / dist[f]
        else:  # the centre on the face: its inward normal
            nx, ny, nz = normals[f, 0], normals[f, 1], normals[f, 2]
        k = emit(k, pa, wa, ma, pra, nrm, ova, pt, wv, wo, i, wall, material, prim0 + f,
                 nx, ny, nz, r - dist[f], px, py, pz, motion)
    return k


class _PlanesWall(RecordedPose, KernelWall):
    """Shared state: plane points (m, 3) and inward unit normals (m, 3)."""

    _points: np.ndarray
    _normals: np.ndarray
    #: the edge lengths of an open-top box (its faces finite beyond its volume), else empty
    _open_box: np.ndarray = np.zeros(0)

    @property
    def n_primitives(self) -> int:
        return self._points.shape[0]

    def _run(self, n, pos, radius, start, out):
        return planes_kernel(n, pos, radius, self._points, self._normals, self._open_box,
                             self.index,
                             self.material_index, self.primitive_offset, self.motion,
                             start, out)

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Distance to the planes, negative on the far side of one; above an open box's
        rim is free space (positive: the distance to the nearest face, as a rectangle)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        d = np.einsum("kmj,mj->km", p[:, None, :] - self._points[None, :, :], self._normals)
        out = d.min(axis=1)
        if self._open_box.shape[0] == 3:
            sizes = self._open_box
            # box-frame coordinates along the inward normals of faces -x, -y, -z
            u = (p - self._points[0]) @ self._normals[[0, 2, 4]].T
            above = u[:, 2] > sizes[2]
            if above.any():
                ua = u[above]
                nearest = np.full(len(ua), np.inf)
                for f in range(5):
                    axis = f // 2
                    q = np.clip(ua, 0.0, sizes)
                    q[:, axis] = 0.0 if f % 2 == 0 else sizes[axis]
                    nearest = np.minimum(nearest, np.linalg.norm(ua - q, axis=1))
                out[above] = nearest
        return out

    def move(self, displacement, rotation=None, origin=None) -> None:
        rot, o, d = rigid_motion(displacement, rotation, origin)
        self.track_pose(rot, o, d)
        self._points = np.ascontiguousarray(move_points(self._points, rot, o, d))
        self._normals = np.ascontiguousarray(rotate_unit(self._normals, rot))


class PlaneWall(_PlanesWall):
    """An infinite plane; particles live on the side its normal points to."""

    summary = "infinite plane (particles on the side the normal points to)"

    class Config(PluginConfig):
        type: Literal["plane"] = "plane"
        name: str = Field(description="wall name (unique; operations refer to it)")
        material: str = Field(description="material name (a key of `materials`)")
        point: Vec3 = Field(description="a point on the plane [m]")
        normal: Vec3 = Field(description="direction to the particle side (normalised)")

        @field_validator("point")
        @classmethod
        def _point(cls, v: Vec3, info: ValidationInfo) -> Vec3:
            return check_vector(info.field_name, v)

        @field_validator("normal")
        @classmethod
        def _normal(cls, v: Vec3, info: ValidationInfo) -> Vec3:
            return check_direction(info.field_name, v)

    def __init__(self, config: Config, study_dir: Path) -> None:
        super().__init__(config, study_dir)
        self._points = np.array([config.point], dtype=np.float64)
        self._normals = np.array([config.normal], dtype=np.float64)

    def surface_mesh(self, domain: Domain | None = None) -> Mesh | None:
        """A square patch of the plane spanning ``domain`` (see
        :func:`granflow_walls.surfaces.plane_patch`); None without a domain."""
        normal = self._normals[0]
        return plane_patch(self._points[0], normal, perpendicular(normal), domain)

    def describe(self) -> str:
        p, nrm = self._points[0], self._normals[0]
        text = (f"{self.describe_head()}: infinite plane through {self.vector_text(p)} m, "
                f"normal {self.vector_text(nrm)}; particles on the side the normal points to")
        axis = self.axis_name(nrm)
        if axis is not None:
            k = "xyz".index(axis[-1])
            text += f" ({axis[-1]} {'<' if axis[0] == '-' else '>'} {self.number_text(p[k])})"
        return text


class BoxWall(_PlanesWall):
    """An axis-aligned box container, particles inside.

    Its primitives are the inward faces -x, +x, -y, +y, -z, +z (local ids 0..5; the +z
    face is left out with ``open_top``). For a centre inside the box the faces are
    infinite planes, which is exact there; a sphere in a corner gets one contact per face
    it overlaps, as it should in a concave corner. A closed box pushes a centre that has
    crossed a face back in. An open box's faces end at the rim: a centre outside its
    volume (above the rim, or outside the box after leaving over it) meets them as finite
    rectangles from either side, one contact at a shared edge, as on a two-sided mesh.
    """

    summary = "axis-aligned box container (optionally open at +z)"

    class Config(PluginConfig):
        type: Literal["box"] = "box"
        name: str = Field(description="wall name (unique; operations refer to it)")
        material: str = Field(description="material name (a key of `materials`)")
        lower: Vec3 = Field(description="lower corner [m]")
        upper: Vec3 = Field(description="upper corner [m], > lower in every component")
        open_top: bool = Field(False, description="leave out the +z face")

        @field_validator("lower")
        @classmethod
        def _lower(cls, v: Vec3, info: ValidationInfo) -> Vec3:
            return check_vector(info.field_name, v)

        @field_validator("upper")
        @classmethod
        def _upper(cls, v: Vec3, info: ValidationInfo) -> Vec3:
            check_vector(info.field_name, v)
            lower = info.data.get("lower")
            if lower is not None and not all(u > lo for u, lo in zip(v, lower, strict=True)):
                raise ValueError(f"upper is not above lower in every component: got upper "
                                 f"{list(v)!r}, lower {list(lower)!r}")
            return v

    def __init__(self, config: Config, study_dir: Path) -> None:
        super().__init__(config, study_dir)
        lo = np.array(config.lower, dtype=np.float64)
        hi = np.array(config.upper, dtype=np.float64)
        points, normals = [], []
        for axis in range(3):
            for corner, sign in ((lo, 1.0), (hi, -1.0)):
                if axis == 2 and sign < 0 and config.open_top:
                    continue
                normal = np.zeros(3)
                normal[axis] = sign
                points.append(corner.copy())
                normals.append(normal)
        self._points = np.array(points)
        self._normals = np.array(normals)
        if config.open_top:
            self._open_box = hi - lo
        # kept for bounds() after the box has been moved (rotated boxes stay boxes)
        self._corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                                  for z in (lo[2], hi[2])])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self._corners.min(axis=0), self._corners.max(axis=0)

    def surface_mesh(self, domain: Domain | None = None) -> Mesh | None:
        """The box's faces (five with ``open_top``), two triangles each."""
        return box_faces(self._corners, self.config.open_top)

    def describe(self) -> str:
        lo, hi = self.bounds()
        size = " x ".join(self.number_text(s) for s in hi - lo)
        top = (", open at the top (+z; particles that leave over the rim meet the "
               "outside)" if self.config.open_top else "")
        return (f"{self.describe_head()}: {self.bounds_text(lo, hi)} ({size} m){top}; "
                f"particles inside")

    def move(self, displacement, rotation=None, origin=None) -> None:
        rot, o, d = rigid_motion(displacement, rotation, origin)
        super().move(d, rot, o)
        self._corners = move_points(self._corners, rot, o, d)
