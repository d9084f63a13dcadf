"""Trajectory output: a netCDF4 writer for simulation frames and a reader summary.

Layout follows the AMBER trajectory style and the CF discrete-sampling-geometry
"trajectory" feature type:

* dimensions ``time`` (unlimited), ``particle`` (unlimited, because particles are inserted
  during a run; the index along it *is* the particle's permanent id), ``spatial`` (3) and
  ``wall`` (number of walls);
* per-particle static data (radius, mass, material, insertion/removal) along ``particle``;
* per-frame data along ``time``; per-particle per-frame vectors are NaN where a particle is
  not present (before its insertion, after its removal).

The file is written with the netCDF4 library because xarray cannot append along an
unlimited dimension; it is read and analysed with xarray (see :func:`describe`).
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Sequence
from datetime import datetime, timezone
from enum import IntEnum
from pathlib import Path
from types import TracebackType
from typing import Any, NamedTuple

import netCDF4
import numpy as np
import numpy.typing as npt
import xarray as xr

from granflow import __version__

__all__ = ["SCHEMA", "VECTOR_VARIABLES", "RemovalReason", "TrajectoryWriter", "describe"]


class RemovalReason(IntEnum):
    """Why a particle left the simulation (stored in ``removal_reason``)."""

    NOT_REMOVED = 0
    LEFT_DOMAIN = 1
    OUTLET = 2
    REMOVED_BY_PLUGIN = 3


# Chunk shapes. One frame per chunk for the big (time, particle, spatial) arrays, so writing
# a frame touches only its own chunks and never rewrites earlier ones. Particles per chunk:
# the expected particle count, capped so a chunk stays ~1.5 MiB (fits netCDF's 16 MiB
# per-variable chunk cache several times over).
PARTICLE_CHUNK_CAP = 65536
DEFAULT_PARTICLE_CHUNK = 4096
# 1-D time series get long chunks: one chunk per frame would make reading a series slow.
SERIES_CHUNK = 1024

# Compression: zlib level 1, shuffle on. Measured for one 20,000-particle frame (position,
# velocity, angular_velocity of random-looking float64 values, chunk = 20,000 particles,
# sync included; netCDF-C 4.10.1 / HDF5 2.2.0, 2-core CPU container), median of 30 frames:
#   uncompressed           ~2-3 ms (up to ~10 while the OS flushes)  1.47 MB/frame
#   zlib-1, no shuffle     ~35-42 ms                                  1.39 MB/frame
#   zlib-1, shuffle        ~26-42 ms                                  1.27 MB/frame
# With 25 % of the ids absent (NaN padding): 2.94 MB raw vs 1.45 MB compressed.
# Shuffle never slows writing (it makes the bytes more compressible, so zlib does less
# work), so it is on with compression. zlib itself costs ~10x over raw writes, but that is
# ~30-40 ms a frame, small next to the steps between frames, and it halves NaN-padded
# frames (filling runs, removals); pass compression=False to write raw.
DEFAULT_COMPRESSION = True
DEFAULT_SHUFFLE = True

_RESERVED_ATTRS = frozenset(
    {
        "featureType",
        "Conventions",
        "title",
        "study",
        "study_name",
        "seed",
        "granflow_version",
        "plugins",
        "created",
        "source",
        "history",
    }
)


class _Var(NamedTuple):
    dtype: Any  # numpy dtype code, or str for a netCDF string variable
    dims: tuple[str, ...]
    units: str
    long_name: str
    fill: float | None = None  # _FillValue; None = no fill attribute (always written)


_T, _P, _S, _W = ("time",), ("particle",), ("spatial",), ("wall",)
# The file schema. Integer variables have no _FillValue on purpose: xarray would otherwise
# decode them to float; they are always written (see add_particles).
SCHEMA: dict[str, _Var] = {
    "spatial": _Var(str, _S, "1", "Cartesian axis"),
    "wall_name": _Var(str, _W, "1", "wall name"),
    # per-frame series
    "time": _Var("f8", _T, "s", "simulation time", np.nan),
    "step": _Var("i8", _T, "1", "time-step number"),
    "particle_count": _Var("i8", _T, "1", "number of particles present"),
    "kinetic_energy": _Var("f8", _T, "J", "total kinetic energy", np.nan),
    "kinetic_energy_translational": _Var("f8", _T, "J", "translational kinetic energy", np.nan),
    "kinetic_energy_rotational": _Var("f8", _T, "J", "rotational kinetic energy", np.nan),
    "contact_count": _Var("i8", _T, "1", "number of touching particle-particle contacts"),
    "wall_contact_count": _Var("i8", _T, "1", "number of touching particle-wall contacts"),
    "wall_force": _Var(
        "f8", _T + _W + _S, "N", "total force exerted by the particles on each wall", np.nan
    ),
    # per-particle static data, written once as particles appear
    "particle_id": _Var("i8", _P, "1", "permanent particle id"),
    "radius": _Var("f8", _P, "m", "particle radius", np.nan),
    "mass": _Var("f8", _P, "kg", "particle mass", np.nan),
    "material": _Var("i4", _P, "1", "particle material index"),
    "inserted_at": _Var("f8", _P, "s", "time the particle was inserted", np.nan),
    "removed_at": _Var("f8", _P, "s", "time the particle was removed (fill while present)", np.nan),
    "removal_reason": _Var("i1", _P, "1", "why the particle was removed"),
    # per-frame per-particle vectors, NaN where the particle is absent
    "position": _Var("f8", _T + _P + _S, "m", "particle centre position", np.nan),
    "velocity": _Var("f8", _T + _P + _S, "m s-1", "particle translational velocity", np.nan),
    "angular_velocity": _Var("f8", _T + _P + _S, "rad s-1", "particle angular velocity", np.nan),
}
VECTOR_VARIABLES = ("position", "velocity", "angular_velocity")


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _flag_meanings(names: Sequence[str]) -> str:
    # CF flag_meanings is a blank-separated list, so blanks inside one name become "_".
    return " ".join("_".join(str(n).split()) for n in names)


def _attr_value(value: Any) -> Any:
    """Coerce a Python value into something a netCDF attribute can hold."""
    if isinstance(value, bool | np.bool_):
        return int(value)
    if isinstance(value, str | int | float | np.integer | np.floating):
        return value
    if isinstance(value, list | tuple | np.ndarray):
        arr = np.asarray(value)
        if arr.ndim == 1 and arr.dtype.kind in "iuf":
            return arr
        if arr.ndim == 1 and all(isinstance(v, str) for v in value):
            return list(value)
    return json.dumps(value, default=str)


def _as_ids(ids: npt.ArrayLike) -> np.ndarray:
    arr = np.asarray(ids)
    if arr.ndim != 1:
        raise ValueError(f"particle ids must be a 1-D array, got shape {arr.shape}")
    if arr.size and arr.dtype.kind not in "iu":
        raise ValueError(f"particle ids must be integers, got dtype {arr.dtype}")
    return arr.astype(np.int64, copy=False)


def _per_particle(values: npt.ArrayLike, n: int, name: str, dtype: Any) -> np.ndarray:
    """Broadcast a scalar or (n,) array to (n,) of ``dtype``."""
    arr = np.asarray(values, dtype=dtype)
    if arr.ndim == 0:
        return np.full(n, arr, dtype=dtype)
    if arr.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {arr.shape}")
    return arr


def _write_rows(var: netCDF4.Variable, ids: np.ndarray, values: np.ndarray) -> None:
    """Write ``values[i]`` to ``var[ids[i]]`` along a leading particle dimension."""
    if ids.size == 0:
        return
    order = np.argsort(ids, kind="stable")
    ids, values = ids[order], values[order]
    lo, hi = int(ids[0]), int(ids[-1])
    if hi - lo + 1 == ids.size:  # contiguous block of ids: one slice write
        var[lo : hi + 1] = values
    else:  # rare (static data only); netCDF4 orthogonal indexing is fine at this size
        var[ids] = values


class TrajectoryWriter:
    """Append-only writer of a granflow trajectory file.

    Usage::

        with TrajectoryWriter(path, study_text=..., study_name=..., seed=..., plugins=...,
                              material_names=[...], wall_names=[...]) as out:
            out.add_particles(ids, radius, mass, material, inserted_at=t)
            out.write_frame(time=t, step=n, ids=ids, position=x, ...)
            out.mark_removed(gone_ids, time=t, reason=RemovalReason.OUTLET)

    Every :meth:`write_frame` ends with a sync, so a run that is killed leaves a readable
    file holding every frame written so far.

    Resuming (``mode="a"``): reopens an existing file and appends after its frames. With
    ``keep_frames=F`` (the number of frames written when the checkpoint being resumed was
    taken), later frames are dropped, together with particles inserted and removals
    recorded after ``checkpoint_time`` (default: time of frame F), because the resumed run
    will produce them again. netCDF cannot shrink an unlimited dimension, so this rewrites
    the file into a temporary copy and atomically renames it over the original. A trailing
    frame left incomplete by a crash (its ``time`` never written) is always dropped. The
    file keeps its own study attributes; ``study_name``, ``seed``, materials and walls must
    match it, and the layout options (chunking, compression) are those of the file.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        study_text: str,
        study_name: str,
        seed: int,
        plugins: str,
        material_names: Sequence[str],
        wall_names: Sequence[str],
        extra_attrs: dict[str, Any] | None = None,
        mode: str = "w",
        keep_frames: int | None = None,
        checkpoint_time: float | None = None,
        expected_particles: int | None = None,
        compression: bool = DEFAULT_COMPRESSION,
        shuffle: bool = DEFAULT_SHUFFLE,
    ) -> None:
        self.path = Path(path)
        self.material_names = [str(m) for m in material_names]
        self.wall_names = [str(w) for w in wall_names]
        if not self.material_names:
            raise ValueError("material_names must name at least one material")
        if mode not in ("w", "a"):
            raise ValueError(f"mode must be 'w' or 'a', got {mode!r}")
        if mode == "w" and (keep_frames is not None or checkpoint_time is not None):
            raise ValueError("keep_frames/checkpoint_time only apply to mode='a'")

        if mode == "w":
            self._ds = netCDF4.Dataset(self.path, "w", format="NETCDF4")
            try:
                self._create(
                    study_text=study_text,
                    study_name=study_name,
                    seed=seed,
                    plugins=plugins,
                    extra_attrs=extra_attrs or {},
                    expected_particles=expected_particles,
                    compression=compression,
                    shuffle=shuffle,
                )
            except BaseException:
                self._ds.close()
                raise
            self._ds.sync()
        else:
            self._ds = self._reopen(study_name, seed, keep_frames, checkpoint_time)
        self._frames = len(self._ds.dimensions["time"])
        self._n_particles = len(self._ds.dimensions["particle"])

    # ------------------------------------------------------------------ creation / reopen

    def _create(
        self,
        *,
        study_text: str,
        study_name: str,
        seed: int,
        plugins: str,
        extra_attrs: dict[str, Any],
        expected_particles: int | None,
        compression: bool,
        shuffle: bool,
    ) -> None:
        ds = self._ds
        clash = _RESERVED_ATTRS.intersection(extra_attrs)
        if clash:
            raise ValueError(f"extra_attrs may not override {sorted(clash)}")
        ds.setncatts(
            {
                "featureType": "trajectory",
                "Conventions": "CF-1.10",
                "title": f"granflow trajectory: {study_name}",
                "study": study_text,
                "study_name": study_name,
                "seed": int(seed),
                "granflow_version": __version__,
                "plugins": plugins,
                "created": _now(),
                "source": "granflow",
                "history": f"{_now()}: created by granflow {__version__}",
            }
        )
        ds.setncatts({k: _attr_value(v) for k, v in extra_attrs.items()})

        n_walls = len(self.wall_names)
        ds.createDimension("time", None)
        ds.createDimension("particle", None)
        ds.createDimension("spatial", 3)
        # A zero-length netCDF4 dimension is unlimited; harmless, it simply stays empty.
        ds.createDimension("wall", n_walls)

        pchunk = int(np.clip(expected_particles or DEFAULT_PARTICLE_CHUNK, 1, PARTICLE_CHUNK_CAP))
        chunks = {
            _T: (SERIES_CHUNK,),
            _P: (pchunk,),
            _T + _P + _S: (1, pchunk, 3),  # one frame per chunk: appends never rewrite
            _T + _W + _S: (256, max(n_walls, 1), 3),
        }
        for name, spec in SCHEMA.items():
            numeric = spec.dtype is not str
            v = ds.createVariable(
                name,
                spec.dtype,
                spec.dims,
                zlib=compression and numeric,
                complevel=1,
                shuffle=shuffle and compression and numeric,
                chunksizes=chunks.get(spec.dims),
                fill_value=spec.fill,
            )
            v.setncatts({"units": spec.units, "long_name": spec.long_name})

        ds["spatial"][:] = np.array(["x", "y", "z"], dtype=object)
        if n_walls:
            ds["wall_name"][:] = np.array(self.wall_names, dtype=object)
        ds["time"].setncatts({"standard_name": "time", "axis": "T"})
        ds["particle_id"].cf_role = "trajectory_id"
        ds["material"].setncatts(
            {
                "flag_values": np.arange(len(self.material_names), dtype=np.int32),
                "flag_meanings": _flag_meanings(self.material_names),
                "material_names": list(self.material_names),
            }
        )
        ds["removal_reason"].setncatts(
            {
                "flag_values": np.array([r.value for r in RemovalReason], dtype=np.int8),
                "flag_meanings": _flag_meanings([r.name.lower() for r in RemovalReason]),
            }
        )

    def _reopen(
        self,
        study_name: str,
        seed: int,
        keep_frames: int | None,
        checkpoint_time: float | None,
    ) -> netCDF4.Dataset:
        if not self.path.exists():
            raise ValueError(f"{self.path}: cannot resume, file does not exist")
        with netCDF4.Dataset(self.path, "r") as ds:
            if getattr(ds, "source", None) != "granflow":
                raise ValueError(f"{self.path}: not a granflow trajectory file")
            if ds.study_name != study_name or int(ds.seed) != int(seed):
                raise ValueError(
                    f"{self.path}: written by study {ds.study_name!r} seed {ds.seed}, "
                    f"cannot resume study {study_name!r} seed {seed}"
                )
            materials = list(np.atleast_1d(ds["material"].material_names))
            walls = [str(w) for w in ds["wall_name"][:]] if len(ds.dimensions["wall"]) else []
            if materials != self.material_names or walls != self.wall_names:
                raise ValueError(
                    f"{self.path}: materials {materials} / walls {walls} do not match "
                    f"{self.material_names} / {self.wall_names}"
                )
            times = np.ma.filled(ds["time"][:], np.nan).astype(float)
            inserted = np.ma.filled(ds["inserted_at"][:], np.nan).astype(float)
            removed = np.ma.filled(ds["removed_at"][:], np.nan).astype(float)

        complete = int(np.argmax(np.isnan(times))) if np.isnan(times).any() else times.size
        if keep_frames is None:
            keep, cutoff = complete, np.inf  # plain append: keep every particle
        else:
            if not 0 <= keep_frames <= complete:
                raise ValueError(
                    f"{self.path}: cannot keep {keep_frames} frames, file has {complete} "
                    "complete frames"
                )
            keep = keep_frames
            if checkpoint_time is not None:
                cutoff = float(checkpoint_time)
            else:
                cutoff = float(times[keep - 1]) if keep else -np.inf
        if (
            keep < times.size
            or (inserted > cutoff).any()  # NaN compares False, so gaps never trigger
            or (removed > cutoff).any()
        ):
            _rewrite_truncated(self.path, keep, cutoff)
        ds = netCDF4.Dataset(self.path, "a")
        ds.history = f"{ds.history}\n{_now()}: resumed at frame {keep}"
        return ds

    # ------------------------------------------------------------------ public API

    @property
    def frames_written(self) -> int:
        """Number of frames in the file (including those kept from before a resume)."""
        return self._frames

    @property
    def particles_in_file(self) -> int:
        """Length of the particle dimension: one past the highest id ever added."""
        return self._n_particles

    def add_particles(
        self,
        ids: npt.ArrayLike,
        radius: npt.ArrayLike,
        mass: npt.ArrayLike,
        material: npt.ArrayLike,
        inserted_at: float,
    ) -> None:
        """Record the static data of newly inserted particles (ids never seen before)."""
        ids = _as_ids(ids)
        k = ids.size
        if k == 0:
            return
        if ids.min() < 0:
            raise ValueError("particle ids must be >= 0")
        if np.unique(ids).size != k:
            raise ValueError("duplicate particle ids in add_particles")
        radius = _per_particle(radius, k, "radius", np.float64)
        mass = _per_particle(mass, k, "mass", np.float64)
        material = _per_particle(material, k, "material", np.int32)
        if material.min() < 0 or material.max() >= len(self.material_names):
            raise ValueError(
                f"material indices must be in [0, {len(self.material_names)}), "
                f"got {material.min()}..{material.max()}"
            )
        ds = self._ds
        old = ids[ids < self._n_particles]
        if old.size and np.isfinite(np.ma.filled(ds["inserted_at"][np.sort(old)], np.nan)).any():
            raise ValueError("add_particles: some ids were already added (ids are never reused)")

        new_n = int(ids.max()) + 1
        if new_n > self._n_particles:
            # Grow the dimension with defined defaults, so ids skipped by the caller still
            # read as "absent" (NaN radius etc.) rather than as netCDF's raw integer fill.
            grow = slice(self._n_particles, new_n)
            ds["particle_id"][grow] = np.arange(self._n_particles, new_n, dtype=np.int64)
            ds["material"][grow] = np.full(new_n - self._n_particles, -1, dtype=np.int32)
            ds["removal_reason"][grow] = np.zeros(new_n - self._n_particles, dtype=np.int8)
            ds["removed_at"][grow] = np.full(new_n - self._n_particles, np.nan)
            self._extend_vectors(self._n_particles, new_n)
            self._n_particles = new_n
        _write_rows(ds["radius"], ids, radius)
        _write_rows(ds["mass"], ids, mass)
        _write_rows(ds["material"], ids, material)
        _write_rows(ds["inserted_at"], ids, np.full(k, float(inserted_at)))

    def mark_removed(self, ids: npt.ArrayLike, time: float, reason: int) -> None:
        """Record that particles left the simulation at ``time`` for ``reason``."""
        ids = _as_ids(ids)
        if ids.size == 0:
            return
        reason = RemovalReason(int(reason))  # ValueError on an unknown code
        if reason is RemovalReason.NOT_REMOVED:
            raise ValueError("reason must be a removal reason, not NOT_REMOVED")
        self._check_known(ids)
        _write_rows(self._ds["removed_at"], ids, np.full(ids.size, float(time)))
        _write_rows(self._ds["removal_reason"], ids, np.full(ids.size, reason, dtype=np.int8))

    def write_frame(
        self,
        *,
        time: float,
        step: int,
        ids: npt.ArrayLike,
        position: npt.ArrayLike,
        velocity: npt.ArrayLike,
        angular_velocity: npt.ArrayLike,
        ke_translational: float,
        ke_rotational: float,
        contact_count: int,
        wall_contact_count: int,
        wall_force: npt.ArrayLike,
    ) -> None:
        """Append one frame. ``ids`` (k,) are the live particles; vectors are (k, 3)."""
        ds = self._ds
        t = self._frames
        ids = _as_ids(ids)
        k = ids.size
        vectors = {
            "position": position,
            "velocity": velocity,
            "angular_velocity": angular_velocity,
        }
        vectors = {name: np.asarray(v, dtype=np.float64) for name, v in vectors.items()}
        for name, arr in vectors.items():
            if arr.shape != (k, 3):
                raise ValueError(f"{name} must have shape ({k}, 3), got {arr.shape}")
        wall_force = np.asarray(wall_force, dtype=np.float64).reshape(-1, 3)
        if wall_force.shape[0] != len(self.wall_names):
            raise ValueError(
                f"wall_force must have shape ({len(self.wall_names)}, 3), got {wall_force.shape}"
            )

        if k:
            self._check_known(ids)
        n = self._n_particles
        if n:
            # One contiguous slice write per variable over rows [lo, n): ids not live in
            # that range get NaN, which is what "absent" means anyway. netCDF4 orthogonal
            # indexing with an int array is ~10x slower (measured with zlib-1: 113 ms for
            # 10,000 of 20,000 ids vs 11 ms for the padded row): it splits into many writes.
            # The block always reaches the last particle row and is written even for an
            # empty frame, so each variable's HDF5 extent equals the (time, particle) dims;
            # see _extend_vectors for why that matters.
            lo = int(ids.min()) if k else n - 1
            span = n - lo
            slot = ids - lo
            seen = np.zeros(span, dtype=bool)
            seen[slot] = True
            if np.count_nonzero(seen) != k:
                raise ValueError("duplicate particle ids in write_frame")
            identity = span == k and bool(np.all(slot == np.arange(k)))
            for name, arr in vectors.items():
                if not identity:
                    block = np.full((span, 3), np.nan)
                    block[slot] = arr
                    arr = block
                ds[name][t, lo:n, :] = arr

        if len(self.wall_names):
            ds["wall_force"][t] = wall_force
        ke_t, ke_r = float(ke_translational), float(ke_rotational)
        ds["kinetic_energy_translational"][t] = ke_t
        ds["kinetic_energy_rotational"][t] = ke_r
        ds["kinetic_energy"][t] = ke_t + ke_r
        ds["contact_count"][t] = int(contact_count)
        ds["wall_contact_count"][t] = int(wall_contact_count)
        ds["particle_count"][t] = k
        ds["step"][t] = int(step)
        # time last: a frame cut short by a crash keeps time = NaN and is dropped on resume.
        ds["time"][t] = float(time)
        ds.sync()  # an interrupted run leaves a valid file up to this frame
        self._frames = t + 1

    def sync(self) -> None:
        """Flush pending writes (e.g. removals recorded after the last frame) to disk."""
        self._ds.sync()

    def close(self) -> None:
        if self._ds.isopen():
            self._ds.close()

    def __enter__(self) -> TrajectoryWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def _extend_vectors(self, old_n: int, new_n: int) -> None:
        """Stretch the (time, particle, spatial) variables over new particle rows.

        netCDF-C (seen with 4.10.1) returns garbage, not the fill value, when reading a
        variable with two unlimited dimensions past its own HDF5 extent (a region that
        exists only because *another* variable grew the shared dimension; cf.
        Unidata/netcdf-c#1567). Writing NaN for the new particles into the last frame
        (where they were indeed absent) keeps every extent equal to the dimensions, so
        all unwritten cells lie inside the dataset and read as the _FillValue.
        """
        if self._frames:
            nan = np.full((new_n - old_n, 3), np.nan)
            for name in VECTOR_VARIABLES:
                self._ds[name][self._frames - 1, old_n:new_n, :] = nan

    def _check_known(self, ids: np.ndarray) -> None:
        if ids.min() < 0 or ids.max() >= self._n_particles:
            raise ValueError(
                f"particle ids must be in [0, {self._n_particles}) (added with "
                f"add_particles), got {ids.min()}..{ids.max()}"
            )


