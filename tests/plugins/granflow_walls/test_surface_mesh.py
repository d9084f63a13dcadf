"""Wall.surface_mesh of the built-in walls (plugins/granflow_walls/surfaces.py).

Each surface is checked against the geometry itself: every vertex lies on the wall
(``signed_distance`` 0 to round-off, 1e-12 m for O(0.1 m) walls), every triangle's
right-hand normal points to the side the particles belong on (a point just off the
triangle's centroid along it is inside), and the area is the analytic one: exact for
flat faces (1e-12 relative), for a faceted surface of revolution the exact area of the
facets (1e-12) and the smooth surface's to within the faceting error ((2 pi/n)^2 / 6
for the caps, the larger).
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

import numpy as np
import pytest

from granflow_walls import BoxWall, ConeWall, CylinderWall, MeshWall, PlaneWall
from granflow_walls.surfaces import SEGMENTS

TOL = 1e-12


def make(cls, **fields):
    return cls(cls.Config(name="w", material="steel", **fields), Path("."))


def rotation(axis, angle: float) -> np.ndarray:
    """Rodrigues' rotation matrix about the unit ``axis``."""
    x, y, z = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def area(vertices: np.ndarray, triangles: np.ndarray) -> float:
    t = vertices[triangles]
    return 0.5 * float(np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]),
                                      axis=1).sum())


def check_on_wall_and_facing(wall, vertices, triangles, eps: float = 1e-6) -> None:
    """Vertices on the surface; each triangle's normal towards the particle side."""
    assert np.abs(wall.signed_distance(vertices)).max() < TOL
    t = vertices[triangles]
    normal = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    probe = t.mean(axis=1) + eps * normal
    assert (wall.signed_distance(probe) > 0.5 * eps).all()


def test_box_faces_area_sides_and_open_top() -> None:
    lo, hi = np.array([0.0, -0.1, 0.2]), np.array([0.3, 0.1, 0.7])
    a, b, c = hi - lo
    closed = make(BoxWall, lower=tuple(lo), upper=tuple(hi))
    v, t = closed.surface_mesh()
    assert t.shape == (12, 3)
    assert area(v, t) == pytest.approx(2 * (a * b + b * c + c * a), rel=TOL)
    check_on_wall_and_facing(closed, v, t)
    open_top = make(BoxWall, lower=tuple(lo), upper=tuple(hi), open_top=True)
    v, t = open_top.surface_mesh()
    assert t.shape == (10, 3)
    assert area(v, t) == pytest.approx(2 * (a * b + b * c + c * a) - a * b, rel=TOL)
    assert v[t][..., 2].max() == pytest.approx(hi[2])  # the side faces reach the top
    check_on_wall_and_facing(open_top, v, t)


def test_box_surface_follows_a_rigid_move() -> None:
    box = make(BoxWall, lower=(0.0, 0.0, 0.0), upper=(0.2, 0.1, 0.3), open_top=True)
    v0, t0 = box.surface_mesh()
    rot, origin, d = rotation([1, 2, 3], 0.7), np.array([0.1, 0.0, 0.1]), np.array(
        [0.05, -0.02, 0.3])
    box.move(d, rot, origin)
    v1, t1 = box.surface_mesh()
    np.testing.assert_array_equal(t0, t1)
    np.testing.assert_allclose(v1, (v0 - origin) @ rot.T + origin + d, atol=TOL)
    check_on_wall_and_facing(box, v1, t1)


def test_plane_patch_spans_the_domain() -> None:
    normal = np.array([0.0, 0.3, 1.0]) / np.linalg.norm([0.0, 0.3, 1.0])
    plane = make(PlaneWall, point=(0.0, 0.0, 0.05), normal=tuple(normal))
    assert plane.surface_mesh() is None  # an infinite plane has no size of its own
    lo, hi = np.array([-0.1, -0.2, 0.0]), np.array([0.3, 0.2, 0.4])
    v, t = plane.surface_mesh((lo, hi))
    check_on_wall_and_facing(plane, v, t)
    diagonal = float(np.linalg.norm(hi - lo))
    assert area(v, t) == pytest.approx(diagonal**2, rel=TOL)  # a square as wide as it
    # every domain corner's foot on the plane lies inside the patch
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])])
    feet = corners - ((corners - plane._points[0]) @ normal)[:, None] * normal
    centre = v.mean(axis=0)
    edge = v[1] - v[0]
    u = edge / np.linalg.norm(edge)
    w = np.cross(normal, u)
    half = 0.5 * np.linalg.norm(edge)
    assert (np.abs((feet - centre) @ u) <= half).all()
    assert (np.abs((feet - centre) @ w) <= half).all()


def faceted_frustum_area(r0: float, r1: float, length: float, n: int) -> float:
    """Lateral area of the n-facet frustum whose corners lie on the circles r0, r1: n
    trapezoids with parallel sides 2 r sin(pi/n) at apothems r cos(pi/n)."""
    c0, c1 = 2 * r0 * math.sin(math.pi / n), 2 * r1 * math.sin(math.pi / n)
    slant = math.hypot(length, (r1 - r0) * math.cos(math.pi / n))
    return n * 0.5 * (c0 + c1) * slant


