"""Mass properties of rigid multi-sphere shapes, their templates and orientations.

Templates
---------
A :class:`BodyTemplate` is a set of sub-spheres (centres and radii, overlaps allowed). A
lattice fill (spheres of diameter d_p on a cubic lattice of spacing d_p, Natsui) stands
for the solid it fills: each point for a cube of side d_p, so its mass properties are
those of the cubes (:func:`voxel_mass_properties`, Natsui Eq. 16; mass rho N d_p^3, which
is how Natsui's Table 1 relates 6703 points at 1 mm to d_v = 23.39 mm). Any other
template's mass properties are those of the *union* of its spheres (overlaps counted
once), found by :func:`union_mass_properties`. Spheres that overlap none of the others (a
lattice fill of touching spheres, a dumbbell) are summed exactly (sphere moments plus the
parallel-axis terms). Otherwise a column quadrature is used: exact along z (the chords of
the spheres through each column are merged exactly) and the midpoint rule over an (x, y)
grid of columns of side ``h``, by default ``h = r_min / 128`` (at most 4000 columns a
side). Its error, measured in ``tests/plugins/granflow_bodies/test_bodies.py`` against the
analytic single sphere, non-overlapping dumbbell, two overlapping spheres (lens formula)
and the 7-sphere coke (ray-integrated reference), is 3e-6 to 1.5e-5 (relative) in the
volume and the principal moments at the default resolution, and up to 3.1e-5 on grids that
do not start at a sphere's edge (h = r/160, r/192); it falls roughly like ``(h / r)^1.5``,
with scatter. The template is then expressed in its principal frame: the body frame has
its origin at the centre of mass and its axes along the principal axes (right handed), so
the inertia tensor is ``diag(I1, I2, I3)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from granflow.engine import rigid_body_kernels as bk
from granflow.geometry import mass_property_kernels as mk

#: default quadrature: column side as a fraction of the smallest sub-sphere radius
DEFAULT_COLUMNS_PER_RADIUS = 128
#: at most this many columns along one side of the (x, y) grid
MAX_COLUMNS_PER_SIDE = 4000


# ----------------------------------------------------------------------------- mass properties


@dataclass(frozen=True)
class MassProperties:
    """Mass properties of a sphere union per unit density, in the template's frame."""

    volume: float
    centre: np.ndarray            # (3,) centre of mass
    inertia_tensor: np.ndarray    # (3, 3) about the centre of mass, per unit density
    principal_moments: np.ndarray  # (3,) ascending
    principal_axes: np.ndarray    # (3, 3) columns: body axes in the template frame
    column_side: float            # quadrature resolution h [m]

    @property
    def volume_equivalent_diameter(self) -> float:
        return float((6.0 * self.volume / np.pi) ** (1.0 / 3.0))


def union_moments(centres: np.ndarray, radii: np.ndarray,
                  h: float | None = None) -> tuple[np.ndarray, float]:
    """Raw volume moments [V, Sx, Sy, Sz, Sxx, Syy, Szz, Sxy, Sxz, Syz] of the union of
    spheres and the column side used (see :func:`mass_property_kernels.union_column_moments`)."""
    centres = np.ascontiguousarray(centres, dtype=np.float64).reshape(-1, 3)
    radii = np.ascontiguousarray(radii, dtype=np.float64).reshape(-1)
    if len(radii) == 0 or not np.all(radii > 0):
        raise ValueError("a body needs at least one sub-sphere, every radius > 0")
    lo = (centres[:, :2] - radii[:, None]).min(axis=0)
    hi = (centres[:, :2] + radii[:, None]).max(axis=0)
    extent = float((hi - lo).max())
    if h is None:
        h = float(radii.min()) / DEFAULT_COLUMNS_PER_RADIUS
        h = max(h, extent / MAX_COLUMNS_PER_SIDE)
    nx, ny = (np.ceil((hi - lo) / h).astype(np.int64) + 1).tolist()
    # (x, y) bins about two of the largest radii wide; each sphere goes to every bin its
    # disc's bounding square touches
    bin_h = max(2.0 * float(radii.max()), extent / 256.0)
    bnx, bny = (np.floor((hi - lo) / bin_h).astype(np.int64) + 1).tolist()
    b0 = np.floor((centres[:, :2] - radii[:, None] - lo) / bin_h).astype(np.int64)
    b1 = np.floor((centres[:, :2] + radii[:, None] - lo) / bin_h).astype(np.int64)
    b0 = np.clip(b0, 0, [bnx - 1, bny - 1])
    b1 = np.clip(b1, 0, [bnx - 1, bny - 1])
    cells, items = [], []
    for j in range(len(radii)):
        bx, by = np.meshgrid(np.arange(b0[j, 0], b1[j, 0] + 1),
                             np.arange(b0[j, 1], b1[j, 1] + 1), indexing="ij")
        c = (bx * bny + by).ravel()
        cells.append(c)
        items.append(np.full(len(c), j, np.int64))
    cells_a = np.concatenate(cells)
    items_a = np.concatenate(items)
    order = np.argsort(cells_a, kind="stable")
    bin_start = np.zeros(bnx * bny + 1, np.int64)
    np.add.at(bin_start, cells_a + 1, 1)
    bin_start = np.cumsum(bin_start)
    moments = mk.union_column_moments(centres, radii, float(lo[0]), float(lo[1]), float(h),
                                      int(nx), int(ny), lo.astype(np.float64), bin_h,
                                      int(bnx), int(bny), bin_start, items_a[order])
    return moments, float(h)


