"""The committed JSON Schema of a study file is what ``granflow schema`` writes now.

The schema is assembled from the plugins' Config models, so any change to a built-in
plugin's options changes it; this test fails until schemas/study.schema.json is
regenerated. Plugins from other distributions (a developer's locally installed one) are
left out of the comparison: the committed schema describes granflow's own plugins.
"""

from __future__ import annotations

import difflib
import json
import os
import subprocess
import sys
from importlib.metadata import entry_points
from pathlib import Path

from granflow.cli import schema_text

ROOT = Path(__file__).resolve().parent.parent
SCHEMA_FILE = ROOT / "schemas" / "study.schema.json"
HOW = ("regenerate it with `granflow schema` (run from the repository root, with no "
       "third-party granflow plugin installed) and commit schemas/study.schema.json")


def _foreign_plugins() -> list[str]:
    """Entry-point names of granflow plugins that granflow itself does not ship."""
    return sorted(ep.name for ep in entry_points(group="granflow")
                  if ep.dist is None or ep.dist.name != "granflow")


def current_schema(tmp_path: Path) -> str:
    foreign = _foreign_plugins()
    if not foreign:
        return schema_text()
    # this process loaded them; a fresh one with them blocked writes granflow's own
    env = {**os.environ, "GRANFLOW_DISABLE_PLUGINS": ",".join(foreign)}
    out = tmp_path / "schema.json"
    proc = subprocess.run([sys.executable, "-m", "granflow.cli", "schema", "-o", str(out)],
                          capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return out.read_text()


def test_committed_schema_is_current(tmp_path):
    assert SCHEMA_FILE.is_file(), f"{SCHEMA_FILE} is missing: {HOW}"
    committed = SCHEMA_FILE.read_text()
    now = current_schema(tmp_path)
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
