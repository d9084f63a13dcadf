"""Tests of the built-in walls (plugins/granflow_walls).

Every kernel is checked against a plain-Python oracle written here from the geometry
alone. Unless said otherwise, geometry is O(1) m, so round-off is ~1e-16; a tolerance of
1e-12 leaves room for a different order of operations but catches any formula error.
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError
from scipy.optimize import minimize

from granflow.interfaces import WallContacts
from granflow.plugin.registry import Registry
from granflow_walls import (
    BoxWall,
    ConeWall,
    CylinderWall,
    MeshWall,
    PlaneWall,
    granflow_register,
    read_stl,
)

TOL = 1e-12  # see the module docstring
FIELDS = ("particle", "wall", "material", "primitive", "normal", "overlap", "point",
          "wall_vel", "wall_omega")


# ----------------------------------------------------------------------------- helpers

def make(cls, study_dir: Path = Path("."), index: int = 3, material_index: int = 2,
         primitive_offset: int = 10, **fields):
    wall = cls(cls.Config(name="w", material="steel", **fields), study_dir)
    wall.index = index
    wall.material_index = material_index
    wall.primitive_offset = primitive_offset
    return wall


def detect(wall, pos, radius, capacity: int = 100_000) -> dict[str, np.ndarray]:
    """All contacts of ``wall``; the arrays are padded past n to check only n is read."""
    n = len(radius)
    pos_cap = np.full((n + 7, 3), 1e6)
    pos_cap[:n] = pos
    rad_cap = np.full(n + 7, 1e6)
    rad_cap[:n] = radius
    contacts = WallContacts(capacity)
    total = wall.detect(n, pos_cap, rad_cap, contacts)
    assert total == contacts.count
    return {f: getattr(contacts, f)[:total].copy() for f in FIELDS}


def rigid(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def write_ascii_stl(path: Path, tris: np.ndarray, name: str = "part one") -> Path:
    lines = [f"solid {name}"]
    for t in tris:
        n = np.cross(t[1] - t[0], t[2] - t[0])
        lines.append(f"  facet normal {n[0]:.17g} {n[1]:.17g} {n[2]:.17g}")
        lines.append("    outer loop")
        lines += [f"      vertex {v[0]:.17g} {v[1]:.17g} {v[2]:.17g}" for v in t]
        lines.append("    endloop")
        lines.append("  endfacet")
    lines.append(f"endsolid {name}")
    path.write_text("\n".join(lines) + "\n")
    return path


def write_binary_stl(path: Path, tris: np.ndarray, header: bytes = b"binary") -> Path:
    out = bytearray(header.ljust(80, b" ")[:80])
    out += struct.pack("<I", len(tris))
    for t in tris:
        out += struct.pack("<3f", 0.0, 0.0, 0.0)
        for v in t:
            out += struct.pack("<3f", *v)
        out += struct.pack("<H", 0)
    path.write_bytes(bytes(out))
    return path


def square_mesh(k: int, size: float = 2.0) -> np.ndarray:
    """A flat k x k grid of squares in z = 0 over [0, size]^2, two triangles each."""
    x = np.linspace(0.0, size, k + 1)
    tris = []
    for i in range(k):
        for j in range(k):
            a = (x[i], x[j], 0.0)
            b = (x[i + 1], x[j], 0.0)
            c = (x[i + 1], x[j + 1], 0.0)
            d = (x[i], x[j + 1], 0.0)
            tris += [(a, b, c), (a, c, d)]
    return np.array(tris)


def cube_mesh(lo: float = 0.0, hi: float = 1.0) -> np.ndarray:
    """A closed cube of 12 triangles (two per face)."""
    v = np.array([[x, y, z] for x in (lo, hi) for y in (lo, hi) for z in (lo, hi)])
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4),
             (1, 5, 7, 3)]
    tris = []
    for a, b, c, d in quads:
        tris += [(v[a], v[b], v[c]), (v[a], v[c], v[d])]
    return np.array(tris)


def assert_same_contacts(got: dict, want: dict, fields=FIELDS, tol: float = TOL) -> None:
    assert len(got["particle"]) == len(want["particle"])
    for f in fields:
        if got[f].dtype.kind in "iu":
            np.testing.assert_array_equal(got[f], want[f], err_msg=f)
        else:
            np.testing.assert_allclose(got[f], want[f], rtol=0, atol=tol, err_msg=f)


def as_contacts(rows: list[tuple], wall) -> dict[str, np.ndarray]:
    """Oracle rows (particle, local primitive, normal, overlap, point) as contact arrays."""
    rows = sorted(rows, key=lambda r: (r[0], r[1]))
    m = len(rows)
    return {
        "particle": np.array([r[0] for r in rows], np.int64),
        "wall": np.full(m, wall.index, np.int64),
        "material": np.full(m, wall.material_index, np.int32),
        "primitive": np.array([wall.primitive_offset + r[1] for r in rows], np.int64),
        "normal": np.array([r[2] for r in rows]).reshape(m, 3),
        "overlap": np.array([r[3] for r in rows]),
        "point": np.array([r[4] for r in rows]).reshape(m, 3),
        "wall_vel": np.zeros((m, 3)),
        "wall_omega": np.zeros((m, 3)),
    }


def dedup(cands: list[tuple], on_primitive, radius: float) -> list[tuple]:
    """The walls' rule, from its statement: candidates (distance, primitive, normal,
    point, ...) nearest first; drop one whose closest point lies (within 1e-9 of the
    radius) on the primitive of a nearer candidate; when a dropped one has the same point
    as an accepted one, that is reported under the lower primitive id."""
    tol = 1e-9 * radius
    ordered = sorted(cands, key=lambda c: (c[0], c[1]))
    accepted = []  # [candidate, reported primitive]
    for x, cand in enumerate(ordered):
        if not any(on_primitive(near[1], cand[3]) <= tol for near in ordered[:x]):
            accepted.append([cand, cand[1]])
            continue
        same = [a for a in accepted
                if np.linalg.norm(np.subtract(a[0][3], cand[3])) <= tol]
        if same:
            same[0][1] = min(same[0][1], cand[1])
    return [(c[0], label, *c[2:]) for c, label in accepted]


# ----------------------------------------------------------------------------- oracles

def plane_oracle(points, normals, pos, radius):
    rows = []
    for i, (c, r) in enumerate(zip(pos, radius, strict=True)):
        for f, (p, n) in enumerate(zip(points, normals, strict=True)):
            d = float(np.dot(c - p, n))
            if r - d > 0:
                rows.append((i, f, n, r - d, c - d * n))
    return rows


def segment_closest_2d(q, p0, p1):
    """Closest point of segment p0-p1 to q (2-D) and its parameter in [0, 1]."""
    w = p1 - p0
    s = float(np.clip(np.dot(q - p0, w) / np.dot(w, w), 0.0, 1.0))
    return p0 + s * w, s


def open_box_oracle(lo, hi, pos, radius):
    """Contacts of an open-top, axis-aligned box: the plane contacts for a centre inside
    its volume; outside it, each of the five faces as a finite rectangle (the point of
    the face nearest the centre by clamping to the rectangle), met from either side, with
    the walls' rule for a point two faces share."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    faces = []  # (local id, fixed axis, level)
    for axis in range(3):
        for level in (lo[axis], hi[axis]):
            if not (axis == 2 and level == hi[2]):
                faces.append((len(faces), axis, level))
    points = [np.where(np.arange(3) == ax, lv, lo) for _, ax, lv in faces]
    normals = [np.eye(3)[ax] * (1.0 if lv == lo[ax] else -1.0) for _, ax, lv in faces]
    rows = []
    for i, (c, r) in enumerate(zip(pos, radius, strict=True)):
        if np.all(c >= lo) and np.all(c <= hi):
            rows += [(i, *row[1:]) for row in plane_oracle(points, normals, [c], [r])]
            continue

        def on_face(f, q):
            _, ax, lv = faces[f]
            inplane = np.clip(q, lo, hi)
            inplane[ax] = lv
            return float(np.linalg.norm(q - inplane))

        cands = []
        for f, ax, lv in faces:
            q = np.clip(c, lo, hi)
            q[ax] = lv
            d = float(np.linalg.norm(c - q))
            if r - d > 0:
                cands.append((d, f, (c - q) / d, q))
        rows += [(i, f, n, r - d, q) for d, f, n, q in dedup(cands, on_face, r)]
    return rows


