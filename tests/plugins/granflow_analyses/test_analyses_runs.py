"""The analysis kind end to end: a study with ``analyses:`` writes each to its own group
with its own time coordinate (the frames by default, or the states its ``when`` selects),
a resumed run cuts the groups back to its checkpoint and ends with the same records as an
uninterrupted one, and ``granflow analyse`` on the written trajectory gives the same
values as the analyses made during the run."""

from __future__ import annotations

import copy
import csv
import os
import signal
from pathlib import Path
from typing import Literal

import netCDF4
import numpy as np
import pytest
import xarray as xr
import yaml
from conftest import open_box_walls
from typer.testing import CliRunner

from granflow.cli import app
from granflow.engine.simulation import Simulation
from granflow.geometry.regions import BoxRegion
from granflow.interfaces import Analysis, AnalysisConfig, OutputDeclaration, OutputVariable
from granflow.io.study import StudyError, load_study
from granflow.plugin.registry import Registry
from granflow.testing import run_straight_and_resumed
from granflow.tools.analyse import load_analyses
from granflow_analyses import BedHeight
from granflow_analyses.bed import bed_height, coordination, solid_fraction

S = 0.02  # box side [m]
BEADS = {"density": 2500.0, "youngs_modulus": 5e6, "poissons_ratio": 0.25}
LOW = {"shape": "box", "lower": [0.0, 0.0, 0.0], "upper": [S, S, 0.012]}

ANALYSES = [
    {"type": "bed_height"},
    {"type": "solid_fraction", "region": LOW},
    {"type": "coordination", "name": "coordination_often",
     "when": {"kind": "every_steps", "steps": 10}},
    {"type": "wall_force", "walls": ["bottom", "xlo"]},
    {"type": "void_fraction_profile", "region": {"lower": [0.0, 0.0, 0.0],
                                                 "upper": [S, S, 0.03]},
     "thickness": 0.005, "per_material": True, "csv": True},
]
GROUPS = ["bed_height", "solid_fraction", "coordination_often", "wall_forces",
          "void_fraction"]


def study(steps: int = 100, every: int = 20) -> dict:
    return {
        "name": "analyses", "seed": 5,
        "materials": {"beads": dict(BEADS), "ore": dict(BEADS, density=3500.0)},
        "interaction_defaults": {"restitution": 0.5, "friction": 0.4},
        "contact": {"type": "hertz_mindlin"},
        "particles": [
            {"type": "random_fill", "material": m, "count": 40,
             "region": {"shape": "box", "lower": [0, 0, z0], "upper": [S, S, z0 + 0.015]},
             "size": {"kind": "uniform", "of": "diameter", "min": 0.0036, "max": 0.0044}}
            for m, z0 in (("beads", 0.0), ("ore", 0.015))],
        "walls": open_box_walls(S, "beads"),
        "analyses": copy.deepcopy(ANALYSES),
        "run": {"dt": 4e-5, "steps": steps, "impact_speed": 1.0},
        "output": {"path": "out.nc", "every_steps": every, "checkpoint_interval": 0.0},
    }


def groups_of(path: Path) -> dict[str, xr.Dataset]:
    out = {}
    for g in GROUPS:
        with xr.open_dataset(path, group=g) as ds:
            out[g] = ds.load()
    return out


@pytest.fixture(scope="module")
def written(tmp_path_factory) -> tuple[Path, Simulation]:
    tmp = tmp_path_factory.mktemp("run")
    path = tmp / "study.yaml"
    path.write_text(yaml.safe_dump(study(), sort_keys=False))
    sim = Simulation.from_study(load_study(path), output_path=tmp / "out.nc")
    sim.run()
    return tmp / "out.nc", sim


def test_each_analysis_has_its_group_and_time(written):
    out, _ = written
    with xr.open_dataset(out) as root:
        frames = root["time"].values
        pos = root["position"].values
        rad = root["radius"].values
        steps = root["step"].values
    np.testing.assert_array_equal(steps, [0, 20, 40, 60, 80, 100])
    g = groups_of(out)
    for name in ("bed_height", "solid_fraction", "wall_forces", "void_fraction"):
        np.testing.assert_array_equal(g[name]["time"].values, frames, err_msg=name)
    # its own trigger: every 10 steps, so records between frames too
    np.testing.assert_array_equal(g["coordination_often"]["step"].values,
                                  np.arange(0, 101, 10))
    # the records are the functions of the frames' state (the file holds it exactly)
    region = BoxRegion(lower=LOW["lower"], upper=LOW["upper"])
    for t in range(len(frames)):
        here = np.isfinite(pos[t, :, 0])
        p, r = pos[t][here], rad[here]
        assert g["bed_height"]["bed_height"].values[t] == bed_height(p, r)
        # solid_fraction's default volume is mass / density: the sphere itself here
        assert g["solid_fraction"]["solid_fraction"].values[t] == pytest.approx(
            solid_fraction(p, r, region), rel=1e-14)
        z, _ = coordination(p, r)
        assert g["coordination_often"]["coordination"].values[2 * t] == z
    wf = g["wall_forces"]
    assert list(wf["wall_name"].values) == ["bottom", "xlo"]
    with xr.open_dataset(out) as root:
        np.testing.assert_array_equal(wf["force"].values,
                                      root["wall_force"].values[:, [0, 1], :])
    np.testing.assert_allclose(wf["load"].values, -wf["force"].values[:, :, 2], rtol=1e-15)
    assert wf["force"].attrs["units"] == "N"
    assert g["void_fraction"].attrs["analysis"] == "void_fraction_profile"
    rows = list(csv.reader(out.with_name("out_void_fraction.csv").open()))
    assert rows[0][:2] == ["time", "step"] and len(rows) == 1 + len(frames)