def _rewrite_truncated(path: Path, keep_frames: int, cutoff: float) -> None:
    """Rewrite ``path`` keeping the first ``keep_frames`` frames and the particles inserted
    at or before ``cutoff``; removals after ``cutoff`` are reset. Atomic via rename."""
    tmp = path.with_name(path.name + ".resume-tmp")
    try:
        with (
            netCDF4.Dataset(path, "r") as src,
            netCDF4.Dataset(tmp, "w", format="NETCDF4") as dst,
        ):
            src.set_auto_mask(False)  # copy raw values, fill values included
            inserted = src["inserted_at"][:]
            kept = np.flatnonzero(inserted <= cutoff)
            n_keep = int(kept.max()) + 1 if kept.size else 0
            length = {"time": keep_frames, "particle": n_keep}

            dst.setncatts({a: src.getncattr(a) for a in src.ncattrs()})
            dst.history = f"{src.history}\n{_now()}: truncated to {keep_frames} frames for resume"
            for name, dim in src.dimensions.items():
                dst.createDimension(name, None if dim.isunlimited() else len(dim))
            for var in src.variables.values():
                _copy_variable(src, dst, var, length)

            # Insertions and removals after the checkpoint will happen again in the resumed
            # run. (Ids grow with insertion time, so late insertions are normally all past
            # n_keep; this also covers ids handed out out of order.)
            if n_keep:
                _blank(dst, inserted[:n_keep] > cutoff, radius=np.nan, mass=np.nan,
                       inserted_at=np.nan, material=-1)  # fmt: skip
                _blank(dst, dst["removed_at"][:] > cutoff, removed_at=np.nan,
                       removal_reason=RemovalReason.NOT_REMOVED)  # fmt: skip
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def _blank(dst: netCDF4.Dataset, rows: np.ndarray, **values: Any) -> None:
    """Set ``dst[name][rows] = value`` for each per-particle variable given."""
    if rows.any():
        for name, value in values.items():
            column = dst[name][:]
            column[rows] = value
            dst[name][: rows.size] = column


