"""The ``granflow`` command line."""

from __future__ import annotations

import inspect
import json
import math
import os
import signal
import sys
import threading
import time
from pathlib import Path

import typer

# Let `granflow info` read an output a running study still holds open (must be set
# before netCDF4 / HDF5 is first imported).
os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")

from granflow import __version__  # noqa: E402

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="granflow: discrete-element studies from YAML files.")

SCHEMA_PATH = Path("schemas") / "study.schema.json"


def _fail(message: str, code: int = 2) -> None:
    typer.secho(f"error: {message}", fg=typer.colors.RED, err=True)
    raise typer.Exit(code)


def _load(study: Path, overrides: list[str]):
    from granflow.io.study import StudyError, load_study

    try:
        loaded = load_study(study, overrides)
    except StudyError as exc:
        _fail(str(exc))
    # before the build, whose errors (a time step refused ...) a unit slip often causes
    for line in loaded.warnings:
        typer.secho(line, fg=typer.colors.YELLOW, err=True)
    return loaded


def _build(loaded, output: Path | None):
    from granflow.engine.simulation import Simulation
    from granflow.io.study import StudyError

    try:
        return Simulation.from_study(loaded, output_path=output)
    except StudyError as exc:
        _fail(f"{loaded.source}: {exc}")


def _last_frame_time(path: Path) -> float | None:
    """Time of the last complete frame of an output file (None if there is none)."""
    import netCDF4
    import numpy as np

    try:
        with netCDF4.Dataset(path, "r") as ds:
            times = np.ma.filled(ds["time"][:], np.nan).astype(float)
    except (OSError, KeyError, IndexError):
        return None
    times = times[np.isfinite(times)]
    return float(times[-1]) if times.size else None


class _StopBetweenSteps:
    """Ctrl-C (SIGINT) or SIGTERM (what cluster schedulers send) stops the run between two
    steps, never inside a kernel.

    Python raises KeyboardInterrupt wherever the signal handler happens to run; inside a
    numba kernel call that surfaces as ``SystemError: CPUDispatcher(...) returned a result
    with an exception set`` instead, which no ``except KeyboardInterrupt`` catches. So
    the handler only sets a flag, and this object, called by the time loop after every
    step, raises KeyboardInterrupt there (after that step's output); the run then writes
    a restart file of that state, so ``--resume`` loses nothing. A second signal
    interrupts at once. It also calls ``progress`` every ``every`` seconds.
    """

    def __init__(self, progress, every: float = 0.5) -> None:
        self.progress = progress
        self.every = every
        self.requested = False
        self.between_steps = False
        self._last = time.perf_counter()
        self._previous = None

    def __call__(self, sim) -> None:
        if self.requested:
            self.between_steps = True  # the state is whole: a restart file may be taken
            raise KeyboardInterrupt
        if self.progress is not None:
            now = time.perf_counter()
            if now - self._last >= self.every:
                self._last = now
                self.progress(sim)

    def _handler(self, signum, frame) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True
        self.signal_name = signal.Signals(signum).name

    def __enter__(self) -> _StopBetweenSteps:
        self.signal_name = "SIGINT"
        if threading.current_thread() is threading.main_thread():
            self._previous = {sig: signal.signal(sig, self._handler)
                              for sig in (signal.SIGINT, signal.SIGTERM)}
        return self

    def __exit__(self, *exc) -> None:
        if self._previous is not None:
            for sig, handler in self._previous.items():
                signal.signal(sig, handler)
            self._previous = None


class _Every:
    """True at most once every ``seconds`` of wall time, the first time included: how
    often a log gets a line."""

    def __init__(self) -> None:
        self._last = -math.inf

    def due(self, seconds: float) -> bool:
        now = time.perf_counter()
        if now - self._last < seconds:
            return False
        self._last = now
        return True


