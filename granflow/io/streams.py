"""Record streams: series of records with their own schedule, each in its own group.

The trajectory frames are one series (the root group, along ``time``); every analysis
and every operation log is another: a netCDF group with its own unlimited ``time``
dimension and ``time`` / ``step`` coordinates, and the variables it declared
(:class:`granflow.interfaces.OutputVariable`, names relative to the group), written and
flushed record by record. Read one with ``xarray.open_dataset(path, group=NAME)``.

A stream may keep a CSV copy (``csv``): one row per record, the scalar variables and the
components of small vectors as columns, written beside the trajectory and named after it
(``OUT_<name>.csv``), so that two runs never write the same CSV file. A resumed run cuts
both back to the records written before its checkpoint.

Dimensions a stream's variables may use: ``time`` first (one value per record; without
it the variable is static, written once), the root dimensions ``spatial`` and ``wall``,
and fixed-size dimensions the declaration adds (``OutputDimension("bins", 40)``, a name
without a group). Per-particle values per record belong to the trajectory frames (a
plugin's ``output_variables``), not to a stream.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import netCDF4
import numpy as np

from granflow.interfaces import OutputDeclaration, OutputVariable

#: records per chunk of a stream's series
RECORD_CHUNK = 256
#: largest vector whose components a CSV copy writes as columns
CSV_MAX_COMPONENTS = 16

_RESERVED = ("time", "step")


class RecordStream:
    """One record series: ``name`` is its group; ``declaration`` its variables."""

    def __init__(self, name: str, declaration: OutputDeclaration,
                 csv_path: Path | None = None, attrs: dict[str, Any] | None = None,
                 labels: dict[str, Sequence[str]] | None = None) -> None:
        if not name or "/" in name or name.startswith("_"):
            raise ValueError(f"stream name {name!r}: a plain group name is needed")
        self.name = name
        self.csv_path = csv_path
        self.attrs = dict(attrs or {})
        #: names of the entries of a dimension, for the CSV copy's column names
        #: (``{"material": ["coke", "ore"]}``); others are numbered, spatial is x, y, z
        self.labels = {"spatial": ("x", "y", "z"), **{k: tuple(v) for k, v in
                                                    (labels or {}).items()}}
        self.dimensions = {d.name: d.size for d in declaration.dimensions}
        for dim, size in self.dimensions.items():
            if "/" in dim or dim in ("time", "particle") or size is None or size < 1:
                raise ValueError(f"stream {name!r}: dimension {dim!r} must be a plain name "
                                 f"with a fixed size >= 1 (got {size})")
        self.variables: dict[str, OutputVariable] = {}
        for var in declaration.variables:
            if "/" in var.name or var.name in _RESERVED:
                raise ValueError(f"stream {name!r}: variable {var.name!r} must be a plain "
                                 f"name other than time and step")
            if "time" in var.dims[1:]:
                raise ValueError(f"stream {name!r}: {var.name!r}: time must come first")
            for d in var.dims:
                if d == "particle":
                    raise ValueError(
                        f"stream {name!r}: {var.name!r} is per particle; per-particle "
                        f"values belong to the trajectory frames (output_variables)")
                if d not in ("time", "spatial", "wall") and d not in self.dimensions:
                    raise ValueError(f"stream {name!r}: {var.name!r} uses the undeclared "
                                     f"dimension {d!r}")
            if not var.units:
                raise ValueError(f"stream {name!r}: {var.name!r} has no units ('1' if none)")
            self.variables[var.name] = var
        self.static = dict(declaration.static)
        self.records = 0
        self._group: netCDF4.Dataset | None = None
        #: (variable, shape, names of its flag values or None) per CSV variable
        self._csv_columns: list[tuple[str, tuple[int, ...], tuple[str, ...] | None]] = []

    # ------------------------------------------------------------------ file
    def open(self, ds: netCDF4.Dataset, n_walls: int, compression: bool,
             keep_records: int | None = None) -> None:
        """Create the group in ``ds`` (or, in a resumed file, take it over with the
        records it has: ``keep_records`` of them, the rest already cut off)."""
        g = ds.groups.get(self.name)
        if g is None and self.name in ds.variables:
            # netCDF groups and variables share one namespace
            raise ValueError(f"record stream {self.name!r}: the output already has a "
                             f"variable of that name; give the stream (the analysis' "
                             f"name) another one")
        if g is None:
            g = ds.createGroup(self.name)
            g.createDimension("time", None)
            for dim, size in self.dimensions.items():
                g.createDimension(dim, size)
            t = g.createVariable("time", "f8", ("time",), chunksizes=(RECORD_CHUNK,),
                                 fill_value=np.nan)
            t.setncatts({"units": "s", "long_name": "simulation time of the record",
                         "standard_name": "time", "axis": "T"})
            s = g.createVariable("step", "i8", ("time",), chunksizes=(RECORD_CHUNK,))
            s.setncatts({"units": "1", "long_name": "time-step number of the record"})
            sizes = {"spatial": 3, "wall": max(n_walls, 1), **self.dimensions}
            for name, spec in self.variables.items():
                per_record = spec.per_frame
                shape = [sizes[d] for d in spec.dims if d != "time"]
                chunks = ((RECORD_CHUNK, *shape) if per_record else None)
                var = g.createVariable(
                    name, spec.dtype, spec.dims, zlib=compression, complevel=1,
                    shuffle=compression, chunksizes=chunks,
                    fill_value=(float(spec.fill) if spec.dtype.startswith("f") else None))
                var.setncatts({"units": spec.units, "long_name": spec.long_name})
                var.setncatts({k: v for k, v in spec.attrs.items()})
            g.setncatts({"granflow_stream": "records", **self.attrs})
            for name, value in self.static.items():
                g.variables[name][...] = np.asarray(value)
            self.records = 0
        else:
            self.records = len(g.dimensions["time"]) if keep_records is None else keep_records
        self._group = g
        self._open_csv(keep_records)

    def append(self, time: float, step: int, values: dict[str, Any]) -> None:
        """Write one record (every per-record variable; a missing one is fill) and flush
        it with the file (the caller syncs)."""
        unknown = set(values) - set(self.variables)
        if unknown:
            raise ValueError(f"stream {self.name!r}: values for undeclared variables "
                             f"{sorted(unknown)}")
        k = self.records
        g = self._group
        if g is not None:
            for name, spec in self.variables.items():
                if not spec.per_frame:
                    if name in values and values[name] is not None:
                        g.variables[name][...] = np.asarray(values[name])
                    continue
                var = g.variables[name]
                value = values.get(name)
                rest = var.shape[1:]
                arr = (np.full(rest, spec.fill, np.dtype(spec.dtype)) if value is None
                       else np.broadcast_to(np.asarray(value, dtype=spec.dtype), rest))
                var[k] = arr
            g.variables["step"][k] = int(step)
            g.variables["time"][k] = float(time)  # last: an unfinished record has no time
        self._csv_row(time, step, values)
        self.records = k + 1

    # ------------------------------------------------------------------ CSV copy
    def _csv_header(self) -> list[str]:
        sizes = {"spatial": 3, **self.dimensions}
        self._csv_columns = []
        header = ["time", "step"]
        for name, spec in self.variables.items():
            if not spec.per_frame or spec.dtype == "str":
                continue
            shape = tuple(sizes.get(d, 0) for d in spec.dims[1:])
            if 0 in shape or int(np.prod(shape, dtype=int)) > CSV_MAX_COMPONENTS:
                continue  # a profile or a per-wall series: the netCDF group has it
            # a coded variable (CF flag_values 0, 1, ... with flag_meanings, e.g. a
            # material index) is written in the CSV by its meaning
            meanings = spec.attrs.get("flag_meanings")
            self._csv_columns.append((name, shape, tuple(meanings.split()) if meanings
                                      else None))
            if not shape:
                header.append(name)
            else:
                for idx in np.ndindex(*shape):
                    labels = [(self.labels[d][i] if d in self.labels
                               and i < len(self.labels[d]) else str(i))
                              for d, i in zip(spec.dims[1:], idx, strict=True)]
                    header.append(f"{name}_{'_'.join(labels)}")
        return header

    def _open_csv(self, keep_records: int | None) -> None:
        if self.csv_path is None:
            return
        header = self._csv_header()
        path = self.csv_path
        if keep_records is not None and path.is_file():
            lines = path.read_text().splitlines(keepends=True)
            path.write_text("".join(lines[: 1 + keep_records]))
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            with path.open("w", newline="") as fh:
                csv.writer(fh).writerow(header)

    def _csv_row(self, time: float, step: int, values: dict[str, Any]) -> None:
        if self.csv_path is None:
            return
        row: list[Any] = [repr(float(time)), int(step)]
        for name, shape, meanings in self._csv_columns:
            value = values.get(name)
            if value is None:
                row.extend([""] * max(1, int(np.prod(shape, dtype=int))))
            else:
                flat = np.ravel(np.asarray(value))
                if meanings is not None:
                    row.extend(meanings[int(v)] if 0 <= int(v) < len(meanings)
                               else int(v) for v in flat)
                else:
                    row.extend(_csv_value(v) for v in flat)
        with self.csv_path.open("a", newline="") as fh:
            csv.writer(fh).writerow(row)


def _csv_value(v: Any) -> Any:
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, (np.integer,)):
        return int(v)
    return v


def stream_csv_path(output: Path | None, name: str) -> Path | None:
    """Where a stream's CSV copy goes: beside the output, named after it."""
    if output is None:
        return None
    return output.with_name(f"{output.stem}_{name}.csv")


def declared(variables: Sequence[OutputVariable], dimensions: Sequence[Any] = (),
             static: dict[str, Any] | None = None) -> OutputDeclaration:
    """An :class:`OutputDeclaration` for a stream (a shorthand)."""
    return OutputDeclaration(variables=list(variables), dimensions=list(dimensions),
                             static=dict(static or {}))
