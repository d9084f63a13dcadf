"""Output management of a run: which records are due after a step, and writing them.

A run's output file holds several record series (see :mod:`granflow.io.streams`):

* the **trajectory frames** (root group): every ``output.every`` (or ``every_steps``) and
  always the last state, with what plugins add through the output hook
  (``output_variables`` / ``frame_output``) and the per-particle fields registered with an
  output unit;
* one group per **analysis** (plugin kind ``analysis``), recorded on the states its
  ``when`` selects (default: the frames);
* one group per **operation stream** (an outlet's outflow, the mass balance, a servo's
  series, charging logs), recorded when the operation says.

"This state is an output frame" has one definition, :meth:`Recorder.is_frame_step`:
step ``s`` is a frame when ``s % every == 0`` or ``s`` is the run's last step. Frame
times are therefore whole numbers of steps: with ``output.every: 0.01`` and a dt that
does not divide it, the frames are ``round(0.01 / dt)`` steps apart, at ``k *
round(0.01 / dt) * dt`` (read the exact times from ``time``; select with
``ds.sel(time=1.0, method="nearest")``), and the last frame is the state at the end.

A restart file is written after a frame when ``output.checkpoint`` is on and
``output.checkpoint_interval`` seconds of wall time have passed since the last one, and
whenever :meth:`checkpoint` is called (the CLI does on Ctrl-C / SIGTERM); it records how
many frames and records each stream had, so a resumed run cuts the file back to them.
"""

from __future__ import annotations

import contextlib
import os
import time as _time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from granflow.contact.contact_list import live_contacts
from granflow.interfaces import OutputDeclaration, OutputVariable, ParticleView
from granflow.io.streams import RecordStream, stream_csv_path
from granflow.plugin.schedule import as_trigger

#: attribute marking a trajectory variable as a registered per-particle field, so that
#: ``granflow analyse`` gives it to the analyses' view under its name
PARTICLE_FIELD_ATTR = "granflow_particle_field"