class _Progress:
    """Simulated time, speed, ETA and what the bed is doing: on a terminal a rich
    progress bar refreshed in place, in a log (stderr not a terminal) one plain line per
    update, every ``LOG_EVERY`` seconds.

    The speed is measured over the last few seconds, not since the start: the first
    steps include compilation, and feeds and outlets change the cost of a step. No ETA
    is shown until the rate has been measured over at least ``ETA_AFTER`` seconds."""

    ETA_AFTER = 2.0
    WINDOW = 10.0
    LOG_EVERY = 10.0
    BUSY_EVERY = 2.0

    def __init__(self, sim, stream=None) -> None:
        self.sim = sim
        self.stream = stream if stream is not None else sys.stderr
        self.t0 = time.perf_counter()
        self.step0 = sim.step_count
        self.tty = self.stream.isatty()
        self._marks: list[tuple[float, int]] = [(self.t0, sim.step_count)]
        self._log_line = _Every()
        self._busy_line = _Every()
        self._bar = None
        if self.tty:
            from rich.console import Console
            from rich.progress import BarColumn, Progress, TaskProgressColumn, TextColumn
            from rich.table import Column

            # no refresh thread: the bar is redrawn by the time loop's calls only; on a
            # narrow terminal the text goes on below instead of squeezing the bar
            self._bar = Progress(
                BarColumn(bar_width=20, table_column=Column(width=20, no_wrap=True)),
                TaskProgressColumn(),
                TextColumn("{task.description}", table_column=Column(ratio=1,
                                                                      overflow="fold")),
                auto_refresh=False, console=Console(file=self.stream, force_terminal=True))
            self._task = self._bar.add_task("", total=max(sim.total_steps, 1),
                                            completed=sim.step_count)
            self._bar.start()

    def status(self, sim) -> str:
        """The text of one update (simulated time, speed, ETA, particles, contacts,
        kinetic energy)."""
        now = time.perf_counter()
        self._marks.append((now, sim.step_count))
        while len(self._marks) > 2 and now - self._marks[1][0] > self.WINDOW:
            self._marks.pop(0)
        t_first, s_first = self._marks[0]
        span = now - t_first
        rate = (sim.step_count - s_first) / span if span > 0 else 0.0
        left = sim.total_steps - sim.step_count
        eta = (f"ETA {left / rate:,.0f} s" if rate > 0 and now - self.t0 >= self.ETA_AFTER
               else "ETA --")
        ke = sum(sim.kinetic_energy)
        return (f"t = {sim.time:.4g} s  {rate:,.0f} steps/s  {eta}  {sim.state.n} particles"
                f"  {sim.contact_count} contacts  KE {ke:.3g} J")

    def busy(self, text: str) -> None:
        """What a plugin busy for minutes inside a step says it is doing: beside the
        status on a terminal, a line of its own in a log (at most one every
        ``BUSY_EVERY`` seconds)."""
        if self._bar is not None:
            self._bar.update(self._task, description=f"{self.status(self.sim)}  ({text})",
                             refresh=True)
            return
        if self._busy_line.due(self.BUSY_EVERY):
            self.stream.write(f"  {text}\n")
            self.stream.flush()

    def __call__(self, sim) -> None:
        if self._bar is not None:
            self._bar.update(self._task, completed=sim.step_count,
                             description=self.status(sim), refresh=True)
            return
        if not self._log_line.due(self.LOG_EVERY):
            return
        frac = sim.step_count / max(sim.total_steps, 1)
        bar = "#" * int(20 * frac) + "-" * (20 - int(20 * frac))
        self.stream.write(f"[{bar}] {100 * frac:5.1f} %  {self.status(sim)}\n")
        self.stream.flush()

    def finish(self) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None


