"""Shared fixtures: study factories in the spirit of HOOMD's snapshot factories."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
STUDIES = ROOT / "studies"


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