def test_resume_cuts_the_groups_back_and_ends_the_same(tmp_path):
    """Interrupted after step 50 (records of coordination_often at 50, past the last
    restart file at the frame of step 40), resumed from step 40: every group ends with
    the records of the uninterrupted run, bit for bit."""
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(study(), sort_keys=False))
    run_straight_and_resumed(load_study(path), tmp_path, cut=50, resumed_at=40)
    whole, cut = groups_of(tmp_path / "whole" / "out.nc"), groups_of(tmp_path / "cut" /
                                                                    "out.nc")
    for name in GROUPS:
        xr.testing.assert_identical(cut[name], whole[name])
    a = (tmp_path / "whole" / "out_void_fraction.csv").read_text()
    assert (tmp_path / "cut" / "out_void_fraction.csv").read_text() == a


def test_granflow_analyse_gives_what_the_run_recorded(written, tmp_path):
    """The same analyses after the fact (named post_*, beside the run's own groups): the
    same values, bit for bit (the file holds the states exactly and the rows are in id
    order in both). coordination_often after the fact sees only the frames: its records
    are those of the run at the frames' steps."""
    out, _ = written
    post = copy.deepcopy(ANALYSES)
    for a, g in zip(post, GROUPS, strict=True):
        a["name"] = "post_" + g
    spec = tmp_path / "analyses.yaml"
    spec.write_text(yaml.safe_dump({"analyses": post}))
    new = tmp_path / "new.nc"
    res = CliRunner().invoke(app, ["analyse", str(out), str(spec), "-o", str(new)])
    assert res.exit_code == 0, res.output
    assert f"wrote {new}" in res.output
    during = groups_of(out)
    for g in GROUPS:
        with xr.open_dataset(new, group="post_" + g) as ds:
            after = ds.load()
        run = during[g]
        if g == "coordination_often":
            run = run.isel(time=slice(0, None, 2))
        for var in run.data_vars:
            np.testing.assert_array_equal(after[var].values, run[var].values,
                                          err_msg=f"{g}/{var}")
        np.testing.assert_array_equal(after["step"].values, run["step"].values)
    # a copy of the trajectory, plus the groups
    with netCDF4.Dataset(new) as nc, netCDF4.Dataset(out) as src:
        assert set(nc.groups) == set(src.groups) | {"post_" + g for g in GROUPS}
        np.testing.assert_array_equal(nc["position"][:], src["position"][:])
    assert (tmp_path / "new_post_void_fraction.csv").is_file()
    # the default output name; the run's own groups may not be written again
    spec.write_text(yaml.safe_dump({"analyses": [{"type": "bed_height", "name": "bh2",
                                                  "when": {"kind": "every_steps",
                                                           "steps": 40}}]}))
    res = CliRunner().invoke(app, ["analyse", str(out), str(spec)])
    assert res.exit_code == 0, res.output
    with xr.open_dataset(out.with_name("out_analysed.nc"), group="bh2") as ds:
        np.testing.assert_array_equal(ds["step"].values, [0, 40, 80])
    spec.write_text(yaml.safe_dump({"analyses": [{"type": "bed_height"}]}))
    res = CliRunner().invoke(app, ["analyse", str(out), str(spec), "-o", str(new)])
    assert res.exit_code == 2
    assert "already has a group 'bed_height'; give the analysis another name" in res.output


def test_granflow_analyse_says_why_a_group_is_empty(written, tmp_path):
    """An analysis whose schedule takes none of the frames (a run shorter than its
    ``after``) writes an empty group, and the command says why beside the count."""
    out, _ = written
    spec = tmp_path / "late.yaml"
    spec.write_text(yaml.safe_dump({"analyses": [
        {"type": "bed_height", "name": "late", "when": {"kind": "after", "time": 10.0}},
        {"type": "bed_height", "name": "all"}]}))
    res = CliRunner().invoke(app, ["analyse", str(out), str(spec), "-o",
                                   str(tmp_path / "late.nc")])
    assert res.exit_code == 0, res.output
    assert ("late: 0 records (its 'when' {kind: after, time: 10.0} takes none of the 6 "
            "frames at t = 0 ... 0.004 s)") in res.output
    assert "  all: 6 records\n" in res.output