@app.command()
def run(
    study: Path = typer.Argument(..., help="study file (YAML)"),
    output: Path | None = typer.Option(None, "-o", "--output",
                                          help="netCDF output (overrides output.path)"),
    set_: list[str] = typer.Option([], "--set", help="override a field: dotted.path=value"),
    resume: bool = typer.Option(False, "--resume",
                                help="continue from the restart file beside the output"),
    threads: int | None = typer.Option(None, "--threads", min=1,
                                          help="numba threads (default: all cores)"),
    quiet: bool = typer.Option(False, "-q", "--quiet", help="no progress bar"),
) -> None:
    """Run a study."""
    if threads is not None:
        import numba

        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    loaded = _load(study, set_)
    t_setup = time.perf_counter()
    sim = _build(loaded, output)
    from granflow.engine.checkpoint import resume as do_resume
    from granflow.engine.simulation import InstabilityError

    for line in sim.messages:
        typer.echo(line, err=True)
    if resume:
        try:
            resumed = do_resume(sim)
        except ValueError as exc:
            _fail(str(exc))
        typer.echo(f"resumed at step {sim.step_count} (t = {sim.time:.6g} s)" if resumed
                   else "no restart file found: starting from the beginning", err=True)
    setup = time.perf_counter() - t_setup
    typer.echo(f"{sim.state.n} particles, {len(sim.walls)} walls, {sim.total_steps} steps "
               f"of {sim.dt:.4g} s (setup incl. compilation {setup:.1f} s)", err=True)
    progress = None if quiet else _Progress(sim)
    sim.on_busy = None if progress is None else progress.busy
    stop = _StopBetweenSteps(progress)
    try:
        with stop:
            summary = sim.run(progress=stop, progress_every=0.0)
    except InstabilityError as exc:
        if progress:
            progress.finish()
        sim.close()
        written = ""
        if sim.output_path:
            last = _last_frame_time(sim.output_path)
            written = (f" The output {sim.output_path} is valid up to its last frame"
                       + (f", t = {last:.6g} s." if last is not None else "."))
        _fail(f"{exc}{written}", code=3)
    except KeyboardInterrupt:
        if progress:
            progress.finish()
        saved = sim.checkpoint() if stop.between_steps else None
        sim.close()
        _accuracy_lines(sim, err=True)
        if saved is not None:
            _fail(f"interrupted at step {sim.step_count} (t = {sim.time:.6g} s) by "
                  f"{stop.signal_name}; restart file {saved} written: continue with --resume "
                  f"(it loses nothing)", code=130)
        reason = ("the study turns checkpoints off (output.checkpoint: false)"
                  if sim.output_path is not None else "the run has no output file")
        _fail(f"interrupted at step {sim.step_count}; no restart file: {reason}; the output "
              "is valid up to its last frame", code=130)
    if progress:
        progress.finish()
    typer.echo(
        f"done: {summary['steps']} steps in {summary['wall_seconds']:.2f} s, "
        f"{summary['particle_steps_per_second']:,.0f} particle-steps/s; "
        f"{summary['contacts']} particle contacts, {summary['wall_contacts']} wall "
        f"contacts at the end; {summary['neighbour_builds']} neighbour builds")
    _accuracy_lines(sim)
    hint = skin_advice(summary, sim.neighbours.skin, _largest_skin(sim))
    if hint:
        _notes([hint])
    _analysis_notes(sim.analyses)
    if summary["output"]:
        typer.echo(f"wrote {summary['output']}")


def _accuracy_lines(sim, err: bool = False) -> None:
    """Overlap, Coulomb share, dt fractions and the energy balance of the run so far
    (granflow.engine.accuracy)."""
    for line in sim.accuracy.summary_lines(sim):
        typer.echo(line, err=err)


@app.command()
def validate(
    study: Path = typer.Argument(..., help="study file (YAML)"),
    set_: list[str] = typer.Option([], "--set", help="override a field: dotted.path=value"),
) -> None:
    """Check a study without running it (also builds particles and walls); says what
    each wall is: its extent and which side the particles belong on."""
    loaded = _load(study, set_)
    sim = _build(loaded, None)
    for line in sim.messages:
        typer.echo(line)
    for wall in sim.walls:
        typer.echo(wall.describe())
    typer.echo(f"{study}: valid ({sim.state.n} particles, {len(sim.walls)} walls, "
               f"{sim.total_steps} steps)")