class Recorder:
    """The output of one simulation (``sim.output``)."""

    def __init__(self) -> None:
        self.path: Path | None = None
        self.every = 1
        self.checkpoint_enabled = False
        self.checkpoint_interval = 60.0
        self.writer: Any = None
        self.frames_written = 0
        #: objects that declared variables through the output hook (see open)
        self.hook_sources: list[Any] = []
        #: record streams by name: analyses' and operations'
        self.streams: dict[str, RecordStream] = {}
        #: analyses with their trigger (None: the frames)
        self._analysis_triggers: list[tuple[Any, Any]] = []
        self._last_checkpoint = -np.inf
        self._held = 0
        #: particles inserted since the file last received new particles: (ids, radius,
        #: mass, material, time) batches, written together before the next frame (see
        #: particles_added)
        self._new_particles: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                        float]] = []
        #: records made before the file was opened (in ``attach``): (stream, time, step,
        #: values or a callable giving them), written after frame 0
        self._pending: list[tuple[RecordStream, float, int, Any]] = []
        self._opened = False

    # ------------------------------------------------------------------ set-up
    def configure(self, sim: Any, output_path: str | Path | None) -> None:
        out = sim.study.output
        self.path = Path(output_path) if output_path else (Path(out.path) if out else None)
        if out is not None and out.every_steps is not None:
            self.every = out.every_steps
        elif out is not None and out.every is not None:
            self.every = max(1, int(round(out.every / sim.dt)))
        else:
            self.every = max(1, sim.total_steps // 100)
        self.checkpoint_enabled = bool(out.checkpoint) if out else False
        if out is not None:
            self.checkpoint_interval = out.checkpoint_interval

    def add_analysis(self, analysis: Any) -> None:
        when = analysis.config.when
        trigger = None if when is None else as_trigger(when)
        self._analysis_triggers.append((analysis, trigger))

    def stream(self, sim: Any, name: str, variables: list[OutputVariable],
               dimensions: list[Any] = (), csv: bool = False,
               attrs: dict[str, Any] | None = None, static: dict[str, Any] | None = None,
               labels: dict[str, list[str]] | None = None) -> RecordStream:
        """A record stream of an operation: declare it in ``attach`` and write a record
        with ``sim.output.record(sim, stream, values)``. ``csv``: also a CSV copy beside
        the output, named after it (``OUT_<name>.csv``). ``labels``: names of a
        dimension's entries for the CSV's columns (material and wall names are known)."""
        if name in self.streams:
            raise ValueError(f"output: two record streams are named {name!r}; give one of "
                             f"them another name")
        decl = OutputDeclaration(variables=list(variables), dimensions=list(dimensions),
                                 static=dict(static or {}))
        stream = RecordStream(name, decl, stream_csv_path(self.path, name) if csv else None,
                              attrs, {**self._labels(sim), **(labels or {})})
        self.streams[name] = stream
        return stream

    def prepare_first_forces(self, sim: Any) -> None:
        """The force pass at t = 0 feeds frame 0 (and analyses due at step 0)."""
        sim.force_step = 0
        sim.force_needs = self.needs_at(sim, 0, opening=True)

    # ------------------------------------------------------------------ schedule
    def is_frame_step(self, sim: Any, step: int) -> bool:
        return step % self.every == 0 or step == sim.total_steps

    def _analysis_due(self, sim: Any, trigger: Any, step: int, time: float) -> bool:
        if trigger is None:
            return self.is_frame_step(sim, step)
        return trigger.fires(step, time, sim.dt)

    def needs_at(self, sim: Any, step: int, opening: bool = False) -> frozenset[str]:
        """What the force pass for the state after ``step`` must compute for the records
        due then (time of that state estimated as ``sim.time + dt``)."""
        live = opening or self.writer is not None
        if not live or self.path is None:
            return frozenset()
        needs: set[str] = set()
        if self.is_frame_step(sim, step):
            needs.add("wall_torque")
        if self._analysis_triggers:
            time = sim.time + (0.0 if opening else sim.dt)
            for analysis, trigger in self._analysis_triggers:
                if self._analysis_due(sim, trigger, step, time):
                    needs |= analysis.needs
        return frozenset(needs)

    # ------------------------------------------------------------------ file
    def open(self, sim: Any, resume: dict[str, Any] | None = None) -> None:
        """Create the output file and write frame 0 (or, with ``resume``, reopen it cut
        back to the checkpoint's frames and records). Nothing without an output path."""
        if self.path is None or self.writer is not None:
            return
        from granflow.io.output import TrajectoryWriter

        self._opened = True

        self.path.parent.mkdir(parents=True, exist_ok=True)
        kwargs = dict(
            study_text=sim.loaded.text, study_name=sim.study.name, seed=sim.study.seed,
            plugins=sim.plugin_listing(), material_names=list(sim.materials.names),
            wall_names=[w.name for w in sim.walls],
            extra_attrs={"dt": sim.dt,
                         "time_step_report": sim.messages[0] if sim.messages else "",
                         # the --set overrides the run applied to the study file, one a
                         # line ("" without): the study text above is the file's own
                         "study_overrides": "\n".join(sim.loaded.overrides),
                         # where the study's relative paths start (a mesh wall's STL
                         # file), for pictures drawn from an output kept elsewhere
                         "study_directory": str(Path(sim.loaded.directory).resolve())})
        # the output hook: what each plugin adds is declared now, so the file's layout is
        # fixed before the first frame; an object that declares nothing is never asked
        # again, so a study without bodies or shrinking pays nothing per frame
        declarations, self.hook_sources = [], []
        for obj in self.output_sources(sim):
            decl = obj.output_variables(sim)
            if decl:
                declarations.append(decl)
                self.hook_sources.append(obj)
        fields = self._field_declaration(sim)
        if fields:
            declarations.append(fields)
        if sim.periodic is not None:
            declarations.append(OutputDeclaration(variables=[OutputVariable(
                "image", ("time", "particle", "spatial"), "1",
                "periodic image: periods the particle has crossed along each axis; the "
                "unwrapped position is position + image * period", "i4",
                attrs={"period": sim.periodic.length3})]))
        kwargs["outputs"] = declarations
        view = particle_view(sim)
        for analysis, _ in self._analysis_triggers:
            self._add_analysis_stream(analysis, view)
        if resume is None:
            self.writer = TrajectoryWriter(self.path, **kwargs)
            st = sim.state
            self.writer.add_particles(st.live("ids"), st.live("radius"), st.live("mass"),
                                      st.live("material"), 0.0)
            self._open_streams(None)
            self.write_frame(sim, sync=False)
            self._record_analyses(sim, view)
            self._write_pending()  # and flushes frame 0 with every record of t = 0
        else:
            self._pending = []  # the resumed file has them
            records = resume.get("records", {})
            self.writer = TrajectoryWriter(
                self.path, mode="a", keep_frames=resume["frames"], next_id=sim.state.next_id,
                checkpoint_time=sim.time,
                keep_records={name: records.get(name, 0) for name in self.streams}, **kwargs)
            self.frames_written = resume["frames"]
            self._open_streams(records)

    def _add_analysis_stream(self, analysis: Any, view: ParticleView) -> None:
        if analysis.group in self.streams:
            return
        decl = analysis.declare(view)
        csv = analysis.config.csv
        path = (stream_csv_path(self.path, analysis.group) if csv is True
                else (Path(csv) if isinstance(csv, str) else None))
        self.streams[analysis.group] = RecordStream(
            analysis.group, decl, path, {"analysis": analysis.type_name()},
            self._labels(view.sim))

    @staticmethod
    def _labels(sim: Any) -> dict[str, list[str]]:
        return {"material": list(sim.materials.names), "wall": [w.name for w in sim.walls]}

    def _open_streams(self, records: dict[str, int] | None) -> None:
        ds = self.writer.dataset
        n_walls = len(self.writer.wall_names)
        for name, stream in self.streams.items():
            keep = None if records is None else records.get(name, 0)
            stream.open(ds, n_walls, self.writer.compression, keep)
        ds.sync()

    def output_sources(self, sim: Any) -> list[Any]:
        """Every object that may add variables to the frames (the output hook of
        :mod:`granflow.interfaces`): laws, walls, extensions, bonds, operations,
        analyses, the gas."""
        objects = [sim.contact_law, sim.rolling_law, *sim.walls, *sim.extensions,
                   *sim.bonds, *sim.operations, *sim.analyses,
                   getattr(sim, "fluid_solver", None)]
        return [o for o in objects if o is not None and hasattr(o, "output_variables")]

    def _field_declaration(self, sim: Any) -> OutputDeclaration | None:
        """The registered per-particle fields that asked to be written, per frame."""
        st = sim.state
        variables = []
        for name in st.extra_fields:
            f = st.fields[name]
            if f.units is None:
                continue
            if f.width not in (0, 3):
                raise ValueError(f"particle field {name!r}: only fields of width 0 (a "
                                 f"scalar) or 3 (a vector) can be written, not {f.width}")
            dims = ("time", "particle") + (("spatial",) if f.width else ())
            variables.append(OutputVariable(name, dims, f.units, f.long_name or name,
                                            np.dtype(f.dtype).str[1:],
                                            attrs={PARTICLE_FIELD_ATTR: 1}))
        return OutputDeclaration(variables=variables) if variables else None

    # ------------------------------------------------------------------ writing
    def after_step(self, sim: Any) -> None:
        if self.writer is None:
            return
        frame = self.is_frame_step(sim, sim.step_count)
        if frame:
            self.write_frame(sim, sync=False)
        recorded = self._record_analyses(sim, None)
        if frame or recorded:
            self.writer.sync()  # the frame and the records of this step, flushed together
        if frame:
            self._checkpoint_if_due(sim)

    def _record_analyses(self, sim: Any, view: ParticleView | None) -> bool:
        """Records of the analyses due at the state now (not synced); whether any."""
        due = [a for a, trig in self._analysis_triggers
               if self._analysis_due(sim, trig, sim.step_count, sim.time)]
        if not due:
            return False
        self._write_new_particles()  # a record may hold a value per particle
        view = view or particle_view(sim)
        if view.contacts is None and any("contacts" in a.needs for a in due):
            view.contacts = live_contacts(sim)
        for analysis in due:
            values = analysis.compute(view)
            self.streams[analysis.group].append(sim.time, sim.step_count, values)
        return True

    def write_frame(self, sim: Any, sync: bool = True) -> None:
        st = sim.state
        ke_t, ke_r = sim.kinetic_energy
        extra: dict[str, Any] = {}
        for obj in self.hook_sources:
            extra.update(obj.frame_output(sim))
        for name in st.extra_fields:
            if st.fields[name].units is not None:
                extra[name] = st.live(name)
        position = st.live("position")
        if sim.periodic is not None:
            position, extra["image"] = periodic_frame(sim.periodic, position,
                                                      st.live("image"))
        # the torque is computed in the force pass of frame steps only: a frame written
        # at another step (by hand) has none
        fresh = sim.wall_torque_step == sim.step_count
        self._write_new_particles()
        self.writer.write_frame(
            time=sim.time, step=sim.step_count, ids=st.live("ids"),
            position=position, velocity=st.live("velocity"),
            angular_velocity=st.live("angular_velocity"), ke_translational=ke_t,
            ke_rotational=ke_r, contact_count=sim.contact_count,
            wall_contact_count=sim.wall_contact_count, wall_force=sim.wall_force,
            wall_torque=sim.wall_torque if fresh else None,
            wall_torque_point=sim.wall_torque_point if fresh else None, extra=extra,
            sync=sync)
        self.frames_written += 1

    def record(self, sim: Any, stream: RecordStream,
               values: dict[str, Any] | Callable[[], dict[str, Any]]) -> None:
        """Append a record of an operation's stream at the state now (written when the
        run has an output file; the CSV copy too). A record made before the file is
        open (the state at t = 0, seen in ``attach``) waits and is written right after
        frame 0; a resumed run drops it (its file has it). ``values`` may then be a
        callable, evaluated when the file opens: after the force pass at t = 0, which
        comes after ``attach``."""
        if self.writer is None:
            if self.path is not None and not self._opened:
                self._pending.append((stream, float(sim.time), int(sim.step_count), values))
            return
        stream.append(sim.time, sim.step_count, values() if callable(values) else values)
        self.writer.sync()

    def _write_pending(self) -> None:
        for stream, time, step, values in self._pending:
            stream.append(time, step, values() if callable(values) else values)
        self._pending = []
        self.writer.sync()

    # ------------------------------------------------------------------ particles
    @contextlib.contextmanager
    def holding_new_particles(self) -> Iterator[None]:
        """Particles inserted inside this block are not written at insertion (the caller
        writes them with :meth:`particles_added` once their data is final)."""
        self._held += 1
        try:
            yield
        finally:
            self._held -= 1

    def particles_added(self, sim: Any, ids: np.ndarray, rows: slice) -> None:
        """Keep the static data of particles inserted now (copies: a radius may change
        later) for the file, which receives them before the next frame, removal, restart
        file or the end: no frame refers to them before, so an interrupted file is whole
        without them, and a feed inserting every few steps pays one write a frame instead
        of one an insertion (studies/boundaries/silo_cycles.yaml: 748 writes in its first
        second, 3.7 ms each under cProfile; 51 now)."""
        if self.writer is not None and not self._held:
            st = sim.state
            self._new_particles.append((np.array(ids, np.int64), st.radius[rows].copy(),
                                        st.mass[rows].copy(), st.material[rows].copy(),
                                        float(sim.time)))

    def _write_new_particles(self) -> None:
        if not self._new_particles:
            return
        batches, self._new_particles = self._new_particles, []
        ids, radius, mass, material = (np.concatenate([b[k] for b in batches])
                                       for k in range(4))
        times = np.concatenate([np.full(len(b[0]), b[4]) for b in batches])
        self.writer.add_particles(ids, radius, mass, material, times)

    def particles_removed(self, sim: Any, ids: np.ndarray, reason: int) -> None:
        if self.writer is not None:
            self._write_new_particles()
            self.writer.mark_removed(ids, sim.time, reason)

    # ------------------------------------------------------------------ restart files
    @property
    def checkpoint_path(self) -> Path | None:
        if self.path is None or not self.checkpoint_enabled:
            return None
        return self.path.with_suffix(".restart.npz")

    def resume_state(self) -> dict[str, Any]:
        """What a checkpoint records of the output."""
        return {"frames": self.frames_written,
                "records": {name: s.records for name, s in self.streams.items()}}

    def _checkpoint_if_due(self, sim: Any) -> None:
        now = _time.monotonic()
        if (self.checkpoint_path is not None and sim.step_count < sim.total_steps
                and now - self._last_checkpoint >= self.checkpoint_interval):
            self.checkpoint(sim)
            self._last_checkpoint = now

    def checkpoint(self, sim: Any) -> Path | None:
        """Write the restart file of the state now (None: the run has no output file or
        the study turns checkpoints off)."""
        path = self.checkpoint_path
        if path is None or self.writer is None:
            return None
        from granflow.engine.checkpoint import save_checkpoint

        self._write_new_particles()
        self.writer.sync()
        save_checkpoint(sim, path)
        return path

    def close(self, sim: Any) -> None:
        if self.writer is not None:
            self._write_new_particles()
            accuracy = getattr(sim, "accuracy", None)
            if accuracy is not None:  # what is known of the run, also when interrupted
                self.writer.dataset.setncatts(accuracy.attributes(sim))
            self.writer.close()
            self.writer = None
        path = self.checkpoint_path
        if path is not None and sim.step_count >= sim.total_steps:
            with contextlib.suppress(FileNotFoundError):
                os.remove(path)


def periodic_frame(periodic: Any, position: np.ndarray,
                   image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions inside the period and image counts, as a frame writes them. The state
    wraps particles only at neighbour rebuilds, so between them a particle may lie up to
    half a skin outside; the frame wraps a copy (the state is not touched) so that every
    written position is inside and ``position + image * period`` is the unwrapped path."""
    pos = position.copy()
    img = image.astype(np.int32, copy=True)
    for a, lo, length in zip(periodic.axes, periodic.lower, periodic.length, strict=True):
        shift = np.floor((pos[:, a] - lo) / length)
        pos[:, a] -= shift * length
        # rounding can leave a value of exactly lo + length: that is lo of the next period
        over = pos[:, a] >= lo + length
        pos[over, a] -= length
        shift[over] += 1
        img[:, a] += shift.astype(np.int32)
    return pos, img


def particle_view(sim: Any) -> ParticleView:
    """The live state of ``sim`` as an analysis sees it (views, no copies)."""
    st = sim.state
    return ParticleView(
        time=sim.time, step=sim.step_count, ids=st.live("ids"),
        position=st.live("position"), velocity=st.live("velocity"),
        angular_velocity=st.live("angular_velocity"), radius=st.live("radius"),
        mass=st.live("mass"), material=st.live("material"),
        material_names=tuple(sim.materials.names), density=sim.materials.density,
        wall_names=tuple(w.name for w in sim.walls), wall_force=sim.wall_force,
        gravity=sim.gravity, inserted_at=st.live("inserted_at"), sim=sim,
        body=st.live("body"), fields={name: st.live(name) for name in st.extra_fields},
        busy=getattr(sim, "on_busy", None))
