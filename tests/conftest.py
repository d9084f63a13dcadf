"""Shared fixtures: study factories in the spirit of HOOMD's snapshot factories."""

from __future__ import annotations

import copy
import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
STUDIES = ROOT / "studies"


def material(density: float, youngs_modulus: float, poissons_ratio: float) -> dict:
    """A study's material entry (``materials.<name>``)."""
    return {"density": density, "youngs_modulus": youngs_modulus,
            "poissons_ratio": poissons_ratio}


def glass_spheres_study(name: str, seed: int, positions: list, **keys) -> dict:
    """A study of 1 mm glass spheres (soft: E = 10 MPa) at ``positions`` [m] under
    Hertz-Mindlin (e = 0.5, mu = 0.3); ``keys`` adds or replaces study keys."""
    return {
        "name": name, "seed": seed,
        "materials": {"glass": material(2500.0, 1e7, 0.25)},
        "interactions": [{"materials": ["glass", "glass"], "restitution": 0.5,
                          "friction": 0.3}],
        "contact": {"type": "hertz_mindlin"},
        "particles": [{"type": "explicit", "material": "glass", "radius": 0.001,
                       "positions": positions}],
        **keys,
    }


def open_box_walls(side: float, material: str) -> list[dict]:
    """The study's ``walls`` of an open-topped square box on z = 0: the floor and the four
    sides x = 0, x = ``side``, y = 0, y = ``side`` [m], every normal pointing inward."""
    planes = [("bottom", [0, 0, 0], [0, 0, 1]), ("xlo", [0, 0, 0], [1, 0, 0]),
              ("xhi", [side, 0, 0], [-1, 0, 0]), ("ylo", [0, 0, 0], [0, 1, 0]),
              ("yhi", [0, side, 0], [0, -1, 0])]
    return [{"type": "plane", "name": n, "material": material, "point": p, "normal": q}
            for n, p, q in planes]


@pytest.fixture
def two_sphere_data() -> dict:
    """The two-sphere impact study of studies/ as a dict (a fresh copy each time)."""
    return copy.deepcopy(yaml.safe_load((STUDIES / "two_sphere_impact.yaml").read_text()))


@pytest.fixture
def write_study(tmp_path):
    """Write a study dict to a YAML file in tmp_path and return its path."""

    def _write(data: dict, name: str = "study.yaml") -> Path:
        path = tmp_path / name
        path.write_text(yaml.safe_dump(data, sort_keys=False))
        return path

    return _write


# ------------------------------------------------------------------ third-party plugin
#
# tests/third_party_plugin is installed with pip into a temporary directory, never into
# the test environment; ``pip install --no-build-isolation`` builds with the setuptools of
# this environment, which needs a ``bdist_wheel`` command: setuptools >= 70.1 has one,
# older ones take it from the ``wheel`` package. Without either the tests are skipped.


def _can_build() -> str | None:
    """Why pip cannot build the plugin here, or None."""
    if importlib.util.find_spec("setuptools") is None:
        return "setuptools is not installed"
    if (importlib.util.find_spec("setuptools.command.bdist_wheel") is None
            and importlib.util.find_spec("wheel") is None):
        return ("pip --no-build-isolation needs bdist_wheel: install setuptools >= 70.1 or "
                "the wheel package (the test extra should list one of them)")
    return None


@pytest.fixture(scope="session")
def plugin_env(tmp_path_factory) -> dict:
    """Environment for subprocesses that see the installed example plugin."""
    reason = _can_build()
    if reason:
        pytest.skip(reason)
    work = tmp_path_factory.mktemp("plugin")
    # build from a copy: setuptools writes build/ and *.egg-info beside the sources
    src = work / "src"
    shutil.copytree(ROOT / "tests" / "third_party_plugin", src, ignore=shutil.ignore_patterns(
        "__pycache__", "build", "*.egg-info", "tests"))
    target = work / "site"
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "--no-build-isolation",
         "--no-index", "--disable-pip-version-check", "--quiet", "--target", str(target),
         str(src)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert (target / "granflow_example_law").is_dir()
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [str(target)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    # the example law's kernels are generated from granflow's skeleton beside the install
    # (keyed by its path: a temporary install would leave one module per run in the user's
    # kernel folder)
    env["GRANFLOW_KERNEL_DIR"] = str(work / "kernels")
    return env


def run_granflow(env: dict, *args, cwd=None) -> subprocess.CompletedProcess:
    """``granflow ARGS`` in a subprocess with ``env`` (see plugin_env)."""
    return subprocess.run([sys.executable, "-m", "granflow.cli", *map(str, args)],
                          capture_output=True, text=True, env=env, cwd=cwd, timeout=300)


@pytest.fixture
def granflow_with_plugin(plugin_env):
    """``granflow_with_plugin(*args, cwd=None)``: the granflow command with the example
    plugin installed."""
    return lambda *args, cwd=None: run_granflow(plugin_env, *args, cwd=cwd)
