"""The kernel's regions (granflow.geometry.regions) and field types (granflow.plugin.fields).

Statistical checks give the sample size and the bound in standard errors; the generators
are seeded, so they are deterministic.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import BaseModel, Field, TypeAdapter, ValidationError

from granflow.geometry.regions import (
    BoxRegion,
    CylinderRegion,
    FillRegion,
    HalfSpaceRegion,
    Region,
    SectorRegion,
    SlabRegion,
    SphereRegion,
)
from granflow.plugin.fields import Direction, NonNegative, Positive, PositiveInt, Vec3

REGION = TypeAdapter(Region)
FILL = TypeAdapter(FillRegion)


def test_study_syntax_of_every_shape():
    box = REGION.validate_python({"shape": "box", "lower": [0, 0, 0], "upper": [1, 2, 3]})
    cyl = REGION.validate_python({"shape": "cylinder", "center": [0, 0], "radius": 0.5,
                                  "z_min": 0, "z_max": 1})
    ann = REGION.validate_python({"shape": "cylinder", "center": [0, 0], "radius": 0.5,
                                  "inner_radius": 0.2, "z_min": 0, "z_max": 1})
    ball = REGION.validate_python({"shape": "sphere", "center": [0, 0, 0], "radius": 2.0})
    half = REGION.validate_python({"shape": "half_space", "point": [0, 0, 1],
                                   "normal": [0, 0, -3]})
    assert isinstance(box, BoxRegion) and box.volume() == 6.0
    assert cyl.volume() == math.pi * 0.25 and ann.volume() == pytest.approx(math.pi * 0.21)
    assert ball.volume() == pytest.approx(4.0 / 3.0 * math.pi * 8.0)
    assert half.normal == (0.0, 0.0, -1.0)  # normalised
    assert half.volume() == math.inf and half.bounds() is None
    lo, hi = cyl.bounds()
    assert lo.tolist() == [-0.5, -0.5, 0.0] and hi.tolist() == [0.5, 0.5, 1.0]
    lo, hi = ball.bounds()
    assert lo.tolist() == [-2.0] * 3 and hi.tolist() == [2.0] * 3


def test_fill_region_refuses_a_half_space_listing_the_valid_shapes():
    with pytest.raises(ValidationError, match="half_space.*box.*cylinder.*sphere"):
        FILL.validate_python({"shape": "half_space", "point": [0, 0, 0],
                              "normal": [0, 0, 1]})
    half = HalfSpaceRegion(point=(0, 0, 0), normal=(0, 0, 1))
    with pytest.raises(ValueError, match="unbounded.*box, cylinder or sphere"):
        half.sample(np.random.default_rng(0), np.full(3, 0.1))


@pytest.mark.parametrize("data,text", [
    ({"shape": "box", "lower": [0, 0, 0], "upper": [1, 0, 1]},
     "upper y = 0.0 is not > lower y = 0.0"),
    ({"shape": "cylinder", "center": [0, 0], "radius": 0.5, "z_min": 1, "z_max": 1},
     "z_max = 1.0 is not > z_min = 1.0"),
    ({"shape": "cylinder", "center": [0, 0], "radius": 0.5, "inner_radius": 0.5,
      "z_min": 0, "z_max": 1}, "inner_radius 0.5 is not < radius 0.5"),
    ({"shape": "sphere", "center": [0, 0, 0], "radius": -1.0}, "-1.0 is not > 0"),
    ({"shape": "half_space", "point": [0, 0, 0], "normal": [0, 0, 0]},
     "is not a valid direction"),
    ({"shape": "sphere", "center": [0, float("nan"), 0], "radius": 1.0},
     "nan is not a finite number"),
])
def test_region_errors_name_the_value_and_what_is_valid(data, text):
    with pytest.raises(ValidationError, match=text):
        REGION.validate_python(data)


def test_contains_centre_counts_the_boundary_and_contains_sphere_the_whole_sphere():
    pts = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [0.5, 0.5, 0.05], [0.5, 0.5, 0.5]])
    box = BoxRegion(lower=(0, 0, 0), upper=(1, 1, 1))
    assert box.contains_centre(pts).tolist() == [True, True, True, True]
    # radius 0.05 at z = 0.05 touches the floor exactly: inside; the corners stick out
    assert box.contains_sphere(pts, 0.05).tolist() == [False, False, True, True]
    assert box.contains_sphere(pts, np.array([0.0, 0.0, 0.06, 0.5])).tolist() == [
        True, True, False, True]
    ball = SphereRegion(center=(0.5, 0.5, 0.5), radius=0.5)
    assert ball.contains_centre(pts).tolist() == [False, False, True, True]
    assert ball.contains_sphere(pts, 0.1).tolist() == [False, False, False, True]
    # jitter: up to j per axis moves a centre up to sqrt(3) j
    assert ball.contains_sphere(pts[3:], 0.4, jitter=0.1 / math.sqrt(3.0)).tolist() == [True]
    assert not ball.contains_sphere(pts[3:], 0.4, jitter=0.06).any()
    half = HalfSpaceRegion(point=(0, 0, 0.5), normal=(0, 0, 1))
    assert half.contains_centre(pts).tolist() == [False, True, False, True]
    assert half.contains_sphere(pts, 0.5).tolist() == [False, True, False, False]


def test_annulus_membership():
    ann = CylinderRegion(center=(0, 0), radius=0.4, inner_radius=0.2, z_min=0, z_max=0.1)
    pts = np.array([[0.0, 0.0, 0.05], [0.3, 0.0, 0.05], [0.2, 0.0, 0.05], [0.3, 0.0, 0.2]])
    assert ann.contains_centre(pts).tolist() == [False, True, True, False]
    assert ann.contains_sphere(pts, 0.05).tolist() == [False, True, False, False]
    tall = CylinderRegion(center=(0, 0), radius=0.4, inner_radius=0.2, z_min=0, z_max=1)
    assert tall.fits(0.1) and not tall.fits(0.11)  # the annulus is 0.2 wide
    full = CylinderRegion(center=(0, 0), radius=0.4, z_min=0, z_max=0.1)
    assert full.contains_sphere(pts[:1], 0.05).tolist() == [True]  # on the axis
    assert full.fits(0.05) and not full.fits(0.051)  # the height limits


@pytest.mark.parametrize("region", [
    BoxRegion(lower=(0, 0, 0), upper=(0.2, 0.1, 0.3)),
    CylinderRegion(center=(0.1, -0.1), radius=0.1, z_min=0, z_max=0.3),
    CylinderRegion(center=(0.1, -0.1), radius=0.1, inner_radius=0.05, z_min=0, z_max=0.3),
    SphereRegion(center=(0.1, 0.2, 0.3), radius=0.1),
])
def test_samples_are_uniform_with_the_whole_sphere_inside(region):
    rng = np.random.default_rng(3)
    n = 40_000
    r = np.full(n, 0.01)
    p = region.sample(rng, r)
    assert region.contains_sphere(p, r).all()
    # uniform over the region shrunk by r: half the points lie in the half of its volume
    # closest to the centre / below the mid plane (1 / (2 sqrt(n)) standard error, 5 se)
    if isinstance(region, SphereRegion):
        d = np.linalg.norm(p - np.asarray(region.center), axis=1)
        inner = d < (region.radius - 0.01) * 0.5 ** (1.0 / 3.0)
    elif isinstance(region, CylinderRegion):
        rho2 = (p[:, 0] - region.center[0]) ** 2 + (p[:, 1] - region.center[1]) ** 2
        a = region.inner_radius + 0.01 if region.inner_radius > 0 else 0.0
        b = region.radius - 0.01
        inner = rho2 < 0.5 * (a**2 + b**2)
    else:
        lo, hi = region.bounds()
        inner = p[:, 0] < 0.5 * (lo[0] + hi[0])
    assert abs(inner.mean() - 0.5) < 5 * 0.5 / math.sqrt(n)
    # and the azimuth / the other axes are uniform too: mean of the height near the middle
    lo, hi = region.bounds()
    mid, half = 0.5 * (lo[2] + hi[2]), 0.5 * (hi[2] - lo[2]) - 0.01
    assert abs(p[:, 2].mean() - mid) < 5 * half / math.sqrt(3.0 * n)


def test_field_types_messages():
    class M(BaseModel):
        length: Positive = Field(1.0, description="a length [m]")
        gap: NonNegative = Field(0.0, description="a gap [m]")
        count: PositiveInt = Field(1, description="a count")
        point: Vec3 = Field((0.0, 0.0, 0.0), description="a point [m]")
        normal: Direction = Field((0.0, 0.0, 1.0), description="a direction")

    for data, text in [({"length": -0.5}, "-0.5 is not > 0"),
                       ({"length": float("inf")}, "inf is not a finite number"),
                       ({"gap": -1e-3}, "-0.001 is not >= 0"),
                       ({"count": 0}, "0 is not > 0"),
                       ({"point": [0, float("inf"), 0]}, "inf is not a finite number"),
                       ({"normal": [0, 0, 0]}, r"\[0.0, 0.0, 0.0\] is not a valid direction")]:
        with pytest.raises(ValidationError, match=text):
            M(**data)
    assert M(normal=(3, 0, 4)).normal == (0.6, 0.0, 0.8)


def test_slab_region():
    slab = SlabRegion(point=[0, 0, 1], normal=[0, 0, 2], thickness=0.2)
    pts = np.array([[5, 5, 0.901], [0, 0, 1.099], [0, 0, 1.101], [0, 0, 0.8]])
    assert slab.contains_centre(pts).tolist() == [True, True, False, False]
    assert slab.contains_sphere(pts, 0.05).tolist() == [False, False, False, False]
    assert slab.contains_sphere(np.array([[3, 4, 1.05]]), 0.05).tolist() == [True]
    assert slab.volume() == math.inf and slab.bounds() is None
    with pytest.raises(ValueError, match="a slab region is unbounded"):
        slab.sample(np.random.default_rng(0), np.array([0.01]))
    with pytest.raises(ValidationError, match="thickness"):
        SlabRegion(point=[0, 0, 0], normal=[0, 0, 1], thickness=0.0)


def test_sector_region():
    """A 45-degree sector of the annulus 0.05 <= rho <= 0.1 starting at 30 degrees, about
    (1, 2): membership by centre in polar coordinates; a whole sphere must clear both
    edge half-planes (distance rho sin(phi - edge)), the arcs and the ends."""
    sec = SectorRegion(center=[1, 2], radius=0.1, inner_radius=0.05, start_angle=30,
                       angle=45, z_min=0, z_max=0.2)

    def at(rho, deg, z=0.1):
        a = math.radians(deg)
        return [1 + rho * math.cos(a), 2 + rho * math.sin(a), z]

    pts = np.array([at(0.07, 50), at(0.07, 29), at(0.07, 76), at(0.04, 50), at(0.11, 50),
                    at(0.07, 50, 0.21), at(0.07, 50 + 360)])
    assert sec.contains_centre(pts).tolist() == [True, False, False, False, False, False,
                                                 True]
    # 5 degrees inside the start edge at rho 0.08: edge distance 0.08 sin 5 deg = 6.97 mm
    edge = 0.08 * math.sin(math.radians(5))
    p = np.array([at(0.08, 35)])
    assert sec.contains_sphere(p, edge * 0.999).tolist() == [True]
    assert sec.contains_sphere(p, edge * 1.001).tolist() == [False]
    assert sec.volume() == pytest.approx(45 / 360 * math.pi * (0.1**2 - 0.05**2) * 0.2,
                                         rel=1e-14)
    lo, hi = sec.bounds()
    # corners at 30 and 75 degrees, no axis direction in between
    xs = [1 + r * math.cos(math.radians(a)) for a in (30, 75) for r in (0.05, 0.1)]
    ys = [2 + r * math.sin(math.radians(a)) for a in (30, 75) for r in (0.05, 0.1)]
    np.testing.assert_allclose(lo, [min(xs), min(ys), 0.0], rtol=1e-14)
    np.testing.assert_allclose(hi, [max(xs), max(ys), 0.2], rtol=1e-14)
    wide = SectorRegion(center=[0, 0], radius=1, start_angle=60, angle=60, z_min=0, z_max=1)
    np.testing.assert_allclose(wide.bounds()[1][:2], [math.cos(math.radians(60)), 1.0])
    # fits: on the bisector against the wall, (R - r) sin(angle / 2) >= r
    r_max = 0.1 * math.sin(math.radians(22.5)) / (1 + math.sin(math.radians(22.5)))
    assert sec.fits(0.025 * 0.999) and not sec.fits(0.0251)   # the annulus is 50 mm wide
    narrow = SectorRegion(center=[0, 0], radius=0.1, start_angle=0, angle=45, z_min=0,
                          z_max=1)
    assert narrow.fits(r_max * 0.999) and not narrow.fits(r_max * 1.001)
    bisector = math.radians(22.5)
    c = np.array([[(0.1 - r_max) * math.cos(bisector), (0.1 - r_max) * math.sin(bisector),
                   0.5]])
    assert narrow.contains_sphere(c, r_max * 0.999).tolist() == [True]
    with pytest.raises(ValidationError, match="angle = 200.0 degrees is above 180"):
        SectorRegion(center=[0, 0], radius=1, start_angle=0, angle=200, z_min=0, z_max=1)
    with pytest.raises(ValueError, match="not placed in a sector region"):
        sec.sample(np.random.default_rng(0), np.array([0.01]))
