"""Running independent tasks on Dask: the local cluster, progress, stop on a signal.

* :func:`dask_client` -- a local cluster of worker processes (one thread each, numba
  limited to the member's threads), or a client of an existing ``dask.distributed``
  scheduler given by address (a user's SLURM / PBS cluster through dask-jobqueue, say);
* :class:`StopSignals` -- SIGINT and SIGTERM (what cluster schedulers send) ask the tasks
  to stop instead of killing the driver: the tasks running then checkpoint and return; a
  second signal interrupts at once;
* :func:`run_tasks` -- submit the tasks, show members done, running and failed, and hand
  each result over as it arrives.

A worker process killed mid-task (``kill -9``, out of memory, a node lost) is restarted by
its nanny, and the scheduler starts the task again elsewhere, up to ``retries`` times
(``distributed.scheduler.allowed-failures``); a sweep member then resumes from its restart
file. On a scheduler of the user's own, that setting is the scheduler's.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import sys
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

#: seconds between two refreshes of the progress line (and looks at the stop flag)
POLL = 0.5
#: seconds the tasks running when a stop is asked get to checkpoint and return
STOP_GRACE = 120.0


@dataclass
class ClusterInfo:
    """What the tasks run on."""

    kind: str                         # local or scheduler
    address: str
    workers: int
    start_seconds: float              # starting the cluster (local) or connecting


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None,
                threads: int = 1, retries: int = 2) -> Iterator[tuple[Any, ClusterInfo]]:
    """A ``distributed.Client`` and what it runs on; a local cluster of ``workers``
    processes (default: the cores over ``threads``) when no ``scheduler`` is given."""
    import dask
    from distributed import Client, LocalCluster

    t0 = time.perf_counter()
    if scheduler:
        try:
            client = Client(scheduler, timeout=30)
        except OSError as exc:
            raise ValueError(f"--scheduler: cannot reach {scheduler!r} ({exc}); give the "
                             f"address of a running dask scheduler, e.g. "
                             f"tcp://host:8786") from None
        with client:
            n = len(client.scheduler_info(n_workers=-1)["workers"])
            yield client, ClusterInfo("scheduler", scheduler, n, time.perf_counter() - t0)
        return
    n = workers or max(1, (os.cpu_count() or 1) // threads)
    settings = {
        "distributed.scheduler.allowed-failures": retries,
    }
    # each member limits its own numba threads (numba.set_num_threads, per task thread)
    with dask.config.set(settings):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=":0", silence_logs=logging.ERROR)
        try:
            with Client(cluster) as client:
                client.register_plugin(IgnoreInterrupt(), name="granflow-ignore-sigint")
                client.wait_for_workers(n, timeout=120)
                yield client, ClusterInfo("local", cluster.scheduler_address, n,
                                          time.perf_counter() - t0)
        finally:
            with contextlib.suppress(Exception):
                cluster.close(timeout=30)


class IgnoreInterrupt(WorkerPlugin):
    """A worker plugin for the local cluster's workers: they ignore SIGINT. Ctrl-C in a
    terminal reaches every process of its process group, the workers as well as the
    driver; the driver asks the running members to checkpoint and return, which a worker
    interrupted by the same Ctrl-C could not do. (Dask calls ``setup`` on every worker,
    restarted ones too, in the worker's main thread.)"""

    def setup(self, worker: Any) -> None:
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)


class StopSignals:
    """SIGINT and SIGTERM set ``requested`` (and ``signal_name``); a second interrupts at
    once. Installed only in the main thread (elsewhere signals cannot be caught)."""

    def __init__(self) -> None:
        self.requested = False
        self.signal_name = ""
        self._previous: dict[int, Any] = {}

    def _handler(self, signum: int, frame: Any) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True
        self.signal_name = signal.Signals(signum).name

    def __enter__(self) -> StopSignals:
        if threading.current_thread() is threading.main_thread():
            self._previous = {sig: signal.signal(sig, self._handler)
                              for sig in (signal.SIGINT, signal.SIGTERM)}
        return self

    def __exit__(self, *exc: Any) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous = {}


@dataclass
class Counts:
    """Where the tasks of a run stand."""

    total: int
    done: int = 0
    failed: int = 0
    running: int = 0
    skipped: int = 0
    started: float = field(default_factory=time.perf_counter)

    def line(self) -> str:
        left = self.total - self.done - self.failed
        elapsed = time.perf_counter() - self.started
        return (f"members: {self.done} done, {self.running} running, {self.failed} failed, "
                f"{left - self.running} waiting"
                + (f", {self.skipped} finished before" if self.skipped else "")
                + f"  ({elapsed:,.0f} s)")


class ProgressLine:
    """One refreshed line on a terminal, a line per change otherwise."""

    def __init__(self, quiet: bool = False) -> None:
        self.quiet = quiet
        self.tty = sys.stderr.isatty()
        self._last = ""

    def __call__(self, counts: Counts) -> None:
        if self.quiet:
            return
        text = counts.line()
        key = text.rsplit("  (", 1)[0]
        if self.tty:
            sys.stderr.write("\r" + text + "\033[K")
        elif key != self._last:
            sys.stderr.write(text + "\n")
        self._last = key
        sys.stderr.flush()

    def finish(self) -> None:
        if self.tty and not self.quiet:
            sys.stderr.write("\n")

    def note(self, text: str) -> None:
        if not self.quiet:
            sys.stderr.write(("\r\033[K" if self.tty else "") + text + "\n")
            sys.stderr.flush()


