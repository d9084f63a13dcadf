"""Helpers any operation plugin may use: where it sits in the study, a random generator
of its own, its record stream with an optional CSV copy, random-generator state for
checkpoints, and the live particles as a batch.

Shared by the built-in operation packages (boundaries, bodies) and open to third-party
ones: a plugin package imports from the kernel, never from another plugin package.
"""

from __future__ import annotations

import zlib
from typing import Annotated, Any

import numpy as np
from pydantic import BeforeValidator, Field

from granflow.interfaces import OutputDimension, OutputVariable, ParticleBatch
from granflow.io.streams import RecordStream
from granflow.io.study import StudyError


def where(sim: Any, op: Any) -> str:
    """``operations[i]`` of an operation, for error messages."""
    for i, other in enumerate(getattr(sim, "operations", [])):
        if other is op:
            return f"operations[{i}]"
    return "operations[?]"


def op_index(sim: Any, op: Any) -> int:
    for i, other in enumerate(getattr(sim, "operations", [])):
        if other is op:
            return i
    return 0


def make_rng(sim: Any, op: Any, seed: int = 0) -> np.random.Generator:
    """A generator seeded by the study seed, the operation's place and its own seed."""
    salt = zlib.crc32(type(op).__name__.encode())
    return np.random.default_rng([int(sim.study.seed), op_index(sim, op), int(seed), salt])


def rng_state(rng: np.random.Generator) -> dict[str, Any]:
    """The generator's state as JSON values (big integers included)."""
    return rng.bit_generator.state


def set_rng_state(rng: np.random.Generator, state: dict[str, Any]) -> None:
    rng.bit_generator.state = state


# ----------------------------------------------------------------------------- record streams

def _log_switch(value: Any) -> Any:
    if isinstance(value, str):
        raise ValueError(
            f"{value!r} is a file name, which `log` no longer takes: the CSV log is now a "
            f"copy of the operation's record stream, written beside the output and named "
            f"after it (OUT_<stream>.csv, OUT being the output file without .nc, so that "
            f"two runs never write the same file); write `log: true`")
    return value


#: the ``log:`` field of an operation: also write its record stream as CSV
LogSwitch = Annotated[bool, BeforeValidator(_log_switch)]
#: the ``name:`` field of an operation: its record stream's name
StreamName = Annotated[str, Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$")]


def stream_name_field(default: str, of: str = "") -> Any:
    """The ``name:`` field of an operation with a record stream (of ``of``, e.g. "the
    firings"), named ``default`` when not given."""
    return Field(None, description=f"name of its record stream {of + ' ' if of else ''}"
                 f"(default: {default})")


def log_field(stream: str = "the stream") -> Any:
    """The ``log:`` field of an operation with a record stream."""
    return Field(False, description=f"also write {stream} as CSV beside the output "
                 "(OUT_<stream>.csv)")


def plain_name(text: str) -> str:
    """``text`` usable in a group name (a wall's name, say)."""
    return "".join(c if c.isalnum() or c in "_-." else "_" for c in text)


def open_stream(sim: Any, op: Any, default: str, variables: list[OutputVariable],
                dimensions: list[OutputDimension] = (), attrs: dict[str, Any] | None = None,
                labels: dict[str, list[str]] | None = None) -> RecordStream:
    """The record stream of ``op`` (call in ``attach``): named ``op.config.name`` or
    ``default``, with a CSV copy when ``op.config.log``."""
    c = op.config
    name = c.name or default
    try:
        stream = sim.output.stream(sim, name, variables, dimensions, csv=bool(c.log),
                                   attrs={"operation": c.type, **(attrs or {})},
                                   labels=labels)
    except ValueError as exc:
        raise StudyError(f"{where(sim, op)}.name: {exc}") from None
    if c.log and sim.output.path is None:
        sim.messages.append(f"{where(sim, op)}.log: the run has no output file, so no CSV "
                            f"copy of {name!r} is written")
    return stream


def live_batch(sim: Any) -> ParticleBatch:
    """The live particles as a batch (positions, radii, materials), for insertions."""
    st = sim.state
    return ParticleBatch(st.position[: st.n].copy(), st.radius[: st.n].copy(),
                         st.material[: st.n].copy())