def mass_properties_from_moments(moments: np.ndarray, h: float = 0.0) -> MassProperties:
    V = float(moments[0])
    c = moments[1:4] / V
    # second moments about the centre of mass
    S = np.array([[moments[4], moments[7], moments[8]],
                  [moments[7], moments[5], moments[9]],
                  [moments[8], moments[9], moments[6]]]) - V * np.outer(c, c)
    inertia = np.trace(S) * np.eye(3) - S
    return _principal(V, c, inertia, h)


#: principal moments this close (relative spread) count as equal, making the body a
#: spherical top (turned exactly, see granflow.engine.rigid_body_kernels): for the
#: quadrature a third of its own error (3e-6 .. 1.5e-5 at the default resolution; the
#: cubic 7-sphere coke comes out with a spread of 1e-6), for exact sums rounding
SPHERICAL_TOP_SPREAD = {"quadrature": 5e-6, "exact": 1e-12}


def _principal(V: float, c: np.ndarray, inertia: np.ndarray, h: float) -> MassProperties:
    inertia = 0.5 * (inertia + inertia.T)
    w, A = np.linalg.eigh(inertia)
    spread = SPHERICAL_TOP_SPREAD["quadrature" if h > 0 else "exact"]
    if w[2] - w[0] <= spread * w[2]:
        # equal within the accuracy they were computed to: a spherical top, exactly
        w = np.full(3, float(w.mean()))
    # deterministic, right-handed axes: largest component of each axis positive
    for k in range(3):
        if A[np.argmax(np.abs(A[:, k])), k] < 0:
            A[:, k] = -A[:, k]
    if np.linalg.det(A) < 0:
        A[:, 2] = -A[:, 2]
    return MassProperties(V, c, inertia, w, A, h)


def union_mass_properties(centres: np.ndarray, radii: np.ndarray, h: float | None = None,
                          method: str = "auto") -> MassProperties:
    """Volume, centre of mass, inertia tensor per unit density and principal axes of the
    union of (possibly overlapping) spheres.

    ``method``: ``"exact"`` sums the spheres (right only when none overlap),
    ``"quadrature"`` always integrates the union, ``"auto"`` sums when no two spheres
    overlap (touching allowed) and integrates otherwise."""
    centres = np.ascontiguousarray(centres, dtype=np.float64).reshape(-1, 3)
    radii = np.ascontiguousarray(radii, dtype=np.float64).reshape(-1)
    if method not in ("auto", "exact", "quadrature"):
        raise ValueError(f"method: {method!r} is not 'auto', 'exact' or 'quadrature'")
    if method == "exact" or (method == "auto" and not spheres_overlap(centres, radii)):
        return sphere_sum_properties(centres, radii)
    moments, h = union_moments(centres, radii, h)
    return mass_properties_from_moments(moments, h)


#: overlaps below this fraction of r_i + r_j count as touching (lattice rounding)
TOUCH_TOLERANCE = 1e-9


def spheres_overlap(centres: np.ndarray, radii: np.ndarray) -> bool:
    """Whether any two of the spheres overlap (by more than rounding)."""
    from scipy.spatial import cKDTree

    if len(radii) < 2:
        return False
    pairs = cKDTree(centres).query_pairs(2.0 * float(radii.max()), output_type="ndarray")
    if len(pairs) == 0:
        return False
    rsum = radii[pairs[:, 0]] + radii[pairs[:, 1]]
    d = np.linalg.norm(centres[pairs[:, 0]] - centres[pairs[:, 1]], axis=1)
    return bool(np.any(rsum - d > TOUCH_TOLERANCE * rsum))


def voxel_mass_properties(centres: np.ndarray, spacing: float) -> MassProperties:
    """Mass properties (per unit density) of cubes of side ``spacing`` centred on lattice
    points, as Natsui et al. (2019) Eq. (16): each calculation point stands for a cube
    of the lattice, with its own inertia d^2/6 m plus the parallel-axis term. Exact for
    the voxel union (the cubes tile space without overlap)."""
    centres = np.ascontiguousarray(centres, dtype=np.float64).reshape(-1, 3)
    v = spacing**3
    V = v * len(centres)
    c = centres.mean(axis=0)
    r = centres - c
    S = v * (r.T @ r)
    # each cube about its own centre: v d^2 / 6 about every axis; then parallel axes
    inertia = (np.trace(S) + V * spacing**2 / 6.0) * np.eye(3) - S
    return _principal(V, c, inertia, 0.0)


