"""Body templates: built-in shapes, explicit sub-spheres, and lattice fills of an STL
surface or an ellipsoid (Natsui et al. 2019, Sec. 2.4: spheres of diameter ``d_p`` on a
cubic lattice of spacing ``d_p`` wherever the lattice point lies inside the surface).

Chosen in a study by ``kind``::

    template: {kind: builtin, name: adema_coke7}
    template: {kind: spheres, centres: [[0, 0, 0], [0.01, 0, 0]], radii: [0.008, 0.006]}
    template: {kind: stl, path: ore.stl, spacing: 0.001, scale: 0.001}
    template: {kind: ellipsoid, semi_axes: [0.012, 0.011, 0.010], spacing: 0.002}

Built-in shapes (coordinates in :data:`BUILTIN`):

``adema_coke7``
    Adema et al. (2009): six 1.6 cm spheres around a central 1.6 cm sphere, 3.6 cm
    across (outer centres at +-1.0 cm on x, y, z; neighbouring spheres overlap).
``coke_a`` ... ``coke_d``
    Four irregular multi-sphere coke lumps in the spirit of the EDEM coke shapes of
    Omorodion (2019, Fig. 9): a blocky 4-sphere lump, an elongated bent 4-sphere piece,
    a flat 5-sphere plate and a 6-lobe irregular lump. The thesis shows its shapes only
    as a figure, so these sub-sphere layouts are our own; each is scaled to a
    volume-equivalent diameter of 20 mm (the thesis's mean coke size).

A lattice fill's mass properties are those of its lattice cubes (Natsui Eq. 16), so its
mass is rho N d_p^3 and its volume-equivalent diameter ``d_v = (6 N d_p^3 / pi)^(1/3)``
as in Natsui's Table 1; other templates' are those of the union of their spheres.
Every template reports its sub-sphere count, ``d_v`` and Carman's sphericity as
Natsui's Table 1 uses it,
``phi = pi d_v^2 / (4 A_proj)`` with ``A_proj`` the projected area of the sphere
assembly averaged over 64 directions; an STL template also reports the mesh's volume,
``d_v`` and Wadell's sphericity ``pi d_v^2 / S`` (S the mesh area).
"""

from __future__ import annotations

import math
from abc import abstractmethod
from functools import cache, lru_cache
from pathlib import Path
from typing import Annotated, Literal

import numba
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from granflow.geometry.mass_properties import (
    BodyTemplate,
    union_mass_properties,
    voxel_mass_properties,
)
from granflow.plugin.fields import Positive, Vec3

#: directions the projected area is averaged over (Fibonacci sphere)
PROJECTION_DIRECTIONS = 64
#: projected areas are rastered with cells of side min(r_min / 8, extent / 600)
PROJECTION_CELLS_PER_RADIUS = 8
PROJECTION_CELLS_PER_EXTENT = 600
#: most lattice points a fill may test
MAX_LATTICE_POINTS = 20_000_000
#: the lattice is shifted by this fraction of the spacing times (sqrt 2, sqrt 3, sqrt 5)
#: - 1 so that no lattice point lies exactly on a mesh edge or vertex (where counting
#: ray crossings is ambiguous); it moves the fill by less than 1e-6 spacing
_LATTICE_NUDGE = 1e-7

_MM = 1e-3
#: built-in shapes: (centres [m], radii [m], volume-equivalent diameter to scale to or None)
BUILTIN: dict[str, tuple[list[tuple[float, float, float]], list[float], float | None]] = {
    "adema_coke7": ([(0.0, 0.0, 0.0), (0.01, 0.0, 0.0), (-0.01, 0.0, 0.0), (0.0, 0.01, 0.0),
                     (0.0, -0.01, 0.0), (0.0, 0.0, 0.01), (0.0, 0.0, -0.01)],
                    [0.008] * 7, None),
    "coke_a": ([(0, 0, 0), (6 * _MM, 0, 0), (2 * _MM, 5.5 * _MM, 0),
                (2 * _MM, 2 * _MM, 5.5 * _MM)],
               [7 * _MM, 6 * _MM, 5.5 * _MM, 5 * _MM], 0.020),
    "coke_b": ([(-8 * _MM, 0, 0), (0, 0, 0), (8 * _MM, 1.5 * _MM, 0),
                (13 * _MM, 4 * _MM, 1 * _MM)],
               [5 * _MM, 6.5 * _MM, 5.5 * _MM, 4 * _MM], 0.020),
    "coke_c": ([(0, 0, 0), (7 * _MM, 0, 0), (-6 * _MM, 3 * _MM, 0),
                (2 * _MM, 7 * _MM, 0.5 * _MM), (-2 * _MM, -6 * _MM, -0.5 * _MM)],
               [5.5 * _MM, 5 * _MM, 5 * _MM, 5 * _MM, 4.5 * _MM], 0.020),
    "coke_d": ([(0, 0, 0), (6 * _MM, 3 * _MM, 0), (-5 * _MM, 4 * _MM, 2 * _MM),
                (1 * _MM, -5 * _MM, 3 * _MM), (-2 * _MM, 1 * _MM, -6 * _MM),
                (4 * _MM, -2 * _MM, -4 * _MM)],
               [6 * _MM, 4.5 * _MM, 5 * _MM, 4 * _MM, 4.5 * _MM, 3.5 * _MM], 0.020),
}