def schema_text(all_plugins: bool = False) -> str:
    """The JSON Schema of a study file: for the built-in plugins (those of the granflow
    distribution; the committed schemas/study.schema.json), or for every plugin
    installed."""
    from granflow.io.study import build_study_model, study_model
    from granflow.plugin.registry import BUILTIN_DISTRIBUTION, load_registry

    model = (study_model() if all_plugins
             else build_study_model(load_registry().only(BUILTIN_DISTRIBUTION)))
    return json.dumps(model.model_json_schema(), indent=2, sort_keys=True) + "\n"


@app.command()
def schema(
    output: Path | None = typer.Option(
        None, "-o", "--output",
        help=f"where to write (default: {SCHEMA_PATH}; with --all, required)"),
    all_plugins: bool = typer.Option(
        False, "--all", help="every installed plugin, third-party ones too (the default "
        "is granflow's own, the schema committed in the repository)"),
) -> None:
    """Write the JSON Schema of a study file (granflow's built-in plugins; --all: every
    installed plugin)."""
    if output is None:
        if all_plugins:
            _fail(f"--all needs -o FILE: {SCHEMA_PATH} is the schema of granflow's own "
                  f"plugins")
        output = SCHEMA_PATH
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text(schema_text(all_plugins))
    typer.echo(f"wrote {output}")


@app.command()
def plugins(
    name: str | None = typer.Argument(
        None, help="a plugin's type name: show its kind, summary and every option"),
) -> None:
    """List the plugins loaded: name, kind, distribution, version, summary; with NAME,
    one plugin's options (type, default, unit, description)."""
    from granflow.plugin.describe import field_lines
    from granflow.plugin.registry import load_registry, summary_of

    registry = load_registry()
    if name is None:
        header = ("name", "kind", "distribution", "version", "summary")
        rows = [(p.name, p.kind, p.distribution, p.version, summary_of(p.cls))
                for p in registry.all()]
        widths = [max(len(r[c]) for r in rows + [header]) for c in range(4)]
        for r in [header] + rows:
            typer.echo("  ".join([v.ljust(w) for v, w in zip(r[:4], widths, strict=True)]
                                 + [r[4]]).rstrip())
        return
    found = registry.find(name)
    if not found:
        valid = ", ".join(sorted({p.name for p in registry.all()}))
        _fail(f"no plugin named {name!r}; plugins: {valid}")
    for k, p in enumerate(found):
        if k:
            typer.echo("")
        typer.echo(f"{p.name} ({p.kind}) from {p.distribution} {p.version}".rstrip())
        summary = summary_of(p.cls)
        if summary:
            typer.echo(f"  {summary}")
        typer.echo("options:")
        for line in field_lines(p.cls.Config):
            typer.echo(line)


@app.command()
def info(path: Path = typer.Argument(..., help="a granflow netCDF output")) -> None:
    """Summarise an output file."""
    from granflow.io.output import describe

    try:
        typer.echo(describe(path))
    except (ValueError, OSError) as exc:
        _fail(str(exc))


