"""A test plugin that kills the process it runs in, once: ``test_kill_worker_once``.

At step ``at_step`` it creates ``marker`` (atomically: of members running at once, only
one wins) and, if it created it, sends SIGKILL to its own process -- on a Dask worker, the
worker dies as it would from ``kill -9`` or the out-of-memory killer. Every later run finds
the marker and does nothing, so the member's retry runs on.
"""

from __future__ import annotations

import os
import signal
from typing import Literal

from pydantic import Field

from granflow.hooks import hookimpl
from granflow.interfaces import Operation, PluginConfig


class KillWorkerOnce(Operation):
    summary = "kill the own process at a step, the first time only (tests)"

    class Config(PluginConfig):
        type: Literal["test_kill_worker_once"] = "test_kill_worker_once"
        marker: str = Field(description="file whose creation marks the kill done")
        at_step: int = Field(ge=1, description="step after which to kill [-]")

    def after_step(self, sim) -> None:
        if sim.step_count != self.config.at_step:
            return
        try:
            fd = os.open(self.config.marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            return
        os.write(fd, f"{os.getpid()}\n".encode())
        os.close(fd)
        os.kill(os.getpid(), signal.SIGKILL)


@hookimpl
def granflow_register(registry):
    registry.add("operation", KillWorkerOnce)
