"""Seed 004 (``004_…``, Omorodion 2019, thesis section 6.1): the percolation studies of
``studies/seeds/004_percolation`` load with the thesis's numbers, every sweep member is a
valid study with the size ratio and descent velocity it is labelled with and the same
coke mass, and a few steps write the virtual boxes that descend with the coke layer."""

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
FOLDER = ROOT / "studies" / "seeds" / "004_percolation"
PELLET_DIAMETER = 0.005


def coke_entries(model):
    return [p for p in model.particles if p.material == "coke"]


def descent_velocity(model) -> float:
    ramp = model.operations[1].velocity[2]
    return float(ramp.to)


def coke_volume(model) -> float:
    """Coke volume asked [m^3]: bodies x the mean volume-equivalent sphere (the size's
    spread changes the mean volume by < 1 %, the same at every ratio)."""
    return sum(p.count * np.pi / 6.0 * p.size.mean**3 for p in coke_entries(model))


def test_the_full_variant_has_the_thesis_numbers():
    """Section 6.1.1: 0.3 m square, 700 coke (four shapes, 20 mm: ratio 1:4), 7500
    pellets of 5 mm, descent at 0.06 m/s from 15 s to 20 s."""
    model = load_study(FOLDER / "full.yaml").model
    coke = coke_entries(model)
    assert sorted(p.template.name for p in coke) == ["coke_a", "coke_b", "coke_c", "coke_d"]
    assert sum(p.count for p in coke) == 700
    assert all(p.size.mean == 0.020 and p.size.cap == 0.25 for p in coke)
    assert model.operations[0].layers[0].count == 7500
    assert model.operations[1].velocity[2].start == 15.0
    assert descent_velocity(model) == -0.06 and model.run.duration == 20.0
    walls = {w.name: w for w in model.walls}
    assert walls["x_hi"].point[0] == 0.3 and walls["y_hi"].point[1] == 0.3


def test_the_full_expanding_shaft_has_the_thesis_numbers():
    """Section 6.1.3: a 30 cm throat, size ratio 1:4, about 40,000 pellets, descent at
    0.06 m/s; its sweep's cones widen 0.6 m below the throat at shaft angles 90, 86.5
    and 83 degrees (radius 0.15 + 0.6 tan(90 deg - angle))."""
    model = load_study(FOLDER / "expanding_shaft_full.yaml").model
    walls = {w.name: w for w in model.walls}
    assert walls["throat"].radius == 0.15 and walls["shaft"].radius_max == 0.15
    assert walls["shaft"].length_min == -0.6
    coke = coke_entries(model)
    assert sum(p.count for p in coke) == 552 and all(p.size.mean == 0.020 for p in coke)
    assert model.operations[0].layers[0].count == 40000
    assert descent_velocity(model) == -0.06
    # ten seconds of descent take the layers through the 0.6 m cone
    assert model.run.duration - model.operations[1].velocity[2].end >= 0.6 / 0.06 - 1e-9
    members = expand(load_sweep(FOLDER / "expanding_shaft_full.yaml"))
    assert len(members) == 3
    for m, angle in zip(members, (90.0, 86.5, 83.0), strict=True):
        r = load_study(FOLDER / "expanding_shaft_full.yaml", m.overrides).model.walls[1]
        want = 0.15 + 0.6 * np.tan(np.radians(90.0 - angle))
        assert r.radius_min == pytest.approx(want, abs=1e-4)


def test_the_sweep_members_have_their_ratio_velocity_and_one_coke_mass():
    sweep = load_sweep(FOLDER / "reduced.yaml")
    members = expand(sweep)
    assert len(members) == 15  # 5 cases x 3 replicates
    expected = {"r2_v06": (2.0, -0.06), "r3_v06": (3.0, -0.06), "r4_v06": (4.0, -0.06),
                "r4_v02": (4.0, -0.02), "r5_v06": (5.0, -0.06)}
    labels = [c.label for c in sweep.section.axes[0].cases]
    assert sorted(labels) == sorted(expected)
    volumes = []
    for m in members:
        model = load_study(FOLDER / "reduced.yaml", list(m.overrides)).model
        ratio, velocity = expected[labels[m.index[0]]]
        for p in coke_entries(model):
            assert p.size.mean / PELLET_DIAMETER == pytest.approx(ratio, rel=1e-12)
            assert p.size.std / p.size.mean == pytest.approx(0.05, rel=1e-12)  # std 5 %
        assert descent_velocity(model) == velocity
        volumes.append(coke_volume(model))
    # the same coke layer at every ratio: counts rounded from 1 / d^3 (< 1 % apart)
    assert max(volumes) / min(volumes) == pytest.approx(1.0, abs=0.01)
    assert sorted({m.seed for m in members}) == [4, 5, 6]


def test_a_few_steps_write_virtual_boxes_that_follow_the_coke_bottom(tmp_path):
    short = load_study(FOLDER / "reduced.yaml",
                       ["run.steps=20", "run.duration=null", "output.every_steps=10",
                        "output.every=null", "output.checkpoint_interval=0"])
    out = tmp_path / "out.nc"
    sim = Simulation.from_study(short, output_path=out)
    sim.run()
    with xr.open_dataset(out) as frames, xr.open_dataset(out, group="virtual_boxes") as g:
        assert list(g["region_name"].values) == ["overall", "left", "centre", "right"]
        names = frames["material"].attrs["flag_meanings"].split()
        coke = frames["material"].values == names.index("coke")
        assert coke.sum() == 18 * (4 + 4 + 5 + 6)  # 18 bodies each of coke_a ... coke_d
        z, r = frames["position"].values[:, :, 2], frames["radius"].values
        lowest = (z[:, coke] - r[coke]).min(axis=1)
        # the oracle: the coke's lowest sphere bottom from the frames, to round-off
        assert np.allclose(g["z_origin"].values, lowest, rtol=0, atol=1e-12)
        assert g["count"].sum() == 0  # no pellet yet: the layer is charged at 0.2 s


def test_the_expanding_shaft_cases_have_their_angles():
    """Shaft angle a (90 degrees: vertical wall): the cone's radius 0.2 m below the
    0.065 m throat is 0.065 + 0.2 tan(90 - a), to 0.05 degrees (values given to 0.1 mm)."""
    path = FOLDER / "expanding_shaft.yaml"
    sweep = load_sweep(path)
    angles = {"deg90": 90.0, "deg86_5": 86.5, "deg83": 83.0}
    members = expand(sweep)
    assert len(members) == 9  # 3 angles x 3 replicates
    # replicate 0 keeps the study's seed 4 (the earlier single runs), then 5 and 6
    assert sorted({m.seed for m in members}) == [4, 5, 6]
    for m in members:
        model = load_study(path, list(m.overrides)).model
        throat, shaft = model.walls[0], model.walls[1]
        assert throat.radius == shaft.radius_max == 0.065 and shaft.length_max == 0.0
        widening = (shaft.radius_min - shaft.radius_max) / (shaft.length_max
                                                            - shaft.length_min)
        angle = 90.0 - np.degrees(np.arctan(widening))
        label = sweep.section.axes[0].cases[m.index[0]].label
        assert angle == pytest.approx(angles[label], abs=0.05)