@app.command()
def analyse(
    trajectory: Path = typer.Argument(..., help="a granflow netCDF output"),
    analyses: Path = typer.Argument(..., help="YAML file holding `analyses: [...]`"),
    output: Path | None = typer.Option(
        None, "-o", "--output", help="file to write (default: OUT_analysed.nc beside "
        "the trajectory)"),
) -> None:
    """Run analyses on the frames of a written trajectory: a copy of it with their groups."""
    from granflow.io.study import StudyError
    from granflow.plugin.registry import PluginError
    from granflow.tools.analyse import analyse_trajectory, default_output

    # Ctrl-C / SIGTERM stop between two frames (never inside an analysis' kernel): the
    # output then holds every group's records of the frames done, a valid file
    stopper = _StopBetweenSteps(None)
    done = [0, 0]

    def between_frames(k: int, n: int) -> None:
        done[:] = [k, n]
        stopper(None)

    busy_line = _Every()

    def busy(text: str) -> None:
        # a pore-flow solve of minutes on one frame: a line now and then
        if busy_line.due(_Progress.BUSY_EVERY):
            typer.echo(f"  frame {done[0] + 1}: {text}", err=True)

    try:
        with stopper:
            result = analyse_trajectory(trajectory, analyses, output,
                                        progress=between_frames, busy=busy)
    except StudyError as exc:
        _fail(str(exc))
    except (ValueError, OSError, PluginError) as exc:
        _fail(f"{trajectory}: {exc}" if str(trajectory) not in str(exc) else str(exc))
    except KeyboardInterrupt:
        target = output if output is not None else default_output(trajectory)
        if done[1] == 0:
            _fail(f"interrupted ({stopper.signal_name}) before the first frame was "
                  "analysed", code=130)
        _fail(f"interrupted ({stopper.signal_name}) after {done[0]} of {done[1]} frames: "
              f"{target} holds their records (a valid file); run the command again to "
              "analyse every frame", code=130)
    for group, records in result["records"].items():
        why = result["empty"].get(group)
        typer.echo(f"  {group}: {records} records" + (f" ({why})" if why else ""))
    _analysis_notes(result["analyses"])
    typer.echo(f"wrote {result['path']}")