BuiltinName = Literal["adema_coke7", "coke_a", "coke_b", "coke_c", "coke_d"]


# ----------------------------------------------------------------------------- kernels


@numba.njit(cache=True, parallel=True)
def inside_mesh(points, tris, bin_lo, bin_h, bnx, bny, bin_start, bin_items):
    """Whether each point is inside the closed triangle mesh: parity of the crossings of
    the ray from the point along +z. Triangles are looked up in an (x, y) bin grid
    (CSR ``bin_start`` / ``bin_items``, each triangle in every bin its xy bounding box
    touches)."""
    n = points.shape[0]
    out = np.zeros(n, np.bool_)
    for p in numba.prange(n):
        px = points[p, 0]
        py = points[p, 1]
        pz = points[p, 2]
        bx = int(math.floor((px - bin_lo[0]) / bin_h))
        by = int(math.floor((py - bin_lo[1]) / bin_h))
        if bx < 0 or by < 0 or bx >= bnx or by >= bny:
            continue
        cell = bx * bny + by
        crossings = 0
        for t in range(bin_start[cell], bin_start[cell + 1]):
            j = bin_items[t]
            ax = tris[j, 0, 0] - px
            ay = tris[j, 0, 1] - py
            bxx = tris[j, 1, 0] - px
            byy = tris[j, 1, 1] - py
            cx = tris[j, 2, 0] - px
            cy = tris[j, 2, 1] - py
            # signed areas of the point with each edge, in the xy projection
            w0 = bxx * cy - byy * cx
            w1 = cx * ay - cy * ax
            w2 = ax * byy - ay * bxx
            if not ((w0 > 0.0 and w1 > 0.0 and w2 > 0.0)
                    or (w0 < 0.0 and w1 < 0.0 and w2 < 0.0)):
                continue
            s = w0 + w1 + w2
            z = (w0 * tris[j, 0, 2] + w1 * tris[j, 1, 2] + w2 * tris[j, 2, 2]) / s
            if z > pz:
                crossings += 1
        out[p] = (crossings % 2) == 1
    return out


@numba.njit(cache=True)
def projected_disc_area(xy, radii, h):
    """Area of the union of discs (centres ``xy`` (k, 2), ``radii``) by counting raster
    cells of side ``h`` whose centre lies in some disc."""
    k = xy.shape[0]
    x0 = np.inf
    y0 = np.inf
    x1 = -np.inf
    y1 = -np.inf
    for i in range(k):
        x0 = min(x0, xy[i, 0] - radii[i])
        y0 = min(y0, xy[i, 1] - radii[i])
        x1 = max(x1, xy[i, 0] + radii[i])
        y1 = max(y1, xy[i, 1] + radii[i])
    nx = int(math.ceil((x1 - x0) / h)) + 1
    ny = int(math.ceil((y1 - y0) / h)) + 1
    grid = np.zeros((nx, ny), np.bool_)
    for i in range(k):
        r = radii[i]
        i0 = max(int(math.floor((xy[i, 0] - r - x0) / h)), 0)
        i1 = min(int(math.floor((xy[i, 0] + r - x0) / h)), nx - 1)
        j0 = max(int(math.floor((xy[i, 1] - r - y0) / h)), 0)
        j1 = min(int(math.floor((xy[i, 1] + r - y0) / h)), ny - 1)
        for a in range(i0, i1 + 1):
            dx = x0 + (a + 0.5) * h - xy[i, 0]
            for b in range(j0, j1 + 1):
                dy = y0 + (b + 0.5) * h - xy[i, 1]
                if dx * dx + dy * dy < r * r:
                    grid[a, b] = True
    count = 0
    for a in range(nx):
        for b in range(ny):
            if grid[a, b]:
                count += 1
    return count * h * h