def axisym_oracle(a, e, l0, l1, r0, r1, bottom, top, pos, radius):
    """Contacts of a cylinder / frustum from the 2-D meridian picture, separately coded.

    With an open end (finite, uncapped, of radius > 0) the wall is a sheet touched from
    either side: a signed distance below zero (the centre outside) is a contact from the
    outside, its normal turned. Closed, the centre outside is one to push back in."""
    a, e = np.asarray(a, float), np.asarray(e, float) / np.linalg.norm(e)
    two_sided = ((not bottom and math.isfinite(l0) and r0 > 0)
                 or (not top and math.isfinite(l1) and r1 > 0))
    caps = []
    if bottom:
        caps.append((len(caps) + 1, l0, r0, +1.0))
    if top:
        caps.append((len(caps) + 1, l1, r1, -1.0))
    rows = []
    for i, (c, r) in enumerate(zip(pos, radius, strict=True)):
        v = c - a
        t = float(v @ e)
        radial = v - t * e
        rho = float(np.linalg.norm(radial))
        h = radial / rho
        mer = np.array([t, rho])

        def to3d(q2, h=h):
            return a + q2[0] * e + q2[1] * h

        cands = []  # (d, primitive, normal, point3d, (t, rho) of the point)
        if math.isinf(l0) or math.isinf(l1):  # infinite cylinder: the generator is a line
            tc = min(max(t, l0), l1)
            q2 = np.array([tc, r0])
            if tc == t:
                d, n = r0 - rho, -h
                if two_sided and d < 0:
                    d, n = -d, -n
            else:
                d = float(np.linalg.norm(mer - q2))
                n = (c - to3d(q2)) / d
        else:
            p0, p1 = np.array([l0, r0]), np.array([l1, r1])
            q2, s = segment_closest_2d(mer, p0, p1)
            w = (p1 - p0) / np.linalg.norm(p1 - p0)
            n2 = np.array([w[1], -w[0]])  # generator turned towards the axis
            if 0.0 < s < 1.0:
                d = float((mer - p0) @ n2)
                n = n2[0] * e + n2[1] * h
                if two_sided and d < 0:
                    d, n = -d, -n
            else:
                d = float(np.linalg.norm(mer - q2))
                n = (c - to3d(q2)) / d
        if r - d > 0:
            cands.append((d, 0, n, to3d(q2), q2))
        for prim, end, r_end, sign in caps:
            q2 = np.array([end, min(rho, r_end)])
            if rho <= r_end:
                d, n = sign * (t - end), sign * e
                if two_sided and d < 0:
                    d, n = -d, -n
            else:
                d = float(np.linalg.norm(mer - q2))
                n = (c - to3d(q2)) / d
            if r - d > 0:
                cands.append((d, prim, n, to3d(q2), q2))

        def on_primitive(prim, q2):
            # distance of a meridian point to primitive prim (both surfaces are finite)
            if prim == 0:
                if math.isinf(l0) or math.isinf(l1):
                    return abs(q2[1] - r0) + max(l0 - q2[0], q2[0] - l1, 0.0)
                return float(np.linalg.norm(
                    q2 - segment_closest_2d(q2, np.array([l0, r0]), np.array([l1, r1]))[0]))
            _, end, r_end, _ = next(cap for cap in caps if cap[0] == prim)
            return abs(q2[0] - end) + max(q2[1] - r_end, 0.0)

        cand_rows = [(d, p, n, q2, q3) for d, p, n, q3, q2 in cands]
        for d, p, n, _, q3 in dedup(cand_rows, on_primitive, r):
            rows.append((i, p, n, r - d, q3))
    return rows


def triangle_closest(tri, p):
    """Closest point of a triangle: the plane projection when inside, else the nearest of
    the three edges (independent of the kernel's Voronoi-region formulation)."""
    a, b, c = tri
    n = np.cross(b - a, c - a)
    n = n / np.linalg.norm(n)
    q = p - np.dot(p - a, n) * n
    # barycentric coordinates of q
    m = np.array([b - a, c - a]).T
    v, w = np.linalg.lstsq(m, q - a, rcond=None)[0]
    if v >= 0 and w >= 0 and v + w <= 1:
        return q
    best = None
    for s0, s1 in ((a, b), (b, c), (c, a)):
        d = s1 - s0
        s = np.clip(np.dot(p - s0, d) / np.dot(d, d), 0.0, 1.0)
        x = s0 + s * d
        if best is None or np.linalg.norm(p - x) < np.linalg.norm(p - best):
            best = x
    return best


