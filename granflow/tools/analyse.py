"""Analyses after the fact: ``granflow analyse OUT.nc ANALYSES.yaml [-o NEW.nc]``.

``ANALYSES.yaml`` holds the same list a study's ``analyses:`` section holds::

    analyses:
      - {type: bed_height}
      - {type: solid_fraction, region: {shape: box, lower: [0, 0, 0.01],
                                        upper: [0.1, 0.1, 0.05]}}

Each frame of the trajectory becomes a :class:`granflow.interfaces.ParticleView`: the
particles present in it (finite ``position``; rows in id order), their ``velocity`` and
``angular_velocity``, ``radius``, ``mass``, ``material``, ``inserted_at``, ``body``
(from ``particle_body``; -1 for free spheres), the registered per-particle fields the
run wrote (variables with the attribute ``granflow_particle_field``), the frame's
``wall_force``, ``time`` and ``step``; material names from
``material.attrs["material_names"]``, the densities and gravity from the study text in
the file's ``study`` attribute (with the ``--set`` overrides it records). An analysis
runs on the frames its ``when`` selects, evaluated as during a run (the state after step
``step`` at ``time``, with the run's ``dt``): by default every frame, and ``{kind:
every_steps, steps: N}`` the frames a run would have measured with it; states between
frames are not in the file, so an analysis never sees them.

The result is a copy of the trajectory with one group per analysis, written with
:class:`granflow.io.streams.RecordStream`, so it reads as if the analysis had run during
the run (``xarray.open_dataset(NEW, group=name)``). An analysis that needs the live
simulation (``needs = {"simulation"}``) or the contacts with their forces (``needs =
{"contacts"}``) is refused, naming it and why.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import netCDF4
import numpy as np
from pydantic import ConfigDict, Field, ValidationError, create_model

from granflow.interfaces import Analysis, ParticleView
from granflow.io.recorder import PARTICLE_FIELD_ATTR
from granflow.io.streams import RecordStream, stream_csv_path
from granflow.io.study import (
    StudyError,
    _union,
    format_validation_error,
    parse_yaml,
    recorded_study,
)
from granflow.plugin.registry import Registry, load_registry
from granflow.plugin.schedule import as_trigger


def load_analyses(path: str | Path, registry: Registry | None = None) -> list[Analysis]:
    """The analyses of a file holding ``analyses: [...]``, validated with the registry's
    analysis configs; :class:`StudyError` with ``path: message`` lines otherwise."""
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise StudyError(f"analyses file {source!r} not found")
    data = parse_yaml(path.read_text(), source)
    registry = registry or load_registry()
    configs = registry.configs("analysis")
    if not configs:
        raise StudyError("no analysis plugin is installed (granflow plugins lists them)",
                         source)
    model = create_model("Analyses", __config__=ConfigDict(extra="forbid"),
                         analyses=(list[_union(configs)], Field(min_length=1)))
    try:
        parsed = model.model_validate(data)
    except ValidationError as exc:
        raise StudyError(format_validation_error(exc, data, model), source) from None
    analyses: list[Analysis] = []
    groups: dict[str, int] = {}
    problems: list[str] = []
    for i, cfg in enumerate(parsed.analyses):
        cls = registry.get("analysis", cfg.type)
        if "simulation" in cls.needs:
            problems.append(f"analyses[{i}]: {cfg.type!r} needs the live simulation, so it "
                            f"cannot run on a written trajectory; add it to the study's "
                            f"analyses: and run the study")
            continue
        if "contacts" in cls.needs:
            problems.append(f"analyses[{i}]: {cfg.type!r} needs the contact law's forces "
                            f"and the wall contacts, which a trajectory does not hold (nor "
                            f"the walls' geometry at each frame or the law's history to "
                            f"recompute them), so it runs only during a run; add it to the "
                            f"study's analyses: and run the study (coordination counts "
                            f"particle contacts from positions, also afterwards)")
            continue
        try:
            analysis = cls(cfg)
        except (ValueError, StudyError) as exc:
            problems.append(f"analyses[{i}]: {exc}")
            continue
        if analysis.group in groups:
            problems.append(f"analyses[{i}].name: {analysis.group!r} is the output group of "
                            f"analyses[{groups[analysis.group]}] too; give each a name")
        groups[analysis.group] = i
        analyses.append(analysis)
    if problems:
        raise StudyError(problems, source)
    return analyses


class Trajectory:
    """The frames of a granflow output file, as particle views."""

    def __init__(self, path: Path) -> None:
        self.path = path
        try:
            self.ds = netCDF4.Dataset(path, "r")
        except OSError as exc:
            raise ValueError(f"cannot be read as a netCDF file ({exc})") from None
        ds = self.ds
        ds.set_auto_mask(False)
        if getattr(ds, "source", None) != "granflow" or "particle" not in ds.dimensions:
            ds.close()
            raise ValueError("not a granflow trajectory file (no source='granflow')")
        self.material_names = tuple(str(m) for m in
                                    np.atleast_1d(ds["material"].material_names))
        self.wall_names = (tuple(str(w) for w in ds["wall_name"][:])
                           if len(ds.dimensions["wall"]) and "wall_name" in ds.variables
                           else ())
        self.dt = float(getattr(ds, "dt", np.nan))
        study = self._study(str(getattr(ds, "study", "")),
                            getattr(ds, "study_overrides", None))
        mats = study.get("materials") or {}
        missing = [m for m in self.material_names if m not in mats
                   or "density" not in (mats[m] or {})]
        if missing:
            raise ValueError(f"the study text in the file gives no density for material "
                             f"{missing[0]!r}")
        self.density = np.array([float(mats[m]["density"]) for m in self.material_names])
        self.gravity = np.array(study.get("gravity", (0.0, 0.0, -9.81)), dtype=np.float64)
        times = ds["time"][:]
        #: frames written completely (an interrupted run may leave one without time)
        self.frames = np.flatnonzero(np.isfinite(times))
        self.times = times
        self.steps = ds["step"][:]
        #: the registered per-particle fields the run wrote, by variable name
        self.fields = tuple(name for name, var in ds.variables.items()
                            if PARTICLE_FIELD_ATTR in var.ncattrs())

    @staticmethod
    def _study(text: str, overrides: str | None = None) -> dict[str, Any]:
        """The study text with its overrides (:func:`granflow.io.study.recorded_study`)."""
        return recorded_study(text, overrides)

    def _per_particle(self, name: str, t: int) -> np.ndarray:
        var = self.ds[name]
        return var[t] if var.dimensions[0] == "time" else var[:]

    def view(self, t: int) -> ParticleView:
        ds = self.ds
        position = np.asarray(ds["position"][t], dtype=np.float64)
        ids = np.flatnonzero(np.isfinite(position[:, 0]))
        n_walls = len(self.wall_names)
        wall_force = (np.asarray(ds["wall_force"][t], dtype=np.float64) if n_walls
                      else np.zeros((0, 3)))
        return ParticleView(
            time=float(self.times[t]), step=int(self.steps[t]), ids=ids,
            position=np.ascontiguousarray(position[ids]),
            velocity=np.ascontiguousarray(ds["velocity"][t][ids], dtype=np.float64),
            angular_velocity=np.ascontiguousarray(ds["angular_velocity"][t][ids],
                                                  dtype=np.float64),
            radius=np.ascontiguousarray(self._per_particle("radius", t)[ids], np.float64),
            mass=np.ascontiguousarray(self._per_particle("mass", t)[ids], np.float64),
            material=np.ascontiguousarray(self._per_particle("material", t)[ids], np.int32),
            material_names=self.material_names, density=self.density,
            wall_names=self.wall_names, wall_force=wall_force, gravity=self.gravity,
            inserted_at=np.ascontiguousarray(self._per_particle("inserted_at", t)[ids],
                                             np.float64),
            sim=None, body=self._body(ids),
            fields={name: np.ascontiguousarray(ds[name][t][ids]) for name in self.fields})

    def _body(self, ids: np.ndarray) -> np.ndarray:
        """Body id per particle ``ids`` (-1: a free sphere; all free without bodies)."""
        if "particle_body" not in self.ds.variables:
            return np.full(len(ids), -1, dtype=np.int64)
        return np.ascontiguousarray(self.ds["particle_body"][:][ids], dtype=np.int64)

    def close(self) -> None:
        self.ds.close()


def default_output(trajectory: Path) -> Path:
    """``OUT_analysed.nc`` beside ``OUT.nc``."""
    return trajectory.with_name(f"{trajectory.stem}_analysed{trajectory.suffix or '.nc'}")


def analyse_trajectory(trajectory: str | Path, analyses: str | Path,
                       output: str | Path | None = None,
                       progress: Callable[[int, int], None] | None = None,
                       busy: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run the analyses of the file ``analyses`` on the frames of ``trajectory`` and write
    a copy of it with their groups to ``output`` (default :func:`default_output`).
    ``progress(frames done, frames)`` after each frame; ``busy`` is what the frames'
    views pass on (:attr:`ParticleView.busy`).
    Returns ``{"path": output, "records": {group: count}, "empty": {group: why no
    record}, "analyses": the analyses run (their ``notes``)}``."""
    trajectory = Path(trajectory)
    if not trajectory.is_file():
        raise ValueError(f"{trajectory}: no such file")
    found = load_analyses(analyses)
    out = Path(output) if output is not None else default_output(trajectory)
    if out.resolve() == trajectory.resolve():
        raise ValueError(f"-o {out}: the output must be another file than the trajectory")
    traj = Trajectory(trajectory)
    try:
        if len(traj.frames) == 0:
            raise ValueError(f"{trajectory}: the file holds no complete frame")
        clash = [a.group for a in found if a.group in traj.ds.groups]
        if clash:
            raise StudyError(f"analyses: the trajectory already has a group {clash[0]!r}; "
                             f"give the analysis another name", str(analyses))
        first = traj.view(int(traj.frames[0]))
        labels = {"material": list(traj.material_names), "wall": list(traj.wall_names)}
        streams: list[tuple[Analysis, Any, RecordStream]] = []
        for a in found:
            decl = a.declare(first)
            csv = a.config.csv
            csv_path = (stream_csv_path(out, a.group) if csv is True
                        else (Path(csv) if isinstance(csv, str) else None))
            when = a.config.when
            streams.append((a, None if when is None else as_trigger(when),
                            RecordStream(a.group, decl, csv_path,
                                         {"analysis": a.type_name(),
                                          "recorded": "after the run, on its frames"},
                                         labels)))
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(trajectory, out)
        with netCDF4.Dataset(out, "a") as ds:
            for _, _, stream in streams:
                stream.open(ds, len(traj.wall_names), True, None)
            ds.sync()
            for k, t in enumerate(traj.frames):
                view = traj.view(int(t))
                view.busy = busy
                for a, trigger, stream in streams:
                    if trigger is None or trigger.fires(view.step, view.time, traj.dt):
                        stream.append(view.time, view.step, a.compute(view))
                if progress is not None:
                    progress(k + 1, len(traj.frames))
            ds.setncattr("history", f"{getattr(ds, 'history', '')}\n"
                         f"granflow analyse: groups {[a.group for a in found]} added from "
                         f"the frames of {trajectory.name}")
        times = traj.times[traj.frames]
        span = (f"{len(times)} frame{'s' if len(times) != 1 else ''} at t = "
                f"{float(times.min()):.6g} ... {float(times.max()):.6g} s")
        # why a group is empty: a schedule that takes none of the frames
        empty = {s.name: (f"its 'when' {_when_text(a.config.when)} takes none of the "
                          f"{span}")
                 for a, trigger, s in streams if s.records == 0 and trigger is not None}
    finally:
        traj.close()
    return {"path": out, "records": {s.name: s.records for _, _, s in streams},
            "empty": empty, "analyses": found}


def _when_text(when: Any) -> str:
    """A schedule as a study file writes it (``{kind: after, time: 0.95}``): its kind and
    the fields that were given, nested schedules likewise."""
    if isinstance(when, (list, tuple)):
        return "[" + ", ".join(_when_text(w) for w in when) + "]"
    if isinstance(when, dict):
        return "{" + ", ".join(f"{k}: {_when_text(v)}" for k, v in when.items()) + "}"
    if not hasattr(when, "model_fields_set"):
        return str(when)
    given = [name for name in type(when).model_fields if name in when.model_fields_set
             and name != "kind"]
    parts = ([f"kind: {when.kind}"] if hasattr(when, "kind") else []) + [
        f"{name}: {_when_text(getattr(when, name))}" for name in given]
    return "{" + ", ".join(parts) + "}"
