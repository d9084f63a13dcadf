"""One member of a sweep, run where a Dask worker puts it (any process, any thread).

:func:`run_member` runs the base study with the member's overrides exactly as ``granflow
run STUDY --set ... -o MEMBER.nc`` would, with these differences, all about running
unattended:

* **resume**: a restart file beside the member's output (left by an interrupted or killed
  attempt) is continued from, as ``--resume`` does; the result is the same as that of an
  uninterrupted run (:mod:`granflow.engine.checkpoint`);
* **stop**: the sweep asks its members to stop through a Dask ``Event`` (the driver sets
  it on SIGINT / SIGTERM); a member looks at it every ``STOP_POLL`` seconds between two
  steps, writes a restart file and returns ``interrupted``;
* **failure**: a study refused (a bad override), a run gone unstable or any other error
  is the member's result, with its message: it never raises, so the other members go on;
* **record**: the result (status, message, run summary, timings, provenance: the study
  text after the overrides, the seed, granflow's and every plugin's version) is written
  atomically to ``MEMBER.json`` beside the output once the member is finished; a member
  that has one with status ``ok`` is done.

Each start of a member is counted in ``MEMBER.attempts`` (a worker killed mid-member never
gets to write anything else), so the result says how often it was started.
"""

from __future__ import annotations

import json
import os
import socket
import time
from pathlib import Path
from typing import Any

#: seconds between two looks at the sweep's stop event
STOP_POLL = 0.5
#: statuses of a member that is finished (its result is final for this study text)
FINISHED = ("ok", "refused", "unstable", "error")


class MemberStopRequestedError(Exception):
    """The sweep asked its members to stop (raised between two steps)."""


class _StopPoll:
    """Called by the time loop between steps: raises MemberStopRequestedError once the
    sweep's stop event is set."""

    def __init__(self, event_name: str | None) -> None:
        self.event = None
        if event_name:
            from distributed import Event

            self.event = Event(event_name)

    def requested(self) -> bool:
        return self.event is not None and self.event.is_set()

    def __call__(self, sim: Any) -> None:
        if self.requested():
            raise MemberStopRequestedError


def _count_attempt(path: Path) -> int:
    """One more start of this member, counted in its ``.attempts`` file."""
    try:
        n = int(path.read_text().strip() or 0)
    except (OSError, ValueError):
        n = 0
    path.write_text(f"{n + 1}\n")
    return n + 1


