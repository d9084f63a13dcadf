"""The restitution calibrations kept between processes (restitution._Store): a second
process reads the same numbers to the bit without importing scipy; a corrupt, foreign
or unwritable store changes no number."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from granflow_contact_laws import restitution as rest

SCRIPT = """
import json, sys
from granflow_contact_laws import restitution as r
out = {"beta": r.hertz_damping_coefficient(0.5), "zeta": r.linear_damping_ratio(0.3),
       "hertz": r.hertz_collision(0.5).__dict__, "linear": r.linear_collision(0.3).__dict__,
       "scipy": sorted(m for m in ("scipy.integrate", "scipy.optimize") if m in sys.modules)}
print(json.dumps(out))
"""


def run_in_process(kernel_dir: Path) -> dict:
    env = dict(os.environ, GRANFLOW_KERNEL_DIR=str(kernel_dir))
    done = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True,
                          env=env, check=True)
    return json.loads(done.stdout)


def test_a_second_process_reads_the_same_numbers_without_scipy(tmp_path):
    first = run_in_process(tmp_path)
    assert first.pop("scipy") == ["scipy.integrate", "scipy.optimize"]
    assert (tmp_path / rest.STORE_NAME).is_file()
    second = run_in_process(tmp_path)
    assert second.pop("scipy") == []
    assert second == first      # floats through repr: the same to the bit
    # and what this process computes itself (its own caches, whatever store it has)
    assert first["beta"] == rest.hertz_damping_coefficient(0.5)
    assert first["hertz"] == rest.hertz_collision(0.5).__dict__


@pytest.mark.parametrize("text", ["{not json", json.dumps({"key": "other", "entries": {
    "calibration hertz 0.5": 0.123}}), json.dumps([1, 2])])
def test_a_corrupt_or_foreign_store_is_ignored_and_rewritten(tmp_path, text):
    want = run_in_process(tmp_path / "clean")
    want.pop("scipy")
    (tmp_path / rest.STORE_NAME).write_text(text)
    got = run_in_process(tmp_path)
    assert got.pop("scipy") == ["scipy.integrate", "scipy.optimize"]
    assert got == want
    stored = json.loads((tmp_path / rest.STORE_NAME).read_text())
    assert stored["key"] == rest._Store.key()


def test_an_unwritable_store_folder_changes_no_number(tmp_path):
    want = run_in_process(tmp_path / "clean")
    want.pop("scipy")
    blocked = tmp_path / "file"
    blocked.write_text("a file where the folder would be")
    got = run_in_process(blocked)
    got.pop("scipy")
    assert got == want