def polygon_area(r: float, n: int) -> float:
    return 0.5 * n * r * r * math.sin(2 * math.pi / n)


def test_cylinder_with_caps_area_and_sides() -> None:
    r, l0, l1 = 0.08, -0.1, 0.4
    axis = np.array([1.0, 1.0, 2.0]) / np.linalg.norm([1.0, 1.0, 2.0])
    wall = make(CylinderWall, axis_point=(0.1, 0.0, 0.0), axis=tuple(axis), radius=r,
                length_min=l0, length_max=l1, bottom=True, top=True)
    v, t = wall.surface_mesh()
    n = SEGMENTS
    exact = faceted_frustum_area(r, r, l1 - l0, n) + 2 * polygon_area(r, n)
    assert area(v, t) == pytest.approx(exact, rel=TOL)
    smooth = 2 * math.pi * r * (l1 - l0) + 2 * math.pi * r * r
    # faceting: sides sin(x)/x of the smooth area (x = pi/n), caps sin(2x)/(2x)
    assert area(v, t) == pytest.approx(smooth, rel=(2 * math.pi / n) ** 2 / 6)
    assert area(v, t) < smooth
    check_on_wall_and_facing(wall, v, t)


def test_cone_open_and_apex() -> None:
    wall = make(ConeWall, axis_point=(0.0, 0.0, 0.0), axis=(0.0, 0.0, 1.0), radius_min=0.02,
                radius_max=0.12, length_min=0.0, length_max=0.3, bottom=True)
    v, t = wall.surface_mesh()
    n = SEGMENTS
    exact = faceted_frustum_area(0.02, 0.12, 0.3, n) + polygon_area(0.02, n)
    assert area(v, t) == pytest.approx(exact, rel=TOL)
    check_on_wall_and_facing(wall, v, t)
    apex = make(ConeWall, axis_point=(0.0, 0.0, 0.0), axis=(0.0, 0.0, -1.0), radius_min=0.0,
                radius_max=0.1, length_min=0.0, length_max=0.2, top=True)
    v, t = apex.surface_mesh()
    tri = v[t]
    twice = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    assert twice.min() > 1e-6  # no degenerate triangle at the apex
    exact = faceted_frustum_area(0.0, 0.1, 0.2, n) + polygon_area(0.1, n)
    assert area(v, t) == pytest.approx(exact, rel=TOL)
    check_on_wall_and_facing(apex, v, t)


def test_infinite_cylinder_is_cut_at_the_domain() -> None:
    wall = make(CylinderWall, axis_point=(0.0, 0.0, 0.0), axis=(0.0, 0.0, 1.0), radius=0.05)
    assert wall.surface_mesh() is None
    v, t = wall.surface_mesh((np.array([-0.1, -0.1, 0.2]), np.array([0.1, 0.1, 0.5])))
    assert v[:, 2].min() == pytest.approx(0.2) and v[:, 2].max() == pytest.approx(0.5)
    assert area(v, t) == pytest.approx(faceted_frustum_area(0.05, 0.05, 0.3, SEGMENTS),
                                       rel=TOL)
    check_on_wall_and_facing(wall, v, t)
    half = make(CylinderWall, axis_point=(0.0, 0.0, 0.0), axis=(0.0, 0.0, 1.0), radius=0.05,
                length_min=0.3, bottom=True)
    v, t = half.surface_mesh((np.array([-0.1, -0.1, 0.0]), np.array([0.1, 0.1, 0.5])))
    assert v[:, 2].min() == pytest.approx(0.3) and v[:, 2].max() == pytest.approx(0.5)
    assert half.surface_mesh((np.array([-0.1, -0.1, 0.0]), np.array([0.1, 0.1, 0.2]))) is None


def test_mesh_wall_gives_its_triangles_where_it_is(tmp_path: Path) -> None:
    tris = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[1, 0, 0], [1, 1, 0], [0, 1, 0]]],
                    dtype=float)
    out = bytearray(b"binary".ljust(80, b" "))
    out += struct.pack("<I", len(tris))
    for tri in tris:
        out += struct.pack("<3f", 0.0, 0.0, 0.0)
        for vertex in tri:
            out += struct.pack("<3f", *vertex)
        out += struct.pack("<H", 0)
    (tmp_path / "plate.stl").write_bytes(bytes(out))
    wall = MeshWall(MeshWall.Config(name="m", material="steel", path="plate.stl",
                                    scale=0.1), tmp_path)
    v, t = wall.surface_mesh()
    np.testing.assert_allclose(v[t], tris * 0.1, atol=TOL)
    rot = rotation([0, 1, 0], 0.4)
    wall.move(np.array([0.0, 0.0, 0.2]), rot, np.zeros(3))
    v, t = wall.surface_mesh()
    np.testing.assert_allclose(v[t], tris * 0.1 @ rot.T + [0.0, 0.0, 0.2], atol=TOL)
    assert np.abs(wall.signed_distance(v)).max() < TOL