def sphere_sum_properties(centres: np.ndarray, radii: np.ndarray) -> MassProperties:
    """Exact mass properties of non-overlapping spheres (per unit density)."""
    v = 4.0 / 3.0 * np.pi * radii**3
    V = float(v.sum())
    c = (v[:, None] * centres).sum(axis=0) / V
    r = centres - c
    inertia = np.zeros((3, 3))
    for k in range(len(v)):
        inertia += v[k] * ((r[k] @ r[k] + 0.4 * radii[k] ** 2) * np.eye(3)
                           - np.outer(r[k], r[k]))
    return _principal(V, c, inertia, 0.0)


# ----------------------------------------------------------------------------- templates


class BodyTemplate:
    """A rigid shape made of sub-spheres, with its mass properties.

    ``centres`` (k, 3) and ``radii`` (k,) are in the template's own frame [m]; the body
    frame (:attr:`offsets`) is the principal frame about the centre of mass.
    ``properties`` may be given when they are known (to skip the quadrature)."""

    def __init__(self, name: str, centres: np.ndarray, radii: np.ndarray,
                 properties: MassProperties | None = None, h: float | None = None,
                 info: dict[str, Any] | None = None,
                 member_volume: np.ndarray | None = None) -> None:
        self.name = name
        self.centres = np.ascontiguousarray(centres, dtype=np.float64).reshape(-1, 3)
        self.radii = np.ascontiguousarray(radii, dtype=np.float64).reshape(-1)
        if len(self.radii) != len(self.centres):
            raise ValueError(f"template {name!r}: {len(self.centres)} centres but "
                             f"{len(self.radii)} radii")
        self.properties = properties or union_mass_properties(self.centres, self.radii, h)
        p = self.properties
        #: member offsets in the body (principal) frame
        self.offsets = np.ascontiguousarray((self.centres - p.centre) @ p.principal_axes)
        #: radius of the sphere about the centre of mass that holds every sub-sphere
        self.bounding_radius = float(np.max(np.linalg.norm(self.offsets, axis=1)
                                            + self.radii))
        #: free-form facts about the template (sub-sphere spacing, sphericity ...)
        self.info: dict[str, Any] = dict(info or {})
        #: the volume each member stands for (they sum to the body's volume): by default
        #: the body volume shared in proportion to r^3; a lattice fill gives each member
        #: its lattice cube (Natsui Eq. 16)
        if member_volume is None:
            w = self.radii**3
            member_volume = self.properties.volume * w / w.sum()
        self.member_volume = np.ascontiguousarray(member_volume, dtype=np.float64)
        if self.member_volume.shape != self.radii.shape:
            raise ValueError(f"template {name!r}: member_volume has the wrong length")

    @property
    def count(self) -> int:
        return len(self.radii)

    @property
    def volume(self) -> float:
        return self.properties.volume

    @property
    def volume_equivalent_diameter(self) -> float:
        return self.properties.volume_equivalent_diameter

    @property
    def principal_moments(self) -> np.ndarray:
        """Principal moments per unit density [m^5]."""
        return self.properties.principal_moments

    def describe(self) -> str:
        p = self.properties
        return (f"template {self.name!r}: {self.count} sub-spheres, union volume "
                f"{p.volume:.6g} m^3, volume-equivalent diameter "
                f"{p.volume_equivalent_diameter:.6g} m, principal moments / density "
                f"{', '.join(f'{v:.6g}' for v in p.principal_moments)} m^5")


# ----------------------------------------------------------------------------- orientation


def random_quaternions(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` uniformly random unit quaternions (Shoemake's method), shape (n, 4)."""
    u1, u2, u3 = rng.random((3, n))
    a, b = np.sqrt(1.0 - u1), np.sqrt(u1)
    # uniform on the unit 3-sphere, so uniform over rotations (any order of components)
    return np.stack([a * np.sin(2 * np.pi * u2), a * np.cos(2 * np.pi * u2),
                     b * np.sin(2 * np.pi * u3), b * np.cos(2 * np.pi * u3)], axis=1)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    out = np.empty((3, 3))
    bk.quat_to_matrix(np.ascontiguousarray(q, dtype=np.float64), out)
    return out


def quats_to_matrices(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (k, 3, 3) of unit quaternions ``q`` (k, 4)."""
    w, x, y, z = np.asarray(q, dtype=np.float64).T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)],
        axis=1)


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors ``v`` (k, 3) by the unit quaternion ``q`` (4,)."""
    return np.asarray(v) @ quat_to_matrix(q).T


