"""The boundary plugin's walls: ``outlet_plane`` (a thin plate with openings) and
``sector`` (two half-planes through an axis, optional apex fillet).

Each kernel is checked against a plain-Python oracle written from the geometry alone
(closest point of the plate / of the sector boundary). Geometry is O(0.1-1) m, so
round-off is ~1e-16; a tolerance of 1e-12 leaves room for a different order of
operations but catches any formula error.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from granflow.interfaces import WallContacts
from granflow.plugin.registry import Registry
from granflow_boundaries import OutletPlaneWall, SectorWall, granflow_register

TOL = 1e-12  # see the module docstring


def make(cls, **fields):
    wall = cls(cls.Config(name="w", material="steel", **fields), Path("."))
    wall.index = 2
    wall.material_index = 1
    wall.primitive_offset = 5
    return wall


def detect(wall, pos, radius):
    contacts = WallContacts(4)  # small on purpose: the kernel must report what it needs
    n = len(radius)
    total = wall.detect(n, pos, radius, contacts)
    if total > contacts.capacity:
        contacts = WallContacts(total)
        total = wall.detect(n, pos, radius, contacts)
    assert total == contacts.count
    return {f: getattr(contacts, f)[:total].copy() for f in
            ("particle", "wall", "material", "primitive", "normal", "overlap", "point",
             "wall_vel")}


def test_registers_walls_and_operations():
    reg = Registry()
    granflow_register(reg)
    assert set(reg.plugins["wall"]) == {"outlet_plane", "sector"}
    assert set(reg.plugins["operation"]) == {
        "move_walls", "vibrate_walls", "servo_wall", "free_wall", "outlet", "remove_zone", "shrink",
        "charge_layers", "feed", "mass_balance"}


# ----------------------------------------------------------------------------- outlet plane

OPENINGS = [
    {"name": "square", "shape": "rectangle", "center": [0.0, 0.0], "size": [0.3, 0.2],
     "open": True},
    {"name": "round", "shape": "circle", "center": [0.5, 0.1], "radius": 0.08, "open": True},
    {"name": "shut", "shape": "circle", "center": [-0.5, 0.0], "radius": 0.1},
]


def tilted_plate():
    n = np.array([0.2, -0.3, 1.0])
    n /= np.linalg.norm(n)
    u = np.cross(n, [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    return make(OutletPlaneWall, point=[0.1, 0.2, 0.3], normal=n.tolist(), u_axis=u.tolist(),
                openings=OPENINGS)


def oracle_distance(wall, p):
    """Distance from p to the plate (solid part and rims), from the geometry."""
    rel = p - wall._point
    d = rel @ wall._normal
    u, v = rel @ wall._u, rel @ wall._v
    best = math.inf
    for k, o in enumerate(OPENINGS):
        if not wall.is_open[k]:
            continue
        cu, cv = o["center"]
        if o["shape"] == "circle":
            rho = math.hypot(u - cu, v - cv)
            if rho < o["radius"]:
                return math.hypot(o["radius"] - rho, d)
        else:
            a, b = o["size"][0] / 2, o["size"][1] / 2
            if abs(u - cu) < a and abs(v - cv) < b:
                gap = min(a - abs(u - cu), b - abs(v - cv))
                return math.hypot(gap, d)
    return min(best, abs(d))


def test_outlet_plane_contacts_match_the_geometry():
    wall = tilted_plate()
    rng = np.random.default_rng(4)
    k = 4000
    # in-plane points over the openings and the plate, heights within a radius
    uv = rng.uniform([-0.7, -0.3], [0.7, 0.3], (k, 2))
    h = rng.uniform(-0.06, 0.06, k)
    pos = (wall._point + uv[:, :1] * wall._u + uv[:, 1:] * wall._v + h[:, None] * wall._normal)
    radius = rng.uniform(0.02, 0.06, k)
    c = detect(wall, pos, radius)
    assert (c["wall"] == 2).all() and (c["material"] == 1).all()
    found = np.full(k, math.inf)
    for j in range(len(c["particle"])):
        i = c["particle"][j]
        # each contact: point at distance r - overlap along the normal, on the plate plane
        gap = radius[i] - c["overlap"][j]
        assert np.allclose(pos[i] - c["point"][j], gap * c["normal"][j], atol=TOL)
        assert abs((c["point"][j] - wall._point) @ wall._normal) < TOL
        assert abs(np.linalg.norm(c["normal"][j]) - 1.0) < TOL
        found[i] = min(found[i], gap)
    for i in range(k):
        dist = oracle_distance(wall, pos[i])
        if dist < radius[i]:
            assert abs(found[i] - dist) < TOL, (i, found[i], dist)
        else:
            assert found[i] == math.inf, (i, found[i], dist)


def test_closed_opening_is_plate_and_primitives_are_distinct():
    wall = make(OutletPlaneWall, point=[0, 0, 0], normal=[0, 0, 1], openings=[
        {"name": "h", "shape": "rectangle", "center": [0.0, 0.0], "size": [0.1, 0.1]}])
    pos = np.array([[0.0, 0.0, 0.004], [0.0, 0.0, -0.004], [0.046, 0.046, 0.0]])
    r = np.full(3, 0.005)
    c = detect(wall, pos, r)
    # closed: one plate contact each, pushed away from the plate on its own side
    assert list(c["primitive"]) == [5, 5, 5]
    assert np.allclose(c["normal"][:, 2], [1.0, -1.0, 1.0])
    assert np.allclose(c["overlap"], [0.001, 0.001, 0.005], atol=TOL)
    wall.set_open("h", True)
    c = detect(wall, pos, r)
    # open: the first two are in the middle of the hole (no contact); the third sits in
    # the corner and touches the +u and +v edges (primitives 5 + 1 + 0 and 5 + 1 + 2)
    assert list(c["particle"]) == [2, 2]
    assert sorted(c["primitive"]) == [6, 8]
    assert np.allclose(c["overlap"], 0.001, atol=TOL)


def test_circle_spanned_by_a_big_sphere_rests_on_two_rim_points():
    wall = make(OutletPlaneWall, point=[0, 0, 0], normal=[0, 0, 1], openings=[
        {"name": "h", "shape": "circle", "center": [0.0, 0.0], "radius": 0.01, "open": True}])
    c = detect(wall, np.array([[0.002, 0.0, 0.005]]), np.array([0.02]))
    assert sorted(c["primitive"]) == [6, 7]
    # nearest rim point (0.01, 0, 0), farthest (-0.01, 0, 0)
    pts = c["point"][np.argsort(c["primitive"])]
    assert np.allclose(pts, [[0.01, 0, 0], [-0.01, 0, 0]], atol=TOL)
    # both push the sphere up
    assert (c["normal"][:, 2] > 0).all()


def test_outlet_plane_moves_and_reports_wall_velocity():
    wall = make(OutletPlaneWall, point=[0, 0, 0], normal=[0, 0, 1], openings=[])
    rot = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    wall.move(np.array([0.0, 0.0, 0.5]), rot, np.array([1.0, 0.0, 0.0]))
    assert np.allclose(wall._point, [1.0, -1.0, 0.5], atol=TOL)
    assert np.allclose(wall._normal, [0, 0, 1], atol=TOL)
    assert np.allclose(wall._u, [0, 1, 0], atol=TOL)
    wall.motion[:] = [0.1, 0.0, 0.0, 0.0, 0.0, 2.0, 1.0, -1.0, 0.5]
    c = detect(wall, np.array([[1.0, 0.0, 0.504]]), np.array([0.005]))
    # v + w x (p - o) at p = (1, 0, 0.5): (0.1, 0, 0) + (0, 0, 2) x (0, 1, 0) = (-1.9, 0, 0)
    assert np.allclose(c["wall_vel"][0], [-1.9, 0.0, 0.0], atol=TOL)


def test_outflow_marking_matches_the_heights():
    """The outlet's every-step pass (``mark_outflow``) against its definition from the
    wall's own plane coordinates: a centre more than r + drop below the plate, on a
    tilted, moved plate (to round-off of the height: no sphere within 1e-12 m of it)."""
    from granflow_boundaries.outlet import mark_outflow

    rng = np.random.default_rng(8)
    wall = OutletPlaneWall(OutletPlaneWall.Config(
        type="outlet_plane", name="floor", material="steel", point=(0.1, -0.2, 0.3),
        normal=(0.2, 0.1, 0.9)), Path("."))
    wall.move(np.array([0.0, 0.05, -0.1]))
    pos = rng.uniform(-1.0, 1.0, (2000, 3))
    radius = rng.uniform(0.01, 0.2, 2000)
    drop = 0.05
    d, _, _ = wall.plane_coordinates(pos)
    want = d < -(radius + drop)
    assert np.abs(d + radius + drop).min() > 1e-12 and 100 < want.sum() < 1900
    mask = np.ones(2010, dtype=np.bool_)  # longer than n: only the first n are written
    count = mark_outflow(2000, pos, radius, wall.plate_point, wall.plate_normal, drop, mask)
    assert count == want.sum()
    np.testing.assert_array_equal(mask[:2000], want)
    assert mask[2000:].all()


def test_outlet_plane_config_errors():
    with pytest.raises(ValidationError, match="overlap"):
        OutletPlaneWall.Config(name="w", material="m", point=[0, 0, 0], normal=[0, 0, 1],
                               openings=[{"name": "a", "shape": "circle", "center": [0, 0],
                                          "radius": 0.1},
                                         {"name": "b", "shape": "rectangle",
                                          "center": [0.15, 0], "size": [0.2, 0.2]}])
    with pytest.raises(ValidationError, match="unique"):
        OutletPlaneWall.Config(name="w", material="m", point=[0, 0, 0], normal=[0, 0, 1],
                               openings=[{"name": "a", "shape": "circle", "center": [0, 0],
                                          "radius": 0.1},
                                         {"name": "a", "shape": "circle", "center": [1, 0],
                                          "radius": 0.1}])
    with pytest.raises(ValidationError, match="perpendicular"):
        OutletPlaneWall.Config(name="w", material="m", point=[0, 0, 0], normal=[0, 0, 1],
                               u_axis=[0, 1, 1])


# ----------------------------------------------------------------------------- sector

def sector_oracle(X, Y, half, apex):
    """Distance from (X, Y) (bisector frame) to the sector boundary: the two rays from
    the tangent points outward and the fillet arc between them (or the apex point)."""
    best = math.inf
    s_t = apex / math.tan(half) if apex > 0 else 0.0
    for sgn in (-1.0, 1.0):
        e = np.array([math.cos(half), sgn * math.sin(half)])
        s = max(np.dot([X, Y], e), s_t)  # closest point on the ray from s_t outward
        best = min(best, float(np.hypot(X - s * e[0], Y - s * e[1])))
    if apex > 0:
        c = np.array([apex / math.sin(half), 0.0])
        d = np.array([X, Y]) - c
        theta = math.atan2(d[1], d[0])
        if abs(theta) >= math.pi / 2 + half:  # within the arc's angular range
            best = min(best, abs(apex - float(np.hypot(*d))))
    return best


@pytest.mark.parametrize("angle,apex", [(45.0, 0.0), (45.0, 0.01), (120.0, 0.0),
                                        (120.0, 0.02)])
def test_sector_contacts_match_the_geometry(angle, apex):
    ref = np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0)
    wall = make(SectorWall, axis_point=[0.1, -0.2, 0.3], axis=[0, 0, 1],
                reference=ref.tolist(), start_angle=10.0, angle=angle, apex_radius=apex)
    half = math.radians(angle / 2)
    rng = np.random.default_rng(7)
    k = 3000
    # points inside the sector near the apex and the planes
    rho = rng.uniform(0.0, 0.12, k)
    phi = rng.uniform(-half, half, k)
    X, Y = rho * np.cos(phi), rho * np.sin(phi)
    z = rng.uniform(-1, 1, k)
    pos = (wall._a + X[:, None] * wall._b1 + Y[:, None] * wall._b2 + z[:, None] * wall._e)
    radius = rng.uniform(0.005, 0.03, k)
    c = detect(wall, pos, radius)
    found = np.full(k, math.inf)
    for j in range(len(c["particle"])):
        i = c["particle"][j]
        gap = radius[i] - c["overlap"][j]
        assert np.allclose(pos[i] - c["point"][j], gap * c["normal"][j], atol=TOL)
        found[i] = min(found[i], gap)
    sd = wall.signed_distance(pos)
    for i in range(k):
        # inside the solid corner (between the apex and the fillet) the oracle distance
        # is to the arc from outside; those centres are not in the particle domain
        dist = sector_oracle(X[i], Y[i], half, apex)
        if apex > 0 and np.hypot(X[i] - apex / math.sin(half), Y[i]) > apex and \
                X[i] * math.cos(half) - abs(Y[i]) * math.sin(half) < apex / math.tan(half):
            continue
        assert abs(sd[i] - dist) < TOL, (i, sd[i], dist)
        if dist < radius[i]:
            assert abs(found[i] - dist) < TOL, (i, found[i], dist)
        else:
            assert found[i] == math.inf


def test_sector_plane_azimuths():
    wall = make(SectorWall, angle=45.0, start_angle=0.0)
    # a particle just inside plane 1 (azimuth 0: y = 0+) and one near plane 2 (azimuth 45)
    p2 = np.array([math.cos(math.radians(45)), math.sin(math.radians(45)), 0.0])
    n2 = np.array([math.sin(math.radians(45)), -math.cos(math.radians(45)), 0.0])
    pos = np.array([[0.5, 0.001, 0.0], (0.5 * p2 + 0.001 * n2)])
    c = detect(wall, pos, np.full(2, 0.002))
    assert sorted(c["primitive"]) == [5, 6]
    by_prim = {int(p): c["normal"][j] for j, p in enumerate(c["primitive"])}
    assert np.allclose(by_prim[5], [0, 1, 0], atol=TOL)
    assert np.allclose(by_prim[6], n2, atol=TOL)


def test_sector_config_errors():
    with pytest.raises(ValidationError, match=r"not in \(0, 180\)"):
        SectorWall.Config(name="w", material="m", angle=200.0)
    with pytest.raises(ValidationError, match="parallel"):
        SectorWall.Config(name="w", material="m", angle=45.0, reference=[0, 0, 2])
