"""The committed JSON Schema of a study file is what ``granflow schema`` writes now.

The schema is assembled from the plugins' Config models, so any change to a built-in
plugin's options changes it; this test fails until schemas/study.schema.json is
regenerated. Plugins from other distributions (a developer's locally installed one) are
not in it: ``granflow schema`` writes the schema of granflow's own plugins
(tests/kernel/io/test_study_checks.py checks that with the example plugin installed).
"""

from __future__ import annotations

import difflib
import json
from pathlib import Path

from granflow.cli import schema_text

ROOT = next(p for p in Path(__file__).resolve().parents if (p / "pyproject.toml").is_file())
SCHEMA_FILE = ROOT / "schemas" / "study.schema.json"
HOW = ("regenerate it with `granflow schema` (run from the repository root) and commit "
       "schemas/study.schema.json")


def test_committed_schema_is_current():
    assert SCHEMA_FILE.is_file(), f"{SCHEMA_FILE} is missing: {HOW}"
    committed = SCHEMA_FILE.read_text()
    now = schema_text()
    if committed != now:
        diff = "".join(list(difflib.unified_diff(
            committed.splitlines(keepends=True), now.splitlines(keepends=True),
            "committed", "granflow schema"))[:40])
        raise AssertionError(f"{SCHEMA_FILE.relative_to(ROOT)} is out of date: {HOW}.\n"
                             f"{diff}")


def test_schema_describes_every_section():
    schema = json.loads(SCHEMA_FILE.read_text())
    assert schema["title"] == "Study"
    assert {"name", "materials", "run", "contact"} <= set(schema["required"])
    assert {"materials", "interactions", "contact", "rolling", "particles", "walls",
            "run", "guard", "output"} <= set(schema["properties"])
    text = json.dumps(schema)
    for tag in ("hertz_mindlin", "linear_spring_dashpot", "constant_torque", "plane",
                "cylinder", "mesh", "random_fill", "explicit"):
        assert f'"const": "{tag}"' in text or f'"{tag}"' in text, tag
