"""The ``granflow`` command line: run, validate, schema, plugins, info, errors, resume.

Most commands run in-process with typer's CliRunner (stdout and stderr apart, exit codes
kept). What only a real process shows runs as ``python -m granflow.cli``: that user
errors print no traceback, and that Ctrl-C (SIGINT) leaves a file ``--resume`` continues.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml
from typer.testing import CliRunner

import granflow
from granflow.cli import app, schema_text
from granflow.engine.checkpoint import resume
from granflow.engine.simulation import Simulation
from granflow.io.study import load_study

ROOT = next(p for p in Path(__file__).resolve().parents if (p / "pyproject.toml").is_file())
TWO_SPHERE = ROOT / "studies" / "two_sphere_impact.yaml"


def invoke(*args: str):
    return CliRunner().invoke(app, [str(a) for a in args])


def run_cli(*args, timeout: float = 120, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "granflow.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, **kw)


def interrupt_at(sim: Simulation, step: int) -> None:
    """Run ``sim``, press Ctrl-C after ``step`` and close it, as `granflow run` does."""

    def interrupt(s):
        if s.step_count == step:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sim.run(progress=interrupt, progress_every=0.0)
    sim.close()


def assert_clean_failure(result, code: int = 2) -> str:
    """Non-zero exit with an ``error:`` line and no traceback; returns stderr."""
    assert result.exit_code == code, (result.exit_code, result.stdout, result.stderr)
    assert isinstance(result.exception, SystemExit), result.exception
    assert "Traceback" not in result.stderr
    assert "error:" in result.stderr
    return result.stderr


# --------------------------------------------------------------------------- run


@pytest.fixture(scope="module")
def two_sphere_output(tmp_path_factory):
    """``granflow run`` of the two-sphere study with -o and --set (50 frames, not 1000)."""
    work = tmp_path_factory.mktemp("run")
    out = work / "sub" / "impact.nc"
    cwd = os.getcwd()
    os.chdir(work)  # where output.path (two_sphere_impact.nc) would land without -o
    try:
        result = invoke("run", TWO_SPHERE, "-o", out, "--set", "output.every=2e-6", "-q")
    finally:
        os.chdir(cwd)
    return work, out, result


def test_run_writes_the_output_and_a_summary(two_sphere_output):
    work, out, result = two_sphere_output
    assert result.exit_code == 0, result.stderr
    assert out.is_file()
    assert not (work / "two_sphere_impact.nc").exists(), "-o did not replace output.path"
    summary = result.stdout
    assert re.search(r"done: 1000 steps in [0-9.]+ s, [0-9,]+ particle-steps/s", summary)
    assert f"wrote {out}" in summary
    # the time-step report goes to stderr, not into the summary
    assert "Rayleigh time" in result.stderr


def test_run_output_has_the_required_layout(two_sphere_output):
    _work, out, _result = two_sphere_output
    with xr.open_dataset(out) as ds:
        assert {"time", "particle", "spatial"} <= set(ds.dims)
        assert ds.sizes["particle"] == 2 and ds.sizes["spatial"] == 3
        # --set output.every=2e-6 over 1e-4 s: 50 frames after the one at t = 0
        assert ds.sizes["time"] == 51
        np.testing.assert_allclose(ds["time"].values, np.arange(51) * 2e-6, rtol=1e-9)
        required = {
            "particle_id": ("particle",), "radius": ("particle",),
            "material": ("particle",), "position": ("time", "particle", "spatial"),
            "velocity": ("time", "particle", "spatial"),
            "angular_velocity": ("time", "particle", "spatial"),
            "kinetic_energy": ("time",), "kinetic_energy_translational": ("time",),
            "kinetic_energy_rotational": ("time",), "contact_count": ("time",),
        }
        for name, dims in required.items():
            assert name in ds.variables, name
            assert ds[name].dims == dims, (name, ds[name].dims)
        for name, var in ds.variables.items():
            assert var.attrs.get("units"), f"{name} has no units"
            assert var.attrs.get("long_name"), f"{name} has no long_name"
        assert list(np.atleast_1d(ds["material"].attrs["material_names"])) == ["glass",
                                                                            "steel"]
        assert ds["material"].values.tolist() == [0, 0]
        np.testing.assert_array_equal(ds["particle_id"].values, [0, 1])
        np.testing.assert_array_equal(ds["radius"].values, [0.01, 0.01])
        np.testing.assert_allclose(ds["position"].values[0],
                                   [[0.0, 0.0, 0.05], [0.0201, 0.0, 0.05]], rtol=1e-15)
        ke = ds["kinetic_energy"].values
        np.testing.assert_allclose(
            ke, ds["kinetic_energy_translational"].values
            + ds["kinetic_energy_rotational"].values, rtol=1e-15)
        assert ds["contact_count"].values.max() == 1  # the spheres touched
        assert ds["contact_count"].values[-1] == 0    # and parted
        attrs = ds.attrs
        assert attrs["study"].startswith(TWO_SPHERE.read_text())
        assert "# overrides: output.every=2e-6" in attrs["study"]
        assert attrs["study_overrides"] == "output.every=2e-6"
        assert attrs["granflow_version"] == granflow.__version__
        assert int(attrs["seed"]) == 1
        assert re.search(r"hertz_mindlin \(contact\) from granflow", attrs["plugins"])


def test_info_summarises_the_output(two_sphere_output):
    _work, out, _result = two_sphere_output
    result = invoke("info", out)
    assert result.exit_code == 0, result.stderr
    text = result.stdout
    assert "study:            two-sphere-impact" in text
    assert "frames:           51" in text
    assert "materials:        0=glass, 1=steel" in text
    assert re.search(r"position\(time, particle, spatial\)\s+\[m\]", text)


def test_info_on_a_file_that_is_not_netcdf(tmp_path):
    bad = tmp_path / "not.nc"
    bad.write_text("hello")
    assert "not.nc" in assert_clean_failure(invoke("info", bad))
    assert "no such file" in assert_clean_failure(invoke("info", tmp_path / "none.nc"))


# --------------------------------------------------------------------------- validate etc.


def test_validate(tmp_path):
    result = invoke("validate", TWO_SPHERE)
    assert result.exit_code == 0, result.stderr
    assert f"{TWO_SPHERE}: valid (2 particles, 1 walls, 1000 steps)" in result.stdout
    assert "Rayleigh time" in result.stdout
    result = invoke("validate", TWO_SPHERE, "--set", "run.steps=7", "--set",
                    "run.duration=null")
    assert result.exit_code == 0, result.stderr
    assert "7 steps" in result.stdout


def test_schema_writes_the_json_schema(tmp_path):
    out = tmp_path / "nested" / "study.schema.json"
    result = invoke("schema", "-o", out)
    assert result.exit_code == 0, result.stderr
    assert out.read_text() == schema_text()
    schema = json.loads(out.read_text())
    assert {"materials", "run", "contact", "particles", "walls"} <= set(schema["properties"])
    assert {"name", "materials", "run", "contact"} <= set(schema["required"])


def test_plugins_lists_name_kind_distribution_version():
    result = invoke("plugins")
    assert result.exit_code == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[0].split() == ["name", "kind", "distribution", "version", "summary"]
    rows = {tuple(line.split()[:4]) for line in lines[1:]}  # the summary follows
    version = granflow.__version__
    for name, kind in (("hertz_mindlin", "contact"), ("linear_spring_dashpot", "contact"),
                       ("constant_torque", "rolling"), ("plane", "wall"),
                       ("mesh", "wall"), ("random_fill", "insertion")):
        assert (name, kind, "granflow", version) in rows, (name, result.stdout)


# --------------------------------------------------------------------------- user errors


def test_user_errors_exit_nonzero_without_traceback(tmp_path, two_sphere_data):
    """In a real process: bad restitution, a missing file, malformed YAML."""
    two_sphere_data["interactions"][0]["restitution"] = 1.7
    bad_e = tmp_path / "bad_e.yaml"
    bad_e.write_text(yaml.safe_dump(two_sphere_data, sort_keys=False))
    malformed = tmp_path / "malformed.yaml"
    malformed.write_text("name: x\nrun:\n  dt: [1.0\n  steps: 3\n")
    cases = {
        bad_e: "interactions[0].restitution: 1.7 is not in (0, 1]",
        tmp_path / "missing.yaml": "not found",
        malformed: "malformed YAML at line",
    }
    for path, message in cases.items():
        proc = run_cli("run", path, "-o", tmp_path / "x.nc", cwd=tmp_path)
        assert proc.returncode == 2, (path, proc.returncode, proc.stderr)
        assert message in proc.stderr, (path, proc.stderr)
        assert "Traceback" not in proc.stderr, proc.stderr
        assert not (tmp_path / "x.nc").exists()


def test_bad_override_is_a_user_error(tmp_path):
    text = assert_clean_failure(invoke("validate", TWO_SPHERE, "--set", "run.dt"))
    assert "expected dotted.path=value" in text
    text = assert_clean_failure(invoke("validate", TWO_SPHERE, "--set",
                                       "particles[5].radius=1"))
    assert "does not exist" in text


# --------------------------------------------------------------------------- instability


UNSTABLE = """\
name: unstable
materials:
  glass: {density: 2500.0, youngs_modulus: 6.0e10, poissons_ratio: 0.23}