@app.command()
def accuracy(
    study: Path = typer.Argument(..., help="study file (YAML)"),
    set_: list[str] = typer.Option([], "--set", help="override a field: dotted.path=value"),
    dt_fractions: str = typer.Option(
        "0.01,0.02,0.05,0.1,0.2,0.3,0.4", "--dt-fractions",
        help="time steps to try, as fractions of the Rayleigh time (comma-separated)"),
    moduli: str = typer.Option(
        "1,0.1,0.01", "--moduli",
        help="Young's (and so shear) modulus factors to try (Lommen et al. 2014)"),
    skins: str = typer.Option(
        "0.05,0.1,0.2,0.4", "--skins",
        help="neighbour skins to try, in smallest diameters ('' for none)"),
    reference: float = typer.Option(
        0.005, "--reference", help="dt of the reference run, as a fraction of the Rayleigh "
        "time"),
    case: str = typer.Option(
        "auto", "--case", help="bed (a bed settled on a floor), impact (a collision of two "
        "particles) or auto (impact for two particles at the start, else bed); a study "
        "that does not fit its case is refused, saying why"),
    replicates: int = typer.Option(
        3, "--replicates", min=1, help="reference runs that differ only in the seed: their "
        "scatter is shown beside each error"),
    replicate_settings: bool = typer.Option(
        False, "--replicate-settings", help="run every setting as --replicates runs too "
        "(their mean is compared)"),
    settled_below: float = typer.Option(
        0.01, "--settled-below", help="case bed: kinetic energy per particle, as a fraction "
        "of m g d (mean mass and diameter), below which the bed counts as settled"),
    output: Path | None = typer.Option(
        None, "-o", "--output", help="prefix of the CSV and PNG written "
        "(default: <study name>_accuracy in the working directory)"),
    threads: int | None = typer.Option(None, "--threads", min=1,
                                          help="numba threads (default: all cores)"),
    workers: int | None = typer.Option(
        None, "--workers", min=1, help="run the settings side by side on a local Dask "
        "cluster of this many worker processes, one numba thread each (as granflow sweep; "
        "runs side by side share the machine: their wall times are those of neighbours)"),
    scheduler: str | None = typer.Option(
        None, "--scheduler", help="run the settings on an existing dask.distributed "
        "scheduler at this address"),
    quiet: bool = typer.Option(False, "-q", "--quiet", help="no line per finished run"),
) -> None:
    """Sweep dt, stiffness and skin on a study: wall time against error (table, CSV, PNG)."""
    import math

    from granflow.io.study import StudyError
    from granflow.tools import accuracy as acc

    if threads is not None:
        import numba

        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))

    def floats(text: str, option: str) -> list[float]:
        try:
            values = [float(v) for v in text.split(",") if v.strip()]
        except ValueError:
            _fail(f"{option}: {text!r} is not a comma-separated list of numbers")
        if any(not (v > 0) for v in values):
            _fail(f"{option}: every value must be > 0 (got {text!r})")
        return values

    fractions = floats(dt_fractions, "--dt-fractions")
    factors = floats(moduli, "--moduli")
    skin_list = floats(skins, "--skins")
    _load(study, set_)  # report study errors before the first run

    def progress(res) -> None:
        if not quiet:
            err = ("" if math.isnan(res.error)
                   else f", max rel. error {100 * res.error:.3g} %")
            runs = f" x {len(res.seeds)} runs" if len(res.seeds) > 1 else ""
            typer.echo(f"  {res.setting.label}: {res.status}, {res.wall_seconds:.3g} s"
                       f"{runs}{err}", err=True)

    def run_sweep(pool=None):
        return acc.sweep(study, set_, fractions, factors, skin_list, reference, case,
                         progress=progress, replicates=replicates,
                         replicate_settings=replicate_settings,
                         settled_below=settled_below, pool=pool)

    if scheduler is not None and workers is not None:
        _fail("--workers is for a local cluster; with --scheduler the cluster has its own")
    try:
        if workers is None and scheduler is None:
            report = run_sweep()
        else:
            from granflow.sweep.cluster import DaskPool, StopSignals, dask_client

            with dask_client(scheduler, workers, threads or 1) as (client, info), \
                    StopSignals() as stop:
                if not quiet:
                    typer.echo(f"runs on {info.workers} workers ({info.kind} "
                               f"{info.address})", err=True)
                report = run_sweep(DaskPool(client, stop, threads=threads or 1))
    except StudyError as exc:
        _fail(f"{study}: {exc}")
    except ValueError as exc:
        _fail(str(exc))
    except KeyboardInterrupt:
        _fail("interrupted: the runs on the cluster were stopped; nothing was written",
              code=130)
    typer.echo(acc.format_table(report))
    prefix = output if output is not None else Path(f"{study.stem}_accuracy")
    prefix.parent.mkdir(parents=True, exist_ok=True)
    csv_path = prefix.with_name(prefix.name + ".csv")
    png_path = prefix.with_name(prefix.name + ".png")
    acc.write_csv(report, csv_path)
    typer.echo(f"wrote {csv_path}")
    note = acc.plot(report, png_path)
    typer.echo(note if note else f"wrote {png_path}")


def _notes(lines: list[str]) -> None:
    for line in lines:
        typer.secho(f"note: {line}", fg=typer.colors.YELLOW, err=True)


#: neighbour builds taking at least this share of the time loop earn a note on the skin
BUILD_SHARE_NOTE = 0.15


def _largest_skin(sim) -> float:
    """The largest skin the study allows [m]: a periodic period must hold twice the ghost
    reach, 2 x the largest radius + skin (infinite without periodic axes)."""
    if sim.periodic is None:
        return math.inf
    return 0.5 * float(min(sim.periodic.length)) - (sim.ghost_reach - sim.neighbours.skin)


def skin_advice(summary: dict, skin: float, largest: float = math.inf) -> str | None:
    """A note when neighbour builds took a large share of the run's time loop: the skin
    is small for how fast the particles move (a falling stream rebuilds every few steps),
    and a larger one (up to ``largest``, what a periodic period allows) rebuilds less
    often at the price of more listed pairs. None when the builds took less than
    ``BUILD_SHARE_NOTE`` of it (or the run was too short to say)."""
    builds, wall = summary.get("run_builds", 0), summary.get("wall_seconds", 0.0)
    if builds < 50 or not wall > 1.0:
        return None
    share = summary.get("build_seconds", 0.0) / wall
    if share < BUILD_SHARE_NOTE:
        return None
    head = (f"neighbour builds took {100 * share:.0f} % of the time loop ({builds} builds, "
            f"one every {summary['steps'] / builds:.3g} steps, run.skin = {skin:.3g} m): "
            f"the particles move fast for that skin. ")
    if largest < 1.1 * skin:
        return head + (f"The periodic period allows no larger skin (at most {largest:.3g} "
                       f"m: twice the largest radius plus the skin must fit twice in it)")
    return head + (f"A larger skin rebuilds less often but lists more pairs; compare a "
                   f"short run with --set run.skin={min(2 * skin, largest):.3g}")


