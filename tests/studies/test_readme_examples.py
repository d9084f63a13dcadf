"""Every ```python block of README.md runs, after the README's own install command (the core
dependencies: matplotlib is one of them), against a small study output made first at the
path the README's commands write to.

New examples are run by default. A block that is a sketch and not a program (a plugin
class whose kernels are ``...``) is listed in ``FRAGMENTS`` by a line it contains, with
why; the list is checked against the README so that it cannot go stale."""

from __future__ import annotations

import importlib.metadata
import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from granflow.cli import app

ROOT = next(p for p in Path(__file__).resolve().parents if (p / "pyproject.toml").is_file())
README = ROOT / "README.md"

#: a line of a block (stripped) -> why that block is not run
FRAGMENTS = {
    "class LinearElastic(ContactLaw):": "plugin-class sketch: its kernels and methods are "
                                         "`...`",
}

#: the outputs the README's examples read, made by a small study before they run
OUTPUTS = ("out/p1_box_settle.nc",)


def python_blocks(text: str) -> list[tuple[int, str]]:
    """(line number, code) of every ```python block."""
    blocks = []
    for m in re.finditer(r"^```python[ \t]*\n(.*?)^```", text, re.M | re.S):
        blocks.append((text.count("\n", 0, m.start()) + 1, m.group(1)))
    return blocks


BLOCKS = python_blocks(README.read_text())


def _fragment(code: str) -> str | None:
    """The FRAGMENTS key this block contains, if any."""
    lines = {line.strip() for line in code.splitlines()}
    return next((key for key in FRAGMENTS if key in lines), None)


def small_output(directory: Path, out: str) -> Path:
    """A few dozen spheres dropped into a box, four frames: a study output like P1's."""
    r = 0.002
    g = [0.003 + 0.0045 * i for i in range(3)]
    study = directory / "small_settle.yaml"
    study.write_text(f"""
name: small-settle
seed: 1
materials:
  beads: {{density: 2500.0, youngs_modulus: 5.0e6, poissons_ratio: 0.25}}
interactions:
  - {{materials: [beads, beads], restitution: 0.5, friction: 0.5}}
contact: {{type: hertz_mindlin}}
particles:
  - type: explicit
    material: beads
    radius: {r}
    positions: {[[x, y, 0.003 + 0.0045 * k] for x in g for y in g for k in range(3)]}
walls:
  - {{type: box, name: box, lower: [0.0, 0.0, 0.0], upper: [0.0155, 0.0155, 0.03],
     open_top: true, material: beads}}
gravity: [0.0, 0.0, -9.81]
run: {{dt_rayleigh_fraction: 0.1, steps: 300}}
output: {{path: small_settle.nc, every_steps: 100}}
""")
    path = directory / out
    path.parent.mkdir(parents=True, exist_ok=True)
    res = CliRunner().invoke(app, ["run", str(study), "-o", str(path)])
    assert res.exit_code == 0, res.output
    return path


def test_the_readme_has_python_examples_and_the_fragment_list_is_current():
    assert BLOCKS, "README.md has no ```python block"
    lines = {line.strip() for _, code in BLOCKS for line in code.splitlines()}
    stale = set(FRAGMENTS) - lines
    assert not stale, f"FRAGMENTS names blocks the README no longer has: {sorted(stale)}"
    assert len(FRAGMENTS) < len(BLOCKS), "every example is skipped"


def test_plotting_is_a_core_dependency():
    # the README installs with `pip install -e .`: what its examples import must come with it
    requires = importlib.metadata.requires("granflow") or []
    core = [r for r in requires if "extra ==" not in r]
    assert any(re.match(r"matplotlib\b", r) for r in core), core


@pytest.fixture(scope="module")
def readme_outputs(tmp_path_factory) -> Path:
    directory = tmp_path_factory.mktemp("readme")
    for out in OUTPUTS:
        small_output(directory, out)
    return directory


@pytest.mark.parametrize("line,code", BLOCKS, ids=[f"line{n}" for n, _ in BLOCKS])
def test_readme_python_block_runs(line, code, readme_outputs, monkeypatch):
    key = _fragment(code)
    if key is not None:
        pytest.skip(f"README.md line {line}: {FRAGMENTS[key]}")
    import matplotlib

    matplotlib.use("Agg")  # no display; the examples' plots are drawn, not shown
    import matplotlib.pyplot as plt

    monkeypatch.chdir(readme_outputs)
    try:
        exec(compile(code, f"README.md:{line}", "exec"), {"__name__": "__readme__"})
    finally:
        plt.close("all")
