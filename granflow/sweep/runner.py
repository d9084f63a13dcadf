"""``granflow sweep``: run the members of a sweep on Dask and combine their results.

1. The members are expanded (:func:`granflow.sweep.members.expand`); those whose result
   record says they are finished are skipped (failed ones too, unless ``retry_failed``),
   so a sweep run again does only what is left; an interrupted or killed member resumes
   from its restart file (:mod:`granflow.sweep.member_run`).
2. The Dask cluster is started (:func:`granflow.sweep.cluster.dask_client`), and one
   worker builds one member of each distinct set of plugins and takes a step: numba
   compiles the kernels once and caches them on disk, and the members that follow load
   them instead of each compiling the same code on every worker at once.
3. The members run, each on one worker; the progress line shows members done, running and
   failed. SIGINT or SIGTERM asks the running members to checkpoint and return and
   cancels the rest; run the sweep again to go on.
4. The results are combined (:mod:`granflow.sweep.combine`) into ``<output>/<name>.nc``
   beside the folder ``members/`` of the members' own trajectories -- also after a stop,
   with what is finished.

The sweep folder, the base study and the files it reads must be on a file system the
workers share with the driver (as on any cluster): the members write there.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from granflow.sweep.cluster import (
    ClusterInfo,
    Counts,
    ProgressLine,
    StopSignals,
    dask_client,
    new_stop_event,
    run_tasks,
)
from granflow.sweep.member_run import FINISHED, read_result, run_member, warm_up, write_json
from granflow.sweep.members import Member, expand
from granflow.sweep.spec import Sweep


@dataclass
class SweepRun:
    """What a run of a sweep did."""

    members: list[Member]
    results: dict[str, dict[str, Any]]
    skipped: list[str] = field(default_factory=list)
    ran: list[str] = field(default_factory=list)
    stopped: str = ""                      # the signal that stopped it, if one did
    cluster: ClusterInfo | None = None
    warm_up_seconds: float = 0.0
    wall_seconds: float = 0.0
    combined: Path | None = None

    def count(self, status: str) -> int:
        return sum(1 for r in self.results.values() if r.get("status") == status)


def _plugin_signature(study_text: str) -> str:
    """The plugin types a study chooses (the kernels it needs), as one string."""
    import yaml

    tags: list[str] = []

    def walk(node: Any) -> None:
        if isinstance(node, dict):
            if isinstance(node.get("type"), str):
                tags.append(node["type"])
            for v in node.values():
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)

    walk(yaml.safe_load(study_text))
    return ",".join(sorted(set(tags)))


def _warm_up_overrides(sweep: Sweep, members: list[Member]) -> list[list[str]]:
    """One member's overrides per distinct set of plugin types among ``members``."""
    from granflow.io.study import StudyError
    from granflow.sweep.member_run import resolved_study_text

    seen: dict[str, list[str]] = {}
    for m in members:
        try:
            key = _plugin_signature(resolved_study_text(sweep.study_path, list(m.overrides)))
        except StudyError:
            continue
        seen.setdefault(key, list(m.overrides))
    return list(seen.values())


def run_sweep(sweep: Sweep, scheduler: str | None = None, workers: int | None = None,
              retry_failed: bool = False, quiet: bool = False,
              combine_results: bool = True) -> SweepRun:
    """Run what is left of ``sweep`` (see the module doc)."""
    from granflow.sweep.combine import combine, write_combined

    t0 = time.perf_counter()
    section = sweep.section
    root = sweep.output.resolve()
    (root / "members").mkdir(parents=True, exist_ok=True)
    members = expand(sweep)
    run = SweepRun(members, {})
    todo = []
    for m in members:
        previous = read_result(m.result(root))
        finished = previous is not None and previous.get("status") in FINISHED and (
            previous["status"] == "ok" or not retry_failed)
        if finished:
            run.results[m.name] = previous
            run.skipped.append(m.name)
        else:
            todo.append(m)
    show = ProgressLine(quiet)
    counts = Counts(total=len(todo), skipped=len(run.skipped))
    if todo:
        with dask_client(scheduler, workers, section.threads, section.retries) as (client, info):
            run.cluster = info
            show.note(f"{len(members)} members ({len(todo)} to run, {len(run.skipped)} "
                      f"finished before) on {info.workers} workers ({info.kind} "
                      f"{info.address}, started in {info.start_seconds:.1f} s)")
            with StopSignals() as stop:
                kinds = _warm_up_overrides(sweep, todo)
                if kinds:
                    warm = client.submit(warm_up, str(sweep.study_path), kinds,
                                         section.threads, str(root / "members"),
                                         pure=False).result()
                    run.warm_up_seconds = warm["seconds"]
                    show.note(f"compiled the kernels of {len(kinds)} kind(s) of member in "
                              f"{warm['seconds']:.1f} s")
                event_name, event = new_stop_event(client)
                tasks = [(m.name, {
                    "name": m.name, "study": str(sweep.study_path),
                    "overrides": list(m.overrides), "output": str(m.output(root)),
                    "result": str(m.result(root)), "seed": m.seed,
                    "threads": section.threads, "stop_event": event_name,
                }) for m in todo]
                by_name = {m.name: m for m in todo}

                def on_result(name: str, result: Any, error: BaseException | None) -> bool:
                    if error is not None:
                        # the task never returned: its worker died more often than
                        # `retries` allows, or the worker could not run it at all
                        result = {"name": name, "status": "lost", "seed": by_name[name].seed,
                                  "overrides": list(by_name[name].overrides),
                                  "message": f"{type(error).__name__}: {error}"}
                        write_json(by_name[name].result(root), result)
                    else:
                        # from the worker's end of the member to the driver having it
                        result["result_seconds"] = time.time() - result.get("finished",
                                                                            float("nan"))
                        if result["status"] in FINISHED:
                            write_json(by_name[name].result(root), result)
                    run.results[name] = result
                    run.ran.append(name)
                    stopped = ("ok", "interrupted", "not_run")
                    if result["status"] not in stopped:
                        show.note(f"{name} {result['status']}: "
                                  f"{(result.get('message') or '').splitlines()[0][:300]}")
                    return result["status"] not in stopped

                complete = run_tasks(client, run_member, tasks, on_result, stop, event,
                                     counts, show, retries=section.retries)
                if not complete:
                    run.stopped = stop.signal_name or "stop"
    show.finish()
    if combine_results:
        ds = combine(sweep, members, run.results, root)
        ds.attrs.update(
            cluster=run.cluster.kind if run.cluster else "",
            cluster_workers=run.cluster.workers if run.cluster else 0,
            cluster_start_seconds=run.cluster.start_seconds if run.cluster else 0.0,
            warm_up_seconds=run.warm_up_seconds)
        run.combined = write_combined(ds, root / f"{sweep.name}.nc")
    run.wall_seconds = time.perf_counter() - t0
    return run
