"""Size-class fractions in regions and in the outflow (the silo's fines: in the silo, at
its bottom and in what leaves it)::

    analyses:
      - type: size_fraction
        classes: [0.004, 0.008, 0.016]     # diameter edges [m]: classes [4, 8) and [8, 16) mm
        regions:
          silo: {shape: box, lower: [0, 0, 0], upper: [0.3, 0.3, 0.6]}
          bottom: {shape: box, lower: [0, 0, 0], upper: [0.3, 0.3, 0.05]}
        outflow_from: {shape: box, lower: [0, 0, -0.05], upper: [0.3, 0.3, 0.05]}

Size class ``c`` holds the selected particles (:mod:`.tracking`: by material, size and
id) of diameter ``D_c <= 2 r < D_{c+1}`` (``classes`` are the edges ``D_0 < D_1 < ...``;
they need not cover every particle).

* In region ``R``: ``mass`` ``M_{R,c}`` [kg], the mass of class ``c`` among the selected
  particles whose centre is inside, and ``mass_fraction`` ``M_{R,c} / M_R`` [1] with
  ``M_R`` the mass of *every* selected particle inside (so a class's fraction is its share
  of the region's contents; NaN when the region holds none).
* In the outflow: the particles of the previous record of this analysis that are absent
  now -- removed, through an outlet or otherwise; with ``outflow_from`` only those last
  seen with their centre inside that region (the outlet's neighbourhood) --, per time
  window between two records: ``outflow_mass`` [kg] per class and
  ``outflow_mass_fraction`` [1] of the window's whole outflow mass (NaN when nothing left
  in the window), and ``outflow_mass_total`` [kg], per class since the first record.
  The first record has no window (zero). Particles inserted and removed between two
  records are not seen (see :mod:`.tracking`); a record every output frame suits an
  outlet that removes particles as they fall through.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
from pydantic import Field, field_validator

from granflow.geometry.regions import Region
from granflow.interfaces import (
    Analysis,
    OutputDeclaration,
    OutputDimension,
    OutputVariable,
    ParticleView,
)
from granflow.plugin.fields import Positive

from .tracking import Memory, Remembering, Selecting, SelectionConfig


class SizeFraction(Selecting, Remembering, Analysis):
    summary = "mass fraction per size class in regions and in the outflow"

    class Config(SelectionConfig):
        type: Literal["size_fraction"] = "size_fraction"
        classes: list[Positive] = Field(min_length=2, description="diameter edges of the "
                                        "size classes [m], increasing")
        regions: dict[str, Region] = Field(default_factory=dict, description="regions "
                                           "measured, by name [m]")
        outflow: bool = Field(True, description="also measure the outflow (particles "
                              "removed since the previous record)")
        outflow_from: Region | None = Field(None, description="the outflow counts only the "
                                            "particles last seen inside this region "
                                            "(default: every removed particle)")

        @field_validator("classes")
        @classmethod
        def _increasing(cls, edges: list[float]) -> list[float]:
            for k in range(1, len(edges)):
                if not edges[k] > edges[k - 1]:
                    raise ValueError(f"classes[{k}] = {edges[k]} m is not > classes[{k - 1}]"
                                     f" = {edges[k - 1]} m; give increasing diameter edges")
            return edges

    def __init__(self, config: Config) -> None:
        super().__init__(config)
        if not config.regions and not config.outflow:
            raise ValueError("size_fraction: give regions, or leave outflow on")
        self.memory = Memory(("size_class", "mass", "watched"))

    def _classes(self, radius: np.ndarray) -> np.ndarray:
        """Class index per particle; -1 outside every class."""
        edges = np.asarray(self.config.classes)
        k = np.searchsorted(edges, 2.0 * np.asarray(radius), side="right") - 1
        return np.where((k >= 0) & (k < len(edges) - 1), k, -1)

    def declare(self, view: ParticleView) -> OutputDeclaration:
        self.check_selection(view)
        c = self.config
        n_classes = len(c.classes) - 1
        dims = [OutputDimension("size_class", n_classes)]
        static: dict[str, Any] = {"diameter_lower": list(c.classes[:-1]),
                                  "diameter_upper": list(c.classes[1:])}
        variables = [
            OutputVariable("diameter_lower", ("size_class",), "m", "smallest diameter of "
                           "the class (included)"),
            OutputVariable("diameter_upper", ("size_class",), "m", "diameter bound of the "
                           "class (excluded)")]
        if c.regions:
            trc = ("time", "region", "size_class")
            dims.append(OutputDimension("region", len(c.regions)))
            static["region_name"] = list(c.regions)
            variables += [
                OutputVariable("region_name", ("region",), "1", "region name", "str"),
                OutputVariable("mass", trc, "kg", "mass of the class inside the region"),
                OutputVariable("mass_fraction", trc, "1", "mass of the class over the mass "
                               "of every selected particle inside the region")]
        if c.outflow:
            tc = ("time", "size_class")
            variables += [
                OutputVariable("outflow_mass", tc, "kg", "mass of the class removed since "
                               "the previous record"),
                OutputVariable("outflow_mass_fraction", tc, "1", "outflow mass of the class "
                               "over the whole outflow mass since the previous record"),
                OutputVariable("outflow_mass_total", tc, "kg", "mass of the class removed "
                               "since the first record")]
        return OutputDeclaration(variables=variables, dimensions=dims, static=static)

    def compute(self, view: ParticleView) -> dict[str, Any]:
        c = self.config
        n_classes = len(c.classes) - 1
        sel = self.select(view)
        ids, pos, mass = view.ids[sel], view.position[sel], view.mass[sel]
        size_class = self._classes(view.radius[sel])
        in_class = size_class >= 0
        out: dict[str, Any] = {}
        if c.regions:
            region_mass = np.zeros((len(c.regions), n_classes))
            fraction = np.full((len(c.regions), n_classes), math.nan)
            for k, region in enumerate(c.regions.values()):
                inside = region.contains_centre(pos)
                total = float(mass[inside].sum())
                take = inside & in_class
                region_mass[k] = np.bincount(size_class[take], weights=mass[take],
                                             minlength=n_classes)
                if total > 0.0:
                    fraction[k] = region_mass[k] / total
            out["mass"], out["mass_fraction"] = region_mass, fraction
        if c.outflow:
            mem = self.memory
            gone = mem.gone(ids) & (mem.values["watched"] == 1.0)
            gone_class = mem.values["size_class"][gone].astype(np.int64)
            gone_mass = mem.values["mass"][gone]
            counted = gone_class >= 0
            window = np.bincount(gone_class[counted], weights=gone_mass[counted],
                                 minlength=n_classes)
            whole = float(gone_mass.sum())
            total = self.total("outflow", (n_classes,))
            total += window
            out["outflow_mass"] = window
            out["outflow_mass_fraction"] = (window / whole if whole > 0.0
                                            else np.full(n_classes, math.nan))
            out["outflow_mass_total"] = total.copy()
            watched = (c.outflow_from.contains_centre(pos) if c.outflow_from is not None
                       else np.ones(len(ids), dtype=bool))
            mem.store(view.time, ids, size_class=size_class, mass=mass,
                      watched=watched.astype(np.float64))
        return out