def write_json(path: Path, record: dict[str, Any]) -> None:
    """Write ``record`` to ``path`` atomically (a reader sees the old file or the new)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(record, indent=1, default=float) + "\n")
    os.replace(tmp, path)


def resolved_study_text(study_path: str | Path, overrides: list[str]) -> str:
    """The study after the overrides, as YAML: what the member runs, self-contained."""
    import yaml

    from granflow.io.study import apply_overrides, parse_yaml

    text = Path(study_path).read_text()
    data = apply_overrides(parse_yaml(text, str(study_path)), overrides)
    return yaml.safe_dump(data, sort_keys=False)


def run_member(task: dict[str, Any]) -> dict[str, Any]:
    """Run one member (see the module doc); returns its result record.

    ``task``: ``name``, ``study`` (base study path), ``overrides``, ``output`` (its netCDF
    path), ``result`` (its JSON path), ``seed``, ``threads``, ``stop_event`` (the Dask
    Event's name, or None)."""
    started = time.time()
    t0 = time.perf_counter()
    import numba

    from granflow import __version__
    from granflow.engine.checkpoint import resume
    from granflow.engine.simulation import InstabilityError, Simulation
    from granflow.io.study import StudyError, load_study

    stop = _StopPoll(task.get("stop_event"))
    if stop.requested():
        # the sweep was stopped before this member started: nothing written, run it later
        return {"name": task["name"], "status": "not_run", "seed": task["seed"],
                "overrides": list(task["overrides"]), "message": ""}
    numba.set_num_threads(min(int(task["threads"]), numba.config.NUMBA_NUM_THREADS))
    output, result = Path(task["output"]), Path(task["result"])
    output.parent.mkdir(parents=True, exist_ok=True)
    attempts = _count_attempt(output.with_suffix(".attempts"))
    record: dict[str, Any] = {
        "name": task["name"], "status": "error", "message": "", "seed": task["seed"],
        "overrides": list(task["overrides"]), "output": str(output), "attempts": attempts,
        "granflow_version": __version__, "host": socket.gethostname(), "pid": os.getpid(),
        "started": started, "threads": numba.get_num_threads(), "resumed_from_step": 0,
    }
    try:
        record["study_text"] = resolved_study_text(task["study"], list(task["overrides"]))
    except StudyError as exc:
        record["study_text"] = ""
        return _finish(record, result, "refused", str(exc), t0)
    sim = None
    try:
        try:
            loaded = load_study(task["study"], list(task["overrides"]))
            sim = Simulation.from_study(loaded, output_path=output)
        except StudyError as exc:
            return _finish(record, result, "refused", str(exc), t0)
        record["plugins"] = sim.plugin_listing()
        record["warnings"] = list(loaded.warnings)
        record["setup_seconds"] = time.perf_counter() - t0
        if resume(sim):
            record["resumed_from_step"] = sim.step_count
        record.update(dt=sim.dt, total_steps=sim.total_steps,
                      dt_rayleigh_fraction=sim.dt / sim.dt_report.rayleigh_time)
        try:
            summary = sim.run(progress=stop,
                              progress_every=STOP_POLL)
        except InstabilityError as exc:
            _run_facts(record, sim)
            return _finish(record, result, "unstable", str(exc), t0)
        except MemberStopRequestedError:
            saved = sim.checkpoint()
            _run_facts(record, sim)
            record["restart_file"] = str(saved) if saved else None
            return _finish(record, result, "interrupted",
                           f"stopped at step {sim.step_count} (t = {sim.time:.6g} s); "
                           + ("restart file written: the next run of the sweep resumes it"
                              if saved else "no restart file (output.checkpoint: false): "
                              "the next run of the sweep starts it again"), t0, write=False)
        _run_facts(record, sim)
        record.update(
            run_seconds=summary["wall_seconds"], steps_this_attempt=summary["steps"],
            particle_steps_per_second=summary["particle_steps_per_second"],
            contacts=summary["contacts"], wall_contacts=summary["wall_contacts"],
            neighbour_builds=summary["neighbour_builds"])
        return _finish(record, result, "ok", "", t0)
    except Exception as exc:  # noqa: BLE001 - a member's failure must not stop the sweep
        return _finish(record, result, "error", f"{type(exc).__name__}: {exc}", t0)
    finally:
        if sim is not None:
            sim.close()


def _run_facts(record: dict[str, Any], sim: Any) -> None:
    ke_t, ke_r = sim.kinetic_energy
    record.update(steps=sim.step_count, time=sim.time, particles=sim.state.n,
                  kinetic_energy=ke_t + ke_r,
                  energy_reference=getattr(sim, "energy_reference", float("nan")),
                  energy_injected=sim.energy_injected,
                  mechanical_energy=sim.mechanical_energy)


def _finish(record: dict[str, Any], result: Path, status: str, message: str, t0: float,
            write: bool = True) -> dict[str, Any]:
    record["status"], record["message"] = status, message
    record["member_seconds"] = time.perf_counter() - t0
    record["finished"] = time.time()
    if write:
        write_json(result, record)
    return record


def warm_up(study: str, overrides_by_kind: list[list[str]], threads: int,
            folder: str) -> dict[str, Any]:
    """Run each study (one per distinct set of plugins) up to its first output frame
    after the start, writing a scratch output in ``folder``, so that numba compiles every
    kernel a member uses (steps, output, analyses) and caches it on disk before the members
    start; returns the seconds it took. A study that is refused or goes unstable is left
    to its members to report."""
    import numba

    from granflow.engine.simulation import InstabilityError, Simulation
    from granflow.io.study import StudyError, load_study

    numba.set_num_threads(min(int(threads), numba.config.NUMBA_NUM_THREADS))
    t0 = time.perf_counter()
    for k, overrides in enumerate(overrides_by_kind):
        scratch = Path(folder) / f"warm-up-{os.getpid()}-{k}.nc"
        sim = None
        try:
            sim = Simulation.from_study(load_study(study, overrides), output_path=scratch)
            sim.output.open(sim)
            for _ in range(min(sim.total_steps, sim.output.every)):
                sim.step()
                sim.output.after_step(sim)
        except (StudyError, InstabilityError):
            pass
        finally:
            if sim is not None:
                sim.close()
            for leftover in Path(folder).glob(scratch.stem + "*"):
                leftover.unlink()
    return {"seconds": time.perf_counter() - t0, "host": socket.gethostname(),
            "pid": os.getpid()}


def read_result(path: Path) -> dict[str, Any] | None:
    """A member's result record, or None (none yet, or unreadable)."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None
