"""What the flow analyses share: the particle selection (material, size class, ids,
rigid body, a per-particle field) and the memory of the particles an analysis saw at its
previous record.

**Selection.** ``materials`` (names; default every material), ``diameter_min`` /
``diameter_max`` [m] (a size class: ``diameter_min <= 2 r < diameter_max``; default no
bound), ``id_min`` / ``id_max`` (permanent ids, both included: a tracer set such as
the particles of one insertion), ``bodies`` and ``field_range``. A particle is selected
when it passes every bound given.

``bodies`` selects spheres by the rigid body they belong to (the view's ``body``):
``free`` the free spheres (members of no body), ``members`` the member spheres of every
rigid body, or a list of permanent body ids, the member spheres of those bodies (an id
not present selects nothing: a body may be inserted later). The analyses count and
measure spheres by their centres, so a body counts through its member spheres (a
two-sphere body half inside a box counts one sphere and half its mass there); a body's
own centre of mass is in the output's ``bodies`` group, not in the selection.

Analyses that take a ``region`` (``layer_heights``, ``percolation_velocity``) also
bound the selection to the particles whose centre lies in it.

``field_range: {name, min, max}`` selects by the value of a registered per-particle
field (the view's ``fields``; an integer tag such as the ``tag_field`` of
``charge_layers``, or any scalar field): ``min <= value <= max``, both included, either
bound may be left out. A field name the state analysed does not carry is an error naming
the fields it carries.

**Memory.** Entering, leaving, crossing and outflow compare the state of a record with
the one of the previous record of the same analysis, by permanent particle id (the
``ids`` of :class:`granflow.interfaces.ParticleView`; an id is never reused). The memory
holds, per particle of that previous record, the few values the analysis needs (its
material, mass, which regions held it, ...), plus a few running totals. It is the same
during a run and in ``granflow analyse``, so both give the same records when they see the
same states (the default ``when``: the output frames). A checkpoint saves it (the
analysis' ``state_arrays``), so a resumed run continues with the memory of the last
record before its checkpoint and ends with the records of an uninterrupted run; a restart
file written before analyses kept a memory has none, and the first record after such a
resume counts no entering / leaving (as a first record does).

What happens between two records is not seen: a particle that enters and leaves a region
(or is inserted and removed) between them counts neither way, and a time measured from
records (a residence time) is resolved to the records' interval.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from granflow.geometry.regions import Region
from granflow.interfaces import AnalysisConfig, ParticleView
from granflow.io.study import StudyError
from granflow.plugin.fields import Finite, NonNegative, Positive

_NAME = r"^[A-Za-z][A-Za-z0-9_.-]*$"
_BODY_WORDS = {"free": "the free spheres", "members": "the member spheres of every body"}


class FieldRange(BaseModel):
    """Particles whose registered field ``name`` has a value in ``[min, max]``."""

    model_config = ConfigDict(extra="forbid")
    name: str = Field(min_length=1, description="name of a registered per-particle field "
                      "(a scalar)")
    min: Finite | None = Field(None, description="smallest value selected (included; "
                               "default no bound), in the field's units")
    max: Finite | None = Field(None, description="largest value selected (included; "
                               "default no bound), >= min")

    @model_validator(mode="after")
    def _ordered(self) -> FieldRange:
        if self.min is not None and self.max is not None and self.max < self.min:
            raise ValueError(f"max = {self.max} is < min = {self.min}")
        return self


class SelectionConfig(AnalysisConfig):
    """An analysis config with the particle selection of the module docstring."""

    materials: list[str] | None = Field(None, min_length=1, description="names of the "
                                        "materials selected (default: every material)")
    diameter_min: NonNegative | None = Field(None, description="smallest diameter selected "
                                             "[m], >= 0 (included)")
    diameter_max: Positive | None = Field(None, description="diameter bound [m], > "
                                          "diameter_min (excluded)")
    id_min: int | None = Field(None, ge=0, description="smallest particle id selected")
    id_max: int | None = Field(None, ge=0, description="largest particle id selected "
                               "(included), >= id_min")
    bodies: Literal["free", "members"] | list[int] | None = Field(
        None, description="free: the free spheres; members: the member spheres of every "
        "rigid body; or permanent body ids: the member spheres of those bodies (default: "
        "every sphere)")
    field_range: FieldRange | None = Field(None, description="only the particles whose "
                                           "registered per-particle field has a value in "
                                           "[min, max]")
    name: str | None = Field(None, pattern=_NAME, description="output group (default: the "
                             "type name)")

    @field_validator("bodies", mode="before")
    @classmethod
    def _bodies(cls, value: Any) -> Any:
        valid = ("free (the free spheres), members (the member spheres of every rigid "
                 "body) or a list of body ids >= 0")
        if value is None:
            return value
        if isinstance(value, str):
            if value not in _BODY_WORDS:
                raise ValueError(f"{value!r} is not {valid}")
            return value
        if not isinstance(value, (list, tuple)) or not value:
            raise ValueError(f"{value!r} is not {valid}")
        for k, body in enumerate(value):
            if isinstance(body, bool) or not isinstance(body, int) or body < 0:
                raise ValueError(f"entry {k} ({body!r}) is not a body id (an integer "
                                 f">= 0); give {valid}")
        if len(set(value)) != len(value):
            raise ValueError(f"{list(value)} names a body twice")
        return list(value)

    @model_validator(mode="after")
    def _ordered_bounds(self) -> SelectionConfig:
        lo, hi = self.diameter_min, self.diameter_max
        if lo is not None and hi is not None and not hi > lo:
            raise ValueError(f"diameter_max = {hi} m is not > diameter_min = {lo} m")
        if self.id_min is not None and self.id_max is not None and self.id_max < self.id_min:
            raise ValueError(f"id_max = {self.id_max} is < id_min = {self.id_min}")
        return self


class RegionSelectionConfig(SelectionConfig):
    """A selection that may also bound the particles to a region (by their centre)."""

    region: Region | None = Field(None, description="only the particles whose centre "
                                  "lies in this region (default: all)")


def material_lookup(asked: list[str] | None, names: tuple[str, ...] | list[str],
                    where: str) -> np.ndarray | None:
    """Indices of the materials ``asked`` (None: all); StudyError at ``where`` naming an
    unknown one and the materials there are."""
    if asked is None:
        return None
    unknown = [m for m in asked if m not in names]
    if unknown:
        raise StudyError(f"{where}: no material named {unknown[0]!r}; the materials are "
                         f"{list(names)}")
    return np.array([list(names).index(m) for m in asked], dtype=np.int32)


def material_indices(config: SelectionConfig, names: tuple[str, ...] | list[str],
                     where: str) -> np.ndarray | None:
    """Indices of the selected materials (None: all); StudyError naming an unknown one."""
    return material_lookup(config.materials, names, f"{where}.materials")


def particle_field(view: ParticleView, name: str, where: str,
                   scalar: bool = True) -> np.ndarray:
    """The view's registered per-particle field ``name`` (n,); StudyError naming the
    fields the view carries when it has none of that name, or when ``scalar`` and the
    field has columns."""
    if name not in view.fields:
        there = (f"the fields are {sorted(view.fields)}" if view.fields else
                 "the state analysed carries no registered per-particle field (after the "
                 "fact: only fields registered with units are written)")
        raise StudyError(f"{where}: no per-particle field named {name!r}; {there}")
    values = np.asarray(view.fields[name])
    if scalar and values.ndim != 1:
        raise StudyError(f"{where}: the per-particle field {name!r} has "
                         f"{values.shape[1]} columns; only a scalar field can select")
    return values


def body_mask(config: SelectionConfig, view: ParticleView, where: str) -> np.ndarray | None:
    """Mask (n,) of the spheres ``config.bodies`` takes (None: no body bound)."""
    if config.bodies is None:
        return None
    if view.body is None:
        raise StudyError(f"{where}.bodies: the state analysed carries no body ids")
    body = np.asarray(view.body)
    if config.bodies == "free":
        return body < 0
    if config.bodies == "members":
        return body >= 0
    return np.isin(body, np.asarray(config.bodies, dtype=np.int64))


def check_selection(config: SelectionConfig, view: ParticleView, where: str) -> None:
    """Check the selection against a state (its materials, fields and body ids):
    StudyError naming what it does not hold."""
    material_indices(config, view.material_names, where)
    if config.field_range is not None:
        particle_field(view, config.field_range.name, f"{where}.field_range.name")
    body_mask(config, view, where)


def selected(config: SelectionConfig, view: ParticleView, where: str) -> np.ndarray:
    """Mask (n,) of the view's particles the selection takes."""
    mask = np.ones(view.n, dtype=bool)
    mats = material_indices(config, view.material_names, where)
    if mats is not None:
        mask &= np.isin(view.material, mats)
    diameter = 2.0 * np.asarray(view.radius)
    if config.diameter_min is not None:
        mask &= diameter >= config.diameter_min
    if config.diameter_max is not None:
        mask &= diameter < config.diameter_max
    if config.id_min is not None:
        mask &= view.ids >= config.id_min
    if config.id_max is not None:
        mask &= view.ids <= config.id_max
    bodies = body_mask(config, view, where)
    if bodies is not None:
        mask &= bodies
    bound = config.field_range
    if bound is not None:
        values = particle_field(view, bound.name, f"{where}.field_range.name")
        if bound.min is not None:
            mask &= values >= bound.min
        if bound.max is not None:
            mask &= values <= bound.max
    if isinstance(config, RegionSelectionConfig) and config.region is not None:
        mask &= config.region.contains_centre(view.position)
    return mask