interactions:
  - {materials: [glass, glass], restitution: 0.5, friction: 0.3}
contact: {type: hertz_mindlin}
particles:
  - type: explicit
    material: glass
    radius: 0.005
    positions: [[0.0, 0.0, 0.0], [0.02, 0.0, 0.0]]
    velocities: [[500.0, 0.0, 0.0], [-500.0, 0.0, 0.0]]
gravity: [0.0, 0.0, 0.0]
# the time step is checked for a 1 m/s impact; the spheres meet at 1000 m/s
run: {dt_rayleigh_fraction: 0.1, steps: 100, impact_speed: 1.0}
guard: {max_overlap_fraction: 0.05}
output: {path: unstable.nc, every_steps: 4}
"""


def test_unstable_run_exits_3_and_leaves_a_valid_file(tmp_path):
    study = tmp_path / "unstable.yaml"
    study.write_text(UNSTABLE)
    out = tmp_path / "unstable.nc"
    result = invoke("run", study, "-o", out, "-q")
    text = assert_clean_failure(result, code=3)
    match = re.search(r"unstable at step (\d+)", text)
    assert match, text
    failed_at = int(match.group(1))
    assert "particle 0" in text and "particle 1" in text and "dt below" in text
    with xr.open_dataset(out) as ds:
        steps = ds["step"].values
        assert np.isfinite(ds["time"].values).all()
        assert np.isfinite(ds["position"].values).all()
        # frames every 4 steps, up to the last one before the failing step
        assert steps.tolist() == list(range(0, failed_at, 4))
        last = float(ds["time"].values[-1])
    assert f"valid up to its last frame, t = {last:.6g} s" in text
    assert invoke("info", out).exit_code == 0


# --------------------------------------------------------------------------- resume

RESUME_STUDY = """\
# A hundred beads poured into a box, with sliding and rolling (EPSD) history on particle
# and wall contacts, so that a resume must restore every kind of contact state.
name: resume-check
seed: 7
materials:
  beads: {density: 2500.0, youngs_modulus: 5.0e6, poissons_ratio: 0.25}
