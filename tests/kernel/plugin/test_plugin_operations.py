"""A third-party operation that adds a force, and plugins that fail during set-up.

The example operation ``example_push`` (tests/third_party_plugin) is imported from its
source and registered in a registry of this test's own beside the built-ins, so the
study runs in this process (tests/kernel/plugin/test_third_party_plugin.py installs the package and
runs it through ``granflow run``).
"""

from __future__ import annotations

import copy
import sys
from pathlib import Path
from typing import Literal

import numpy as np
import pytest
import yaml
from conftest import glass_spheres_study

from granflow.engine.simulation import Simulation
from granflow.interfaces import Operation, PluginConfig
from granflow.io.study import LoadedStudy, StudyError, build_study_model
from granflow.plugin.registry import Registry, load_registry

ROOT = next(p for p in Path(__file__).resolve().parents if (p / "pyproject.toml").is_file())
sys.path.insert(0, str(ROOT / "tests" / "third_party_plugin"))
from granflow_example_law.operations import ConstantPush  # noqa: E402


class FailsInAttach(Operation):
    class Config(PluginConfig):
        type: Literal["test_fails_in_attach"] = "test_fails_in_attach"
        error: str = "value"

    def attach(self, sim) -> None:
        if self.config.error == "value":
            raise ValueError("walls: 'hopper' is not a wall of the study")
        raise KeyError("a bug in the plugin")


def registry() -> Registry:
    reg = Registry()
    reg.plugins = copy.deepcopy(load_registry().plugins)
    reg.add("operation", ConstantPush)
    reg.add("operation", FailsInAttach)
    return reg


def build(tmp_path: Path, data: dict) -> Simulation:
    reg = registry()
    model = build_study_model(reg).model_validate(data)
    loaded = LoadedStudy(model, yaml.safe_dump(data), tmp_path, "study.yaml")
    return Simulation.from_study(loaded, registry=reg)


def study(operations: list, steps: int = 2000) -> dict:
    return glass_spheres_study(
        "push", 1, [[0.0, 0.0, 0.0], [0.0, 0.01, 0.0]], gravity=[0.0, 0.0, 0.0],
        operations=operations, run={"dt": 1e-5, "steps": steps})


def test_an_operation_that_adds_a_force_runs_and_its_work_is_booked(tmp_path):
    """Two free spheres at rest, no gravity, pushed by 1 mN along x: the kinetic energy
    grows from zero, which the guard used to take for an instability at step 1 (nothing
    was 'available'). The kernel books the force's work for the operation; for a constant
    force on a free particle the work is F . dx = 1/2 m v^2 exactly in velocity Verlet, so
    the books equal the kinetic energy to round-off."""
    sim = build(tmp_path, study([{"type": "example_push", "force": [1e-3, 0.0, 0.0],
                                  "materials": ["glass"]}]))
    sim.run()
    ke = sum(sim.kinetic_energy)
    m = sim.state.mass[0]
    t = sim.time
    assert sim.state.velocity[0, 0] == pytest.approx(1e-3 / m * t, rel=1e-9)
    booked = sim.energy_by_source["operations[0] (example_push)"]
    assert booked == pytest.approx(ke, rel=1e-6)
    np.testing.assert_allclose(sim.energy_injected, booked, rtol=1e-12)


def test_a_plugin_value_error_in_attach_is_a_clean_study_error(tmp_path):
    with pytest.raises(StudyError) as info:
        build(tmp_path, study([{"type": "example_push", "force": [1e-3, 0, 0],
                                "materials": ["glass"]},
                               {"type": "test_fails_in_attach"}]))
    assert str(info.value) == "operations[1]: walls: 'hopper' is not a wall of the study"


def test_a_plugin_bug_in_attach_names_the_plugin_and_hides_the_traceback(tmp_path,
                                                                         monkeypatch):
    data = study([{"type": "test_fails_in_attach", "error": "bug"}])
    monkeypatch.delenv("GRANFLOW_DEBUG", raising=False)
    with pytest.raises(StudyError, match=r"operations\[0\]: the plugin failed while setting "
                                         r"up the study: KeyError: 'a bug in the plugin' "
                                         r"\(set GRANFLOW_DEBUG=1"):
        build(tmp_path, data)
    monkeypatch.setenv("GRANFLOW_DEBUG", "1")
    with pytest.raises(KeyError):
        build(tmp_path, data)
