"""Seed 004 (``004_…``, Omorodion 2019, thesis section 6.2.1): the top-pressure studies
of ``studies/seeds/004_top_pressure`` load with the thesis's numbers (Table 3), the sweep
sets the lid's pressure, and a few steps run with the lid clear of the bed; the
charged-plate variant puts the charge's weight on a free plate, its sweep sets the
charge, and a few steps run with the plate waiting above the bed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from granflow.engine.simulation import Simulation
from granflow.io.study import load_study
from granflow.sweep.members import expand
from granflow.sweep.spec import load_sweep

ROOT = next(p for p in Path(__file__).resolve().parents if (p / "pyproject.toml").is_file())
FOLDER = ROOT / "studies" / "seeds" / "004_top_pressure"


def servo(model):
    return next(op for op in model.operations if op.type == "servo_wall")


def test_the_full_variant_has_table_3():
    """Table 3: 3087 / 613 / 351 / 224 coke lumps of the four shapes, 58,520 pellets; a
    shaft 0.5 m across at the throat, 0.8 m at the belly, 1.8 m high; the bottom at 0.06
    m/s."""
    model = load_study(FOLDER / "full.yaml").model
    coke = [p for p in model.particles if p.material == "coke"]
    assert [(p.template.name, p.count) for p in coke] == [
        ("coke_a", 3087), ("coke_b", 613), ("coke_c", 351), ("coke_d", 224)]
    assert model.operations[0].layers[0].count == 58520
    walls = {w.name: w for w in model.walls}
    assert 2 * walls["throat"].radius == 0.5 and 2 * walls["shaft"].radius_min == 0.8
    height = walls["throat"].length_max - walls["shaft"].length_min
    assert height == pytest.approx(1.8, abs=1e-12)
    lid = servo(model)
    assert lid.area == pytest.approx(np.pi * 0.25**2, rel=1e-4)
    assert model.operations[1].velocity[2].to == -0.06


def test_the_sweep_sets_the_top_pressure():
    path = FOLDER / "reduced.yaml"
    members = expand(load_sweep(path))
    assert len(members) == 12  # 4 pressures x 3 replicates
    pressures = sorted({float(servo(load_study(path, list(m.overrides)).model)
                              .pressure.at(0.7)) for m in members})
    assert pressures == [0.0, 250.0, 500.0, 1000.0]
    assert sorted({m.seed for m in members}) == [4, 5, 6]


def test_a_few_steps_run_with_the_lid_waiting_clear_of_the_bed(tmp_path):
    short = load_study(FOLDER / "reduced.yaml",
                       ["run.steps=20", "run.duration=null", "output.every_steps=10",
                        "output.every=null", "output.checkpoint_interval=0"])
    sim = Simulation.from_study(short, output_path=tmp_path / "out.nc")
    sim.run()
    lid = next(op for op in sim.operations if type(op).__name__ == "ServoWall")
    # before its start (0.35 s) the lid stands at 0.135 m, above every sphere
    assert lid.displacement == 0.0 and not lid.in_contact and lid.force == 0.0
    n = sim.state.n
    assert (sim.state.position[:n, 2] + sim.state.radius[:n]).max() < 0.135


def test_the_charged_plate_presses_with_its_charge_and_keeps_reduced_materials():
    """The plate and its charge weigh 25 + 500 Pa over the 0.01 m^2 section (its sweep adds
    a second portion: 1000 Pa, which stops seed 4 by the overlap guard); the layer
    pair, its materials and interactions are reduced.yaml's, the servo lid replaced."""
    plate_study = load_study(FOLDER / "charged_plate.yaml").model
    servo_study = load_study(FOLDER / "reduced.yaml").model
    for name in ("pellet", "coke", "wall"):
        assert plate_study.materials[name] == servo_study.materials[name]
    assert plate_study.interactions[:5] == servo_study.interactions
    assert plate_study.particles == servo_study.particles
    plate = next(op for op in plate_study.operations if op.type == "free_wall")
    charge = next(op for op in plate_study.operations
                  if op.type == "charge_layers" and op.name == "charge")
    assert plate.mass * 9.81 / plate.area == pytest.approx(25.0, rel=1e-3)
    # one portion of 500 Pa, charged once the plate rests on the pellets (~0.6 s)
    assert charge.layers[0].mass * 9.81 / plate.area == pytest.approx(500.0, rel=1e-3)
    assert charge.repeat == 1 and charge.when.time == [0.62]
    # the charge is frictionless against the walls and the plate: all its weight on it
    pair = next(i for i in plate_study.interactions if sorted(i.materials) == ["charge",
                                                                               "wall"])
    assert pair.friction == 0.0


def test_the_charged_plate_sweep_sets_the_charge():
    path = FOLDER / "charged_plate.yaml"
    members = expand(load_sweep(path))
    assert len(members) == 4  # 2 charges x 2 replicates
    charges = set()
    for m in members:
        charge = load_study(path, list(m.overrides)).model.operations[3]
        # one firing of `when` per portion
        assert len(charge.when.time) == charge.repeat
        charges.add(round(charge.repeat * charge.layers[0].mass * 9.81 / 0.01))
    assert sorted(charges) == [500, 1000]
    assert sorted({m.seed for m in members}) == [4, 5]


def test_a_few_charged_plate_steps_run_with_the_plate_waiting_above_the_bed(tmp_path):
    short = load_study(FOLDER / "charged_plate.yaml",
                       ["run.steps=20", "run.duration=null", "output.every_steps=10",
                        "output.every=null", "output.checkpoint_interval=0"])
    sim = Simulation.from_study(short, output_path=tmp_path / "out.nc")
    sim.run()
    plate = next(op for op in sim.operations if type(op).__name__ == "FreeWall")
    # before its release (0.35 s) the plate stands at 0.135 / 0.140 m, above every sphere
    assert plate.displacement == 0.0 and not plate.released and plate.force == 0.0
    n = sim.state.n
    assert (sim.state.position[:n, 2] + sim.state.radius[:n]).max() < 0.135
    with xr.open_dataset(tmp_path / "out.nc", group="plate") as stream:
        assert stream.attrs["weight_pressure"] == pytest.approx(25.0, rel=1e-3)
        assert stream["pressure"].shape[1] == 2  # the lower and the upper sheet