def _analysis_notes(analyses: list) -> None:
    """Each analysis' notes on its records (``Analysis.notes``), each line once."""
    _notes(list(dict.fromkeys(line for a in analyses for line in getattr(a, "notes", []))))


@app.command()
def plot(
    trajectory: Path = typer.Argument(..., help="a granflow netCDF output"),
    series: list[str] = typer.Option(
        [], "--series", help="a variable along time: kinetic_energy, wall_force, "
        "GROUP/NAME of an analysis (repeatable)"),
    section: list[str] = typer.Option(
        [], "--section", help="a vertical section coloured by a per-particle quantity: "
        "material, layer, speed, velocity_z, body, a field (repeatable)"),
    profile: list[str] = typer.Option(
        [], "--profile", help="against height: an analysis variable per slab "
        "(void_fraction/void_fraction) or a per-particle quantity (repeatable)"),
    at_time: float | None = typer.Option(None, "--time", help="frame nearest to this "
                                         "time [s] (default: the last)"),
    axis: str = typer.Option("y", "--axis", help="the section plane is normal to x or y"),
    at: float | None = typer.Option(None, "--at", help="where the section plane lies along "
                                    "--axis [m] (default: the middle of the bed)"),
    bins: int = typer.Option(20, "--bins", help="height bins of a per-particle profile"),
    out_dir: Path | None = typer.Option(None, "-o", "--out-dir",
                                        help="folder of the PNG files (default: beside "
                                        "the output)"),
) -> None:
    """PNG pictures of a run: time series, vertical sections, profiles. Without
    --series/--section/--profile: the kinetic energy, a section by material and a
    profile."""
    from granflow.viz.plot import PlotRequest, make_plots
    from granflow.viz.trajectory import VizError

    try:
        request = PlotRequest(series=list(series), sections=list(section),
                              profiles=list(profile), time=at_time, axis=axis, at=at,
                              bins=bins)
        written, notes = make_plots(trajectory, request, out_dir)
    except VizError as exc:
        _fail(str(exc))
    _notes(notes)
    for path in written:
        typer.echo(f"wrote {path}")


export_app = typer.Typer(no_args_is_help=True, help="Write a run in other formats.")
app.add_typer(export_app, name="export")


@export_app.command("vtk")
def export_vtk(
    source: Path = typer.Argument(..., help="a granflow output (.nc), or a study file "
                                  "(.yaml): its walls and initial particles"),
    out_dir: Path | None = typer.Option(None, "-o", "--out-dir",
                                        help="folder to write (default: SOURCE_vtk "
                                        "beside it)"),
    every: int = typer.Option(1, "--every", help="every N-th frame (and the last)"),
    set_: list[str] = typer.Option([], "--set", help="with a study: override a field, "
                                   "dotted.path=value"),
) -> None:
    """A ParaView time series (.pvd + .vtu): particles with every per-particle variable,
    and the walls."""
    from granflow.io.study import StudyError
    from granflow.viz.trajectory import VizError
    from granflow.viz.vtk_export import STUDY_SUFFIXES, export_study, export_trajectory

    try:
        if source.suffix.lower() in STUDY_SUFFIXES:
            result = export_study(source, out_dir, set_)
        else:
            result = export_trajectory(source, out_dir, every)
    except StudyError as exc:
        _fail(str(exc) if str(source) in str(exc) else f"{source}: {exc}")
    except VizError as exc:
        _fail(str(exc))
    _notes(result.notes)
    typer.echo(f"wrote {result.pvd} ({result.frames} frames"
               + (f", walls in {result.wall_file.name}" if result.wall_file else "") + ")")