def _copy_variable(
    src: netCDF4.Dataset, dst: netCDF4.Dataset, var: netCDF4.Variable, length: dict[str, int]
) -> None:
    attrs = {a: var.getncattr(a) for a in var.ncattrs()}
    fill = attrs.pop("_FillValue", None)
    is_str = var.dtype is str
    filters = var.filters() or {}
    chunks = var.chunking()
    out = dst.createVariable(
        var.name,
        str if is_str else var.dtype,
        var.dimensions,
        zlib=bool(filters.get("zlib")) and not is_str,
        complevel=int(filters.get("complevel") or 1),
        shuffle=bool(filters.get("shuffle")) and not is_str,
        chunksizes=None if chunks == "contiguous" else chunks,
        fill_value=fill,
    )
    out.setncatts(attrs)
    region = [length.get(d, len(src.dimensions[d])) for d in var.dimensions]
    if 0 in region:
        return
    if not var.dimensions or var.dimensions[0] != "time":
        out[tuple(slice(0, n) for n in region)] = var[tuple(slice(0, n) for n in region)]
        return
    # Frame blocks of ~64 MiB so a long trajectory is never loaded whole.
    frame_bytes = max(1, int(np.prod(region[1:])) * var.dtype.itemsize)
    block = max(1, (64 << 20) // frame_bytes)
    rest = tuple(slice(0, n) for n in region[1:])
    for t0 in range(0, region[0], block):
        t1 = min(t0 + block, region[0])
        out[(slice(t0, t1), *rest)] = var[(slice(t0, t1), *rest)]


# ---------------------------------------------------------------------- reading


def describe(path: str | os.PathLike[str]) -> str:
    """Human-readable summary of a trajectory file (``granflow info OUT.nc``)."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such file")
    try:
        ds = xr.open_dataset(path, decode_timedelta=False)
    except (OSError, ValueError) as exc:
        raise ValueError(
            f"{path}: cannot be read as a netCDF file ({exc}). If a running simulation is "
            "still writing it, HDF5 file locking blocks readers: set the environment variable "
            "HDF5_USE_FILE_LOCKING=FALSE before starting the reader."
        ) from exc
    with ds:
        if ds.attrs.get("source") != "granflow" or "particle" not in ds.dims:
            raise ValueError(f"{path}: not a granflow trajectory file (no source='granflow')")
        return _summary(path, ds)


def _summary(path: Path, ds: xr.Dataset) -> str:
    a = ds.attrs
    n_frames = ds.sizes["time"]
    inserted = ds["inserted_at"].values
    removed = ds["removed_at"].values
    materials = list(np.atleast_1d(ds["material"].attrs.get("material_names", [])))
    walls = [str(w) for w in ds["wall_name"].values]

    lines = [
        f"granflow trajectory {path}",
        f"  study:            {a.get('study_name', '?')}",
        f"  seed:             {a.get('seed', '?')}",
        f"  granflow version: {a.get('granflow_version', '?')}",
        f"  created:          {a.get('created', '?')}",
    ]
    time = ds["time"].values
    done = np.isfinite(time)  # a frame cut short by a crash has no time
    if done.any():
        step = ds["step"].values[done]
        partial = f", plus {n_frames - done.sum()} incomplete" if not done.all() else ""
        lines.append(
            f"  frames:           {done.sum()}{partial} (t = {time[done].min():.6g} .. "
            f"{time[done].max():.6g} s, steps {step.min()} .. {step.max()})"
        )
    else:
        lines.append(f"  frames:           0 complete of {n_frames}")
    max_live = int(ds["particle_count"].max()) if n_frames else 0
    lines.append(
        f"  particles:        max live {max_live}, total inserted "
        f"{int(np.isfinite(inserted).sum())}, removed {int(np.isfinite(removed).sum())}"
    )
    lines.append(
        "  materials:        " + (", ".join(f"{i}={m}" for i, m in enumerate(materials)) or "-")
    )
    lines.append("  walls:            " + (", ".join(walls) or "-"))
    if done.any():
        last = ds.isel(time=int(np.flatnonzero(done)[-1]))
        lines.append(
            f"  last frame:       t = {float(last['time']):.6g} s, "
            f"{int(last['particle_count'])} particles, "
            f"kinetic energy {float(last['kinetic_energy']):.6g} J "
            f"(translational {float(last['kinetic_energy_translational']):.6g}, "
            f"rotational {float(last['kinetic_energy_rotational']):.6g}), "
            f"contacts {int(last['contact_count'])} particle-particle, "
            f"{int(last['wall_contact_count'])} particle-wall"
        )
        for w, f in zip(walls, last["wall_force"].values, strict=True):
            lines.append(f"    force on {w}: ({f[0]:.4g}, {f[1]:.4g}, {f[2]:.4g}) N")
    plugins = str(a.get("plugins", "")).strip()
    if plugins:
        lines.append("  plugins:")
        lines.extend(f"    {line}" for line in plugins.splitlines())
    lines.append("  variables:")
    names = [n for n in SCHEMA if n in ds.variables]
    names += [n for n in ds.variables if n not in SCHEMA]
    heads = {n: f"{n}({', '.join(ds[n].dims)})" for n in names}
    width = max(map(len, heads.values()))
    for n in names:
        attrs = ds[n].attrs
        units = f"[{attrs.get('units', '?')}]"
        lines.append(f"    {heads[n]:<{width}}  {units:<9} {attrs.get('long_name', '')}")
    return "\n".join(lines)
