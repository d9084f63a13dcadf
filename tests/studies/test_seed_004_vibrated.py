"""Seed 004 (``004_…``, Omorodion 2019, thesis sections 5.3 and 6.2.2): the vibrated bed
of ``studies/seeds/004_vibrated_bed`` loads with the thesis's rig and bed, its sieve is
what ``make_meshes.py`` writes with the 1.17 cm openings, the funnel its cone, the sweep
members carry the frequency and amplitude they are labelled with, and the rig sorts by
size: a 6 mm sphere dropped onto an opening passes the sieve and the funnel and is
counted as passed, a 1.6 cm bead dropped on the same spot stays on the sieve."""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

from granflow.engine.simulation import Simulation
from granflow.geometry.stl import read_stl
from granflow.io.study import load_study
from granflow.sweep.members import expand
from granflow.sweep.spec import load_sweep

ROOT = next(p for p in Path(__file__).resolve().parents if (p / "pyproject.toml").is_file())
FOLDER = ROOT / "studies" / "seeds" / "004_vibrated_bed"


def make_meshes():
    spec = importlib.util.spec_from_file_location("make_meshes", FOLDER / "make_meshes.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def walls_of(model) -> dict:
    return {w.name: w for w in model.walls}


def vibration(model):
    return next(op for op in model.operations if op.type == "vibrate_walls")


def test_the_full_variant_has_the_thesis_numbers():
    """Section 5.3: pipe 14.4 cm across, 50 cm with the funnel, funnel to a 3 cm opening;
    65 beads of 2.5 cm, 195 of 1.6 cm, ~2470 small of 6 mm and 0.3 g; 20 Hz."""
    model = load_study(FOLDER / "vibrated_bed_full.yaml").model
    beads = sorted((p.size.diameter, p.count) for p in model.particles)
    assert beads == [(0.016, 195), (0.025, 65)]
    charge = next(op for op in model.operations if op.type == "charge_layers")
    small = charge.layers[0]
    assert small.count == 2470 and small.size.diameter == 0.006
    density = model.materials[small.material].density
    # 0.3 g each (739.6 g / 2470), to the 1 % the text's rounding allows
    assert density * np.pi / 6 * 0.006**3 == pytest.approx(3.0e-4, rel=0.01)
    w = walls_of(model)
    assert 2 * w["pipe"].radius == pytest.approx(0.144)
    funnel = read_stl(FOLDER / w["funnel"].path)
    radius = np.hypot(funnel[:, :, 0], funnel[:, :, 1])
    bottom = funnel[:, :, 2] == funnel[:, :, 2].min()
    assert np.allclose(2 * radius[bottom], 0.03, rtol=0, atol=1e-6)  # 7 digits in the file
    assert np.allclose(radius[~bottom], w["pipe"].radius, rtol=0, atol=1e-6)
    assert funnel[:, :, 2].max() == w["pipe"].length_min == 0.0
    assert w["pipe"].length_max - funnel[:, :, 2].min() == pytest.approx(0.50)
    assert set(vibration(model).walls) == {"pipe", "sieve", "funnel"}
    assert vibration(model).frequency == 20.0


def test_the_mesh_files_are_the_generated_ones_with_the_sieve_openings():
    """sieve.stl and funnel.stl are make_meshes.py's output; the sieve's gaps between
    neighbouring bars are the thesis's 1.17 cm (to 1 um, the file's precision), an
    opening sits on the axis, and the grid reaches beyond the pipe."""
    module = make_meshes()
    funnel = read_stl(FOLDER / "funnel.stl")
    assert np.allclose(funnel, module.funnel_triangles(), rtol=0, atol=1e-8)
    committed = read_stl(FOLDER / "sieve.stl")
    assert np.allclose(committed, module.sieve_triangles(), rtol=0, atol=1e-8)
    centres = module.bar_centres(module.OPENING, module.BAR, module.HALF_EXTENT)
    gaps = np.diff(centres) - module.BAR
    assert np.allclose(gaps, 0.0117, rtol=0, atol=1e-6)
    assert np.isclose(centres[len(centres) // 2 - 1], -centres[len(centres) // 2])
    assert np.all(committed[:, :, 2] == 0.0)
    model = load_study(FOLDER / "reduced.yaml").model
    assert np.abs(committed[:, :, :2]).max() > walls_of(model)["pipe"].radius


def test_the_sweep_members_have_their_frequency_and_amplitude():
    sweep = load_sweep(FOLDER / "reduced.yaml")
    members = expand(sweep)
    assert len(members) == 24  # 8 cases x 3 replicates
    expected = {"f10_a6": (10.0, 0.006), "f20_a6": (20.0, 0.006), "f40_a6": (40.0, 0.006),
                "f50_a6": (50.0, 0.006), "f20_a0": (20.0, 0.0), "f20_a2": (20.0, 0.002),
                "f20_a4": (20.0, 0.004), "f20_a10": (20.0, 0.010)}
    labels = [c.label for c in sweep.section.axes[0].cases]
    assert sorted(labels) == sorted(expected)
    for m in members:
        model = load_study(FOLDER / "reduced.yaml", list(m.overrides)).model
        v = vibration(model)
        assert (v.frequency, v.amplitude) == expected[labels[m.index[0]]]
    assert sorted({m.seed for m in members}) == [4, 5, 6]


def drop_through_the_sieve(tmp_path: Path, diameter: float, speed: float, duration: float
                           ) -> tuple[xr.Dataset, xr.Dataset]:
    """The reduced rig (standing still) with one sphere of ``diameter`` thrown down at
    ``speed`` from z = 0.02 m onto the sieve opening on the axis; frames and the
    ``passed`` records."""
    study = yaml.safe_load((FOLDER / "reduced.yaml").read_text())
    material = "small" if diameter < 0.01 else "glass"
    study["particles"] = [{"type": "explicit", "material": material,
                           "radius": diameter / 2, "positions": [[0.0, 0.0, 0.02]],
                           "velocities": [[0.0, 0.0, -speed]]}]
    study["operations"] = []
    study.pop("sweep")
    study["seed"] = 11  # not the study's 4: read back by the report (nothing is random here)
    study["run"] = {"dt": 3.0e-5, "duration": duration, "impact_speed": 3.0}
    study["output"] = {"path": "drop.nc", "every": 0.01, "checkpoint_interval": 0}
    for mesh in ("sieve.stl", "funnel.stl"):
        shutil.copy(FOLDER / mesh, tmp_path / mesh)
    path = tmp_path / "drop.yaml"
    path.write_text(yaml.safe_dump(study, sort_keys=False))
    out = tmp_path / "drop.nc"
    Simulation.from_study(load_study(path), output_path=out).run()
    return xr.load_dataset(out), xr.load_dataset(out, group="passed")


def test_a_small_sphere_passes_the_sieve_and_is_counted(tmp_path):
    """6 mm through a 11.7 mm opening: no contact on the way; after 0.1 s it has fallen
    0.2 + 0.049 = 0.249 m (z = -0.229 m), past the funnel's exit (z = -0.1 m) and the
    counting plane (z = -0.115 m), into the sampling box (above its floor at -0.3 m)."""
    frames, passed = drop_through_the_sieve(tmp_path, 0.006, 2.0, 0.1)
    z = frames["position"].values[-1, 0, 2]
    assert z == pytest.approx(0.02 - 2.0 * 0.1 - 0.5 * 9.81 * 0.1**2, abs=1e-4)
    assert frames["contact_count"].values.max() == 0
    small = frames["material"].attrs["flag_meanings"].split().index("small")
    assert passed["crossed_total"].values[-1, small] == 1
    assert passed["crossed_mass_total"].values[-1, small] == pytest.approx(
        2650.0 * np.pi / 6 * 0.006**3, rel=1e-9)
    # the report reads the seed the run was given back from its output
    spec = importlib.util.spec_from_file_location("vibrated_report", FOLDER / "report.py")
    report = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(report)
    assert report.seed_of(tmp_path / "drop.nc") == 11


def test_a_bead_stays_on_the_sieve(tmp_path):
    """1.6 cm on a 11.7 mm square opening: it sinks into the opening until it rests on
    the four bar edges around it (the corners, 8.27 mm from the axis, are out of reach),
    its centre sqrt(8^2 - 5.85^2) = 5.46 mm above the bars, less the Hertz overlap under
    its weight (< 0.1 mm); it never falls below the sieve and nothing is counted."""
    frames, passed = drop_through_the_sieve(tmp_path, 0.016, 0.0, 0.3)
    z = frames["position"].values[:, 0, 2]
    assert z.min() > 0.0
    assert z[-1] == pytest.approx(np.sqrt(0.008**2 - 0.00585**2), abs=1e-4)
    assert passed["crossed_total"].values[-1].sum() == 0


def test_the_report_summary_gives_mean_and_range_over_replicates():
    """Made-up rows of report.row: three replicates of f10_a6 and of f20_a6, one of them
    stopped before 1 s (NaN there): mean and range are over the replicates that have the
    value, and two cases are apart only where their ranges do not overlap."""
    spec = importlib.util.spec_from_file_location("vibrated_report", FOLDER / "report.py")
    report = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(report)
    quantities = dict.fromkeys(report.SUMMARISED, 0.0)
    rows = [{**quantities, "label": "f10_a6", "low_1": v, "low_0.5": w}
            for v, w in ((131.0, 37.0), (212.0, 34.0), (170.0, 40.0))]
    rows += [{**quantities, "label": "f20_a6", "low_1": v, "low_0.5": w}
             for v, w in ((269.0, 68.0), (335.0, 112.0), (np.nan, 39.0))]
    table = report.summary(rows)
    assert list(table["low_1"]) == ["f10_a6", "f20_a6"]
    assert table["low_1"]["f10_a6"] == pytest.approx((171.0, 131.0, 212.0, 3))
    assert table["low_1"]["f20_a6"] == pytest.approx((302.0, 269.0, 335.0, 2))
    assert report.apart(table["low_1"]["f10_a6"], table["low_1"]["f20_a6"])
    # 39 at 20 Hz lies inside 10 Hz's 34-40: not apart
    assert not report.apart(table["low_0.5"]["f10_a6"], table["low_0.5"]["f20_a6"])
    assert report.mean_and_range([np.nan])[3] == 0
