"""What the example studies' comments state as results is checked.

Convention: a result stated in a comment of a study file carries ``[claim: ID]`` on the
same line, and ``CHECKS`` holds a check per ID (quick ones: loading the study, the contact
law's closed forms, a few steps; long ones would carry the ``validation`` marker). A scan
of every comment refuses lines that look like a stated result (energies in J, file names
written, step counts, speeds, "by the end", "settles to", ...) without a claim tag, so a
number measured once cannot drift away from what the study gives unnoticed."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import pytest
from typer.testing import CliRunner

from granflow.cli import app
from granflow.engine.simulation import Simulation
from granflow.io.study import load_study

ROOT = next(p for p in Path(__file__).resolve().parents if (p / "pyproject.toml").is_file())
STUDIES = ROOT / "studies"
FILES = sorted(STUDIES.rglob("*.yaml"))

TAG = re.compile(r"\[claim: ([\w.-]+)\]")
#: what a stated result looks like in a comment
RESULT_PATTERNS = {
    "an energy": r"\d\s*J\b",
    "a file written": r"[\w-]+\.csv\b",
    "a step count": r"\d[\d,.e]*\s+steps\b",
    "a speed of the code": r"particle-steps/s|\bsteps/s\b",
    "a run time": r"\b(on|with) 2 cores\b|\bmin(utes)? on\b",
    "a state at the end": r"\bby the end\b|\bat the end\b",
    "a measurement": r"\bmeasured\b|\bframes show\b|\bsettles? to\b|\bsettled by\b",
}


def comments(path: Path) -> list[tuple[int, str]]:
    out = []
    for i, line in enumerate(path.read_text().splitlines(), 1):
        # a '#' that starts a YAML comment (not inside a quoted value: none in the studies)
        m = re.search(r"(^|\s)#(.*)$", line)
        if m:
            out.append((i, m.group(2)))
    return out


def claimed() -> dict[str, list[str]]:
    ids: dict[str, list[str]] = {}
    for path in FILES:
        for i, text in comments(path):
            for cid in TAG.findall(text):
                ids.setdefault(cid, []).append(f"{path.relative_to(STUDIES)}:{i}")
    return ids


# ----------------------------------------------------------------------------- checks

def _sim(name: str, overrides: list[str] | None = None) -> Simulation:
    return Simulation.from_study(load_study(STUDIES / name, overrides or []))


def _steps(name: str) -> int:
    """The steps of a study from its run section (no particles built: full scales too)."""
    run = load_study(STUDIES / name).model.run
    if run.steps is not None:
        return int(run.steps)
    assert run.dt is not None, f"{name}: run.dt not given"
    return round(run.duration / run.dt)


def check_cylinder_pour_dt() -> None:
    sim = _sim("cylinder_pour.yaml")
    assert sim.dt / sim.dt_report.rayleigh_time == pytest.approx(0.1)
    assert sim.dt == pytest.approx(2.3e-5, rel=0.02)


def check_cylinder_pour_overlap() -> None:
    sim = _sim("cylinder_pour.yaml")
    coke, steel = (sim.materials.names.index(n) for n in ("coke", "steel"))
    r = float(sim.state.live("radius").max())
    m = float(sim.state.live("mass").max())
    # a sphere on a wall: effective radius and mass are the sphere's
    ratio = sim.contact_law.max_overlap(coke, steel, r, m, 3.0) / r
    assert ratio == pytest.approx(0.08, abs=0.005)


def check_cylinder_pour_steps() -> None:
    sim = _sim("cylinder_pour.yaml")
    assert sim.total_steps == 34847 and sim.state.n == 4000


def _csv_names(name: str, expected: list[str]) -> Callable[[], None]:
    def check() -> None:
        import tempfile

        with tempfile.TemporaryDirectory() as tmp:
            stem = Path(name).stem
            out = Path(tmp) / f"{stem}.nc"
            res = CliRunner().invoke(app, [
                "run", str(STUDIES / name), "-o", str(out), "--set", "run.steps=2",
                "--set", "run.duration=null", "--set", "output.every_steps=1",
                "--set", "output.every=null"])
            assert res.exit_code == 0, res.output
            written = sorted(p.name for p in Path(tmp).glob("*.csv"))
            for want in expected:
                assert want in written, (want, written)
    return check


def _step_count(name: str, steps: int) -> Callable[[], None]:
    def check() -> None:
        assert _steps(name) == steps
    return check


CHECKS: dict[str, Callable[[], None]] = {
    "cylinder_pour.dt": check_cylinder_pour_dt,
    "cylinder_pour.overlap": check_cylinder_pour_overlap,
    "cylinder_pour.steps": check_cylinder_pour_steps,
    "csv.silo_cycles": _csv_names("boundaries/silo_cycles.yaml",
                                  ["silo_cycles_outflow_floor.csv",
                                   "silo_cycles_mass_balance.csv"]),
    "csv.adema_slot": _csv_names("boundaries/adema_slot.yaml",
                                 ["adema_slot_mass_balance.csv",
                                  "adema_slot_coke_layers.csv"]),
    "csv.layer_descent": _csv_names("boundaries/layer_descent.yaml",
                                    ["layer_descent_mass_balance.csv",
                                     "layer_descent_layers.csv"]),
    "steps.silo_cycles": _step_count("boundaries/silo_cycles.yaml", 110_000),
    "steps.adema_slot": _step_count("boundaries/adema_slot.yaml", 80_000),
    "steps.adema_slot_full": _step_count("boundaries/adema_slot_full.yaml", 1_120_000),
    "steps.layer_descent_full": _step_count("boundaries/layer_descent_full.yaml", 1_000_000),
}


# ----------------------------------------------------------------------------- tests

def test_every_result_stated_in_a_comment_carries_a_claim():
    untagged = []
    for path in FILES:
        for i, text in comments(path):
            if TAG.search(text):
                continue
            for what, pattern in RESULT_PATTERNS.items():
                if re.search(pattern, text):
                    untagged.append(f"{path.relative_to(STUDIES)}:{i}: {what}: "
                                    f"{text.strip()}")
                    break
    assert not untagged, ("results stated without a [claim: ID] that a test checks "
                          "(tag them and add a check, or drop them):\n" + "\n".join(untagged))


def test_the_scan_finds_a_stated_result():
    # the scan can fail: the sentence the cylinder pour had is caught
    text = " the kinetic energy drops from a peak of ~1.4 J to ~1e-7 J by the end."
    assert any(re.search(p, text) for p in RESULT_PATTERNS.values())


def test_every_claim_has_a_check_and_every_check_a_claim():
    ids = claimed()
    assert not set(ids) - set(CHECKS), f"claims without a check: {sorted(set(ids) - set(CHECKS))}"
    assert not set(CHECKS) - set(ids), (
        f"checks of claims no study makes any more: {sorted(set(CHECKS) - set(ids))}")


@pytest.mark.parametrize("cid", sorted(CHECKS))
def test_claim(cid):
    CHECKS[cid]()