@app.command()
def view(
    trajectory: Path = typer.Argument(..., help="a granflow netCDF output"),
    output: Path | None = typer.Option(None, "-o", "--output",
                                       help="HTML file (default: OUT.html beside it)"),
    every: int = typer.Option(1, "--every", help="every N-th frame (and the last)"),
    colour: str = typer.Option("material", "--colour", help="the quantity coloured at "
                               "first (the page's menu has them all)"),
) -> None:
    """A self-contained HTML page that plays the frames in 3-D, offline."""
    from granflow.viz.trajectory import VizError
    from granflow.viz.viewer import write_viewer

    try:
        page, notes = write_viewer(trajectory, output, every, colour)
    except VizError as exc:
        _fail(str(exc))
    _notes(notes)
    typer.echo(f"wrote {page}")


@app.command()
def sweep(
    sweep_file: Path = typer.Argument(..., help="sweep file, or a study with a `sweep:` "
                                      "section (YAML)"),
    scheduler: str | None = typer.Option(
        None, "--scheduler", help="address of a running dask.distributed scheduler (default: "
        "a local cluster of worker processes)"),
    workers: int | None = typer.Option(
        None, "--workers", min=1, help="worker processes of the local cluster (default: the "
        "cores over the sweep's threads)"),
    retry_failed: bool = typer.Option(
        False, "--retry-failed", help="run members that failed before again (refused, "
        "unstable, error); finished ones are always skipped"),
    quiet: bool = typer.Option(False, "-q", "--quiet", help="no progress line"),
) -> None:
    """Run the members of a parameter sweep on Dask and combine their results."""
    from granflow.io.study import StudyError
    from granflow.sweep.runner import run_sweep
    from granflow.sweep.spec import load_sweep

    if scheduler is not None and workers is not None:
        _fail("--workers is for the local cluster; with --scheduler the cluster has its own")
    try:
        loaded = load_sweep(sweep_file)
        result = run_sweep(loaded, scheduler=scheduler, workers=workers,
                           retry_failed=retry_failed, quiet=quiet)
    except StudyError as exc:
        _fail(str(exc))
    except ValueError as exc:
        _fail(f"{sweep_file}: {exc}")
    except KeyboardInterrupt:
        _fail("interrupted at once by a second signal: members running lose what they ran "
              "since their last restart file; run the sweep again to go on", code=130)
    by_status = {s: result.count(s) for s in
                 ("ok", "refused", "unstable", "error", "lost", "interrupted")}
    counts = ", ".join(f"{n} {s}" for s, n in by_status.items() if n)
    typer.echo(f"{len(result.members)} members: {counts or 'none run'} "
               f"({len(result.skipped)} finished before, {len(result.ran)} run now, "
               f"{result.wall_seconds:.1f} s)")
    if result.combined:
        typer.echo(f"wrote {result.combined}")
    if result.stopped:
        _fail(f"stopped by {result.stopped}: the members running wrote restart files; run "
              f"the sweep again to go on", code=130)


@app.command()
def version() -> None:
    """Print the granflow version."""
    typer.echo(__version__)


def _listing_on_one_line(typer_app: typer.Typer) -> None:
    """The command listing of ``--help`` shows each command's first paragraph; given as
    the docstring's lines it kept their line breaks (a sentence cut in the middle)."""
    for info in typer_app.registered_commands:
        if info.short_help is None and info.callback is not None:
            doc = inspect.getdoc(info.callback) or ""
            info.short_help = " ".join(doc.split("\n\n")[0].split())
    for group in typer_app.registered_groups:
        if group.typer_instance is not None:
            _listing_on_one_line(group.typer_instance)


_listing_on_one_line(app)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
