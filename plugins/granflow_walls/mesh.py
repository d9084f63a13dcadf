"""A wall made of a triangle mesh read from an STL file.

The mesh is two-sided: a contact's normal points from the closest point of the surface to
the sphere centre, whichever side the sphere is on.

Contacts: each triangle whose closest point is nearer than the radius is a candidate.
Adjacent triangles share edges and vertices, so one touch can show up on several of them;
for each particle the candidates are taken nearest first, and one is dropped when its
closest point lies on the triangle of a nearer candidate. That keeps face contacts, keeps a single
contact at a convex edge or vertex, and drops edge "ghosts" beside a face contact, so a
flat mesh gives exactly the contacts of a plane. A contact at an edge or vertex shared by
several triangles is reported with the lowest of their indices as its primitive.

Triangles are binned in a uniform grid (built in the mesh's own frame, so rigid moves cost
nothing); a particle only visits the cells its bounding box overlaps.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import numba
import numpy as np
from pydantic import Field, ValidationInfo, field_validator

from granflow.geometry.stl import read_stl
from granflow.interfaces import PluginConfig

from ._common import (
    KernelWall,
    RecordedPose,
    Vec3,
    check_positive,
    check_vector,
    emit,
    rigid_motion,
)
from .surfaces import Domain, Mesh, triangle_soup

#: most grid cells per valid triangle (and in all): bounds the memory of the grid
_CELLS_PER_TRIANGLE = 8
_MAX_CELLS = 4_000_000


@numba.njit(cache=True, inline="always")
def _edge_dots(abx, aby, abz, acx, acy, acz, qx, qy, qz):
    """(ab . q, ac . q): the two edge projections the Voronoi-region tests compare."""
    return abx * qx + aby * qy + abz * qz, acx * qx + acy * qy + acz * qz


@numba.njit(cache=True)
def closest_on_triangle(tris, j, px, py, pz):
    """Closest point of triangle j to p, by the Voronoi regions of its vertices, edges
    and face (the formulation of Ericson, Real-Time Collision Detection, 5.1.5)."""
    ax, ay, az = tris[j, 0, 0], tris[j, 0, 1], tris[j, 0, 2]
    abx, aby, abz = tris[j, 1, 0] - ax, tris[j, 1, 1] - ay, tris[j, 1, 2] - az
    acx, acy, acz = tris[j, 2, 0] - ax, tris[j, 2, 1] - ay, tris[j, 2, 2] - az
    d1, d2 = _edge_dots(abx, aby, abz, acx, acy, acz, px - ax, py - ay, pz - az)
    if d1 <= 0.0 and d2 <= 0.0:
        return ax, ay, az                                   # vertex a
    d3, d4 = _edge_dots(abx, aby, abz, acx, acy, acz, px - tris[j, 1, 0],
                        py - tris[j, 1, 1], pz - tris[j, 1, 2])
    if d3 >= 0.0 and d4 <= d3:
        return tris[j, 1, 0], tris[j, 1, 1], tris[j, 1, 2]  # vertex b
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        v = d1 / (d1 - d3)                                  # edge ab
        return ax + v * abx, ay + v * aby, az + v * abz
    d5, d6 = _edge_dots(abx, aby, abz, acx, acy, acz, px - tris[j, 2, 0],
                        py - tris[j, 2, 1], pz - tris[j, 2, 2])
    if d6 >= 0.0 and d5 <= d6:
        return tris[j, 2, 0], tris[j, 2, 1], tris[j, 2, 2]  # vertex c
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        w = d2 / (d2 - d6)                                  # edge ac
        return ax + w * acx, ay + w * acy, az + w * acz
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))             # edge bc
        bx, by, bz = tris[j, 1, 0], tris[j, 1, 1], tris[j, 1, 2]
        return (bx + w * (tris[j, 2, 0] - bx), by + w * (tris[j, 2, 1] - by),
                bz + w * (tris[j, 2, 2] - bz))
    denom = 1.0 / (va + vb + vc)                            # face interior
    v = vb * denom
    w = vc * denom
    return ax + abx * v + acx * w, ay + aby * v + acy * w, az + abz * v + acz * w


@numba.njit(cache=True)
def _cell_range(lo, hi, origin, h, dims, axis):
    """Cells [c0, c1] along ``axis`` that [lo, hi] overlaps, clamped; c0 > c1: none."""
    a = (lo - origin[axis]) / h
    b = (hi - origin[axis]) / h
    if not (b >= 0.0 and a < dims[axis]):  # also refuses NaN, which would index wildly
        return 1, 0
    # clamp in floating point first so that huge values cannot overflow the integers
    c0 = int(math.floor(max(a, 0.0)))
    c1 = int(math.floor(min(b, dims[axis] - 1.0)))
    return c0, min(c1, dims[axis] - 1)


@numba.njit(cache=True)
def build_grid(tris, valid, origin, h, dims):
    """CSR lists (cell_start, cell_tris) of the valid triangles overlapping each cell."""
    n_cells = dims[0] * dims[1] * dims[2]
    cell_start = np.zeros(n_cells + 1, np.int64)
    # pass 0 counts the entries per cell, pass 1 fills them
    fill = np.zeros(n_cells, np.int64)
    cell_tris = np.zeros(0, np.int64)
    for step in range(2):
        for j in range(tris.shape[0]):
            if not valid[j]:
                continue
            x0, x1 = _cell_range(min(tris[j, 0, 0], tris[j, 1, 0], tris[j, 2, 0]),
                                 max(tris[j, 0, 0], tris[j, 1, 0], tris[j, 2, 0]),
                                 origin, h, dims, 0)
            y0, y1 = _cell_range(min(tris[j, 0, 1], tris[j, 1, 1], tris[j, 2, 1]),
                                 max(tris[j, 0, 1], tris[j, 1, 1], tris[j, 2, 1]),
                                 origin, h, dims, 1)
            z0, z1 = _cell_range(min(tris[j, 0, 2], tris[j, 1, 2], tris[j, 2, 2]),
                                 max(tris[j, 0, 2], tris[j, 1, 2], tris[j, 2, 2]),
                                 origin, h, dims, 2)
            for ix in range(x0, x1 + 1):
                for iy in range(y0, y1 + 1):
                    for iz in range(z0, z1 + 1):
                        c = (ix * dims[1] + iy) * dims[2] + iz
                        if step == 0:
                            cell_start[c + 1] += 1
                        else:
                            cell_tris[cell_start[c] + fill[c]] = j
                            fill[c] += 1
        if step == 0:
            for c in range(n_cells):
                cell_start[c + 1] += cell_start[c]
            cell_tris = np.zeros(cell_start[n_cells], np.int64)
    return cell_start, cell_tris


@numba.njit(cache=True)
def _on_triangle_tol(r, qx, qy, qz):
    # "on" within 1e-9 of the radius, plus what rounding of the coordinates can give
    return 1e-9 * r + 1e-13 * (abs(qx) + abs(qy) + abs(qz))


@numba.njit(cache=True)
def mesh_kernel(n, pos, radius, rot, trans, tris, tri_normal, origin, h, dims, cell_start,
                cell_tris, wall, material, prim0, motion, k, out):
    """Contacts of the first ``n`` spheres with the mesh (world x = rot @ local + trans).

    Geometry is evaluated in the mesh frame; points and normals are turned back to world.
    """
    pa, wa, ma, pra, nrm, ova, pt, wv, wo = out  # once, outside the loops
    n_tri = tris.shape[0]
    seen = np.full(n_tri, -1, np.int64)  # last particle that visited each triangle
    cap = 16
    c_tri = np.empty(cap, np.int64)
    c_dist = np.empty(cap)
    c_q = np.empty((cap, 3))
    order = np.empty(cap, np.int64)
    taken = np.empty(cap, np.int64)
    label = np.empty(cap, np.int64)  # primitive reported for each taken candidate
    for i in range(n):
        r = radius[i]
        wx = pos[i, 0] - trans[0]
        wy = pos[i, 1] - trans[1]
        wz = pos[i, 2] - trans[2]
        px = rot[0, 0] * wx + rot[1, 0] * wy + rot[2, 0] * wz
        py = rot[0, 1] * wx + rot[1, 1] * wy + rot[2, 1] * wz
        pz = rot[0, 2] * wx + rot[1, 2] * wy + rot[2, 2] * wz
        x0, x1 = _cell_range(px - r, px + r, origin, h, dims, 0)
        y0, y1 = _cell_range(py - r, py + r, origin, h, dims, 1)
        z0, z1 = _cell_range(pz - r, pz + r, origin, h, dims, 2)
        m = 0
        for ix in range(x0, x1 + 1):
            for iy in range(y0, y1 + 1):
                for iz in range(z0, z1 + 1):
                    c = (ix * dims[1] + iy) * dims[2] + iz
                    for s in range(cell_start[c], cell_start[c + 1]):
                        j = cell_tris[s]
                        if seen[j] == i:
                            continue
                        seen[j] = i
                        qx, qy, qz = closest_on_triangle(tris, j, px, py, pz)
                        d2 = (px - qx) ** 2 + (py - qy) ** 2 + (pz - qz) ** 2
                        if d2 >= r * r:
                            continue
                        if m == cap:
                            cap *= 2
                            c_tri = _grown_int(c_tri, cap)
                            c_dist = _grown_float(c_dist, cap)
                            q_new = np.empty((cap, 3))
                            q_new[:m] = c_q[:m]
                            c_q = q_new
                            order = np.empty(cap, np.int64)
                            taken = np.empty(cap, np.int64)
                            label = np.empty(cap, np.int64)
                        c_tri[m] = j
                        c_dist[m] = math.sqrt(d2)
                        c_q[m, 0] = qx
                        c_q[m, 1] = qy
                        c_q[m, 2] = qz
                        m += 1
        if m == 0:
            continue
        # nearest first (ties by triangle index, so the result does not depend on cells)
        for x in range(m):
            order[x] = x
        for x in range(1, m):
            y = x
            while y > 0:
                a = order[y]
                b = order[y - 1]
                if c_dist[a] < c_dist[b] or (c_dist[a] == c_dist[b] and c_tri[a] < c_tri[b]):
                    order[y] = b
                    order[y - 1] = a
                    y -= 1
                else:
                    break
        # drop a candidate whose closest point lies on the triangle of a nearer one
        # (taken or not: on a flat fan, the edge point of a far triangle may lie only on
        # a middle triangle that was itself dropped)
        n_taken = 0
        for x in range(m):
            a = order[x]
            qx, qy, qz = c_q[a, 0], c_q[a, 1], c_q[a, 2]
            tol2 = _on_triangle_tol(r, qx, qy, qz) ** 2
            keep = True
            for y in range(x):
                sx, sy, sz = closest_on_triangle(tris, c_tri[order[y]], qx, qy, qz)
                if (sx - qx) ** 2 + (sy - qy) ** 2 + (sz - qz) ** 2 <= tol2:
                    keep = False
                    break
            if keep:
                taken[n_taken] = a
                label[n_taken] = c_tri[a]
                n_taken += 1
                continue
            # the same point as a taken contact (a shared edge or vertex): report the
            # lowest triangle index, so that round-off in the distances cannot make the
            # primitive id, and with it the contact history, flip between them
            for y in range(n_taken):
                b = taken[y]
                if (c_q[b, 0] - qx) ** 2 + (c_q[b, 1] - qy) ** 2 + (c_q[b, 2] - qz) ** 2 \
                        <= tol2:
                    label[y] = min(label[y], c_tri[a])
                    break
        # write in primitive order
        for x in range(1, n_taken):
            y = x
            while y > 0 and label[y] < label[y - 1]:
                tmp = taken[y]
                taken[y] = taken[y - 1]
                taken[y - 1] = tmp
                tmp = label[y]
                label[y] = label[y - 1]
                label[y - 1] = tmp
                y -= 1
        for x in range(n_taken):
            a = taken[x]
            j = label[x]
            d = c_dist[a]
            qx, qy, qz = c_q[a, 0], c_q[a, 1], c_q[a, 2]
            if d > _on_triangle_tol(r, qx, qy, qz):
                lx, ly, lz = (px - qx) / d, (py - qy) / d, (pz - qz) / d
            else:
                # centre on the surface, where (p - q) / d is round-off: the face normal,
                # turned to the centre's side when it has one
                lx, ly, lz = tri_normal[j, 0], tri_normal[j, 1], tri_normal[j, 2]
                if (px - qx) * lx + (py - qy) * ly + (pz - qz) * lz < 0.0:
                    lx, ly, lz = -lx, -ly, -lz
            nx = rot[0, 0] * lx + rot[0, 1] * ly + rot[0, 2] * lz
            ny = rot[1, 0] * lx + rot[1, 1] * ly + rot[1, 2] * lz
            nz = rot[2, 0] * lx + rot[2, 1] * ly + rot[2, 2] * lz
            gx = rot[0, 0] * qx + rot[0, 1] * qy + rot[0, 2] * qz + trans[0]
            gy = rot[1, 0] * qx + rot[1, 1] * qy + rot[1, 2] * qz + trans[1]
            gz = rot[2, 0] * qx + rot[2, 1] * qy + rot[2, 2] * qz + trans[2]
            k = emit(k, pa, wa, ma, pra, nrm, ova, pt, wv, wo, i, wall, material,
                     prim0 + j, nx, ny, nz, r - d, gx, gy, gz,
                     motion)
    return k


@numba.njit(cache=True)
def _grown_int(a, size):
    b = np.empty(size, np.int64)
    b[: a.shape[0]] = a
    return b


@numba.njit(cache=True)
def _grown_float(a, size):
    b = np.empty(size)
    b[: a.shape[0]] = a
    return b


@numba.njit(cache=True)
def mesh_distance(points, tris, origin, h, dims, cell_start, cell_tris, out):
    """Unsigned distance of mesh-frame ``points`` to the mesh, by growing shells of cells.

    After the shell at Chebyshev distance s around the cell of the point's projection
    onto the grid box, an unvisited cell is at least s*h from that projection along one
    axis, so at least sqrt(box^2 + (s h)^2) from the point (box: its distance to the grid
    box); the search stops once the best distance found is within that.
    """
    seen = np.full(tris.shape[0], -1, np.int64)
    max_shell = max(dims[0], max(dims[1], dims[2]))
    cell = np.empty(3, np.int64)
    for i in range(points.shape[0]):
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        if not (math.isfinite(px) and math.isfinite(py) and math.isfinite(pz)):
            out[i] = math.nan
            continue
        box2 = 0.0
        for ax in range(3):
            x = points[i, ax]
            lo = origin[ax]
            hi = origin[ax] + dims[ax] * h
            gap = max(lo - x, x - hi)
            if gap > 0.0:
                box2 += gap * gap
            cell[ax] = int(math.floor(min(max((x - lo) / h, 0.0), dims[ax] - 1.0)))
        best2 = math.inf
        for s in range(max_shell + 1):
            for ix in range(max(cell[0] - s, 0), min(cell[0] + s, dims[0] - 1) + 1):
                for iy in range(max(cell[1] - s, 0), min(cell[1] + s, dims[1] - 1) + 1):
                    # only the shell (inner cells were visited at smaller s): a whole z
                    # column on its x/y sides, else just the two z ends (then s >= 1)
                    if abs(ix - cell[0]) == s or abs(iy - cell[1]) == s:
                        z_step = 1
                    else:
                        z_step = 2 * s
                    for iz in range(cell[2] - s, cell[2] + s + 1, z_step):
                        if iz < 0 or iz >= dims[2]:
                            continue
                        c = (ix * dims[1] + iy) * dims[2] + iz
                        for e in range(cell_start[c], cell_start[c + 1]):
                            j = cell_tris[e]
                            if seen[j] == i:
                                continue
                            seen[j] = i
                            qx, qy, qz = closest_on_triangle(tris, j, px, py, pz)
                            d2 = (px - qx) ** 2 + (py - qy) ** 2 + (pz - qz) ** 2
                            best2 = min(best2, d2)
            if best2 <= box2 + (s * h) ** 2:
                break
        out[i] = math.sqrt(best2)


class MeshWall(RecordedPose, KernelWall):
    """A rigid triangle mesh from an STL file (ASCII or binary), two-sided.

    Primitive ids are the triangle indices in file order. ``signed_distance`` returns the
    *unsigned* distance (a two-sided mesh has no inside), so it never reports a particle
    as outside; it does report overlaps.
    """

    summary = "triangle mesh from an STL file (ASCII or binary)"

    class Config(PluginConfig):
        type: Literal["mesh"] = "mesh"
        name: str = Field(description="wall name (unique; operations refer to it)")
        material: str = Field(description="material name (a key of `materials`)")
        path: str = Field(description="STL file, relative to the study directory")
        scale: float = Field(1.0, description="factor applied to the coordinates")
        offset: Vec3 = Field((0.0, 0.0, 0.0), description="added after scaling [m]")

        @field_validator("path")
        @classmethod
        def _path(cls, v: str) -> str:
            if not v.strip():
                raise ValueError("path is not valid: got an empty string; give an STL file")
            return v

        @field_validator("scale")
        @classmethod
        def _scale(cls, v: float, info: ValidationInfo) -> float:
            return check_positive(info.field_name, v)

        @field_validator("offset")
        @classmethod
        def _offset(cls, v: Vec3, info: ValidationInfo) -> Vec3:
            return check_vector(info.field_name, v)

    def __init__(self, config: Config, study_dir: Path) -> None:
        super().__init__(config, study_dir)
        path = Path(config.path)
        if not path.is_absolute():
            path = Path(study_dir) / path
        tris = read_stl(path) * config.scale + np.array(config.offset)
        self._tris = np.ascontiguousarray(tris)
        cross = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
        area2 = np.linalg.norm(cross, axis=1)
        edge2 = np.max([((tris[:, a] - tris[:, b]) ** 2).sum(axis=1)
                        for a, b in ((0, 1), (1, 2), (2, 0))], axis=0)
        # zero-area triangles have no face; their edges belong to their neighbours
        self._valid = area2 > 1e-14 * edge2
        if not self._valid.any():
            raise ValueError(f"STL file {str(path)!r} has only degenerate (zero-area) "
                             f"triangles")
        normal = np.zeros_like(cross)
        normal[self._valid] = cross[self._valid] / area2[self._valid, None]
        self._normal = normal
        # world = rot @ mesh-frame + trans; the mesh frame is the loaded geometry
        self._rot = np.eye(3)
        self._trans = np.zeros(3)
        self._grid: tuple | None = None
        self._grid_cell = 0.0

    @property
    def n_primitives(self) -> int:
        return self._tris.shape[0]

    @property
    def triangles(self) -> np.ndarray:
        """Triangles (T, 3, 3) in world coordinates."""
        return self._tris @ self._rot.T + self._trans

    def _ensure_grid(self, radius_max: float) -> tuple:
        """The triangle grid, (re)built when the particles are much bigger than its cells.

        Cells are about the median triangle size but at least two particle diameters (so
        a particle overlaps at most 8 cells).
        """
        want = 4.0 * radius_max
        if self._grid is None or want > 2.0 * self._grid_cell:
            tris = self._tris[self._valid]
            size = float(np.median((tris.max(axis=1) - tris.min(axis=1)).max(axis=1)))
            self._build_grid(max(size, want))
        return self._grid

    def _build_grid(self, cell: float) -> None:
        """Bin the triangles in cubic cells of side ``cell`` or more: the number of cells
        is kept within _CELLS_PER_TRIANGLE per triangle (and _MAX_CELLS)."""
        tris = self._tris[self._valid]
        lo = tris.min(axis=(0, 1))
        extent = tris.max(axis=(0, 1)) - lo
        h = max(cell, 1e-6 * float(extent.max()), 1e-300)
        # a margin so that no vertex sits exactly on the far face of the grid
        lo = lo - 1e-6 * h
        extent = extent + 2e-6 * h
        max_cells = min(_MAX_CELLS, _CELLS_PER_TRIANGLE * len(tris) + 8)
        while True:
            dims = np.maximum(np.ceil(extent / h), 1).astype(np.int64)
            if int(np.prod(dims)) <= max_cells:
                break
            h *= 1.25
        start, cells = build_grid(self._tris, self._valid, lo, h, dims)
        self._grid = (lo, h, dims, start, cells)
        self._grid_cell = h

    def _run(self, n, pos, radius, start, out):
        radius_max = float(radius[:n].max()) if n else 0.0
        origin, h, dims, cell_start, cell_tris = self._ensure_grid(radius_max)
        return mesh_kernel(n, pos, radius, self._rot, self._trans, self._tris, self._normal,
                           origin, h, dims, cell_start, cell_tris, self.index,
                           self.material_index, self.primitive_offset, self.motion, start,
                           out)

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Unsigned distance to the mesh (always >= 0; see the class notes)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        local = np.ascontiguousarray((p - self._trans) @ self._rot)
        origin, h, dims, cell_start, cell_tris = self._ensure_grid(0.0)
        out = np.empty(len(local))
        mesh_distance(local, self._tris, origin, h, dims, cell_start, cell_tris, out)
        return out

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        world = self.triangles.reshape(-1, 3)
        return world.min(axis=0), world.max(axis=0)

    def surface_mesh(self, domain: Domain | None = None) -> Mesh | None:
        """The triangles of the STL file where the mesh is now, wound as in the file
        (the mesh is two-sided)."""
        return triangle_soup(self.triangles)

    def describe(self) -> str:
        lo, hi = self.bounds()
        size = " x ".join(self.number_text(s) for s in hi - lo)
        return (f"{self.describe_head()}: {self.n_primitives} triangles from "
                f"{self.config.path!r} (scale {self.number_text(self.config.scale)}), "
                f"{self.bounds_text(lo, hi)} ({size} m); two-sided: particles on either "
                f"side")

    def move(self, displacement, rotation=None, origin=None) -> None:
        rot, o, d = rigid_motion(displacement, rotation, origin)
        self.track_pose(rot, o, d)
        # world' = rot (world - o) + o + d with world = R local + t
        new_rot = rot @ self._rot
        # re-orthonormalise so that many small rotations do not drift
        u, _, vt = np.linalg.svd(new_rot)
        self._rot = np.ascontiguousarray(u @ vt)
        self._trans = rot @ (self._trans - o) + o + d
