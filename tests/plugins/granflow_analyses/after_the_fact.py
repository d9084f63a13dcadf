"""A run, and ``granflow analyse`` on its trajectory, for the run-versus-after tests: the same
analyses under other group names (``post_<group>``), compared with the run's records bit
for bit, and bad analyses refused with a message."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import xarray as xr
import yaml
from typer.testing import CliRunner

from granflow.cli import app
from granflow.engine.simulation import Simulation
from granflow.io.study import load_study


def run_study(data: dict, folder: Path) -> Path:
    """Run the study ``data`` (written to ``folder/study.yaml``); its output file."""
    path = folder / "study.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    Simulation.from_study(load_study(path), output_path=folder / "out.nc").run()
    return folder / "out.nc"


def analyse(trajectory: Path, analyses: list[dict], out: Path) -> object:
    """``granflow analyse trajectory analyses.yaml -o out``; the CLI's result."""
    spec = out.with_suffix(".yaml")
    spec.write_text(yaml.safe_dump({"analyses": analyses}, sort_keys=False))
    return CliRunner().invoke(app, ["analyse", str(trajectory), str(spec), "-o", str(out)])


def assert_analyse_gives_the_run_records(trajectory: Path, analyses: list[dict],
                                         groups: list[str], tmp_path: Path) -> None:
    """The ``analyses`` (whose records the run wrote to ``groups``) run again on the
    trajectory's frames write what the run wrote, variable by variable."""
    post = copy.deepcopy(analyses)
    for a, group in zip(post, groups, strict=True):
        a["name"] = "post_" + group
    new = tmp_path / "new.nc"
    res = analyse(trajectory, post, new)
    assert res.exit_code == 0, res.output
    for group in groups:
        with xr.open_dataset(trajectory, group=group) as run, \
                xr.open_dataset(new, group="post_" + group) as after:
            for var in run.data_vars:
                np.testing.assert_array_equal(after[var].values, run[var].values,
                                              err_msg=f"{group}/{var}")


def assert_analyse_refuses(trajectory: Path, analysis: dict, message: str,
                           tmp_path: Path) -> None:
    """``granflow analyse`` with ``analysis`` exits with code 2, saying ``message``."""
    res = analyse(trajectory, [analysis], tmp_path / "refused.nc")
    assert res.exit_code == 2, res.output
    assert message in " ".join(res.output.split()), res.output
