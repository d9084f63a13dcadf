"""Boundary operations' configs and helpers: clear errors, regions and footprints."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

from granflow.geometry.regions import BoxRegion, CylinderRegion, HalfSpaceRegion, SphereRegion
from granflow.plugin.distributions import ConstantSize, UniformSize
from granflow_boundaries import ChargeLayers, Feed, RemoveZone, ServoWall, Shrink, VibrateWalls
from granflow_boundaries.charging import SectorFoot, SectorRegion, _draw_for_mass
from granflow_boundaries.motion import rotation_matrix

SIZE = {"kind": "constant", "diameter": 0.005}


@pytest.mark.parametrize("cls,fields,text", [
    (ServoWall, {"walls": ["lid"], "direction": [0, 0, -1], "pressure": 100.0, "gain": 1.0,
                 "max_speed": 0.1}, "pressure needs area"),
    (ServoWall, {"walls": ["lid"], "direction": [0, 0, -1], "gain": 1.0, "max_speed": 0.1},
     "exactly one of force or pressure"),
    (ServoWall, {"walls": ["lid"], "direction": [0, 0, 0], "force": 1.0, "gain": 1.0,
                 "max_speed": 0.1}, "not a valid direction"),
    (RemoveZone, {"region": {"shape": "sphere", "center": [0, 0, 0], "radius": 1.0},
                  "mode": "mass_rate"}, "mode mass_rate needs rate"),
    (VibrateWalls, {"walls": ["w"], "amplitude": 0.01, "frequency": 10, "start": 2.0,
                    "stop": 1.0}, "stop 1.0 is not after start 2.0"),
    (Shrink, {"lines": [{"height": 0.1, "scale": 1.5}]}, "scale 1.5 is not <= 1"),
    (Shrink, {"lines": [{"height": 0.1}]}, "exactly one of radius, scale or remove"),
    (ChargeLayers, {"footprint": {"shape": "box", "lower": [0, 0], "upper": [1, 1]},
                    "base": 0.0, "when": {"kind": "at", "time": 0.0},
                    "layers": [{"material": "a", "size": SIZE, "mass": 1.0, "count": 3}]},
     "exactly one of mass, count or thickness"),
    (ChargeLayers, {"footprint": {"shape": "box", "lower": [0, 0], "upper": [1, 1]},
                    "base": 0.0, "when": {"kind": "at", "time": 0.0}, "fill_fraction": 0.5,
                    "layers": [{"material": "a", "size": SIZE, "mass": 1.0}]},
     "fill_fraction 0.5 is not < 0.4"),
    (ChargeLayers, {"footprint": {"shape": "sector", "center": [0, 0], "radius": 1,
                                  "angle": 270}, "base": 0.0,
                    "when": {"kind": "at", "time": 0.0},
                    "layers": [{"material": "a", "size": SIZE, "mass": 1.0}]},
     "angle 270.0 is not <= 180"),
    (Feed, {"material": "a", "size": SIZE, "rate": {"kind": "ramp", "start": 1, "end": 0,
                                                   "from": 0, "to": 1},
            "region": {"shape": "box", "lower": [0, 0, 0], "upper": [1, 1, 1]}},
     "end 0.0 is not after start 1.0"),
])
def test_config_errors(cls, fields, text):
    with pytest.raises(ValidationError, match=text):
        cls.Config(**fields)


def test_defaults_are_validated_schedules():
    feed = Feed.Config(material="a", size=SIZE, rate=0.5,
                       region={"shape": "box", "lower": [0, 0, 0], "upper": [1, 1, 1]})
    assert feed.when.fires(200, 0.0, 1e-3) and not feed.when.fires(201, 0.0, 1e-3)
    assert feed.rate.integral(0.0, 2.0) == 1.0


def test_zones_contain_centres():
    pts = np.array([[0.5, 0.5, 0.5], [1.5, 0.5, 0.5], [0.0, 0.0, 0.05], [0.0, 0.3, 0.05]])
    assert BoxRegion(lower=[0, 0, 0], upper=[1, 1, 1]).contains_centre(pts).tolist() == [
        True, False, True, True]
    annulus = CylinderRegion(center=[0, 0], radius=0.4, inner_radius=0.2, z_min=0, z_max=0.1)
    assert annulus.contains_centre(pts).tolist() == [False, False, False, True]
    assert annulus.volume() == pytest.approx(math.pi * (0.16 - 0.04) * 0.1, rel=1e-15)
    assert SphereRegion(center=[0.5, 0.5, 0.5], radius=0.1).contains_centre(pts).tolist() == [
        True, False, False, False]
    below = HalfSpaceRegion(point=[0, 0, 0.1], normal=[0, 0, -2])
    assert below.contains_centre(pts).tolist() == [False, False, True, True]


def test_sector_region_samples_inside_and_knows_its_size():
    region = SectorRegion(center=(0.1, -0.2), radius=0.3, start_angle=30.0, angle=45.0,
                          z_min=1.0, z_max=1.5)
    rng = np.random.default_rng(3)
    r = np.full(5000, 0.01)
    pts = region.sample(rng, r)
    assert region.contains_sphere(pts, np.zeros(5000)).all()
    # the random fill keeps a sphere within the arc and the z range
    assert (np.hypot(pts[:, 0] - 0.1, pts[:, 1] + 0.2) <= 0.3 - 0.01 + 1e-15).all()
    assert (pts[:, 2] >= 1.01).all() and (pts[:, 2] <= 1.49).all()
    lo, hi = region.bounds()
    assert (pts >= lo).all() and (pts <= hi).all()
    assert region.volume() == pytest.approx(0.5 * math.radians(45) * 0.09 * 0.5, rel=1e-15)
    # uniform over the area: the fraction within half the radius is ~1/4
    inner = np.hypot(pts[:, 0] - 0.1, pts[:, 1] + 0.2) < 0.145
    assert abs(inner.mean() - 0.25) < 0.03  # binomial std for 5000 draws: 0.006
    foot = SectorFoot(center=(0, 0), radius=1.0, angle=45.0)
    assert foot.area() == pytest.approx(math.pi / 8, rel=1e-15)
    xy = np.array([[0.5, 0.1], [0.5, -0.1], [0.1, 0.5]])
    assert foot.over(xy).tolist() == [True, False, False]


def test_layer_mass_is_met_to_one_particle():
    rng = np.random.default_rng(9)
    size = UniformSize(of="diameter", min=0.004, max=0.006)
    radii = _draw_for_mass(size, rng, 0.5, 2500.0)
    mass = 2500 * 4 / 3 * math.pi * radii**3
    assert abs(mass.sum() - 0.5) <= 0.5 * mass.max()
    radii = _draw_for_mass(ConstantSize(diameter=0.1), rng, 1e-6, 2500.0)
    assert len(radii) == 1  # at least one


def test_rotation_matrix_is_a_rotation():
    axis = np.array([1.0, 2.0, -2.0]) / 3.0
    rot = rotation_matrix(axis, 0.7)
    assert np.allclose(rot @ rot.T, np.eye(3), atol=1e-15)
    assert np.allclose(rot @ axis, axis, atol=1e-15)
    assert np.trace(rot) == pytest.approx(1 + 2 * math.cos(0.7), abs=1e-15)
