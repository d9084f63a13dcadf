"""Trajectory output: a netCDF4 writer for simulation frames and a reader summary.

Layout follows the AMBER trajectory style and the CF discrete-sampling-geometry
"trajectory" feature type:

* dimensions ``time`` (unlimited), ``particle`` (unlimited, because particles are inserted
  during a run; the index along it *is* the particle's permanent id), ``spatial`` (3) and
  ``wall`` (number of walls);
* per-particle static data (radius, mass, material, insertion/removal) along ``particle``;
* per-frame data along ``time``; per-particle per-frame vectors are NaN where a particle is
  not present (before its insertion, after its removal);
* what plugins add through the output hook (:class:`granflow.interfaces.OutputVariable`):
  root variables (``radius_per_frame`` in a study that shrinks particles, ...) and netCDF
  groups (``bodies``, ``joint_springs``), read with
  ``xarray.open_dataset(path, group="bodies")`` or ``xarray.open_datatree(path)``. Each
  group with per-frame data holds its own copy of ``time``.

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
from typing import TYPE_CHECKING, Any, NamedTuple

import netCDF4
import numpy as np
import numpy.typing as npt

from granflow import __version__
from granflow.interfaces import OutputDeclaration, OutputDimension, OutputVariable, Rows

if TYPE_CHECKING:  # xarray only reads files back (describe): its import is 0.4 s of a start
    import xarray as xr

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
    "wall_torque": _Var(
        "f8", _T + _W + _S, "N m",
        "total torque exerted by the particles on each wall about wall_torque_point", np.nan
    ),
    "wall_torque_point": _Var(
        "f8", _T + _W + _S, "m", "point each wall's torque is taken about", np.nan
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


#: dimensions of the root group a plugin's variable may use (a group may not redeclare them)
ROOT_DIMENSIONS = ("time", "particle", "spatial", "wall")
#: rows per chunk along a group's unlimited id dimension (bodies: few, so small)
GROUP_ID_CHUNK = 1024
#: frames per chunk of a per-frame variable whose other dimensions are all fixed
SMALL_FRAME_CHUNK = 256


def _group(ds: netCDF4.Dataset, path: str, create: bool) -> netCDF4.Dataset | None:
    """The (sub)group at ``path`` ("" = root), created if missing and ``create``."""
    g = ds
    for part in [p for p in path.split("/") if p]:
        if part in g.groups:
            g = g.groups[part]
        elif create:
            g = g.createGroup(part)
        else:
            return None
    return g


class _HookSchema:
    """Variables plugins declared through the output hook: merged and checked, created
    in the file, written at each frame (see :class:`granflow.interfaces.OutputVariable`)."""

    def __init__(self, outputs: Sequence[OutputDeclaration]) -> None:
        self.variables: dict[str, OutputVariable] = {}
        self.dimensions: dict[str, OutputDimension] = {}
        self.static: dict[str, Any] = {}
        self.group_attrs: dict[str, dict[str, Any]] = {}
        for decl in outputs:
            if not decl:
                continue
            for dim in decl.dimensions:
                self._add_dimension(dim)
            for var in decl.variables:
                self._add_variable(var)
            for name, value in decl.static.items():
                if name not in self.variables or self.variables[name].per_frame:
                    raise ValueError(f"output hook: static value {name!r} is not a declared "
                                     "variable without a time dimension")
                self.static[name] = value
            for group, attrs in decl.group_attrs.items():
                self.group_attrs.setdefault(group, {}).update(attrs)
        #: per variable: the unlimited dimension its rows are ids of ("particle" or a
        #: group dimension's full name), or None
        self.id_dim: dict[str, str | None] = {n: self._check_dims(v)
                                              for n, v in self.variables.items()}
        self.time_groups = sorted({v.group for v in self.variables.values()
                                   if v.per_frame and v.group})
        self._vars: dict[str, netCDF4.Variable] = {}
        self._dims: dict[str, netCDF4.Dimension] = {}
        self._times: list[netCDF4.Variable] = []

    def __bool__(self) -> bool:
        return bool(self.variables)

    # ------------------------------------------------------------------ declaration
    def _add_dimension(self, dim: OutputDimension) -> None:
        group, _, local = dim.name.rpartition("/")
        if not group or not local:
            raise ValueError(f"output hook: dimension {dim.name!r} must be 'group/name' "
                             "(the root dimensions are the writer's)")
        if local in ROOT_DIMENSIONS:
            raise ValueError(f"output hook: dimension {dim.name!r} would hide the root "
                             f"dimension {local!r}")
        if dim.size is not None and dim.size < 1:
            raise ValueError(f"output hook: dimension {dim.name!r} needs size >= 1 or None "
                             "(unlimited)")
        old = self.dimensions.get(dim.name)
        if old is not None and old != dim:
            raise ValueError(f"output hook: dimension {dim.name!r} declared twice with "
                             f"sizes {old.size} and {dim.size}")
        self.dimensions[dim.name] = dim

    def _add_variable(self, var: OutputVariable) -> None:
        parts = var.name.split("/")
        if not all(parts) or any(p.startswith("_") for p in parts):
            raise ValueError(f"output hook: bad variable name {var.name!r}")
        if not var.group and var.name in SCHEMA:
            raise ValueError(f"output hook: {var.name!r} is a variable of the writer")
        if var.dtype != "str":
            np.dtype(var.dtype)  # TypeError on an unknown code
        elif var.per_frame:
            raise ValueError(f"output hook: {var.name!r}: string variables must be static")
        if not var.units:
            raise ValueError(f"output hook: {var.name!r} has no units ('1' if none)")
        old = self.variables.get(var.name)
        if old is not None and old != var:
            raise ValueError(f"output hook: variable {var.name!r} declared twice, "
                             f"differently: {old} and {var}")
        self.variables[var.name] = var

    def _resolve(self, group: str, dim: str) -> str:
        """Full name of dimension ``dim`` seen from ``group`` (netCDF scoping)."""
        parts = [p for p in group.split("/") if p]
        while parts:
            full = "/".join(parts) + "/" + dim
            if full in self.dimensions:
                return full
            parts.pop()
        if dim in ROOT_DIMENSIONS:
            return dim
        raise ValueError(f"output hook: dimension {dim!r} of a variable in group "
                         f"{group or '/'!r} is not declared")

    def _unlimited(self, full: str) -> bool:
        return full == "particle" or (full in self.dimensions
                                      and self.dimensions[full].size is None)

    def _check_dims(self, var: OutputVariable) -> str | None:
        dims = [self._resolve(var.group, d) for d in var.dims]
        if "time" in dims[1:]:
            raise ValueError(f"output hook: {var.name!r}: time must be the first dimension")
        rest = dims[1:] if var.per_frame else dims
        unlimited = [k for k, d in enumerate(rest) if self._unlimited(d)]
        if unlimited and unlimited != [0]:
            raise ValueError(f"output hook: {var.name!r}: only the first dimension after "
                             "time may be unlimited (its index is a permanent id)")
        return rest[0] if unlimited else None

    # ------------------------------------------------------------------ file
    def create(self, ds: netCDF4.Dataset, pchunk: int, compression: bool,
               shuffle: bool) -> None:
        """Create the groups, dimensions and variables; in a file being resumed, check
        the ones it has and add what it lacks."""
        for full, dim in self.dimensions.items():
            group, _, local = full.rpartition("/")
            g = _group(ds, group, create=True)
            if local in g.dimensions:
                have = g.dimensions[local]
                size = None if have.isunlimited() else len(have)
                if size != dim.size:
                    raise ValueError(f"{full}: the file's dimension has size {size}, the "
                                     f"study declares {dim.size}")
            else:
                g.createDimension(local, dim.size)
            self._dims[full] = g.dimensions[local]
        for name, spec in self.variables.items():
            g = _group(ds, spec.group, create=True)
            local = name.rpartition("/")[2]
            if local in g.variables:
                have = g.variables[local]
                if tuple(have.dimensions) != tuple(spec.dims):
                    raise ValueError(f"{name}: the file's variable has dimensions "
                                     f"{have.dimensions}, the study declares {spec.dims}")
                self._vars[name] = have
                continue
            numeric = spec.dtype != "str"
            var = g.createVariable(
                local,
                spec.dtype if numeric else str,
                spec.dims,
                zlib=compression and numeric,
                complevel=1,
                shuffle=shuffle and compression and numeric,
                chunksizes=self._chunks(spec, pchunk) if numeric else None,
                fill_value=(float(spec.fill) if numeric and spec.dtype.startswith("f")
                            else None),
            )
            var.setncatts({"units": spec.units, "long_name": spec.long_name})
            var.setncatts({k: _attr_value(v) for k, v in spec.attrs.items()})
            self._vars[name] = var
            frames = len(ds.dimensions["time"])
            if spec.per_frame and frames and 0 not in var.shape[1:]:
                # added to a resumed file that has frames: its extent must cover them,
                # or reading them returns garbage (see TrajectoryWriter._extend_vectors)
                var[frames - 1] = np.full(var.shape[1:], spec.fill, np.dtype(spec.dtype))
            if name in self.static:
                self._write_static(name, self.static[name], 0)
        for group in self.time_groups:
            g = _group(ds, group, create=True)
            if "time" not in g.variables:
                tv = g.createVariable("time", "f8", ("time",), chunksizes=(SERIES_CHUNK,),
                                      fill_value=np.nan)
                tv.setncatts({"units": "s", "long_name": "simulation time (copy of /time)",
                              "standard_name": "time", "axis": "T"})
            self._times.append(g.variables["time"])
        for group, attrs in self.group_attrs.items():
            _group(ds, group, create=True).setncatts(
                {k: _attr_value(v) for k, v in attrs.items()})

    def _chunks(self, spec: OutputVariable, pchunk: int) -> tuple[int, ...]:
        dims = [self._resolve(spec.group, d) for d in spec.dims]
        sizes = []
        for d in dims:
            if d == "particle":
                sizes.append(pchunk)
            elif d in ("spatial", "wall"):
                sizes.append(-1)  # the file's length, filled below
            elif d in self.dimensions:
                size = self.dimensions[d].size
                sizes.append(GROUP_ID_CHUNK if size is None else size)
            else:
                sizes.append(0)  # time
        rest_unlimited = any(self._unlimited(d) for d in dims[1:])
        out = []
        for d, c in zip(dims, sizes, strict=True):
            if d == "time":
                # one frame per chunk next to an id dimension: appends never rewrite
                c = 1 if rest_unlimited else (SERIES_CHUNK if len(dims) == 1
                                              else SMALL_FRAME_CHUNK)
            elif c == -1:
                c = 3
            out.append(max(int(c), 1))
        return tuple(out)

    def write(self, t: int, time: float, values: dict[str, Any], n_particles: int) -> None:
        """Write the plugins' values of frame ``t`` (every per-frame variable: a missing
        value is written as fill, so every variable's extent follows the dimensions)."""
        if not self and not values:
            return
        unknown = set(values) - set(self.variables)
        if unknown:
            raise ValueError(f"output hook: values for undeclared variables {sorted(unknown)}")
        # rows each unlimited group dimension needs this frame, so that every variable
        # along it is written to the same length
        need = {full: len(dim) for full, dim in self._dims.items() if dim.isunlimited()}
        for name, value in values.items():
            full = self.id_dim[name]
            if full is None or full == "particle" or value is None:
                continue
            if isinstance(value, Rows):
                ids = _as_ids(value.ids)
                if ids.size:
                    need[full] = max(need[full], int(ids.max()) + 1)
            else:
                need[full] = max(need[full], len(value))
        for name, spec in self.variables.items():
            value = values.get(name)
            full = self.id_dim[name]
            n = need.get(full, n_particles) if full is not None else 0
            if spec.per_frame:
                self._write_frame_var(name, t, value, n)
            elif value is not None:
                self._write_static(name, value, n)
        for tv in self._times:
            tv[t] = float(time)

    def _write_frame_var(self, name: str, t: int, value: Any, n: int) -> None:
        spec, var = self.variables[name], self._vars[name]
        dtype = np.dtype(spec.dtype)
        rest = var.shape[1:]
        if self.id_dim[name] is None:
            arr = (np.full(rest, spec.fill, dtype) if value is None
                   else np.asarray(value, dtype=dtype))
            if arr.shape != rest:
                arr = np.broadcast_to(arr, rest) if arr.ndim == 0 else arr
                if arr.shape != rest:
                    raise ValueError(f"{name}: a frame value must have shape {rest}, got "
                                     f"{arr.shape}")
            var[t] = arr
            return
        if n == 0:
            return
        inner = rest[1:]
        if value is None:
            var[t, n - 1 : n] = np.full((1, *inner), spec.fill, dtype)
            return
        if isinstance(value, Rows):
            ids = _as_ids(value.ids)
            vals = np.asarray(value.values, dtype=dtype)
            if vals.shape != (ids.size, *inner):
                raise ValueError(f"{name}: Rows values must have shape "
                                 f"{(ids.size, *inner)}, got {vals.shape}")
            if ids.size and (ids.min() < 0 or ids.max() >= n):
                raise ValueError(f"{name}: row ids must be in [0, {n}), got "
                                 f"{ids.min()}..{ids.max()}")
            lo = int(ids.min()) if ids.size else n - 1
            if ids.size == n - lo and np.array_equal(ids, np.arange(lo, n)):
                block = vals
            else:
                block = np.full((n - lo, *inner), spec.fill, dtype)
                block[ids - lo] = vals
            var[t, lo:n] = block
            return
        arr = np.asarray(value, dtype=dtype)
        if arr.shape[1:] != inner or len(arr) > n:
            raise ValueError(f"{name}: a frame value must have shape (<= {n}, *{inner}), "
                             f"got {arr.shape}")
        if len(arr) < n:
            arr = np.concatenate([arr, np.full((n - len(arr), *inner), spec.fill, dtype)])
        var[t, 0:n] = arr

    def _write_static(self, name: str, value: Any, n: int) -> None:
        spec, var = self.variables[name], self._vars[name]
        numeric = spec.dtype != "str"
        as_array = (lambda v: np.asarray(v, dtype=spec.dtype)) if numeric else (
            lambda v: np.asarray([str(x) for x in np.ravel(v)], dtype=object))
        if isinstance(value, Rows):
            if self.id_dim[name] is None:
                raise ValueError(f"{name}: Rows need an unlimited id dimension")
            ids = _as_ids(value.ids)
            if ids.size == 0:
                return
            vals = as_array(value.values)
            if ids.min() < 0 or ids.max() >= n:
                raise ValueError(f"{name}: row ids must be in [0, {n}), got "
                                 f"{ids.min()}..{ids.max()}")
            lo = int(ids.min())
            # keep the rows already written (static data of ids that are gone now); rows
            # past the dimension's present length do not exist yet
            have = min(n, var.shape[0])
            old = var[lo:have] if have > lo else np.zeros(0, dtype=spec.dtype if numeric
                                                          else object)
            old = (np.ma.filled(old, spec.fill).astype(spec.dtype) if numeric
                   else np.array(["" if v is None else v for v in np.ravel(old)],
                                 dtype=object))
            block = np.full((n - lo, *var.shape[1:]), spec.fill,
                            dtype=spec.dtype if numeric else object)
            block[: len(old)] = old
            block[ids - lo] = vals
            var[lo:n] = block
            return
        arr = as_array(value)
        if self.id_dim[name] is None:
            if arr.shape != var.shape:
                raise ValueError(f"{name}: value must have shape {var.shape}, got {arr.shape}")
            var[...] = arr
        elif len(arr):
            var[0 : len(arr)] = arr

    def extend_particles(self, frame: int, old_n: int, new_n: int) -> None:
        """Fill the new particle rows of the last frame (see _extend_vectors)."""
        for name, spec in self.variables.items():
            if spec.per_frame and self.id_dim[name] == "particle":
                var = self._vars[name]
                var[frame, old_n:new_n] = np.full((new_n - old_n, *var.shape[2:]), spec.fill,
                                                  np.dtype(spec.dtype))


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
    taken), later frames are dropped, together with the particles inserted after the
    checkpoint (ids from ``next_id`` on, the checkpoint's next id; without it, those
    inserted after ``checkpoint_time``) and removals recorded after ``checkpoint_time``
    (default: time of frame F), because the resumed run will produce them again. netCDF
    cannot shrink an unlimited dimension, so this rewrites the file into a temporary copy
    and atomically renames it over the original. A trailing
    frame left incomplete by a crash (its ``time`` never written) is always dropped. The
    file keeps its own study attributes; ``study_name``, ``seed``, materials and walls must
    match it, and the layout options (chunking, compression) are those of the file.

    ``outputs``: what plugins declared through the output hook
    (:class:`granflow.interfaces.OutputDeclaration`); created with the file (on resume:
    checked against it, and added where an older file lacks them), written by
    :meth:`write_frame` from its ``extra`` values, truncated with the frames on resume.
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
        next_id: int | None = None,
        expected_particles: int | None = None,
        compression: bool = DEFAULT_COMPRESSION,
        shuffle: bool = DEFAULT_SHUFFLE,
        outputs: Sequence[OutputDeclaration] = (),
        keep_records: dict[str, int] | None = None,
    ) -> None:
        self.path = Path(path)
        self.compression = compression
        # plugin variables (the output hook), merged and checked before the file is touched
        self._hook = _HookSchema(outputs)
        self.material_names = [str(m) for m in material_names]
        self.wall_names = [str(w) for w in wall_names]
        if not self.material_names:
            raise ValueError("material_names must name at least one material")
        if mode not in ("w", "a"):
            raise ValueError(f"mode must be 'w' or 'a', got {mode!r}")
        if mode == "w" and (keep_frames is not None or checkpoint_time is not None
                            or next_id is not None):
            raise ValueError("keep_frames/checkpoint_time/next_id only apply to mode='a'")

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
                self._hook.create(self._ds, self._chunk_particles, compression, shuffle)
            except BaseException:
                self._ds.close()
                raise
            self._ds.sync()
        else:
            self._ds = self._reopen(study_name, seed, keep_frames, checkpoint_time, next_id,
                                    keep_records or {})
            try:
                # a file written before a plugin declared its variables gets them now
                pos = self._ds["position"]
                filters = pos.filters() or {}
                chunks = pos.chunking()
                self._chunk_particles = (DEFAULT_PARTICLE_CHUNK if chunks == "contiguous"
                                         else int(chunks[1]))
                self.compression = bool(filters.get("zlib"))
                self._hook.create(self._ds, self._chunk_particles, bool(filters.get("zlib")),
                                  bool(filters.get("shuffle")))
            except BaseException:
                self._ds.close()
                raise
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
        self._chunk_particles = pchunk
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
        next_id: int | None = None,
        keep_records: dict[str, int] | None = None,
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
            # record streams (analyses, operation logs): groups with their own time
            records = {name: len(g.dimensions["time"]) for name, g in ds.groups.items()
                       if getattr(g, "granflow_stream", None) == "records"}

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
            or (next_id is not None and inserted.size > next_id)
            or any(n > (keep_records or {}).get(name, 0) for name, n in records.items())
        ):
            _rewrite_truncated(self.path, keep, cutoff, next_id,
                               {f"/{name}/time": (keep_records or {}).get(name, 0)
                                for name in records})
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
        inserted_at: npt.ArrayLike,
    ) -> None:
        """Record the static data of newly inserted particles (ids never seen before);
        ``inserted_at`` [s] one time for all or one a particle."""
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
        inserted_at = _per_particle(inserted_at, k, "inserted_at", np.float64)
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
        _write_rows(ds["inserted_at"], ids, inserted_at)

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
        wall_torque: npt.ArrayLike | None = None,
        wall_torque_point: npt.ArrayLike | None = None,
        extra: dict[str, Any] | None = None,
        sync: bool = True,
    ) -> None:
        """Append one frame. ``ids`` (k,) are the live particles; vectors are (k, 3).

        ``wall_torque`` / ``wall_torque_point`` (n_walls, 3): NaN when not given.
        ``extra``: values of the variables declared through the output hook, by name
        (see :class:`granflow.interfaces.OutputVariable`); written before the frame's
        ``time``, so they are flushed with it."""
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
        n_walls = len(self.wall_names)
        walls = {"wall_force": wall_force, "wall_torque": wall_torque,
                 "wall_torque_point": wall_torque_point}
        for name, arr in walls.items():
            arr = (np.full((n_walls, 3), np.nan) if arr is None
                   else np.asarray(arr, dtype=np.float64).reshape(-1, 3))
            if arr.shape[0] != n_walls:
                raise ValueError(f"{name} must have shape ({n_walls}, 3), got {arr.shape}")
            walls[name] = arr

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

        if n_walls:
            for name, arr in walls.items():
                if name in ds.variables:  # a file from before wall_torque lacks it
                    ds[name][t] = arr
        self._hook.write(t, float(time), extra or {}, self._n_particles)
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
        if sync:  # (the caller syncs after the records written with the frame)
            ds.sync()  # an interrupted run leaves a valid file up to this frame
        self._frames = t + 1

    @property
    def dataset(self) -> netCDF4.Dataset:
        """The open netCDF dataset (record streams add their groups to it)."""
        return self._ds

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
            self._hook.extend_particles(self._frames - 1, old_n, new_n)

    def _check_known(self, ids: np.ndarray) -> None:
        if ids.min() < 0 or ids.max() >= self._n_particles:
            raise ValueError(
                f"particle ids must be in [0, {self._n_particles}) (added with "
                f"add_particles), got {ids.min()}..{ids.max()}"
            )