def new_stop_event(client: Any) -> tuple[str, Any]:
    """A Dask Event the tasks look at to stop, with a name of its own."""
    from distributed import Event

    name = f"granflow-stop-{uuid.uuid4().hex}"
    return name, Event(name, client=client)


def run_tasks(client: Any, fn: Callable[[Any], Any], tasks: list[tuple[str, Any]],
              on_result: Callable[[str, Any, BaseException | None], bool],
              stop: StopSignals, stop_event: Any, counts: Counts,
              progress: Callable[[Counts], None] | None = None,
              retries: int = 2) -> bool:
    """Run ``fn(arg)`` for every ``(key, arg)`` of ``tasks`` on ``client``; ``on_result(key,
    result, error)`` sees each as it arrives and says whether it failed. Returns False if
    a stop was asked (the tasks running then were asked to stop and waited for; those not
    started were cancelled), True when every task has come back."""
    token = uuid.uuid4().hex[:8]
    futures = {client.submit(fn, arg, key=f"granflow-{key}-{token}", pure=False,
                             retries=retries):
               key for key, arg in tasks}
    pending = set(futures)
    while pending:
        if stop.requested:
            break
        finished, pending = _wait_first(pending)
        for fut in finished:
            _hand_over(fut, futures[fut], on_result, counts)
        counts.running = _running(client, pending)
        if progress:
            progress(counts)
    if not stop.requested:
        return True
    # stop: the members running checkpoint and return, those not started return at once
    # without running (each sees the event first). Nothing is cancelled before that: which
    # tasks a worker is executing cannot be asked reliably while a kernel holds it, and a
    # member cancelled while running would leave a restart file behind a "not_run".
    stop_event.set()
    running = list(pending)
    deadline = time.perf_counter() + STOP_GRACE
    while running and time.perf_counter() < deadline:
        finished, rest = _wait_first(set(running))
        for fut in finished:
            _hand_over(fut, futures[fut], on_result, counts)
        running = list(rest)
        counts.running = len(running)
        if progress:
            progress(counts)
    client.cancel(running)  # past the grace time: those are lost (like kill -9)
    return False


def _wait_first(pending: set) -> tuple[set, set]:
    """(finished, not finished) of ``pending`` after at most POLL seconds."""
    from distributed import wait

    try:
        done, rest = wait(list(pending), timeout=POLL, return_when="FIRST_COMPLETED")
    except TimeoutError:
        return set(), pending
    return set(done), set(rest)


def _hand_over(fut: Any, key: str, on_result: Callable[[str, Any, BaseException | None], bool],
               counts: Counts) -> None:
    error = None
    result = None
    if fut.cancelled():
        return
    try:
        result = fut.result()
    except BaseException as exc:  # noqa: BLE001 - KilledWorker and the like are results
        if isinstance(exc, KeyboardInterrupt):
            raise
        error = exc
    failed = on_result(key, result, error)
    if failed:
        counts.failed += 1
    else:
        counts.done += 1


def _executing(dask_worker: Any) -> list[str]:
    """The keys a worker is executing now (run on each worker)."""
    return [str(ts.key) for ts in dask_worker.state.executing]


def _running_keys(client: Any) -> set[str]:
    """Keys of the tasks executing on some worker (not those merely assigned to one)."""
    try:
        per_worker = client.run(_executing, on_error="ignore")
    except Exception:  # noqa: BLE001 - progress only
        return set()
    return {k for keys in per_worker.values() if isinstance(keys, list) for k in keys}


def _running(client: Any, pending: set) -> int:
    keys = _running_keys(client)
    return sum(1 for f in pending if str(f.key) in keys)


class DaskPool:
    """``pool(fn, args)``: ``fn`` over ``args`` on a Dask client, results in order -- how
    ``granflow accuracy --workers N`` (or ``--scheduler``) runs its settings. A task that
    never comes back (its worker died more often than the retries allow) raises; a stop
    (SIGINT / SIGTERM) raises KeyboardInterrupt once the running tasks are back."""

    def __init__(self, client: Any, stop: StopSignals, retries: int = 2,
                 threads: int = 1) -> None:
        self.client = client
        self.stop = stop
        self.retries = retries
        self.threads = threads
        self.calls = 0

    def __call__(self, fn: Callable[[Any], Any], args: list[Any]) -> list[Any]:
        results: dict[str, Any] = {}

        def on_result(key: str, result: Any, error: BaseException | None) -> bool:
            if error is not None:
                raise RuntimeError(f"a run on the cluster did not come back: "
                                   f"{type(error).__name__}: {error}") from error
            results[key] = result
            return False

        self.calls += 1
        keys = [f"run{self.calls}-{i}" for i in range(len(args))]
        _, event = new_stop_event(self.client)
        tasks = [(k, (fn, self.threads, a)) for k, a in zip(keys, args, strict=True)]
        complete = run_tasks(self.client, _call_with_threads, tasks, on_result, self.stop,
                             event, Counts(total=len(args)), retries=self.retries)
        if not complete:
            raise KeyboardInterrupt
        return [results[k] for k in keys]


def _call_with_threads(packed: tuple[Callable[[Any], Any], int, Any]) -> Any:
    """``fn(arg)`` with numba limited to ``threads`` in this (worker) thread."""
    import numba

    fn, threads, arg = packed
    numba.set_num_threads(min(int(threads), numba.config.NUMBA_NUM_THREADS))
    return fn(arg)