def test_granflow_analyse_stops_between_frames_on_ctrl_c(written, tmp_path, monkeypatch):
    """SIGINT while the second frame is analysed: the command stops after that frame
    (not inside the analysis), exits 130 saying how far it got, and the output is a
    valid file holding the records of the frames done."""
    out, _ = written
    calls = []
    compute = BedHeight.compute

    def interrupted_on_the_second(self, view):
        calls.append(view.step)
        if len(calls) == 2:
            os.kill(os.getpid(), signal.SIGINT)
        return compute(self, view)

    monkeypatch.setattr(BedHeight, "compute", interrupted_on_the_second)
    spec = tmp_path / "bh.yaml"
    spec.write_text(yaml.safe_dump({"analyses": [{"type": "bed_height", "name": "bh"}]}))
    target = tmp_path / "cut.nc"
    res = CliRunner().invoke(app, ["analyse", str(out), str(spec), "-o", str(target)])
    assert res.exit_code == 130, res.output
    assert (f"interrupted (SIGINT) after 2 of 6 frames: {target} holds their records (a "
            "valid file)") in res.output
    assert len(calls) == 2
    with xr.open_dataset(target, group="bh") as ds:
        np.testing.assert_array_equal(ds["step"].values, [0, 20])


@pytest.mark.parametrize(("text", "message"), [
    ("analyses: [{type: bed_hight}]", "analyses[0].type: 'bed_hight' is not a valid type; "
                                     "valid:"),
    ("analyses: [{type: bed_height, colum: 0.01}]", "analyses[0].colum: unknown field"),
    ("analyses: [{type: solid_fraction}]", "analyses[0].region: required field missing"),
    ("analyses: [{type: bed_height}, {type: bed_height}]",
     "analyses[1].name: 'bed_height' is the output group of analyses[0] too"),
    ("analysis: [{type: bed_height}]", "analysis: unknown field"),
    ("analyses: []", "analyses: List should have at least 1 item"),
    ("analyses: [{type: wall_force, walls: [roof], name: w2}]",
     "wall_force.walls: no wall named 'roof'; the walls are ['bottom', 'xlo', 'xhi', "
     "'ylo', 'yhi']"),
])
def test_granflow_analyse_reports_bad_input(written, tmp_path, text, message):
    out, _ = written
    spec = tmp_path / "a.yaml"
    spec.write_text(text)
    res = CliRunner().invoke(app, ["analyse", str(out), str(spec)])
    assert res.exit_code == 2
    assert message in " ".join(res.output.split()), res.output


def test_granflow_analyse_refuses_what_is_not_a_trajectory(tmp_path):
    spec = tmp_path / "a.yaml"
    spec.write_text("analyses: [{type: bed_height}]")
    res = CliRunner().invoke(app, ["analyse", str(tmp_path / "none.nc"), str(spec)])
    assert res.exit_code == 2 and "no such file" in res.output
    with netCDF4.Dataset(tmp_path / "other.nc", "w") as nc:
        nc.createDimension("x", 1)
    res = CliRunner().invoke(app, ["analyse", str(tmp_path / "other.nc"), str(spec)])
    assert res.exit_code == 2 and "not a granflow trajectory file" in res.output


class _ContactList(Analysis):
    needs = frozenset({"simulation"})

    class Config(AnalysisConfig):
        type: Literal["contact_list"] = "contact_list"

    def declare(self, view):
        return OutputDeclaration([OutputVariable("n", ("time",), "1", "contacts")])

    def compute(self, view):
        return {"n": view.sim.contact_count}


def test_an_analysis_that_needs_the_simulation_is_refused_after_the_fact(tmp_path):
    registry = Registry()
    registry.add("analysis", BedHeight)
    registry.add("analysis", _ContactList)
    spec = tmp_path / "a.yaml"
    spec.write_text("analyses: [{type: bed_height}, {type: contact_list}]")
    with pytest.raises(StudyError, match=r"analyses\[1\]: 'contact_list' needs the live "
                                         r"simulation, so it cannot run on a written "
                                         r"trajectory"):
        load_analyses(spec, registry)


def test_a_group_named_like_a_frame_variable_is_refused(tmp_path):
    """netCDF groups and variables share names: the run stops at the start naming it."""
    data = study(steps=2)
    data["analyses"] = [{"type": "bed_height", "name": "position"}]
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    sim = Simulation.from_study(load_study(path), output_path=tmp_path / "out.nc")
    with pytest.raises(ValueError, match="record stream 'position': the output already "
                                         "has a variable of that name"):
        sim.run()