def _rewrite_truncated(path: Path, keep_frames: int, cutoff: float,
                       next_id: int | None = None,
                       keep_records: dict[str, int] | None = None) -> None:
    """Rewrite ``path`` keeping the first ``keep_frames`` frames and the particles that
    existed at the checkpoint: ids below ``next_id`` when it is given, else those inserted
    at or before ``cutoff``. Removals after ``cutoff`` are reset. Atomic via rename.

    By id is exact: a particle inserted by the first step after the checkpoint carries
    the checkpoint's time as its insertion time, yet the resumed run inserts it again.
    """
    tmp = path.with_name(path.name + ".resume-tmp")
    try:
        with (
            netCDF4.Dataset(path, "r") as src,
            netCDF4.Dataset(tmp, "w", format="NETCDF4") as dst,
        ):
            src.set_auto_mask(False)  # copy raw values, fill values included
            inserted = src["inserted_at"][:]
            if next_id is not None:
                late = np.arange(inserted.size) >= next_id
            else:
                late = inserted > cutoff
            kept = np.flatnonzero(~late & np.isfinite(inserted))
            n_keep = int(kept.max()) + 1 if kept.size else 0
            length = {"time": keep_frames, "particle": n_keep, **(keep_records or {})}

            dst.setncatts({a: src.getncattr(a) for a in src.ncattrs()})
            dst.history = f"{src.history}\n{_now()}: truncated to {keep_frames} frames for resume"
            _copy_tree(src, dst, length)

            # Insertions and removals after the checkpoint will happen again in the resumed
            # run. (Ids grow with insertion time, so late insertions are normally all past
            # n_keep; this also covers ids handed out out of order.)
            if n_keep:
                _blank(dst, late[:n_keep], radius=np.nan, mass=np.nan,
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


def _copy_tree(src: netCDF4.Dataset, dst: netCDF4.Dataset, length: dict[str, int]) -> None:
    """Copy the dimensions, variables and (recursively) the groups of ``src`` into ``dst``;
    the root dimensions named in ``length`` are cut to that length, and a group's own
    dimensions named there by their path (``"/outflow/time"``, a record stream)."""
    for name, dim in src.dimensions.items():
        dst.createDimension(name, None if dim.isunlimited() else len(dim))
    for var in src.variables.values():
        _copy_variable(src, dst, var, length)
    for name, group in src.groups.items():
        sub = dst.createGroup(name)
        sub.setncatts({a: group.getncattr(a) for a in group.ncattrs()})
        _copy_tree(group, sub, length)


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
    # a group's variable may use the root's dimensions (time, particle): those are cut;
    # a group's own dimensions (bodies) keep their length
    region = [length.get(d.name, len(d)) if d.group().path == "/"
              else length.get(f"{d.group().path}/{d.name}", len(d)) for d in var.get_dims()]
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
    import xarray as xr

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
        text = _summary(path, ds)
        time = ds["time"].values
    done = np.flatnonzero(np.isfinite(time))
    last = int(done[-1]) if done.size else None
    with netCDF4.Dataset(path, "r") as nc:
        groups = _groups_summary(nc, last)
    return text + ("\n" + "\n".join(groups) if groups else "")


def _walk_groups(g: netCDF4.Dataset) -> list[netCDF4.Dataset]:
    out = []
    for sub in g.groups.values():
        out.append(sub)
        out.extend(_walk_groups(sub))
    return out


def _groups_summary(nc: netCDF4.Dataset, last: int | None) -> list[str]:
    """The netCDF groups plugins added (bodies, joint springs, record streams): their
    dimensions and variables, and the last complete frame's (a stream: record's) value of
    each scalar series."""
    groups = _walk_groups(nc)
    if not groups:
        return []
    lines = ["  groups (read with xarray.open_dataset(path, group=NAME)):"]
    for g in groups:
        dims = ", ".join(f"{n}: {len(d)}" for n, d in g.dimensions.items())
        lines.append(f"    {g.path.lstrip('/')}" + (f" ({dims})" if dims else ""))
        heads = {n: f"{n}({', '.join(v.dimensions)})" for n, v in g.variables.items()}
        width = max(map(len, heads.values()), default=0)
        # a record stream has its own time: its last complete record, not the last frame
        stream = getattr(g, "granflow_stream", None) == "records" and "time" in g.variables
        at, what = last, "last frame"
        if stream:
            done = np.flatnonzero(np.isfinite(np.ma.filled(g.variables["time"][:], np.nan)))
            at, what = (int(done[-1]) if done.size else None), "last record"
        for n, v in g.variables.items():
            units = f"[{getattr(v, 'units', '?')}]"
            text = f"      {heads[n]:<{width}}  {units:<9} {getattr(v, 'long_name', '')}"
            if at is not None and v.dimensions == ("time",) and n != "time":
                value = np.ma.filled(v[at], np.nan)
                text += f" = {float(value):.6g} ({what})"
            lines.append(text)
    return lines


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
        if "wall_torque" in last:
            for w, m, o in zip(walls, last["wall_torque"].values,
                               last["wall_torque_point"].values, strict=True):
                if np.isfinite(m).all():
                    lines.append(f"    torque on {w}: ({m[0]:.4g}, {m[1]:.4g}, {m[2]:.4g}) N m "
                                 f"about ({o[0]:.4g}, {o[1]:.4g}, {o[2]:.4g}) m")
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