class Selecting:
    """Mixin of an analysis whose config is a :class:`SelectionConfig`: the selection
    checked when the run starts (its materials) and when the output is declared (against
    the first state: materials, fields, body ids), and applied to a view."""

    config: SelectionConfig

    @property
    def where(self) -> str:
        """The config's place in a study, for messages."""
        return f"analyses: {self.type_name()}"  # type: ignore[attr-defined]

    def attach(self, sim: Any) -> None:
        material_indices(self.config, sim.materials.names, self.where)

    def check_selection(self, view: ParticleView) -> None:
        check_selection(self.config, view, self.where)

    def select(self, view: ParticleView) -> np.ndarray:
        """Mask (n,) of the view's particles the selection takes."""
        return selected(self.config, view, self.where)


def per_material(material: np.ndarray, n_materials: int,
                 weights: np.ndarray | None = None) -> np.ndarray:
    """Count (or sum of ``weights``) per material index, length ``n_materials``."""
    out = np.bincount(np.asarray(material, dtype=np.int64), weights=weights,
                      minlength=n_materials)
    return out if weights is not None else out.astype(np.int64)


class Memory:
    """Per-particle values by permanent id from an analysis' previous record, and running
    totals (see the module docstring). ``columns``: the per-particle value names."""

    def __init__(self, columns: tuple[str, ...]) -> None:
        self.columns = columns
        self.time = math.nan  # of the record remembered; NaN: none yet
        self.ids = np.zeros(0, dtype=np.int64)
        self.values: dict[str, np.ndarray] = {c: np.zeros(0) for c in columns}
        #: running totals kept across records (arrays of the analysis' own shapes)
        self.totals: dict[str, np.ndarray] = {}

    @property
    def seen(self) -> bool:
        """Whether a previous record exists."""
        return not math.isnan(self.time)

    def lookup(self, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For each id: whether it is remembered, and its row in the memory (valid where
        remembered)."""
        ids = np.asarray(ids, dtype=np.int64)
        if len(self.ids) == 0:
            return np.zeros(len(ids), dtype=bool), np.zeros(len(ids), dtype=np.int64)
        row = np.minimum(np.searchsorted(self.ids, ids), len(self.ids) - 1)
        return self.ids[row] == ids, row

    def gone(self, ids: np.ndarray) -> np.ndarray:
        """Mask over the memory's rows of the particles absent from ``ids``."""
        return ~np.isin(self.ids, np.asarray(ids, dtype=np.int64))

    def store(self, time: float, ids: np.ndarray, **values: np.ndarray) -> None:
        """Remember ``values`` (one array per column) of the particles ``ids`` at
        ``time``, replacing what was remembered."""
        ids = np.asarray(ids, dtype=np.int64)
        order = np.argsort(ids, kind="stable")
        self.time = float(time)
        self.ids = ids[order]
        self.values = {c: np.asarray(values[c], dtype=np.float64)[order] for c in self.columns}

    def state_arrays(self) -> dict[str, np.ndarray]:
        out = {"time": np.array([self.time]), "ids": self.ids}
        out.update({f"value_{c}": v for c, v in self.values.items()})
        out.update({f"total_{k}": v for k, v in self.totals.items()})
        return out

    def load_state_arrays(self, arrays: dict[str, Any]) -> None:
        if "ids" not in arrays:  # a restart file from before the memory: start afresh
            return
        self.time = float(np.asarray(arrays["time"]).reshape(-1)[0])
        self.ids = np.asarray(arrays["ids"], dtype=np.int64)
        self.values = {c: np.asarray(arrays[f"value_{c}"], dtype=np.float64)
                       for c in self.columns}
        self.totals = {k[len("total_"):]: np.asarray(v, dtype=np.float64).copy()
                       for k, v in arrays.items() if k.startswith("total_")}


class Remembering:
    """Mixin of an analysis with a :class:`Memory` (``self.memory``) that a checkpoint
    saves and a resumed run restores."""

    memory: Memory

    def state_arrays(self) -> dict[str, np.ndarray]:
        return self.memory.state_arrays()

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        self.memory.load_state_arrays(arrays)

    def total(self, name: str, shape: tuple[int, ...]) -> np.ndarray:
        """The running total ``name`` (zeros of ``shape`` at first)."""
        if name not in self.memory.totals:
            self.memory.totals[name] = np.zeros(shape)
        return self.memory.totals[name]
