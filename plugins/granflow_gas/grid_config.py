"""The ``grid:`` entry of a fluid solver: the cells the gas lives on and how particles
map onto them (:mod:`granflow.fields.grid`, :mod:`granflow.fields.mapping`)."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from granflow.fields.grid import AXES, CellGrid
from granflow.fields.mapping import ParticleMapping
from granflow.plugin.fields import Positive, PositiveInt, Vec3


class GridConfig(BaseModel):
    """A uniform Cartesian grid of the gas."""

    model_config = ConfigDict(extra="forbid")

    lower: Vec3 = Field(description="lower corner of the grid [m]")
    upper: Vec3 = Field(description="upper corner of the grid [m]")
    cells: tuple[PositiveInt, PositiveInt, PositiveInt] = Field(
        description="number of cells along x, y, z")
    mapping: Literal["centroid", "divided", "smoothed"] = Field(
        "divided", description="how particles map to cells: centroid (cells >= 3 "
        "diameters), divided (the part of each sphere in each cell; cells >= 1 diameter), "
        "smoothed (divided, then diffused over smoothing_length; for cells of 1.5-3 "
        "diameters)")
    smoothing_length: Positive | None = Field(
        None, description="smoothed mapping: standard deviation of the equivalent "
        "Gaussian kernel [m], e.g. 3 particle diameters")
    min_void_fraction: float = Field(
        0.05, gt=0.0, lt=1.0, description="floor of a cell's void fraction [1], in (0, 1) "
        "(cells packed beyond it are counted as clipped)")

    @model_validator(mode="after")
    def _box(self) -> GridConfig:
        for a, axis in enumerate(AXES):
            if not self.upper[a] > self.lower[a]:
                raise ValueError(f"upper.{axis} {self.upper[a]!r} must be above lower.{axis} "
                                 f"{self.lower[a]!r}")
        if self.mapping == "smoothed" and self.smoothing_length is None:
            raise ValueError("smoothing_length: the smoothed mapping needs one [m] (e.g. 3 "
                             "particle diameters)")
        return self


def build_grid(config: GridConfig, sim: Any) -> tuple[CellGrid, ParticleMapping]:
    """The grid cut by the study's walls and periodic faces, and its mapping, checked
    against the largest particle present or planned."""
    grid = CellGrid(config.lower, config.upper, config.cells)
    grid.check_periodic(getattr(sim.study, "periodic", None))
    grid.cut_by_walls(sim.walls)
    mapping = ParticleMapping(grid, config.mapping, config.smoothing_length or 0.0,
                              config.min_void_fraction)
    st = sim.state
    radii = [float(st.radius[: st.n].max())] if st.n else []
    radii += [p.max_radius for p in sim.planned]
    if radii:
        mapping.check_cell_size(2.0 * max(radii))
    return grid, mapping


def void_fraction_at_particles(grid: CellGrid, mapping: ParticleMapping,
                               sim: Any) -> np.ndarray:
    """Map the live particles, store the cells' void fraction in the grid field
    ``void_fraction`` and return it at each particle (the weighted mean of its cells)."""
    st = sim.state
    n = st.n
    mapping.update(n, st.position, st.radius)
    grid["void_fraction"][...] = mapping.void_fraction(n, st.radius)
    return mapping.gather(n, grid.flat("void_fraction"))[:, 0]
