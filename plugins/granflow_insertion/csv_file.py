"""Particles read from a comma-separated file::

    - type: csv
      material: glass
      path: box_settle.csv      # relative to the study file's folder

The first line names the columns: ``x, y, z`` and either ``radius`` or ``d`` (diameter;
``diameter`` is accepted too), optionally ``vx, vy, vz`` (all three). Other columns are
ignored; lines starting with ``#`` are comments. Values are SI (metres, m/s).
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field

from granflow.geometry.placement import material_index
from granflow.interfaces import Insertion, InsertionContext, ParticleBatch, PluginConfig

from .common import InsertionFileError, check_no_overlap

_DIAMETER_NAMES = ("d", "diameter")


class CsvInsertion(Insertion):
    summary = "particles read from a CSV file (x, y, z, radius or d, optional vx, vy, vz)"

    class Config(PluginConfig):
        type: Literal["csv"] = "csv"
        material: str = Field(description="material name (a key of `materials`)")
        path: str = Field(description="CSV file relative to the study file's folder; "
                          "columns x, y, z [m], radius or d [m], optional vx, vy, vz [m/s]")

    def generate(self, ctx: InsertionContext) -> ParticleBatch:
        material = material_index(ctx, self.config.material)
        path = (Path(ctx.study_dir) / self.config.path).resolve()
        where = f"{ctx.location}.path"
        if not path.is_file():
            raise InsertionFileError(f"{where}: no such file {path}")
        columns, data = _read(path, where)

        missing = [name for name in ("x", "y", "z") if name not in columns]
        size_names = [name for name in ("radius", *_DIAMETER_NAMES) if name in columns]
        if not size_names:
            missing.append("radius or d")
        if missing:
            raise ValueError(f"{where}: {path} lacks column(s) {', '.join(missing)}; its "
                             f"header names {', '.join(columns)}")
        if len(size_names) > 1:
            raise ValueError(f"{where}: {path} has columns {' and '.join(size_names)}; give "
                             f"one of radius or d")
        velocity_names = [name for name in ("vx", "vy", "vz") if name in columns]
        if velocity_names and len(velocity_names) < 3:
            raise ValueError(f"{where}: {path} has {', '.join(velocity_names)} but not all of "
                             f"vx, vy, vz")

        def column(name: str) -> np.ndarray:
            return data[:, columns.index(name)]

        position = np.column_stack([column("x"), column("y"), column("z")])
        radius = column(size_names[0])
        if size_names[0] in _DIAMETER_NAMES:
            radius = radius / 2.0
        velocity = (np.column_stack([column(v) for v in velocity_names])
                    if velocity_names else None)

        used = np.column_stack([position, radius] + ([velocity] if velocity is not None else []))
        bad = ~np.all(np.isfinite(used), axis=1) | ~(radius > 0)
        if bad.any():
            row = int(np.argmax(bad))
            raise ValueError(f"{where}: {path} data row {row + 1} has a radius that is not > 0 "
                             f"or a value that is not a finite number: {used[row].tolist()}")
        label = path.name.replace("{", "{{").replace("}", "}}") + " data row {}"
        check_no_overlap(ctx, position, radius, label=label, first=1)
        return ParticleBatch(position, radius, np.full(len(radius), material), velocity)


def _read(path: Path, where: str) -> tuple[list[str], np.ndarray]:
    """Column names (lower case) and the data as a float array (rows, columns)."""
    with path.open() as f:
        header = ""
        for line in f:
            if line.strip() and not line.lstrip().startswith("#"):
                header = line
                break
        columns = [name.strip().lower() for name in header.split(",")]
        try:
            with warnings.catch_warnings():
                # a header without rows is reported below, as an error
                warnings.simplefilter("ignore", UserWarning)
                data = np.loadtxt(f, delimiter=",", comments="#", ndmin=2, dtype=np.float64)
        except ValueError as exc:
            raise ValueError(f"{where}: {path} is not a numeric CSV after its header line: "
                             f"{exc}") from None
    if not header.strip():
        raise ValueError(f"{where}: {path} is empty; it needs a header line such as x,y,z,d")
    if data.size == 0:
        raise ValueError(f"{where}: {path} has a header but no data rows")
    if data.shape[1] != len(columns):
        raise ValueError(f"{where}: {path} has {data.shape[1]} values per row but its header "
                         f"names {len(columns)} columns")
    return columns, data
