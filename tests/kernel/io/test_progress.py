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
