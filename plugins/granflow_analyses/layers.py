"""Layers of a burden: the interface heights of a material's layer, and the timelines
traced by tracer layers in a vertical section::

    analyses:
      - {type: layer_heights, materials: [ore]}
      - type: tracer_timeline
        layers: [0.0, 0.05, 0.10, 0.15]     # tracer k: centres in [layers[k], layers[k+1])
                                            # at the first record
        section: {shape: slab, point: [0, 0, 0], normal: [0, 1, 0], thickness: 0.02}
        axis: [1, 0, 0]                     # lateral coordinate s = x . axis [m]
        bins: [-0.2, -0.1, 0.0, 0.1, 0.2]   # its edges

Heights are along z (gravity along -z). The particles are those the selection takes
(:mod:`.tracking`: material, size class, ids, bodies, a field's range), inside
``region`` when one is given.

* ``layer_heights`` -- the layer's maximum and minimum height (``h_max``, ``h_min``, and
  its thickness ``h_max - h_min``: the ore-layer characteristics of the softening study,
  Natsui et al. 2019, Fig. 8): ``h_max = max_i (z_i + r_i)`` [m], the highest sphere top,
  and ``h_min = min_i (z_i - r_i)`` [m], the lowest sphere bottom. Beside these extremes,
  the layer's upper and lower surfaces averaged over lateral square columns of side
  ``column`` (default 2 mean diameters, as ``bed_height``; the first column centred on the
  lowest centre x, y): ``top_mean``, the mean over the non-empty columns of the highest
  sphere top in each, and ``bottom_mean``, of the lowest sphere bottom [m]; a flat layer
  has ``top_mean = h_max`` and ``bottom_mean = h_min``, a layer with one deep finger has
  ``h_min`` at the finger and ``bottom_mean`` near the rest.
* ``tracer_timeline`` -- tracer ``k`` is, with ``layers``, every selected particle whose
  centre height lies in ``[layers[k], layers[k+1])`` at the first record (tagged then:
  horizontal layers of coloured burden; particles inserted later belong to none); with
  ``inserted``, every selected particle inserted at a time in ``[inserted[k],
  inserted[k+1])`` (the tracer layers a charging operation charged in that window, no
  tagging needed); with ``tag: {field, values}``, every selected particle whose integer
  per-particle field ``field`` equals ``values[k]`` (a tag a plugin keeps, e.g. the
  charge number ``charge_layers`` writes with ``tag_field``); without any, each selected
  material. A record places the tracers'
  particles whose centre lies in ``section`` (a vertical slab: the experiment's cut
  plane) in bins of the lateral coordinate ``s = x . axis``; ``height`` [m] (tracer, bin)
  is the mean centre height of a tracer's particles in the bin -- the timeline the layer
  traces in the section -- and ``count`` [1] how many (NaN height where none). The height
  tags are the analysis' memory (:mod:`.tracking`): saved by a checkpoint, the same in
  ``granflow analyse``.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from granflow.geometry.regions import Region
from granflow.interfaces import (
    Analysis,
    OutputDeclaration,
    OutputDimension,
    OutputVariable,
    ParticleView,
)
from granflow.io.study import StudyError
from granflow.plugin.fields import Direction, Finite, NonNegative, Positive

from .tracking import (
    Memory,
    RegionSelectionConfig,
    Remembering,
    Selecting,
    SelectionConfig,
    material_indices,
    particle_field,
)
from .velocity import _increasing


def column_surfaces(position: np.ndarray, radius: np.ndarray,
                    column: float) -> tuple[float, float]:
    """Mean over lateral square columns of side ``column`` [m] of the highest sphere top
    and of the lowest sphere bottom in each non-empty column [m]. The grid's first column
    is centred on the lowest centre x, y, so that a lattice of that spacing puts one
    lattice column in each, away from the column edges."""
    xy = position[:, :2]
    lo = xy.min(axis=0)
    cell = np.floor((xy - lo) / column + 0.5).astype(np.int64)
    width = int(cell[:, 1].max()) + 1
    flat = cell[:, 0] * width + cell[:, 1]
    used, index = np.unique(flat, return_inverse=True)
    top = np.full(len(used), -np.inf)
    bottom = np.full(len(used), np.inf)
    np.maximum.at(top, index, position[:, 2] + radius)
    np.minimum.at(bottom, index, position[:, 2] - radius)
    return float(top.mean()), float(bottom.mean())


class TagTracers(BaseModel):
    """Tracer ``k``: the particles whose integer field ``field`` equals ``values[k]``."""

    model_config = ConfigDict(extra="forbid")
    field: str = Field(min_length=1, description="name of a registered integer "
                       "per-particle field (e.g. the tag_field of charge_layers)")
    values: list[int] = Field(min_length=1, description="the field's value of each "
                              "tracer, one tracer per value")

    @field_validator("values")
    @classmethod
    def _distinct(cls, values: list[int]) -> list[int]:
        if len(set(values)) != len(values):
            raise ValueError(f"values {values} repeat a value; give each tracer's once")
        return values


class LayerHeights(Selecting, Analysis):
    summary = "interface heights h_max, h_min of a material's layer, and its thickness"

    class Config(RegionSelectionConfig):
        type: Literal["layer_heights"] = "layer_heights"
        column: Positive | None = Field(None, description="side of the lateral columns "
                                        "of top_mean and bottom_mean [m], > 0 (default: 2 "
                                        "mean diameters)")

    def declare(self, view: ParticleView) -> OutputDeclaration:
        self.check_selection(view)
        t = ("time",)
        return OutputDeclaration(variables=[
            OutputVariable("h_max", t, "m", "highest sphere top of the layer"),
            OutputVariable("h_min", t, "m", "lowest sphere bottom of the layer"),
            OutputVariable("thickness", t, "m", "h_max - h_min"),
            OutputVariable("top_mean", t, "m", "mean over lateral columns of the highest "
                           "sphere top"),
            OutputVariable("bottom_mean", t, "m", "mean over lateral columns of the lowest "
                           "sphere bottom"),
            OutputVariable("count", t, "1", "particles of the layer", "i8")])

    def compute(self, view: ParticleView) -> dict[str, Any]:
        c = self.config
        sel = self.select(view)
        pos, rad = view.position[sel], view.radius[sel]
        if len(rad) == 0:
            return {k: math.nan for k in ("h_max", "h_min", "thickness", "top_mean",
                                          "bottom_mean")} | {"count": 0}
        h_max = float((pos[:, 2] + rad).max())
        h_min = float((pos[:, 2] - rad).min())
        column = c.column if c.column is not None else 4.0 * float(rad.mean())
        top, bottom = column_surfaces(pos, rad, column)
        return {"h_max": h_max, "h_min": h_min, "thickness": h_max - h_min,
                "top_mean": top, "bottom_mean": bottom, "count": len(rad)}


class TracerTimeline(Selecting, Remembering, Analysis):
    summary = "height of tracer layers per lateral bin in a vertical section (timelines)"

    class Config(SelectionConfig):
        type: Literal["tracer_timeline"] = "tracer_timeline"
        layers: list[Finite] | None = Field(None, min_length=2, description="height edges "
                                            "of the tracer layers at the first record [m], "
                                            "increasing (default: one tracer per material)")
        inserted: list[NonNegative] | None = Field(
            None, min_length=2, description="insertion-time edges of the tracer layers "
            "[s], increasing (instead of layers)")
        tag: TagTracers | None = Field(None, description="tracers by the value of an "
                                       "integer per-particle field (instead of layers)")
        section: Region = Field(description="the section the timelines are seen in "
                                "(a slab: the vertical cut plane) [m]")
        axis: Direction = Field((1.0, 0.0, 0.0), description="lateral direction in the "
                                "section (normalised)")
        bins: list[Finite] = Field(min_length=2, description="edges of the lateral "
                                   "coordinate x . axis [m], increasing")

        @field_validator("layers")
        @classmethod
        def _layers(cls, edges: list[float] | None) -> list[float] | None:
            return None if edges is None else _increasing(edges, "layers")

        @field_validator("inserted")
        @classmethod
        def _inserted(cls, edges: list[float] | None) -> list[float] | None:
            return None if edges is None else _increasing(edges, "inserted", "s")

        @model_validator(mode="after")
        def _one_kind_of_tracer(self) -> TracerTimeline.Config:
            given = [k for k in ("layers", "inserted", "tag") if getattr(self, k) is not None]
            if len(given) > 1:
                many = "both" if len(given) == 2 else "all three"
                raise ValueError(f"give one of layers (tracers by height at the first "
                                 f"record), inserted (by insertion time) or tag (by a "
                                 f"field's value), not {many} ({', '.join(given)})")
            return self

        @field_validator("bins")
        @classmethod
        def _bins(cls, edges: list[float]) -> list[float]:
            return _increasing(edges, "bins", "m")

    def __init__(self, config: Config) -> None:
        super().__init__(config)
        self.memory = Memory(("tracer",))

    def _tracer_names(self, view: ParticleView) -> list[str]:
        c = self.config
        if c.layers is not None:
            return [f"z {lo:g} to {hi:g} m" for lo, hi in zip(c.layers[:-1], c.layers[1:],
                                                              strict=True)]
        if c.inserted is not None:
            return [f"inserted {lo:g} to {hi:g} s"
                    for lo, hi in zip(c.inserted[:-1], c.inserted[1:], strict=True)]
        if c.tag is not None:
            return [f"{c.tag.field} = {value}" for value in c.tag.values]
        return list(c.materials) if c.materials is not None else list(view.material_names)

    def declare(self, view: ParticleView) -> OutputDeclaration:
        self.check_selection(view)
        if self.config.tag is not None:
            self._tag_values(view)
        names = self._tracer_names(view)
        bins = np.asarray(self.config.bins, dtype=np.float64)
        ttb = ("time", "tracer", "bin")
        return OutputDeclaration(
            variables=[
                OutputVariable("tracer_name", ("tracer",), "1", "tracer", "str"),
                OutputVariable("bin_lower", ("bin",), "m", "lower edge of the lateral bin"),
                OutputVariable("bin_upper", ("bin",), "m", "upper edge of the lateral bin"),
                OutputVariable("height", ttb, "m", "mean centre height of the tracer's "
                               "particles in the section and lateral bin"),
                OutputVariable("count", ttb, "1", "particles of the tracer in the section "
                               "and lateral bin", "i8")],
            dimensions=[OutputDimension("tracer", len(names)),
                        OutputDimension("bin", len(bins) - 1)],
            static={"tracer_name": names, "bin_lower": bins[:-1], "bin_upper": bins[1:]})

    def _tag_values(self, view: ParticleView) -> np.ndarray:
        """The tag field of every particle of the view, checked to be a scalar integer."""
        name = self.config.tag.field
        values = particle_field(view, name, f"{self.where}.tag.field")
        if not np.issubdtype(values.dtype, np.integer):
            raise StudyError(f"{self.where}.tag.field: the per-particle field {name!r} "
                             f"holds {values.dtype} values; a tag is an integer field")
        return values

    def _tracers(self, view: ParticleView, sel: np.ndarray) -> np.ndarray:
        """Tracer index per selected particle (-1: none)."""
        c = self.config
        if c.tag is not None:
            values = self._tag_values(view)[sel]
            tracer = np.full(len(values), -1, dtype=np.int64)
            for k, value in enumerate(c.tag.values):
                tracer[values == value] = k
            return tracer
        if c.inserted is not None:
            if view.inserted_at is None:
                raise ValueError("tracer_timeline.inserted: the state analysed carries no "
                                 "insertion times; use layers or materials")
            edges = np.asarray(c.inserted, dtype=np.float64)
            k = np.searchsorted(edges, np.asarray(view.inserted_at)[sel], side="right") - 1
            return np.where((k >= 0) & (k < len(edges) - 1), k, -1)
        if c.layers is None:
            mats = material_indices(c, view.material_names, self.where)
            mats = np.arange(len(view.material_names)) if mats is None else mats
            lookup = np.full(len(view.material_names), -1, dtype=np.int64)
            lookup[mats] = np.arange(len(mats))
            return lookup[view.material[sel]]
        mem = self.memory
        ids = view.ids[sel]
        if not mem.seen:  # the first record tags the layers
            edges = np.asarray(c.layers, dtype=np.float64)
            k = np.searchsorted(edges, view.position[sel, 2], side="right") - 1
            tracer = np.where((k >= 0) & (k < len(edges) - 1), k, -1)
            mem.store(view.time, ids, tracer=tracer)
            return tracer
        known, row = mem.lookup(ids)
        tracer = np.where(known, mem.values["tracer"][row] if len(mem.ids) else -1.0, -1.0)
        return tracer.astype(np.int64)

    def compute(self, view: ParticleView) -> dict[str, Any]:
        c = self.config
        sel = self.select(view)
        tracer = self._tracers(view, sel)
        pos = view.position[sel]
        n_tracers = len(self._tracer_names(view))
        bins = np.asarray(c.bins, dtype=np.float64)
        n_bins = len(bins) - 1
        lateral = pos @ np.asarray(c.axis, dtype=np.float64)
        k = np.searchsorted(bins, lateral, side="right") - 1
        keep = (tracer >= 0) & (k >= 0) & (k < n_bins) & c.section.contains_centre(pos)
        cell = tracer[keep] * n_bins + k[keep]
        count = np.bincount(cell, minlength=n_tracers * n_bins).reshape(n_tracers, n_bins)
        height = np.bincount(cell, weights=pos[keep, 2],
                             minlength=n_tracers * n_bins).reshape(n_tracers, n_bins)
        with np.errstate(invalid="ignore", divide="ignore"):
            height = np.where(count > 0, height / count, math.nan)
        return {"height": height, "count": count.astype(np.int64)}
