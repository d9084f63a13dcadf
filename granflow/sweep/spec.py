"""The sweep file: a base study, axes of overrides, replicates and what to collect.

A sweep is either its own YAML file naming the base study::

    study: ../softened_bed.yaml        # relative to this file
    output: out/ka_sweep               # folder of the members and the combined file
    set: {run.duration: 0.5}           # overrides of every member
    axes:                              # one dimension each; members: their grid product
      - {name: k_a, path: "bonds[0].normal_stiffness", values: [1.0, 0.1, 0.01]}
      - name: velocity                 # also logspace: values evenly spaced in log10
        path: "operations[0].velocity"
        linspace: {start: 0.02, stop: 0.06, num: 3}
      - name: size                     # zipped: several paths varied together
        zip: {"particles[0].radius": [0.01, 0.02], "particles[1].radius": [0.005, 0.01]}
      - name: shaft                    # an explicit list of override sets, by label
        cases:
          - {label: straight, set: {"walls[0].angle": 0.0}}
          - {label: conical, set: {"walls[0].angle": 5.0}}
    replicates: 3                      # seeds: the member's seed + 0, 1, 2
    collect: [bed_height, {group: solid_fraction, records: all}]

or a ``sweep:`` section of a study (the same keys but ``study``): the study itself is then
the base, and ``granflow run`` ignores the section. Paths are the dotted paths of ``granflow
run --set`` (``a.b[0].c``); each member's overrides are applied exactly as ``--set`` would
apply them (:func:`granflow.io.study.apply_overrides`).
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator
from pydantic import model_validator as _model_validator

from granflow.plugin.fields import PositiveInt

#: a dimension / variable name: what netCDF and xarray both take without quoting
_NAME = r"^[A-Za-z][A-Za-z0-9_]*$"
#: dimension names a sweep axis may not take (the combined Dataset uses them)
RESERVED_DIMS = ("replicate",)


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


def override_text(path: str, value: Any) -> str:
    """``path=value`` as ``--set`` takes it, the value written so that it reads back as
    the same YAML value (a float keeps its dot: PyYAML reads ``1e-05`` as a string)."""
    text = yaml.safe_dump(value, default_flow_style=True, width=math.inf).strip()
    text = text.removesuffix("...").strip()
    if yaml.safe_load(text) != value:
        raise ValueError(f"{path}: the value {value!r} does not survive being written as "
                         f"YAML (it reads back as {yaml.safe_load(text)!r})")
    return f"{path}={text}"


def _check_path(path: str) -> str:
    from granflow.io.study import StudyError, parse_override

    try:
        parse_override(f"{path}=0")
    except StudyError as exc:
        raise ValueError(str(exc).replace("--set ", "path ")) from None
    if not re.fullmatch(r"[A-Za-z_][\w]*(\[\d+\]|\.\d+|\.[A-Za-z_][\w]*)*", path):
        raise ValueError(f"{path!r} is not a dotted path like run.dt or "
                         f"interactions[0].friction")
    return path


class Span(_Strict):
    """``num`` values from ``start`` to ``stop``, both included."""

    start: float = Field(description="first value (in the unit of the field swept)")
    stop: float = Field(description="last value (in the unit of the field swept)")
    num: PositiveInt = Field(description="number of values, >= 1")

    @_model_validator(mode="after")
    def _finite(self) -> Span:
        if not (math.isfinite(self.start) and math.isfinite(self.stop)):
            raise ValueError(f"start and stop must be finite (got {self.start!r}, "
                             f"{self.stop!r})")
        return self


class Case(_Strict):
    """One entry of an explicit list: a label and the overrides it stands for."""

    label: str = Field(description="the coordinate of this case along its axis")
    set: dict[str, Any] = Field(description="overrides: dotted path -> value")

    @field_validator("set")
    @classmethod
    def _paths(cls, v: dict[str, Any]) -> dict[str, Any]:
        if not v:
            raise ValueError("a case needs at least one override")
        for path, value in v.items():
            _check_path(path)
            override_text(path, value)
        return v


class Axis(_Strict):
    """One dimension of the sweep. Give one of: ``path`` with ``values``, ``linspace`` or
    ``logspace``; ``zip`` (several paths varied together, lists of one length); ``cases``
    (an explicit list of labelled override sets)."""

    name: str = Field(pattern=_NAME, description="dimension name in the combined Dataset")
    path: str | None = Field(None, description="dotted path of the field swept (as --set)")
    values: list[Any] | None = Field(None, description="the values of the field, in its "
                                     "own (SI) unit")
    linspace: Span | None = Field(None, description="evenly spaced values")
    logspace: Span | None = Field(None, description="values evenly spaced in log10 "
                                  "(start and stop are the values themselves, > 0)")
    zip: dict[str, list[Any]] | None = Field(
        None, description="dotted path -> values: varied together along this axis")
    cases: list[Case] | None = Field(None, description="labelled override sets")

    @field_validator("name")
    @classmethod
    def _not_reserved(cls, v: str) -> str:
        from granflow.sweep.combine import SUMMARY  # combine imports this module

        if v in RESERVED_DIMS:
            raise ValueError(f"{v!r} is reserved for the replicates; choose another name")
        if v in SUMMARY:
            raise ValueError(f"{v!r} names a variable of the run summary in the combined "
                             f"Dataset; choose another name (taken: {', '.join(SUMMARY)})")
        return v

    @field_validator("path")
    @classmethod
    def _path(cls, v: str | None) -> str | None:
        return None if v is None else _check_path(v)

    @field_validator("zip")
    @classmethod
    def _zip(cls, v: dict[str, list[Any]] | None) -> dict[str, list[Any]] | None:
        if v is None:
            return v
        if not v:
            raise ValueError("zip needs at least one path")
        lengths = {path: len(values) for path, values in v.items()}
        if len(set(lengths.values())) != 1 or 0 in lengths.values():
            raise ValueError(f"every list of a zip must have the same length >= 1 "
                             f"(got {lengths})")
        for path, values in v.items():
            _check_path(path)
            for value in values:
                override_text(path, value)
        return v

    @_model_validator(mode="after")
    def _one_form(self) -> Axis:
        sources = [k for k in ("values", "linspace", "logspace") if getattr(self, k) is not None]
        forms = (["path"] if self.path is not None or sources else []) + [
            k for k in ("zip", "cases") if getattr(self, k) is not None]
        if len(forms) != 1:
            raise ValueError(f"axis {self.name!r}: give exactly one of path (with values, "
                             f"linspace or logspace), zip or cases (got "
                             f"{', '.join(forms) or 'none'})")
        if forms == ["path"]:
            if self.path is None:
                raise ValueError(f"axis {self.name!r}: {sources[0]} needs a path")
            if len(sources) != 1:
                raise ValueError(f"axis {self.name!r}: give exactly one of values, "
                                 f"linspace or logspace (got {', '.join(sources) or 'none'})")
            if self.values is not None and not self.values:
                raise ValueError(f"axis {self.name!r}: values is empty")
            if self.logspace is not None and not (self.logspace.start > 0
                                                  and self.logspace.stop > 0):
                raise ValueError(f"axis {self.name!r}: logspace start and stop must be > 0 "
                                 f"(got {self.logspace.start!r}, {self.logspace.stop!r})")
            for value in self.point_values():
                override_text(self.path, value)
        if self.cases is not None:
            labels = [c.label for c in self.cases]
            if not labels:
                raise ValueError(f"axis {self.name!r}: cases is empty")
            if len(set(labels)) != len(labels):
                raise ValueError(f"axis {self.name!r}: case labels must differ (got {labels})")
        return self

    def point_values(self) -> list[Any]:
        """The values of a ``path`` axis."""
        if self.values is not None:
            return list(self.values)
        span = self.linspace or self.logspace
        if span.num == 1:
            return [span.start]
        if self.linspace is not None:
            return [span.start + (span.stop - span.start) * k / (span.num - 1)
                    for k in range(span.num)]
        a, b = math.log10(span.start), math.log10(span.stop)
        return [10.0 ** (a + (b - a) * k / (span.num - 1)) for k in range(span.num)]

    def __len__(self) -> int:
        if self.cases is not None:
            return len(self.cases)
        if self.zip is not None:
            return len(next(iter(self.zip.values())))
        return len(self.point_values())

    def overrides_at(self, k: int) -> list[str]:
        """The ``path=value`` overrides of point ``k`` of this axis."""
        if self.cases is not None:
            return [override_text(p, v) for p, v in self.cases[k].set.items()]
        if self.zip is not None:
            return [override_text(p, vs[k]) for p, vs in self.zip.items()]
        return [override_text(self.path, self.point_values()[k])]

    def coordinate(self) -> list[Any]:
        """The coordinate of this axis: the values, the case labels, or 0 ... n-1 for a
        zip (whose paths' values are coordinates of their own, see ``zip``)."""
        if self.cases is not None:
            return [c.label for c in self.cases]
        if self.zip is not None:
            return list(range(len(self)))
        return self.point_values()


class Collect(_Strict):
    """An analysis group whose variables go into the combined Dataset."""

    group: str = Field(description="the analysis' output group (its `name`, default its "
                       "type)")
    variables: list[str] | None = Field(None, description="variables of the group "
                                        "(default: all)")
    records: Literal["last", "all"] = Field(
        "last", description="last: the last record of each member; all: every record, "
        "along a dimension <group>_record (members with fewer records padded with NaN)")


class SweepSection(_Strict):
    """A sweep of a study: ``granflow sweep FILE`` runs its members on Dask."""

    output: str | None = Field(
        None, description="folder of the members' files and the combined netCDF, relative "
        "to the working directory (default: <sweep file name>_sweep)")
    set: dict[str, Any] = Field({}, description="overrides of every member: dotted path -> "
                                "value (as --set)")
    axes: list[Axis] = Field([], description="the dimensions of the sweep; the members are "
                             "the grid product of the axes")
    replicates: PositiveInt = Field(1, description="runs of each grid point that differ "
                                    "only in the seed: the point's seed + 0, 1, ...")
    collect: list[str | Collect] | None = Field(
        None, description="analysis groups collected (the last record of every group of "
        "the study's analyses by default)")
    threads: PositiveInt = Field(1, description="numba threads of each member")
    retries: int = Field(2, ge=0, description="times a member whose worker died (killed, "
                         "out of memory) is started again, from its restart file")

    @field_validator("set")
    @classmethod
    def _set(cls, v: dict[str, Any]) -> dict[str, Any]:
        for path, value in v.items():
            _check_path(path)
            override_text(path, value)
        return v

    @field_validator("axes")
    @classmethod
    def _names(cls, v: list[Axis]) -> list[Axis]:
        names = [a.name for a in v]
        if len(set(names)) != len(names):
            raise ValueError(f"axis names must differ (got {names})")
        return v

    def collected(self) -> list[Collect] | None:
        if self.collect is None:
            return None
        return [Collect(group=c) if isinstance(c, str) else c for c in self.collect]


class SweepFile(SweepSection):
    """A sweep in its own file: the same keys as a study's ``sweep:`` section and the
    base study."""

    study: str = Field(description="the base study, relative to the sweep file")


class Sweep:
    """A loaded sweep: its model, the base study and where things are."""

    def __init__(self, section: SweepSection, study_path: Path, source: Path,
                 text: str) -> None:
        self.section = section
        self.study_path = study_path
        self.source = source
        self.text = text

    @property
    def name(self) -> str:
        """The sweep's name: its file's, without the suffix (the combined file's name)."""
        return self.source.stem

    @property
    def output(self) -> Path:
        out = self.section.output
        return Path(out) if out else Path(f"{self.source.stem}_sweep")


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file or a study with a ``sweep:`` section
    (:class:`granflow.io.study.StudyError` naming the field, the value and what is valid)."""
    from granflow.io.study import StudyError, format_validation_error, parse_yaml

    path = Path(path)
    if not path.is_file():
        raise StudyError(f"sweep file {str(path)!r} not found")
    text = path.read_text()
    data = parse_yaml(text, str(path))
    if "study" in data and isinstance(data.get("study"), str):
        model_cls, raw = SweepFile, data
    elif isinstance(data.get("sweep"), dict):
        model_cls, raw = SweepSection, data["sweep"]
    else:
        raise StudyError("neither a sweep file (`study: BASE.yaml` with axes, replicates ...) "
                         "nor a study with a `sweep:` section", str(path))
    try:
        section = model_cls.model_validate(raw)
    except ValidationError as exc:
        prefix = "" if model_cls is SweepFile else "sweep."
        raise StudyError([prefix + line for line in format_validation_error(exc, raw,
                                                                           model_cls)],
                         str(path)) from None
    if isinstance(section, SweepFile):
        study_path = (path.parent / section.study).resolve()
        if not study_path.is_file():
            raise StudyError(f"study: {section.study!r} not found (looked for "
                             f"{study_path})", str(path))
    else:
        study_path = path.resolve()
    return Sweep(section, study_path, path, text)
