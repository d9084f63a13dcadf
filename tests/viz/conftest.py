"""Fixtures of the viz tests (the trajectories are made in viz_helpers.py)."""

from __future__ import annotations

from pathlib import Path

import pytest
from viz_helpers import SMALL, TIMES, write_trajectory


@pytest.fixture
def small_trajectory(tmp_path: Path) -> Path:
    return write_trajectory(tmp_path / "small.nc", SMALL, TIMES)