interactions:
  - {materials: [beads, beads], restitution: 0.5, friction: 0.5, rolling_friction: 0.05}
contact: {type: hertz_mindlin}
rolling: {type: epsd}
particles:
  - type: random_fill
    material: beads
    region: {shape: box, lower: [0.0, 0.0, 0.0], upper: [0.04, 0.04, 0.03]}
    size: {kind: normal, of: diameter, mean: 0.004, std: 0.0002}
    count: 100
    velocity: [0.0, 0.0, -0.5]
walls:
  - {type: box, name: box, lower: [0.0, 0.0, 0.0], upper: [0.04, 0.04, 0.08],
     open_top: true, material: beads}
run: {dt_rayleigh_fraction: 0.1, steps: 3000}
output: {path: resume.nc, every_steps: 100, checkpoint_interval: 0}
"""

VECTORS = ("position", "velocity", "angular_velocity")
SERIES = ("time", "step", "kinetic_energy", "contact_count", "wall_contact_count",
          "wall_force")


def assert_same_files(a: Path, b: Path) -> None:
    with xr.open_dataset(a) as da, xr.open_dataset(b) as db:
        assert da.sizes == db.sizes
        for name in VECTORS + SERIES:
            np.testing.assert_array_equal(da[name].values, db[name].values, err_msg=name)


@pytest.fixture
def resume_study(tmp_path) -> Path:
    path = tmp_path / "resume.yaml"
    path.write_text(RESUME_STUDY)
    return path


def test_resume_after_interrupt_is_bit_for_bit(resume_study, tmp_path):
    """In-process: an interrupt at step 1117 (between frames) then a resume from the last
    restart file gives the state and file of an uninterrupted run, bit for bit."""
    loaded = load_study(resume_study, ["run.steps=1500"])
    whole = Simulation.from_study(loaded, output_path=tmp_path / "whole.nc")
    whole.run()
    with xr.open_dataset(tmp_path / "whole.nc") as ds:
        at = ds.isel(time=int(np.flatnonzero(ds["step"].values == 1100)[0]))
        # the restart file at step 1100 must carry particle and wall contact history
        assert int(at["contact_count"]) > 0 and int(at["wall_contact_count"]) > 0

    interrupt_at(Simulation.from_study(loaded, output_path=tmp_path / "cut.nc"), 1117)
    restart = tmp_path / "cut.restart.npz"
    assert restart.is_file()

    again = Simulation.from_study(loaded, output_path=tmp_path / "cut.nc")
    assert resume(again)
    assert again.step_count == 1100  # the last frame (every 100 steps) before 1117
    again.run()
    assert again.step_count == whole.step_count
    n = whole.state.n
    for name in VECTORS + ("force", "torque"):
        np.testing.assert_array_equal(getattr(again.state, name)[:n],
                                      getattr(whole.state, name)[:n], err_msg=name)
    for name, hist in whole.neighbours.history.items():
        np.testing.assert_array_equal(again.neighbours.history[name], hist, err_msg=name)
    assert not restart.exists(), "a finished run keeps no restart file"
    assert_same_files(tmp_path / "whole.nc", tmp_path / "cut.nc")


def _restart_step(path: Path) -> int:
    try:
        with np.load(path) as z:
            return int(z["scalars"][1])
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return -1  # not there yet


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_sigint_then_resume_matches_an_uninterrupted_run(resume_study, tmp_path, signum):
    """A real `granflow run` stopped with SIGINT (Ctrl-C) or SIGTERM (a cluster scheduler)
    once its restart file is a sixth of the way in exits 130 with a hint, having written a
    restart file of the step it stopped at; `--resume` continues from that very step (it
    loses nothing) and finishes it to the uninterrupted file."""
    whole = tmp_path / "whole.nc"
    result = invoke("run", resume_study, "-o", whole, "-q")
    assert result.exit_code == 0, result.stderr

    cut = tmp_path / "cut.nc"
    restart = tmp_path / "cut.restart.npz"
    proc = subprocess.Popen(
        [sys.executable, "-m", "granflow.cli", "run", str(resume_study), "-o", str(cut),
         "-q"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while _restart_step(restart) < 500 and proc.poll() is None:
            assert time.monotonic() < deadline, "no restart file past step 500"
            time.sleep(0.005)
        assert proc.poll() is None, "the run ended before it could be interrupted"
        proc.send_signal(signum)
        _out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err
    assert "interrupted at step" in err and "--resume" in err and "Traceback" not in err
    assert signal.Signals(signum).name in err and "restart file" in err
    stopped = int(re.search(r"interrupted at step (\d+)", err).group(1))
    assert 500 <= stopped < 3000
    assert restart.is_file()
    with xr.open_dataset(cut) as ds:  # readable as it was left
        assert ds.sizes["time"] >= 6

    proc = run_cli("run", resume_study, "-o", cut, "--resume", "-q")
    assert proc.returncode == 0, proc.stderr
    match = re.search(r"resumed at step (\d+)", proc.stderr)
    assert match and int(match.group(1)) == stopped, proc.stderr
    assert not restart.exists()
    assert_same_files(whole, cut)


def test_resume_without_restart_file_starts_afresh(resume_study, tmp_path):
    result = invoke("run", resume_study, "-o", tmp_path / "fresh.nc", "--resume", "-q",
                    "--set", "run.steps=40")
    assert result.exit_code == 0, result.stderr
    assert "no restart file found: starting from the beginning" in result.stderr


def test_resume_refuses_a_changed_study(resume_study, tmp_path):
    loaded = load_study(resume_study, ["run.steps=300"])
    interrupt_at(Simulation.from_study(loaded, output_path=tmp_path / "r.nc"), 150)
    result = invoke("run", resume_study, "-o", tmp_path / "r.nc", "--resume", "-q",
                    "--set", "run.steps=320")
    text = assert_clean_failure(result)
    assert "different study text" in text


def test_command_listing_gives_each_command_one_unbroken_paragraph():
    """``granflow --help`` lists each command with its docstring's first paragraph on
    one line (the docstring's own line breaks had cut sentences in the listing)."""
    import inspect

    from granflow import cli

    infos = list(cli.app.registered_commands)
    for group in cli.app.registered_groups:
        infos += group.typer_instance.registered_commands
    assert len(infos) > 10
    for info in infos:
        first = inspect.getdoc(info.callback).split("\n\n")[0]
        assert info.short_help == " ".join(first.split()), info.callback.__name__
        assert "\n" not in info.short_help
