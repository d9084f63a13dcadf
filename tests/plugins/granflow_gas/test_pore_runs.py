"""The gas analyses end to end: in a study's ``analyses:`` during a run, and after the
run on its trajectory with ``granflow analyse`` (the same records)."""

from __future__ import annotations

import numpy as np
import xarray as xr
import yaml
from conftest import open_box_walls
from typer.testing import CliRunner

from granflow.cli import app
from granflow.engine.simulation import Simulation
from granflow.io.study import load_study

S = 0.012  # box side [m]
ANALYSES = [
    {"type": "porous_bed_flow", "region": {"lower": [0, 0, 0], "upper": [S, S, 0.012]},
     "cells": [2, 2, 4], "superficial_velocity": 0.05},
    {"type": "pore_flow", "region": {"lower": [0, 0, 0], "upper": [S, S, 0.012]},
     "voxel_size": 0.001, "superficial_velocity": 0.05},
]


def study() -> dict:
    return {
        "name": "gas", "seed": 3,
        "materials": {"beads": {"density": 2500.0, "youngs_modulus": 5e6,
                                "poissons_ratio": 0.25}},
        "interaction_defaults": {"restitution": 0.5, "friction": 0.4},
        "contact": {"type": "hertz_mindlin"},
        "particles": [{"type": "random_fill", "material": "beads", "count": 20,
                       "region": {"shape": "box", "lower": [0, 0, 0],
                                  "upper": [S, S, 0.012]},
                       "size": {"kind": "constant", "diameter": 0.003}}],
        "walls": open_box_walls(S, "beads"),
        "analyses": ANALYSES,
        "run": {"dt": 4e-5, "steps": 20, "impact_speed": 1.0},
        "output": {"path": "out.nc", "every_steps": 10, "checkpoint_interval": 0.0},
    }


def test_during_the_run_and_after_it(tmp_path):
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(study(), sort_keys=False))
    Simulation.from_study(load_study(path), output_path=tmp_path / "out.nc").run()
    out = tmp_path / "out.nc"
    run = {}
    for g in ("porous_bed_flow", "pore_flow"):
        with xr.open_dataset(out, group=g) as ds:
            run[g] = ds.load()
    porous, pore = run["porous_bed_flow"], run["pore_flow"]
    np.testing.assert_array_equal(pore["step"].values, [0, 10, 20])
    assert np.all(porous["pressure_drop"].values > 0)
    assert np.all(pore["pressure_drop"].values > 0)
    assert np.all(pore["mdct_pressure_drop"].values > 0)
    assert pore["pressure_drop"].attrs["units"] == "Pa"
    assert pore["layer_pressure"].dims == ("time", "layer")
    np.testing.assert_allclose(pore["superficial_velocity"].values, 0.05, rtol=1e-8)
    # after the fact: the same records
    post = [dict(a, name="post_" + a["type"]) for a in ANALYSES]
    spec = tmp_path / "analyses.yaml"
    spec.write_text(yaml.safe_dump({"analyses": post}))
    new = tmp_path / "new.nc"
    res = CliRunner().invoke(app, ["analyse", str(out), str(spec), "-o", str(new)])
    assert res.exit_code == 0, res.output
    for g, ds in run.items():
        with xr.open_dataset(new, group="post_" + g) as after:
            for var in ("pressure_drop", "layer_pressure"):
                np.testing.assert_allclose(after[var].values, ds[var].values, rtol=1e-9,
                                           err_msg=f"{g}/{var}")
