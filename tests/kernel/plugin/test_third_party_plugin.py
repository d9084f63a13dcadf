"""A contact law from another distribution plugs in through the entry-point group alone.

tests/third_party_plugin (distribution ``granflow-example-law`` 0.2.0, contact laws
``example_linear_elastic`` and ``example_hysteretic_spring``) is installed with pip into
a temporary directory, never into the test environment, and used by ``granflow``
subprocesses that have that directory on PYTHONPATH: ``granflow plugins`` lists it and
``granflow run`` runs a study with it.

The installed package and the ``granflow`` runner are the fixtures ``plugin_env`` and
``granflow_with_plugin`` of ``tests/conftest.py`` (shared with the schema test).
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
from pathlib import Path

import pytest
import xarray as xr

from granflow.plugin.registry import load_registry


def test_plugins_lists_the_third_party_law(plugin_env, granflow_with_plugin):
    proc = granflow_with_plugin("plugins")
    assert proc.returncode == 0, proc.stderr
    rows = {tuple(line.split()[:4]) for line in proc.stdout.splitlines()}  # then summary
    assert ("example_linear_elastic", "contact", "granflow-example-law", "0.2.0") in rows
    # its second law declares history slots (a kept scalar): registration accepts them
    assert ("example_hysteretic_spring", "contact", "granflow-example-law", "0.2.0") in rows
    # the built-in laws are still there, from granflow
    assert any(r[:3] == ("hertz_mindlin", "contact", "granflow") for r in rows)


STUDY = """\
name: third-party-law
materials:
  glass: {density: 2500.0, youngs_modulus: 1.0e7, poissons_ratio: 0.25}
interactions:
  - {materials: [glass, glass], restitution: 0.5, friction: 0.3}
contact: {type: example_linear_elastic, stiffness: 1.0e4}
particles:
  - type: explicit
    material: glass
    radius: 0.005
    positions: [[0.0, 0.0, 0.0], [0.011, 0.0, 0.0]]
    velocities: [[0.5, 0.0, 0.0], [-0.5, 0.0, 0.0]]
gravity: [0.0, 0.0, 0.0]
run: {dt: 1.0e-5, steps: 300}
output: {path: law.nc, every_steps: 10}
"""


def test_run_with_the_third_party_law(plugin_env, granflow_with_plugin, tmp_path):
    study = tmp_path / "study.yaml"
    study.write_text(STUDY)
    proc = granflow_with_plugin("run", study, "-q", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "done: 300 steps" in proc.stdout
    # its kernels are granflow's skeleton around the law's force function
    kernels = Path(plugin_env["GRANFLOW_KERNEL_DIR"])
    assert "example_linear_elastic" in {p.name.rpartition("_")[0]
                                        for p in kernels.glob("*.py")}
    with xr.open_dataset(tmp_path / "law.nc") as ds:
        assert "example_linear_elastic (contact) from granflow-example-law 0.2.0" in (
            ds.attrs["plugins"])
        assert ds["contact_count"].values.max() == 1  # they met ...
        assert ds["contact_count"].values[-1] == 0    # ... and parted
        v = ds["velocity"].values[-1]
    # The law has no damping, so it ignores the study's restitution 0.5 and the spheres
    # part at their approach speed. dt = 1e-5 s is 1.2 % of the contact time
    # pi sqrt(m*/k) = 8.1e-4 s; velocity Verlet's error there is ~1e-4 (second order),
    # so 1e-3 tells an elastic rebound from any dissipation worth the name.
    assert v[1, 0] - v[0, 0] == pytest.approx(1.0, rel=1e-3)
    assert v[0, 0] == pytest.approx(-v[1, 0], rel=1e-12)  # momentum: equal masses


def test_test_environment_stays_clean(plugin_env):
    """The install went to a temporary directory: this process sees no such plugin."""
    with pytest.raises(importlib.metadata.PackageNotFoundError):
        importlib.metadata.distribution("granflow-example-law")
    assert "example_linear_elastic" not in load_registry().plugins["contact"]
