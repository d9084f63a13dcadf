"""Particles charged during the run count before it starts: a study may start empty when
an operation charges particles, and the time step is checked for them too."""

from __future__ import annotations

import pytest

from granflow.engine.simulation import Simulation
from granflow.io.study import StudyError, load_study

SOFT = {"density": 2500.0, "youngs_modulus": 5e6, "poissons_ratio": 0.25}
STIFF = {"density": 3500.0, "youngs_modulus": 5e9, "poissons_ratio": 0.25}


def feed(material: str = "ore", rate: float = 0.05) -> dict:
    return {"type": "feed", "material": material,
            "size": {"kind": "uniform", "of": "diameter", "min": 0.002, "max": 0.003},
            "rate": {"kind": "constant", "value": rate},
            "region": {"shape": "box", "lower": [0, 0, 0.06], "upper": [0.05, 0.05, 0.08]},
            "when": {"kind": "every_steps", "steps": 50}}


def study(particles: list, operations: list, dt: float) -> dict:
    return {
        "name": "planned", "seed": 1,
        "materials": {"beads": SOFT, "ore": STIFF},
        "interaction_defaults": {"restitution": 0.5, "friction": 0.5},
        "contact": {"type": "hertz_mindlin"},
        "particles": particles,
        "walls": [{"type": "box", "name": "box", "lower": [0, 0, 0],
                   "upper": [0.05, 0.05, 0.1], "open_top": True, "material": "beads"}],
        "operations": operations,
        "run": {"dt": dt, "steps": 400},
    }


BEADS = [{"type": "lattice", "material": "beads",
          "region": {"shape": "box", "lower": [0, 0, 0], "upper": [0.05, 0.05, 0.01]},
          "size": {"kind": "constant", "diameter": 0.004}}]


def test_empty_start_with_a_feed_runs_and_charges(write_study):
    sim = Simulation.from_study(load_study(write_study(study([], [feed(rate=2.0)], 1e-6))))
    assert sim.state.n == 0
    # the skin and the time step come from the feed's sizes and material
    assert sim.neighbours.skin == pytest.approx(0.4 * 0.001)
    assert "ore" in sim.dt_report.describe(sim.dt)
    while sim.step_count < sim.total_steps:
        sim.step()
    assert sim.state.n > 10


def test_time_step_checked_for_a_material_charged_later(write_study):
    # 2e-5 s suits the soft beads present at the start (Rayleigh time ~1.4e-4 s) but not
    # the stiff ore the feed brings (Rayleigh time ~4e-6 s)
    ok = Simulation.from_study(load_study(write_study(study(BEADS, [], 2e-5), "a.yaml")))
    assert ok.dt == 2e-5
    with pytest.raises(StudyError, match=r"run\.dt.*ore"):
        Simulation.from_study(load_study(write_study(study(BEADS, [feed()], 2e-5), "b.yaml")))


def test_no_particles_and_nothing_charged_is_an_error(write_study):
    with pytest.raises(StudyError, match="inserts no particle"):
        Simulation.from_study(load_study(write_study(study([], [], 1e-6))))


def test_unknown_material_of_a_feed_is_named(write_study):
    with pytest.raises(StudyError, match=r"operations\[0\].*'slag' is not defined"):
        Simulation.from_study(load_study(write_study(study([], [feed("slag")], 1e-6))))


def test_time_step_checked_for_particles_a_shrink_line_makes_smaller(write_study):
    # beads of 4 mm at 2e-5 s are fine (Rayleigh time ~1.4e-4 s); shrunk to 0.1 mm radius
    # their Rayleigh time is ~7e-6 s
    shrink = {"type": "shrink", "materials": ["beads"],
              "lines": [{"height": 0.005, "radius": 0.0001}]}
    with pytest.raises(StudyError, match=r"run\.dt.*beads"):
        Simulation.from_study(load_study(write_study(study(BEADS, [shrink], 2e-5))))