# ----------------------------------------------------------------------------- geometry


def fibonacci_directions(n: int) -> np.ndarray:
    """``n`` nearly uniform unit vectors (the Fibonacci sphere)."""
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    phi = np.pi * (1.0 + 5**0.5) * k
    rho = np.sqrt(1.0 - z * z)
    return np.stack([rho * np.cos(phi), rho * np.sin(phi), z], axis=1)


def mean_projected_area(centres: np.ndarray, radii: np.ndarray,
                        n_dirs: int = PROJECTION_DIRECTIONS) -> float:
    """Projected area of the sphere assembly averaged over ``n_dirs`` directions."""
    extent = float(np.max(np.ptp(centres, axis=0)) + 2.0 * radii.max())
    h = min(float(radii.min()) / PROJECTION_CELLS_PER_RADIUS,
            extent / PROJECTION_CELLS_PER_EXTENT)
    total = 0.0
    for u in fibonacci_directions(n_dirs):
        a = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
        a /= np.linalg.norm(a)
        b = np.cross(u, a)
        xy = np.ascontiguousarray(np.stack([centres @ a, centres @ b], axis=1))
        total += projected_disc_area(xy, radii, h)
    return total / n_dirs


def carman_sphericity(d_v: float, projected_area: float) -> float:
    """Carman's shape factor as Natsui's Table 1: pi d_v^2 / (4 A_proj)."""
    return math.pi * d_v**2 / (4.0 * projected_area)


def mesh_volume_area(tris: np.ndarray) -> tuple[float, float]:
    """Enclosed volume (divergence theorem, |signed sum|) and area of a closed mesh."""
    v = np.einsum("ij,ij->i", tris[:, 0], np.cross(tris[:, 1], tris[:, 2])).sum() / 6.0
    area = 0.5 * np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]),
                                axis=1).sum()
    return abs(float(v)), float(area)


