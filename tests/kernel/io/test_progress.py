"""The run's progress display (granflow/cli.py, _Progress): a rich bar redrawn in place
on a terminal, one plain line per update in a log."""

from __future__ import annotations

import io
from types import SimpleNamespace

from granflow.cli import _Progress


class FakeTerminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def fake_sim(step: int) -> SimpleNamespace:
    return SimpleNamespace(step_count=step, total_steps=1000, time=step * 1e-4,
                           state=SimpleNamespace(n=1350), contact_count=42,
                           kinetic_energy=(1e-3, 5e-4))


def test_a_log_gets_one_plain_line_per_update() -> None:
    log = io.StringIO()
    progress = _Progress(fake_sim(0), stream=log)
    progress.LOG_EVERY = 0.0  # every call is an update
    for step in (250, 500, 1000):
        progress(fake_sim(step))
    progress.finish()
    lines = log.getvalue().split("\n")
    assert lines[-1] == ""  # every update ends its line
    lines = lines[:-1]
    assert len(lines) == 3
    assert "\r" not in log.getvalue() and "\x1b" not in log.getvalue()  # no terminal codes
    assert lines[0].startswith("[#####---------------]  25.0 %  t = 0.025 s")
    assert lines[2].startswith("[####################] 100.0 %")
    for line in lines:
        assert "1350 particles  42 contacts  KE 0.0015 J" in line


def test_a_log_is_not_flooded() -> None:
    log = io.StringIO()
    progress = _Progress(fake_sim(0), stream=log)  # LOG_EVERY = 10 s
    for step in range(1, 50):
        progress(fake_sim(step))
    assert log.getvalue().count("\n") == 1  # the first update only, the rest within 10 s


def test_a_terminal_gets_a_rich_bar_redrawn_in_place() -> None:
    tty = FakeTerminal()
    progress = _Progress(fake_sim(0), stream=tty)
    for step in (300, 600, 1000):
        progress(fake_sim(step))
    progress.finish()
    out = tty.getvalue()
    assert "\x1b[" in out  # terminal control codes: the line is redrawn, not appended
    assert "60%" in out and "1350 particles" in out and "steps/s" in out
    # the bar keeps its 20 cells on a terminal narrower than bar and text (80 columns
    # here): the text goes on below
    assert "━" * 20 in out


def test_what_a_busy_plugin_says_shows_beside_the_status() -> None:
    # a log: a line of its own, at most one every BUSY_EVERY seconds
    log = io.StringIO()
    progress = _Progress(fake_sim(0), stream=log)
    for k in range(5):
        progress.busy(f"pore_flow: linear solve {k + 1}")
    assert log.getvalue() == "  pore_flow: linear solve 1\n"
    progress.BUSY_EVERY = 0.0
    progress.busy("pore_flow: linear solve 6")
    assert log.getvalue().endswith("  pore_flow: linear solve 6\n")
    # a terminal: beside the status on the bar's line
    tty = FakeTerminal()
    progress = _Progress(fake_sim(0), stream=tty)
    progress.busy("pore_flow: linear solve 3")
    progress.finish()
    out = tty.getvalue()
    assert "(pore_flow: linear solve 3)" in out and "1350 particles" in out


def test_a_run_whose_builds_dominate_gets_a_note_on_the_skin() -> None:
    from granflow.cli import skin_advice

    summary = {"steps": 25_000, "wall_seconds": 12.0, "run_builds": 3_600,
               "build_seconds": 4.2}
    note = skin_advice(summary, 0.0015)
    assert note is not None and "took 35 % of the time loop" in note
    assert "3600 builds, one every 6.94 steps, run.skin = 0.0015 m" in note
    assert "--set run.skin=0.003" in note
    # P1's share (244 builds, ~3 % of its loop), a run too short to say, a resumed
    # run's few builds: no note
    assert skin_advice({**summary, "build_seconds": 0.9}, 0.0015) is None
    assert skin_advice({**summary, "wall_seconds": 0.5, "build_seconds": 0.4}, 0.0015) is None
    assert skin_advice({**summary, "run_builds": 20}, 0.0015) is None
    # a periodic period that allows no larger skin says so instead
    note = skin_advice(summary, 0.001, largest=0.00105)
    assert "allows no larger skin (at most 0.00105 m" in note and "--set" not in note
    # (Adema's slot: 1 mm of the 1.2 mm its 6 cm period allows)
    assert "--set run.skin=0.0012" in skin_advice(summary, 0.001, largest=0.0012)