def mesh_oracle(tris, pos, radius):
    rows = []
    for i, (c, r) in enumerate(zip(pos, radius, strict=True)):
        cands = []
        for j, tri in enumerate(tris):
            q = triangle_closest(tri, c)
            d = float(np.linalg.norm(c - q))
            if d < r:
                cands.append((d, j, (c - q) / d, q))

        def on_triangle(j, q):
            return float(np.linalg.norm(q - triangle_closest(tris[j], q)))

        for d, j, n, q in dedup(cands, on_triangle, r):
            rows.append((i, j, n, r - d, q))
    return rows


# ----------------------------------------------------------------------------- registration

def test_register_all_wall_types():
    registry = Registry()
    granflow_register(registry=registry)
    assert set(registry.plugins["wall"]) == {"plane", "box", "cylinder", "cone", "mesh"}


# ----------------------------------------------------------------------------- planes

def test_plane_kernel_matches_oracle():
    rng = np.random.default_rng(1)
    normal = np.array([0.3, -0.4, 0.85])
    normal /= np.linalg.norm(normal)
    point = np.array([0.2, -0.1, 0.4])
    wall = make(PlaneWall, point=tuple(point), normal=tuple(normal * 3.0))
    pos = point + rng.uniform(-1.0, 1.0, (500, 3))
    radius = rng.uniform(0.05, 0.5, 500)
    got = detect(wall, pos, radius)
    assert 0 < len(got["particle"]) < 500
    assert_same_contacts(got, as_contacts(plane_oracle([point], [normal], pos, radius), wall))


def test_box_kernel_matches_oracle_and_corner_gets_one_contact_per_face():
    rng = np.random.default_rng(2)
    lo, hi = np.array([-1.0, 0.0, 0.5]), np.array([1.0, 1.5, 2.0])
    for open_top in (False, True):
        wall = make(BoxWall, lower=tuple(lo), upper=tuple(hi), open_top=open_top)
        points, normals = [], []
        for axis in range(3):
            for corner, sign in ((lo, 1.0), (hi, -1.0)):
                if not (open_top and axis == 2 and sign < 0):
                    points.append(corner)
                    normals.append(sign * np.eye(3)[axis])
        assert wall.n_primitives == len(points)
        pos = rng.uniform(lo, hi, (500, 3))
        radius = rng.uniform(0.05, 0.4, 500)
        got = detect(wall, pos, radius)
        assert_same_contacts(got, as_contacts(plane_oracle(points, normals, pos, radius), wall))
    # a sphere in a corner touches three faces: three contacts (concave corner)
    wall = make(BoxWall, lower=tuple(lo), upper=tuple(hi))
    got = detect(wall, np.array([lo + 0.1]), np.array([0.2]))
    np.testing.assert_array_equal(got["primitive"], [10, 12, 14])


# ----------------------------------------------------------------------------- cylinder, cone

AXIS = (0.2, -0.3, 1.0)
ORIGIN = (0.1, 0.2, -0.3)

def test_open_box_outside_its_volume_matches_oracle():
    # spheres inside, above the rim and all round the box: inside its volume the plane
    # contacts, outside it the faces as finite rectangles (before, the side faces went on
    # upwards and a centre outside counted as having crossed them)
    rng = np.random.default_rng(5)
    lo, hi = np.array([-1.0, 0.0, 0.5]), np.array([1.0, 1.5, 2.0])
    wall = make(BoxWall, lower=tuple(lo), upper=tuple(hi), open_top=True)
    pos = rng.uniform(lo - 0.5, hi + 0.5, (3000, 3))
    radius = rng.uniform(0.05, 0.4, 3000)
    got = detect(wall, pos, radius)
    want = as_contacts(open_box_oracle(lo, hi, pos, radius), wall)
    outside = ~np.all((pos >= lo) & (pos <= hi), axis=1)
    assert np.isin(np.flatnonzero(outside), got["particle"]).sum() > 300
    assert_same_contacts(got, want)
    # on the rim from above, at an outside edge and below the floor: one contact each
    spheres = np.array([[0.0, 0.02, 2.05],        # on the -y rim
                        [-1.05, -0.05, 1.0],      # at the outside -x/-y edge
                        [1.05, 1.55, 2.05],       # over the +x/+y top corner
                        [0.3, 0.7, 0.45]])        # under the floor
    got = detect(wall, spheres, np.full(4, 0.1))
    np.testing.assert_array_equal(got["particle"], [0, 1, 2, 3])
    np.testing.assert_allclose(got["point"], [[0.0, 0.0, 2.0], [-1.0, 0.0, 1.0],
                                              [1.0, 1.5, 2.0], [0.3, 0.7, 0.5]], atol=TOL)
    np.testing.assert_allclose(got["normal"][3], [0.0, 0.0, -1.0], atol=TOL)


def test_moved_open_box_keeps_its_contacts():
    # a rigid motion of the box and the spheres moves the contacts with them
    rng = np.random.default_rng(6)
    lo, hi = np.array([-1.0, 0.0, 0.5]), np.array([1.0, 1.5, 2.0])
    pos = rng.uniform(lo - 0.5, hi + 0.5, (800, 3))
    radius = rng.uniform(0.05, 0.4, 800)
    wall = make(BoxWall, lower=tuple(lo), upper=tuple(hi), open_top=True)
    before = detect(wall, pos, radius)
    rot = rigid(rng)
    origin, shift = np.array([0.2, -0.3, 0.1]), np.array([0.5, 1.0, -2.0])
    wall.move(shift, rot, origin)
    moved = detect(wall, (pos - origin) @ rot.T + origin + shift, radius)
    for f in ("particle", "primitive", "overlap"):
        np.testing.assert_allclose(moved[f], before[f], atol=1e-12)
    np.testing.assert_allclose(moved["normal"], before["normal"] @ rot.T, atol=1e-12)
    np.testing.assert_allclose(moved["point"], (before["point"] - origin) @ rot.T + origin
                               + shift, atol=1e-12)


