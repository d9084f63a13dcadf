"""The free plate (``free_wall``, plugins/granflow_boundaries/servo_free.py): walls of a
mass moved along one line by their contact force and gravity.

Checked against closed forms: a plate released in vacuum falls at g (leapfrog from a half
kick is exact for a constant force); a plate resting on a sphere on a floor settles where
Hertz's law carries its weight. Beads of E = 5 MPa, dt = 4e-5 s, as in the other boundary
tests; each test runs in a few seconds.
"""

from __future__ import annotations

import math

import pytest
import xarray as xr

from granflow.engine.simulation import Simulation
from granflow.io.study import StudyError, load_study

G = 9.81
BEAD = {"density": 2500.0, "youngs_modulus": 5e6, "poissons_ratio": 0.25}
RADIUS = 0.005  # [m] the sphere under the plate


def plate_study(plate_height: float, plate: dict, duration: float,
                restitution: float = 0.1) -> dict:
    """One 5 mm sphere resting on a floor at the origin, a plane plate (normal down) at
    ``plate_height`` above it moved by ``free_wall`` with the options ``plate``."""
    return {
        "name": "free-plate", "seed": 1,
        "materials": {"beads": dict(BEAD), "steel": dict(BEAD, density=7800.0)},
        "interactions": [{"materials": ["beads", "steel"], "restitution": restitution,
                          "friction": 0.0}],
        "interaction_defaults": {"restitution": restitution, "friction": 0.0},
        "contact": {"type": "hertz_mindlin"},
        "particles": [{"type": "explicit", "material": "beads", "radius": RADIUS,
                       "positions": [[0.0, 0.0, RADIUS]]}],
        "walls": [
            {"type": "plane", "name": "floor", "material": "steel", "point": [0, 0, 0],
             "normal": [0, 0, 1]},
            {"type": "plane", "name": "plate", "material": "steel",
             "point": [0, 0, plate_height], "normal": [0, 0, -1]}],
        "operations": [{"type": "free_wall", "walls": ["plate"], "direction": [0, 0, -1],
                        "area": 0.01, **plate}],
        "gravity": [0.0, 0.0, -G],
        "run": {"dt": 4e-5, "duration": duration, "impact_speed": 0.5},
    }


def build(write_study, data: dict, **kw) -> Simulation:
    return Simulation.from_study(load_study(write_study(data)), **kw)


def test_a_plate_released_in_vacuum_falls_at_g(write_study):
    """Far above the sphere nothing touches it: x(t) = g (t - start)^2 / 2 at every step
    (to round-off: the leapfrog of a constant force from a half kick is exact), and
    before its start it is held."""
    start = 0.01
    sim = build(write_study, plate_study(1.0, {"mass": 0.2, "start": start}, 0.05))
    plate, op = sim.walls[1], sim.operations[0]
    while sim.step_count < sim.total_steps:
        sim.step()
        fallen = 1.0 - plate._points[0, 2]
        free_time = max(sim.time - start, 0.0)
        # 1e-12 m: round-off of ~1000 additions of ~1e-5 m steps (measured ~1e-16)
        assert fallen == pytest.approx(0.5 * G * free_time**2, abs=1e-12)
        assert op.displacement == pytest.approx(fallen, abs=1e-12)
        # the contacts see the plate's velocity within the step (the half-step one)
        assert plate.motion[2] == -op.velocity
    assert op.released and op.force == 0.0
    assert op.velocity == pytest.approx(G * (sim.time - start - 0.5 * sim.dt), rel=1e-9)


def hertz_overlap(force: float, e_star: float, radius: float) -> float:
    """Overlap of a sphere on a plane carrying ``force``: F = 4/3 E* sqrt(R) d^(3/2)."""
    return (3.0 * force / (4.0 * e_star * math.sqrt(radius))) ** (2.0 / 3.0)


def test_a_plate_on_a_sphere_settles_where_hertz_carries_its_weight(write_study, tmp_path):
    """The plate approaches at 0.01 m/s from 1 mm above the sphere, then moves free and
    settles (damped by the contacts, e = 0.1) where the sphere carries its weight: plate
    height 2R - d_top - d_bottom with d from Hertz's law, F_top = M g and F_bottom = (M +
    m) g; the recorded pressure is M g / area."""
    mass, approach, gap = 0.05, 0.01, 0.001
    data = plate_study(2 * RADIUS + gap, {"mass": mass, "approach_speed": approach,
                                          "name": "plate"}, 0.8)
    data["output"] = {"path": "plate.nc", "every": 0.1}
    sim = build(write_study, data, output_path=tmp_path / "plate.nc")
    plate, op = sim.walls[1], sim.operations[0]
    while not op.in_contact:  # kinematic approach at its speed until the sphere pushes
        assert op.velocity in (0.0, approach) and not op.released
        sim.step()
    touched = sim.time  # this step was the first free one
    assert op.released and op.velocity != approach
    e = BEAD["youngs_modulus"]
    nu = BEAD["poissons_ratio"]
    e_star = 1.0 / (2.0 * (1.0 - nu**2) / e)  # two bodies of the same E and nu
    sphere_mass = BEAD["density"] * 4.0 / 3.0 * math.pi * RADIUS**3
    # it met the sphere after crossing the gap and the sphere's own sinking into the
    # floor under its weight (14 um) at the approach speed, within a step
    sunk = hertz_overlap(sphere_mass * G, e_star, RADIUS)
    assert touched == pytest.approx((gap + sunk) / approach, abs=2 * sim.dt)
    sim.run()
    d_top = hertz_overlap(mass * G, e_star, RADIUS)
    d_bottom = hertz_overlap((mass + sphere_mass) * G, e_star, RADIUS)
    expected = 2 * RADIUS - d_top - d_bottom
    # settled: the oscillation (period ~30 ms) decays to well below 1e-3 of the overlaps
    # (~0.16 mm each) in 0.8 s; 0.5 % of the overlaps is 1.6e-6 m and fails if the
    # plate rested at the wrong force (d ~ F^(2/3): a 1 % force error moves it 0.7 %)
    assert plate._points[0, 2] == pytest.approx(expected, abs=0.005 * d_top)
    assert sim.wall_force[1, 2] == pytest.approx(mass * G, rel=1e-3)  # the sphere pushes up
    assert abs(op.velocity) < 1e-4
    with xr.open_dataset(tmp_path / "plate.nc", group="plate") as stream:
        assert stream.attrs["weight_pressure"] == pytest.approx(mass * G / 0.01, rel=1e-12)
        assert float(stream["pressure"].values[-1, 0]) == pytest.approx(mass * G / 0.01,
                                                                        rel=1e-3)


def test_bad_plate_options_name_the_field(write_study):
    with pytest.raises(StudyError, match=r"mass"):
        load_study(write_study(plate_study(1.0, {"mass": 0.0}, 0.01)))
    data = plate_study(1.0, {"mass": 0.1}, 0.01)
    data["operations"][0]["walls"] = ["lid"]
    with pytest.raises(StudyError, match=r"unknown wall.*'lid'"):
        build(write_study, data)
