"""granflow view (granflow/viz/viewer.py): the page's data decoded as the page's script
decodes it, the page self-contained (no network address to load), and the page rendered
by a real headless browser: a screenshot whose pixels show the particles in their
material colours.

The browser test needs Debian's ``chromium`` (``apt-get install chromium``); without it
the test is skipped, saying so. It renders with the software WebGL (SwiftShader) that
Chromium brings, so it needs no GPU.
"""

from __future__ import annotations

import base64
import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner
from viz_helpers import SMALL, TIMES, lattice_bed, write_trajectory

from granflow.cli import app
from granflow.viz.trajectory import Trajectory
from granflow.viz.viewer import QUALITATIVE, viewer_data, write_viewer


def cli(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def f32(text: str) -> np.ndarray:
    return np.frombuffer(base64.b64decode(text), dtype="<f4")


def page_data(page: Path) -> dict:
    text = page.read_text(encoding="utf-8")
    found = re.search(r'<script id="granflow-data" type="application/json">(.*?)</script>',
                      text, re.S)
    assert found
    return json.loads(found.group(1))


def test_page_holds_every_frame_and_quantity(tmp_path: Path, small_trajectory: Path) -> None:
    result = cli("view", small_trajectory, "-o", tmp_path / "page.html", "--colour", "speed")
    assert result.exit_code == 0, result.output
    data = page_data(tmp_path / "page.html")
    assert [f["t"] for f in data["frames"]] == TIMES
    assert data["colour"] == "speed"
    for k, frame in enumerate(data["frames"]):
        ids = [i for i, p in SMALL.items() if p[2][k] is not None]
        np.testing.assert_array_equal(f32(frame["id"]), ids)
        pos = np.array([SMALL[i][2][k] for i in ids], dtype=np.float32)
        np.testing.assert_array_equal(f32(frame["x"]), pos[:, 0])
        np.testing.assert_array_equal(f32(frame["z"]), pos[:, 2])
        speed = np.float32([np.linalg.norm(SMALL[i][3]) for i in ids])
        np.testing.assert_array_equal(f32(frame["values"]["speed"]), speed)
    # one colour scale over all frames: speeds run from 0 to 5 m/s
    assert (data["quantities"]["speed"]["cmin"], data["quantities"]["speed"]["cmax"]) == (0, 5)
    assert data["quantities"]["material"]["ticktext"] == ["glass", "steel"]
    assert [w["name"] for w in data["walls"]] == ["box", "floor"]
    # self-contained: plotly.js inline, nothing fetched from a network address
    text = (tmp_path / "page.html").read_text(encoding="utf-8")
    assert "<script src=" not in text and 'src="http' not in text
    assert "Plotly" in text and len(text) > 1_000_000


def test_bad_colour_and_every_are_refused(small_trajectory: Path, tmp_path: Path) -> None:
    result = cli("view", small_trajectory, "--colour", "hue", "-o", tmp_path / "p.html")
    assert result.exit_code == 2 and "'hue' is not a per-particle quantity" in result.output
    with Trajectory(small_trajectory) as traj, pytest.raises(ValueError, match="every 0"):
        viewer_data(traj, every=0)


def _browser() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def _colour_pixels(png: Path, colour: str, tol: int = 12) -> int:
    """Pixels within ``tol`` of ``colour`` left of the colour bar (the right 15 %)."""
    from PIL import Image

    rgb = np.asarray(Image.open(png).convert("RGB"), dtype=np.int16)
    rgb = rgb[:, : int(0.85 * rgb.shape[1])]
    want = np.array([int(colour[k:k + 2], 16) for k in (1, 3, 5)], dtype=np.int16)
    return int((np.abs(rgb - want).max(axis=2) <= tol).sum())


@pytest.mark.skipif(_browser() is None, reason="no chromium to render the page in "
                    "(Debian: apt-get install chromium)")
def test_headless_browser_shows_the_particles(tmp_path: Path) -> None:
    traj = write_trajectory(tmp_path / "bed.nc", lattice_bed(), [0.0, 0.1], walls=[])
    page, _ = write_viewer(traj, tmp_path / "bed.html")
    shot = tmp_path / "shot.png"
    # as root Chromium needs --no-sandbox; SwiftShader gives WebGL without a GPU
    proc = subprocess.run(
        [_browser(), "--headless", "--no-sandbox", "--use-angle=swiftshader",
         "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist", "--hide-scrollbars",
         "--window-size=800,700", "--virtual-time-budget=20000",
         f"--screenshot={shot}", page.as_uri()],
        capture_output=True, text=True, timeout=240)
    assert shot.is_file(), proc.stderr[-2000:]
    glass, steel = QUALITATIVE[0], QUALITATIVE[1]  # material 0 and 1 on the colour scale
    # 256 spheres of each material drawn ~25 px wide, half of them hidden behind others:
    # ~40,000 pixels of each colour; a page whose script failed shows none
    counts = _colour_pixels(shot, glass), _colour_pixels(shot, steel)
    assert min(counts) > 10_000, counts