AXISYM_CASES = [
    # (cls, fields, (l0, l1, r0, r1))
    (CylinderWall, dict(radius=1.0, length_min=0.0, length_max=2.0, bottom=True, top=True),
     (0.0, 2.0, 1.0, 1.0)),
    (CylinderWall, dict(radius=1.0, length_min=0.0, length_max=2.0), (0.0, 2.0, 1.0, 1.0)),
    (CylinderWall, dict(radius=0.7), (-math.inf, math.inf, 0.7, 0.7)),
    (CylinderWall, dict(radius=0.7, length_min=0.5, bottom=True), (0.5, math.inf, 0.7, 0.7)),
    # hopper: narrow outlet at the bottom (obtuse corners at the bottom cap)
    (ConeWall, dict(radius_min=0.3, radius_max=1.2, length_min=0.0, length_max=1.5,
                    bottom=True, top=True), (0.0, 1.5, 0.3, 1.2)),
    (ConeWall, dict(radius_min=0.3, radius_max=1.2, length_min=0.0, length_max=1.5),
     (0.0, 1.5, 0.3, 1.2)),
    # converging shaft down to an apex
    (ConeWall, dict(radius_min=1.0, radius_max=0.0, length_min=-1.0, length_max=1.0,
                    bottom=True), (-1.0, 1.0, 1.0, 0.0)),
]


