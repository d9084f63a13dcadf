"""What the bed-flow analyses share: the gas, the flow axis, and the void fraction and
particle diameter of each cell of a box grid from exact sphere volumes.

Per cell ``c`` of volume ``V_c`` holding the solid volumes ``V_ic`` of spheres ``i``
(:func:`granflow_gas.porous_kernels.cell_solid_volumes`, weighted by the solid each sphere
stands for, as the void-fraction profile does):

    eps_c = 1 - sum_i w_i V_ic / V_c                                   void fraction [1]
    d_c = sum_i w_i V_ic / sum_i (w_i V_ic / d_i)                      Sauter diameter [m]

(``d_c`` is the bed's Sauter diameter where the cell holds no solid, so that every cell
has a finite one.)
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from granflow.interfaces import PluginConfig
from granflow.plugin.fields import Positive
from granflow_analyses.solid_volume import weights_of_volumes
from granflow_analyses.volumes import GAUSS_T, GAUSS_W

from .porous_kernels import cell_solid_volumes

AXES = {"x": 0, "y": 1, "z": 2}


class Gas(PluginConfig):
    """The gas: constant density and viscosity (air at 20 degC and 1 atm: 1.204 kg/m^3,
    1.81e-5 Pa s)."""

    density: Positive = Field(1.204, description="gas density [kg/m^3], > 0")
    viscosity: Positive = Field(1.81e-5, description="dynamic viscosity [Pa s], > 0")


# config fields of the gas-flow analyses on a box (porous_bed_flow, pore_flow)

#: the flow axis (default it to "z")
FlowAxis = Annotated[Literal["x", "y", "z"], Field(
    description="flow axis: the gas enters at the region's low face along it")]
#: the superficial gas velocity at the inlet
InletVelocity = Annotated[Positive, Field(
    description="gas flow per bed area at the inlet [m/s], > 0")]
#: the gas, air unless given
GasProperties = Annotated[Gas, Field(default_factory=Gas,
                                     description="gas density [kg/m^3] and viscosity [Pa s]")]


def cell_fields(position: np.ndarray, radius: np.ndarray, lower: np.ndarray,
                spacing: np.ndarray, shape: tuple[int, int, int],
                volume: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Void fraction [1] and Sauter diameter [m] per cell (arrays of ``shape``)."""
    position = np.ascontiguousarray(position, dtype=np.float64).reshape(-1, 3)
    radius = np.ascontiguousarray(radius, dtype=np.float64).reshape(-1)
    weight = weights_of_volumes(radius, volume)
    solid, over_d = cell_solid_volumes(position, radius, np.ascontiguousarray(weight),
                                       np.asarray(lower, dtype=np.float64),
                                       np.asarray(spacing, dtype=np.float64),
                                       np.asarray(shape, dtype=np.int64), GAUSS_T, GAUSS_W)
    cell_volume = float(np.prod(spacing))
    void = 1.0 - solid / cell_volume
    total = solid.sum()
    bed_d = float(total / over_d.sum()) if total > 0 else math.nan
    with np.errstate(divide="ignore", invalid="ignore"):
        diameter = np.where(over_d > 0, solid / over_d, bed_d)
    return void, diameter


def grid_shape(lower: np.ndarray, upper: np.ndarray, spacing: float, where: str
               ) -> tuple[int, int, int]:
    """Cells per axis of a box cut into cubes of side ``spacing``; the box's sides must be
    whole multiples of it (within 1e-6 of a cell)."""
    extent = np.asarray(upper, dtype=np.float64) - np.asarray(lower, dtype=np.float64)
    counts = np.rint(extent / spacing).astype(np.int64)
    bad = np.abs(counts * spacing - extent) > 1e-6 * spacing
    if np.any(bad) or np.any(counts < 1):
        axis = "xyz"[int(np.flatnonzero(bad | (counts < 1))[0])]
        raise ValueError(f"{where}: the region's {axis} extent {extent['xyz'.index(axis)]} "
                         f"m is not a whole number of cells of {spacing} m; choose a cell "
                         f"size that divides every side of the region")
    return int(counts[0]), int(counts[1]), int(counts[2])