def open_edges(tris: np.ndarray) -> int:
    """Edges not shared by exactly two triangles (0 for a closed, manifold mesh)."""
    v = np.round(tris.reshape(-1, 3), 12)
    _, inv = np.unique(v, axis=0, return_inverse=True)
    inv = inv.reshape(-1, 3)
    edges = np.sort(np.concatenate([inv[:, [0, 1]], inv[:, [1, 2]], inv[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    return int(np.count_nonzero(counts != 2))


def _bins(lo: np.ndarray, hi: np.ndarray, boxes_lo: np.ndarray, boxes_hi: np.ndarray,
          target: float) -> tuple[float, int, int, np.ndarray, np.ndarray]:
    """CSR (x, y) bins of side about ``target`` holding each box in every bin it touches."""
    extent = hi - lo
    bin_h = max(target, float(extent.max()) / 1024.0, 1e-300)
    bnx, bny = (np.floor(extent / bin_h).astype(np.int64) + 1).tolist()
    b0 = np.clip(np.floor((boxes_lo - lo) / bin_h).astype(np.int64), 0, [bnx - 1, bny - 1])
    b1 = np.clip(np.floor((boxes_hi - lo) / bin_h).astype(np.int64), 0, [bnx - 1, bny - 1])
    spans = (b1[:, 0] - b0[:, 0] + 1) * (b1[:, 1] - b0[:, 1] + 1)
    cells = np.empty(int(spans.sum()), np.int64)
    items = np.repeat(np.arange(len(boxes_lo), dtype=np.int64), spans)
    k = 0
    for j in range(len(boxes_lo)):
        for ax in range(b0[j, 0], b1[j, 0] + 1):
            for ay in range(b0[j, 1], b1[j, 1] + 1):
                cells[k] = ax * bny + ay
                k += 1
    order = np.argsort(cells, kind="stable")
    start = np.zeros(bnx * bny + 1, np.int64)
    np.add.at(start, cells + 1, 1)
    return bin_h, int(bnx), int(bny), np.cumsum(start), items[order]


def points_inside_mesh(points: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """Mask of ``points`` inside the closed mesh ``tris`` (T, 3, 3)."""
    lo = tris[:, :, :2].min(axis=(0, 1))
    hi = tris[:, :, :2].max(axis=(0, 1))
    tlo = tris[:, :, :2].min(axis=1)
    thi = tris[:, :, :2].max(axis=1)
    size = float(np.median(np.max(thi - tlo, axis=1)))
    bin_h, bnx, bny, start, items = _bins(lo, hi, tlo, thi, 2.0 * size)
    return inside_mesh(np.ascontiguousarray(points, dtype=np.float64),
                       np.ascontiguousarray(tris), lo, bin_h, bnx, bny, start, items)


def lattice_points(lo: np.ndarray, hi: np.ndarray, spacing: float) -> np.ndarray:
    """Points of a cubic lattice of ``spacing`` centred on the box [lo, hi]."""
    centre = 0.5 * (lo + hi)
    half = np.floor(0.5 * (hi - lo) / spacing).astype(np.int64) + 1
    count = int(np.prod(2 * half + 1))
    if count > MAX_LATTICE_POINTS:
        raise ValueError(f"a lattice fill of spacing {spacing:g} m would test {count} "
                         f"points (more than {MAX_LATTICE_POINTS}); use a larger spacing")
    axes = [centre[a] + spacing * np.arange(-half[a], half[a] + 1) for a in range(3)]
    g = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    nudge = _LATTICE_NUDGE * spacing * (np.sqrt([2.0, 3.0, 5.0]) - 1.0)
    return g + nudge


def fill_mesh(tris: np.ndarray, spacing: float) -> np.ndarray:
    """Centres of the lattice spheres (spacing d_p) inside the closed mesh."""
    lo = tris.reshape(-1, 3).min(axis=0)
    hi = tris.reshape(-1, 3).max(axis=0)
    pts = lattice_points(lo, hi, spacing)
    return pts[points_inside_mesh(pts, tris)]


def fill_ellipsoid(semi_axes: np.ndarray, spacing: float) -> np.ndarray:
    a = np.asarray(semi_axes, dtype=np.float64)
    pts = lattice_points(-a, a, spacing)
    return pts[((pts / a) ** 2).sum(axis=1) <= 1.0]


# ----------------------------------------------------------------------------- configs


class _Template(BaseModel):
    model_config = ConfigDict(extra="forbid")

    @abstractmethod
    def build(self, study_dir: Path) -> BodyTemplate:
        ...


class BuiltinTemplate(_Template):
    """One of the built-in shapes (see the module notes)."""

    kind: Literal["builtin"] = "builtin"
    name: BuiltinName = Field(description="which built-in shape")

    def build(self, study_dir: Path) -> BodyTemplate:
        return builtin_template(self.name)


class SpheresTemplate(_Template):
    """Sub-spheres given explicitly [m] (overlaps allowed)."""

    kind: Literal["spheres"] = "spheres"
    centres: list[Vec3] = Field(min_length=1, description="sub-sphere centres in the "
                                "body's frame [m]")
    radii: list[Positive] = Field(min_length=1, description="sub-sphere radii [m], each > 0, "
                                  "one per centre")

    @model_validator(mode="after")
    def _same_length(self) -> SpheresTemplate:
        if len(self.centres) != len(self.radii):
            raise ValueError(f"{len(self.centres)} centres but {len(self.radii)} radii")
        return self

    def build(self, study_dir: Path) -> BodyTemplate:
        c, r = np.array(self.centres, dtype=np.float64), np.array(self.radii)
        return with_shape_info(BodyTemplate("spheres", c, r))


class StlTemplate(_Template):
    """A closed STL surface filled with spheres of diameter ``spacing`` on a cubic lattice
    of that spacing (Natsui's d_p); ``scale`` multiplies the file's coordinates first."""

    kind: Literal["stl"] = "stl"
    path: str = Field(description="closed STL surface, relative to the study file's folder")
    spacing: Positive = Field(description="sub-sphere diameter and lattice spacing [m], > 0")
    scale: Positive = Field(1.0, description="factor on the file's coordinates [-] (to "
                            "metres), > 0")

    def build(self, study_dir: Path) -> BodyTemplate:

        path = Path(self.path)
        if not path.is_absolute():
            path = Path(study_dir) / path
        return stl_template(path, self.spacing, self.scale)


class EllipsoidTemplate(_Template):
    """An ellipsoid of ``semi_axes`` [m] filled like an STL surface (an ore-like lump)."""

    kind: Literal["ellipsoid"] = "ellipsoid"
    semi_axes: tuple[Positive, Positive, Positive] = Field(
        description="semi-axes along x, y, z of the body's frame [m], each > 0")
    spacing: Positive = Field(description="sub-sphere diameter and lattice spacing [m], > 0")

    def build(self, study_dir: Path) -> BodyTemplate:
        return ellipsoid_template(tuple(self.semi_axes), self.spacing)


TemplateConfig = Annotated[BuiltinTemplate | SpheresTemplate | StlTemplate | EllipsoidTemplate,
                           Field(discriminator="kind")]


# ----------------------------------------------------------------------------- builders


def with_shape_info(t: BodyTemplate, **info) -> BodyTemplate:
    """Add count, d_v and Carman sphericity to ``t.info`` (and ``info``)."""
    d_v = t.volume_equivalent_diameter
    area = mean_projected_area(t.centres, t.radii)
    t.info.update(count=t.count, volume_equivalent_diameter=d_v,
                  mean_projected_area=area, carman_sphericity=carman_sphericity(d_v, area),
                  **info)
    return t


def describe_template(t: BodyTemplate) -> str:
    i = t.info
    text = (f"{t.describe()}; Carman sphericity {i.get('carman_sphericity', float('nan')):.4f}"
            f" (mean projected area {i.get('mean_projected_area', float('nan')):.4g} m^2)")
    if "mesh_volume" in i:
        text += (f"; mesh: volume {i['mesh_volume']:.6g} m^3, d_v "
                 f"{i['mesh_volume_equivalent_diameter']:.6g} m, Wadell sphericity "
                 f"{i['wadell_sphericity']:.4f}")
    return text


@cache
def builtin_template(name: str) -> BodyTemplate:
    if name not in BUILTIN:
        raise ValueError(f"unknown built-in template {name!r}; valid: {', '.join(BUILTIN)}")
    centres, radii, d_v = BUILTIN[name]
    c, r = np.array(centres, dtype=np.float64), np.array(radii, dtype=np.float64)
    if d_v is not None:
        s = d_v / union_mass_properties(c, r).volume_equivalent_diameter
        c, r = c * s, r * s
    return with_shape_info(BodyTemplate(name, c, r))


def _lattice_template(name: str, centres: np.ndarray, spacing: float,
                      **info) -> BodyTemplate:
    if len(centres) == 0:
        raise ValueError(f"{name}: no lattice point of spacing {spacing:g} m lies inside "
                         f"the shape; use a smaller spacing")
    r = np.full(len(centres), 0.5 * spacing)
    # each point stands for its lattice cube (Natsui Eq. 16): mass rho N d_p^3
    t = BodyTemplate(name, centres, r, properties=voxel_mass_properties(centres, spacing),
                     member_volume=np.full(len(centres), spacing**3))
    return with_shape_info(t, spacing=spacing, **info)


@lru_cache(maxsize=16)
def ellipsoid_template(semi_axes: tuple[float, float, float], spacing: float) -> BodyTemplate:
    c = fill_ellipsoid(np.array(semi_axes), spacing)
    v = 4.0 / 3.0 * math.pi * float(np.prod(semi_axes))
    return _lattice_template("ellipsoid", c, spacing, shape_volume=v,
                             shape_volume_equivalent_diameter=(6.0 * v / math.pi) ** (1 / 3))


def stl_template(path: Path, spacing: float, scale: float = 1.0) -> BodyTemplate:
    from granflow.geometry.stl import read_stl

    tris = np.ascontiguousarray(read_stl(path) * scale)
    holes = open_edges(tris)
    if holes:
        raise ValueError(f"STL file {str(path)!r} is not a closed surface ({holes} edges "
                         f"are not shared by exactly two triangles); a lattice fill needs "
                         f"an inside")
    v, area = mesh_volume_area(tris)
    d_v = (6.0 * v / math.pi) ** (1.0 / 3.0)
    c = fill_mesh(tris, spacing)
    return _lattice_template(f"stl:{path.name}", c, spacing, mesh_volume=v,
                             mesh_area=area, mesh_volume_equivalent_diameter=d_v,
                             wadell_sphericity=math.pi * d_v**2 / area)