@pytest.mark.parametrize(("cls", "fields", "geo"), AXISYM_CASES)
def test_axisymmetric_kernel_matches_oracle(cls, fields, geo):
    rng = np.random.default_rng(3)
    l0, l1, r0, r1 = geo
    wall = make(cls, axis_point=ORIGIN, axis=AXIS, **fields)
    e = np.array(AXIS) / np.linalg.norm(AXIS)
    u = np.cross(e, [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(e, u)
    # spheres around the wall, inside and a little outside, beyond the ends too
    lo = -1.0 if math.isinf(l0) else l0
    hi = 1.0 if math.isinf(l1) else l1
    t = rng.uniform(lo - 0.3, hi + 0.3, 500)
    rho = max(r0, r1) * np.sqrt(rng.uniform(0.0, 1.2, 500))
    phi = rng.uniform(0.0, 2 * np.pi, 500)
    pos = (np.array(ORIGIN) + t[:, None] * e + (rho * np.cos(phi))[:, None] * u
           + (rho * np.sin(phi))[:, None] * v)
    radius = rng.uniform(0.05, 0.35, 500)
    got = detect(wall, pos, radius)
    want = as_contacts(axisym_oracle(ORIGIN, AXIS, l0, l1, r0, r1, fields.get("bottom", False),
                                     fields.get("top", False), pos, radius), wall)
    assert len(got["particle"]) > 100
    assert_same_contacts(got, want)


def test_cone_closest_point_matches_numerical_minimisation():
    rng = np.random.default_rng(4)
    wall = make(ConeWall, axis_point=ORIGIN, axis=AXIS, radius_min=0.2, radius_max=1.0,
                length_min=0.0, length_max=1.0)
    e = np.array(AXIS) / np.linalg.norm(AXIS)
    u = np.cross(e, [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(e, u)

    def surface(x):
        t, phi = x
        return np.array(ORIGIN) + t * e + (0.2 + 0.8 * t) * (np.cos(phi) * u
                                                             + np.sin(phi) * v)

    def dist2(x, c):
        # squared distance from c to the surface point (t, phi) and its gradient
        t, phi = x
        diff = surface(x) - c
        d_t = e + 0.8 * (np.cos(phi) * u + np.sin(phi) * v)
        d_phi = (0.2 + 0.8 * t) * (-np.sin(phi) * u + np.cos(phi) * v)
        return float(diff @ diff), np.array([2 * diff @ d_t, 2 * diff @ d_phi])

    # spheres inside, near the slanted wall, away from the ends
    t = rng.uniform(0.3, 0.7, 40)
    frac = rng.uniform(0.7, 0.98, 40)
    phi = rng.uniform(0.0, 2 * np.pi, 40)
    pos = (np.array(ORIGIN) + t[:, None] * e + (frac * (0.2 + 0.8 * t))[:, None]
           * (np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * v))
    radius = np.full(40, 0.3)
    got = detect(wall, pos, radius)
    np.testing.assert_array_equal(got["particle"], np.arange(40))
    radial_error = []
    for k, c in enumerate(pos):
        res = minimize(dist2, x0=[t[k], phi[k]], args=(c,), jac=True, method="BFGS",
                       options={"gtol": 1e-14})
        q = surface(res.x)
        # BFGS converges on the gradient, giving the point to ~1e-12 m; 1e-10 is far
        # below the centimetres by which the radial-distance point would be off
        np.testing.assert_allclose(got["point"][k], q, atol=1e-10)
        np.testing.assert_allclose(got["overlap"][k], radius[k] - np.linalg.norm(c - q),
                                   atol=1e-10)
        np.testing.assert_allclose(got["normal"][k], (c - q) / np.linalg.norm(c - q),
                                   atol=1e-8)  # a direction: 1e-10 m over ~0.05 m
        radial_error.append(np.linalg.norm(surface((t[k], phi[k])) - q))
    assert min(radial_error) > 1e-3  # the test can tell the two apart


def test_capped_rim_gives_one_contact():
    # a sphere just outside the open end of a cylinder touches only the rim circle ...
    wall = make(CylinderWall, axis_point=(0, 0, 0), axis=(0, 0, 1), radius=1.0,
                length_min=0.0, length_max=1.0)
    c = np.array([[0.95, 0.0, 1.05]])
    got = detect(wall, c, np.array([0.1]))
    np.testing.assert_allclose(got["point"], [[1.0, 0.0, 1.0]], atol=TOL)
    np.testing.assert_allclose(got["normal"], [[-1 / math.sqrt(2), 0, 1 / math.sqrt(2)]],
                               atol=TOL)
    # ... and just outside a capped rim, the cap and the lateral surface share that point:
    # one contact, not two
    wall = make(CylinderWall, axis_point=(0, 0, 0), axis=(0, 0, 1), radius=1.0,
                length_min=0.0, length_max=1.0, top=True)
    got = detect(wall, np.array([[1.05, 0.0, 1.05]]), np.array([0.1]))
    assert len(got["particle"]) == 1
    np.testing.assert_allclose(got["point"], [[1.0, 0.0, 1.0]], atol=TOL)


# ----------------------------------------------------------------------------- mesh

def mesh_wall(tmp_path: Path, tris: np.ndarray, name: str = "m.stl", binary: bool = True,
              **fields) -> MeshWall:
    path = tmp_path / name
    (write_binary_stl if binary else write_ascii_stl)(path, tris)
    return make(MeshWall, study_dir=tmp_path, path=name, **fields)


@pytest.mark.parametrize("k", [1, 4])
def test_flat_mesh_gives_the_plane_contacts(tmp_path, k):
    # k = 4 has fans of triangles: a far triangle's closest point can lie on a middle
    # triangle that is itself dropped (not on the one taken), which a rule checking only
    # taken triangles would let through as a ghost
    wall = mesh_wall(tmp_path, square_mesh(k), binary=False)
    plane = make(PlaneWall, point=(0, 0, 0), normal=(0, 0, 1))
    rng = np.random.default_rng(5)
    grid = np.linspace(0.0, 2.0, k + 1)
    inner = grid[1:-1] if k > 1 else np.array([1.0])
    cell = 2.0 / k
    corner = grid[rng.integers(0, k, (30, 2))]
    f = rng.uniform(0.0, 1.0, (30, 1))
    xy = np.concatenate([
        rng.uniform(0.1, 1.9, (60, 2)),                                     # face interiors
        np.column_stack([rng.choice(inner, 30), rng.uniform(0.1, 1.9, 30)]),  # grid lines
        np.column_stack([rng.uniform(0.1, 1.9, 30), rng.choice(inner, 30)]),
        corner + f * cell,                                                  # diagonals
        [(x, y) for x in grid for y in grid],                               # all vertices
    ])
    pos = np.column_stack([xy, rng.uniform(0.01, 0.3, len(xy))])
    radius = rng.uniform(0.1, 0.4, len(xy))
    got = detect(wall, pos, radius)
    want = detect(plane, pos, radius)
    assert len(want["particle"]) > 0.5 * len(xy)
    assert_same_contacts(got, want, fields=("particle", "normal", "overlap", "point"))


def test_convex_edge_and_vertex_give_one_contact(tmp_path):
    wall = mesh_wall(tmp_path, cube_mesh())
    r = 0.2
    d = 0.1  # distance of the centre from the edge / vertex
    # beyond the edge x = 1, z = 1 (between the +x and +z faces), at several y along it
    for y in (0.5, 0.3, 0.7):
        c = np.array([[1 + d / math.sqrt(2), y, 1 + d / math.sqrt(2)]])
        got = detect(wall, c, np.array([r]))
        assert len(got["particle"]) == 1
        np.testing.assert_allclose(got["point"], [[1.0, y, 1.0]], atol=TOL)
        np.testing.assert_allclose(got["overlap"], [r - d], atol=TOL)
        np.testing.assert_allclose(got["normal"], [[2**-0.5, 0, 2**-0.5]], atol=TOL)
    # beyond the vertex (1, 1, 1), shared by six triangles
    c = np.array([[1 + d / math.sqrt(3)] * 3])
    got = detect(wall, c, np.array([r]))
    assert len(got["particle"]) == 1
    np.testing.assert_allclose(got["point"], [[1.0, 1.0, 1.0]], atol=TOL)
    # over the +z face near the edge: the face contact only, no ghost from the +x face
    got = detect(wall, np.array([[0.95, 0.5, 1.1]]), np.array([r]))
    assert len(got["particle"]) == 1
    np.testing.assert_allclose(got["point"], [[0.95, 0.5, 1.0]], atol=TOL)
    np.testing.assert_allclose(got["normal"], [[0.0, 0.0, 1.0]], atol=TOL)
    # inside the cube the faces meet in concave corners: one contact per face touched
    got = detect(wall, np.array([[0.9, 0.5, 0.9]]), np.array([r]))
    assert len(got["particle"]) == 2


def test_mesh_kernel_matches_brute_force_oracle(tmp_path):
    rng = np.random.default_rng(6)
    # a bumpy height field of 2 * 6 * 6 triangles ...
    k = 6
    x = np.linspace(0.0, 1.5, k + 1)
    z = rng.uniform(0.0, 0.25, (k + 1, k + 1))

    def v(i, j):
        return (x[i], x[j], z[i, j])

    field = [(v(i, j), v(i + 1, j), v(i + 1, j + 1)) for i in range(k) for j in range(k)]
    field += [(v(i, j), v(i + 1, j + 1), v(i, j + 1)) for i in range(k) for j in range(k)]
    # ... and a turned cube beside it
    cube = (cube_mesh(-0.3, 0.3) @ rigid(rng).T) + [2.3, 0.7, 0.2]
    tris = np.concatenate([np.array(field), cube])
    wall = mesh_wall(tmp_path, tris.astype(np.float32).astype(np.float64))
    tris = read_stl(tmp_path / "m.stl")
    pos = rng.uniform([-0.2, -0.2, -0.3], [2.8, 1.7, 0.6], (500, 3))
    radius = rng.uniform(0.03, 0.2, 500)
    got = detect(wall, pos, radius)
    assert np.prod(wall._grid[2]) > 1  # the grid is really used
    assert len(got["particle"]) > 100
    assert_same_contacts(got, as_contacts(mesh_oracle(tris, pos, radius), wall))


def test_mesh_grid_cell_size_does_not_change_contacts(tmp_path, monkeypatch):
    rng = np.random.default_rng(7)
    wall = mesh_wall(tmp_path, square_mesh(8) @ rigid(rng).T)
    pos = rng.uniform(-1.5, 1.5, (300, 3))
    radius = rng.uniform(0.05, 0.3, 300)
    coarse = detect(wall, pos, radius)  # cells of at least two diameters
    assert wall._grid_cell >= 4 * radius.max()
    # cells much smaller than the particles: each particle spans many cells
    wall._build_grid(0.05)
    assert np.prod(wall._grid[2]) > 100
    monkeypatch.setattr(wall, "_ensure_grid", lambda radius_max: wall._grid)
    fine = detect(wall, pos, radius)
    assert len(fine["particle"]) > 10
    # the same arithmetic per triangle whatever the cells: bit-for-bit equal
    assert_same_contacts(fine, coarse, tol=0.0)


def test_binary_and_ascii_stl_load_identically(tmp_path):
    # coordinates exact in float32, so the binary file holds them without rounding
    tris = cube_mesh(-0.75, 1.25) + [0.5, -0.25, 2.0]
    a = read_stl(write_ascii_stl(tmp_path / "a.stl", tris))
    b = read_stl(write_binary_stl(tmp_path / "b.stl", tris))
    # a binary file whose header starts with "solid" is still read as binary
    c = read_stl(write_binary_stl(tmp_path / "c.stl", tris, header=b"solid trap"))
    np.testing.assert_array_equal(a, tris)
    np.testing.assert_array_equal(b, tris)
    np.testing.assert_array_equal(c, tris)
    pos = np.random.default_rng(8).uniform(-1.5, 3.0, (200, 3))
    radius = np.full(200, 0.3)
    wa = make(MeshWall, study_dir=tmp_path, path="a.stl")
    wb = make(MeshWall, study_dir=tmp_path, path=str(tmp_path / "b.stl"))  # absolute
    # identical triangles in, identical arithmetic: bit-for-bit equal
    assert_same_contacts(detect(wa, pos, radius), detect(wb, pos, radius), tol=0.0)


def test_mesh_scale_and_offset(tmp_path):
    wall = mesh_wall(tmp_path, cube_mesh(), scale=2.0, offset=(1.0, 0.0, -1.0))
    lo, hi = wall.bounds()
    np.testing.assert_allclose(lo, [1.0, 0.0, -1.0], atol=TOL)
    np.testing.assert_allclose(hi, [3.0, 2.0, 1.0], atol=TOL)
    assert wall.n_primitives == 12


def test_missing_and_malformed_stl(tmp_path):
    with pytest.raises(FileNotFoundError, match="nothere.stl"):
        make(MeshWall, study_dir=tmp_path, path="nothere.stl")
    bad = tmp_path / "bad.stl"
    write_ascii_stl(bad, cube_mesh())
    text = bad.read_text().splitlines()
    del text[5]  # the third vertex of the first facet
    bad.write_text("\n".join(text))
    with pytest.raises(ValueError, match=r"bad\.stl.*line 6: expected 'vertex'"):
        make(MeshWall, study_dir=tmp_path, path="bad.stl")
    bad.write_text("solid x\n facet normal 0 0 1\n outer loop\n vertex 0 0 zero\n")
    with pytest.raises(ValueError, match="three numbers after 'vertex'"):
        read_stl(bad)
    bad.write_bytes(b"\x00\x01garbage" * 20)
    with pytest.raises(ValueError, match=r"bad\.stl.*is not an STL file"):
        read_stl(bad)
    bad.write_bytes(b"")
    with pytest.raises(ValueError, match="is not an STL file"):
        read_stl(bad)
    write_binary_stl(bad, cube_mesh())
    bad.write_bytes(bad.read_bytes()[:-10])  # truncated
    with pytest.raises(ValueError, match="does not match the triangle count"):
        read_stl(bad)
    bad.write_text("solid empty\nendsolid empty\n")
    with pytest.raises(ValueError, match="contains no triangles"):
        read_stl(bad)
    write_binary_stl(bad, np.full((1, 3, 3), np.nan))
    with pytest.raises(ValueError, match="non-finite"):
        read_stl(bad)


def test_degenerate_triangles_are_skipped_but_keep_their_ids(tmp_path):
    tris = np.concatenate([[[(0, 0, 0), (1, 0, 0), (2, 0, 0)]], square_mesh(1)])
    wall = mesh_wall(tmp_path, tris)
    got = detect(wall, np.array([[0.5, 0.2, 0.1]]), np.array([0.2]))
    np.testing.assert_array_equal(got["primitive"], [10 + 1])
    assert wall.n_primitives == 3


# ----------------------------------------------------------------------------- all walls

def all_walls(tmp_path: Path) -> list:
    return [
        make(PlaneWall, point=(0, 0, 0), normal=(0, 0, 1)),
        make(BoxWall, lower=(0, 0, 0), upper=(1, 1, 1)),
        make(CylinderWall, axis_point=(0.5, 0.5, 0), axis=(0, 0, 1), radius=0.5,
             length_min=0.0, length_max=1.0, bottom=True, top=True),
        make(ConeWall, axis_point=(0.5, 0.5, 0), axis=(0, 0, 1), radius_min=0.3,
             radius_max=0.6, length_min=0.0, length_max=1.0, bottom=True),
        mesh_wall(tmp_path, cube_mesh()),
    ]


def test_buffer_overflow_counts_then_refills(tmp_path):
    rng = np.random.default_rng(9)
    pos = rng.uniform(0.0, 1.0, (200, 3))
    radius = np.full(200, 0.25)
    for wall in all_walls(tmp_path):
        full = detect(wall, pos, radius)
        assert len(full["particle"]) > 4
        contacts = WallContacts(4)
        contacts.count = 1  # as if an earlier wall had written one contact
        needed = wall.detect(200, pos, radius, contacts)
        assert needed == 1 + len(full["particle"])
        assert contacts.count == 1  # left for the caller to grow and retry
        contacts.allocate(needed)
        assert wall.detect(200, pos, radius, contacts) == needed
        assert contacts.count == needed
        again = {f: getattr(contacts, f)[1:needed] for f in FIELDS}
        # the same kernel on the same input: bit-for-bit equal
        assert_same_contacts(again, full, tol=0.0)


def test_contacts_are_in_particle_then_primitive_order(tmp_path):
    rng = np.random.default_rng(10)
    pos = rng.uniform(0.0, 1.0, (300, 3))
    for wall in all_walls(tmp_path):
        got = detect(wall, pos, np.full(300, 0.3))
        key = got["particle"] * 1000 + got["primitive"]
        assert np.all(np.diff(key) > 0), type(wall).__name__
        assert np.all(got["wall"] == 3) and np.all(got["material"] == 2)
        np.testing.assert_allclose(np.linalg.norm(got["normal"], axis=1), 1.0, atol=TOL)


def test_non_finite_particle_does_not_crash(tmp_path):
    # NaN must never reach the mesh grid's cell indices (numba does not bound-check)
    pos = np.array([[np.nan, 0.5, 0.5], [0.5, np.inf, 0.5], [0.5, 0.5, 0.05]])
    for wall in all_walls(tmp_path):
        got = detect(wall, pos, np.full(3, 0.1))
        assert 0 not in got["particle"], type(wall).__name__
        assert 2 in got["particle"], type(wall).__name__
    assert np.isnan(all_walls(tmp_path)[-1].signed_distance(pos[:1])).all()


def test_wall_velocity_from_motion(tmp_path):
    rng = np.random.default_rng(11)
    pos = rng.uniform(0.0, 1.0, (100, 3))
    v, w, o = np.array([0.1, -0.2, 0.3]), np.array([1.0, 2.0, -0.5]), np.array([0.5, 0, 1])
    for wall in all_walls(tmp_path):
        wall.motion[:] = np.concatenate([v, w, o])
        got = detect(wall, pos, np.full(100, 0.3))
        assert len(got["particle"]) > 0
        want = v + np.cross(w, got["point"] - o)
        np.testing.assert_allclose(got["wall_vel"], want, atol=TOL)
        # omega is copied, not computed: exact
        np.testing.assert_allclose(got["wall_omega"], np.tile(w, (len(want), 1)), atol=0)


def test_move_is_a_rigid_motion_of_the_contacts(tmp_path):
    rng = np.random.default_rng(12)
    pos = rng.uniform(-0.2, 1.2, (300, 3))
    radius = rng.uniform(0.05, 0.3, 300)
    rot, o, d = rigid(rng), np.array([0.3, 0.1, -0.2]), np.array([1.0, -2.0, 0.5])
    for wall in all_walls(tmp_path):
        before = detect(wall, pos, radius)
        wall.move(d, rot, o)
        after = detect(wall, (pos - o) @ rot.T + o + d, radius)
        want = dict(before)
        want["normal"] = before["normal"] @ rot.T
        want["point"] = (before["point"] - o) @ rot.T + o + d
        # coordinates grow to O(2) m through the motion: round-off stays ~1e-15
        assert_same_contacts(after, want, fields=("particle", "primitive", "normal",
                                                  "overlap", "point"))
        # moving back restores the original contacts
        wall.move(-d, rot.T, o + d)
        assert_same_contacts(detect(wall, pos, radius), before,
                             fields=("particle", "primitive", "normal", "overlap", "point"))
    with pytest.raises(ValueError, match="rotation"):
        all_walls(tmp_path)[0].move(np.zeros(3), 2 * np.eye(3))


def test_signed_distance(tmp_path):
    plane, box, cyl, cone, mesh = all_walls(tmp_path)
    p = np.array([[0.5, 0.5, 0.5], [0.5, 0.5, -0.25], [0.9, 0.5, 0.2], [2.0, 0.5, 0.5],
                  [0.5, 0.5, 1.5]])
    np.testing.assert_allclose(plane.signed_distance(p), [0.5, -0.25, 0.2, 0.5, 1.5], atol=TOL)
    np.testing.assert_allclose(box.signed_distance(p), [0.5, -0.25, 0.1, -1.0, -0.5],
                               atol=TOL)
    # open at the top: above the rim is free space, the distance to the nearest rim edge
    # (inside the footprint, 0.5 m up and 0.5 m in: hypot) or corner
    open_box = make(BoxWall, lower=(0, 0, 0), upper=(1, 1, 1), open_top=True)
    q = np.concatenate([p, [[1.2, 0.5, 1.1], [1.2, 1.3, 1.4], [0.5, 0.1, 1.0 + 1e-9]]])
    np.testing.assert_allclose(open_box.signed_distance(q),
                               [0.5, -0.25, 0.1, -1.0, math.hypot(0.5, 0.5),
                                math.hypot(0.2, 0.1), math.sqrt(0.2**2 + 0.3**2 + 0.4**2),
                                0.1], atol=1e-8)
    np.testing.assert_allclose(cyl.signed_distance(p), [0.5, -0.25, 0.1, -1.0, -0.5],
                               atol=TOL)
    # cone: radius 0.3 + 0.3 t; perpendicular distance to the slanted generator
    s = 1 / math.sqrt(1 + 0.3**2)
    want = [min(0.5, (0.3 + 0.15) * s), -0.25, (0.3 + 0.06 - 0.4) * s,
            -(1.5 - 0.45) * s, 0.0]
    want[4] = math.hypot(0.5, 0.6)  # above the open top: free space, distance to the rim
    np.testing.assert_allclose(cone.signed_distance(p), want, atol=TOL)
    # mesh: unsigned distance, checked against brute force on random points near and far
    rng = np.random.default_rng(13)
    q = np.concatenate([rng.uniform(-0.5, 1.5, (200, 3)), rng.uniform(-20, 20, (20, 3))])
    tris = read_stl(tmp_path / "m.stl")
    want = [min(np.linalg.norm(x - triangle_closest(t, x)) for t in tris) for x in q]
    # far points have |x| ~ 20 m: round-off grows with it, hence 20 x the usual TOL
    np.testing.assert_allclose(mesh.signed_distance(q), want, atol=TOL * 20)


@pytest.mark.parametrize(("cls", "fields", "geo"), AXISYM_CASES)
def test_axisymmetric_signed_distance_matches_oracle(cls, fields, geo):
    rng = np.random.default_rng(14)
    l0, l1, r0, r1 = geo
    bottom, top = fields.get("bottom", False), fields.get("top", False)
    wall = make(cls, axis_point=ORIGIN, axis=AXIS, **fields)
    e = np.array(AXIS) / np.linalg.norm(AXIS)
    lo = -1.0 if math.isinf(l0) else l0
    hi = 1.0 if math.isinf(l1) else l1
    pts = np.array(ORIGIN) + rng.uniform(-1.5, 1.5, (400, 3)) * [1, 1, 0] + \
        rng.uniform(lo - 0.5, hi + 0.5, 400)[:, None] * e
    want = []
    for x in pts:
        v = x - ORIGIN
        t = float(v @ e)
        rho = float(np.linalg.norm(v - t * e))
        mer = np.array([t, rho])
        # distance to the finite lateral surface and to the caps, from the meridian plane
        if math.isinf(l0) or math.isinf(l1):
            dists = [math.hypot(max(l0 - t, t - l1, 0.0), rho - r0)]
        else:
            q2, _ = segment_closest_2d(mer, np.array([l0, r0]), np.array([l1, r1]))
            dists = [float(np.linalg.norm(mer - q2))]
        for on, end, r_end in ((bottom, l0, r0), (top, l1, r1)):
            if on:
                dists.append(math.hypot(t - end, max(rho - r_end, 0.0)))
        # the particle side: inside the lateral surface within its length, and beyond an
        # end only when that end is open
        if t < l0:
            inside = not bottom
        elif t > l1:
            inside = not top
        else:
            inside = rho <= r0 + (0.0 if r0 == r1 else (r1 - r0) * (t - l0) / (l1 - l0))
        want.append(min(dists) if inside else -min(dists))
    np.testing.assert_allclose(wall.signed_distance(pts), want, atol=TOL)


def test_bounds(tmp_path):
    plane, box, cyl, cone, mesh = all_walls(tmp_path)
    assert plane.bounds() is None
    assert make(CylinderWall, axis_point=(0, 0, 0), axis=(0, 0, 1), radius=1.0).bounds() is None
    assert make(CylinderWall, axis_point=(0, 0, 0), axis=(0, 0, 1), radius=1.0,
                length_min=0.0).bounds() is None
    for wall, lo, hi in ((box, 0, 1), (cyl, 0, 1), (mesh, 0, 1)):
        np.testing.assert_allclose(wall.bounds(), [[lo] * 3, [hi] * 3], atol=TOL)
    np.testing.assert_allclose(cone.bounds(), [[-0.1, -0.1, 0.0], [1.1, 1.1, 1.0]], atol=TOL)
    # a tilted frustum: compare with the extremes of many rim points
    wall = make(ConeWall, axis_point=ORIGIN, axis=AXIS, radius_min=0.2, radius_max=1.0,
                length_min=-0.5, length_max=1.0)
    e = np.array(AXIS) / np.linalg.norm(AXIS)
    u = np.cross(e, [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(e, u)
    phi = np.linspace(0, 2 * np.pi, 200_001)
    rims = np.concatenate([np.array(ORIGIN) + t * e + rr * (np.outer(np.cos(phi), u)
                                                             + np.outer(np.sin(phi), v))
                           for t, rr in ((-0.5, 0.2), (1.0, 1.0))])
    # 2e5 samples round a unit circle miss an extreme by at most ~(pi/2e5)^2 / 2 ~ 1e-10
    np.testing.assert_allclose(wall.bounds(), [rims.min(axis=0), rims.max(axis=0)],
                               atol=1e-9)


def test_ball_on_axis_and_centre_on_mesh(tmp_path):
    # on the axis every meridian is as close: one contact, unit normal, on the surface
    wall = make(CylinderWall, axis_point=(0, 0, 0), axis=(0, 0, 1), radius=0.5)
    got = detect(wall, np.array([[0.0, 0.0, 0.0]]), np.array([0.6]))
    assert len(got["particle"]) == 1
    np.testing.assert_allclose(np.linalg.norm(got["point"][0]), 0.5, atol=TOL)
    np.testing.assert_allclose(got["overlap"], [0.1], atol=TOL)
    # a centre exactly on the mesh: the face normal, overlap = radius
    mesh = mesh_wall(tmp_path, square_mesh(1))
    got = detect(mesh, np.array([[0.5, 0.3, 0.0]]), np.array([0.1]))
    np.testing.assert_allclose(np.abs(got["normal"]), [[0, 0, 1]], atol=TOL)
    np.testing.assert_allclose(got["overlap"], [0.1], atol=TOL)


# ----------------------------------------------------------------------------- configs

@pytest.mark.parametrize(("cls", "fields", "message"), [
    (PlaneWall, dict(point=(0, 0, 0), normal=(0, 0, 0)), r"normal is not a valid direction"),
    (PlaneWall, dict(point=(0, float("nan"), 0), normal=(0, 0, 1)), r"point is not a finite"),
    (PlaneWall, dict(point=(0, 0), normal=(0, 0, 1)), r"point"),
    (PlaneWall, dict(point=(0, 0, 0), normal=(0, 0, 1), colour="red"), r"colour"),
    (BoxWall, dict(lower=(0, 0, 0), upper=(1, 0, 1)), r"upper is not above lower.*\[1"),
    (CylinderWall, dict(axis_point=(0, 0, 0), axis=(0, 0, 1), radius=-1.0),
     r"radius is not a positive finite number: got -1\.0"),
    (CylinderWall, dict(axis_point=(0, 0, 0), axis=(0, 0, 1), radius=float("inf")),
     r"radius is not a positive"),
    (CylinderWall, dict(axis_point=(0, 0, 0), axis=(0, 0, 1), radius=1.0, length_min=1.0,
                        length_max=1.0), r"length_max is not greater than length_min"),
    (CylinderWall, dict(axis_point=(0, 0, 0), axis=(0, 0, 1), radius=1.0, top=True),
     r"top is not possible on an infinite end"),
    (CylinderWall, dict(axis_point=(0, 0, 0), axis=(0, 0, 0), radius=1.0),
     r"axis is not a valid direction"),
    (ConeWall, dict(axis_point=(0, 0, 0), axis=(0, 0, 1), radius_min=-0.1, radius_max=1.0,
                    length_min=0.0, length_max=1.0), r"radius_min is not a finite number >= 0"),
    (ConeWall, dict(axis_point=(0, 0, 0), axis=(0, 0, 1), radius_min=0.0, radius_max=0.0,
                    length_min=0.0, length_max=1.0), r"both 0"),
    (ConeWall, dict(axis_point=(0, 0, 0), axis=(0, 0, 1), radius_min=0.5, radius_max=1.0,
                    length_min=2.0, length_max=1.0), r"length_max is not greater"),
    (ConeWall, dict(axis_point=(0, 0, 0), axis=(0, 0, 1), radius_min=0.5, radius_max=1.0,
                    length_min=float("-inf"), length_max=1.0), r"length_min is not a finite"),
    (ConeWall, dict(axis_point=(0, 0, 0), axis=(0, 0, 1), radius_min=0.5, radius_max=0.0,
                    length_min=0.0, length_max=1.0, top=True), r"top is not possible"),
    (MeshWall, dict(path="a.stl", scale=0.0), r"scale is not a positive finite number"),
    (MeshWall, dict(path=" "), r"path is not valid"),
])
def test_config_validation(cls, fields, message):
    with pytest.raises(ValidationError, match=message):
        cls.Config(name="w", material="steel", **fields)


def test_config_normalises_and_accepts_infinite_cylinder_ends():
    cfg = PlaneWall.Config(name="w", material="m", point=(0, 0, 0), normal=(0, 3, 4))
    assert cfg.normal == pytest.approx((0, 0.6, 0.8), abs=1e-15)
    cfg = CylinderWall.Config(name="w", material="m", axis_point=(0, 0, 0), axis=(0, 0, 1),
                              radius=1.0, length_min=float("-inf"), length_max=float("inf"))
    assert cfg.length_min is None and cfg.length_max is None
    assert CylinderWall.type_name() == "cylinder"
