"""Analyses of the gas (they read the live fluid solver's grid, so they run during a run,
not on a written trajectory; the grid's fields are written at every frame anyway).

* ``gas_pressure_drop``: the gas pressure at planes across an axis (the mean over the
  open cells of the plane, interpolated linearly between cell centres) and the drop from
  each plane to the next [Pa];
* ``gas_layer_velocity``: per layer of cells across an axis, the superficial velocity (the
  gas flux per open area, from the cells' face fluxes) [m/s], the mean interstitial
  velocity (that over the layer's mean void fraction) [m/s] and the mean void fraction
  [1]: in a bed, the bed-averaged gas velocity per layer.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import Field

from granflow.fields.grid import AXES
from granflow.interfaces import (
    Analysis,
    AnalysisConfig,
    OutputDeclaration,
    OutputDimension,
    OutputVariable,
    ParticleView,
)


def _grid_of(sim: Any, what: str) -> Any:
    solver = getattr(sim, "fluid_solver", None)
    grid = getattr(solver, "grid", None)
    if grid is None or "pressure" not in grid.fields \
            or "superficial_velocity" not in grid.fields:
        raise ValueError(f"{what} needs a gas solver with a grid, a pressure and a gas "
                         f"velocity field (gas: {{type: unresolved, ...}})")
    return grid


def layer_means(grid: Any, axis: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per layer across ``axis``: the open volume summed [m^3], the gas volume
    ``sum(eps V)`` [m^3] and the flux volume ``sum(eps u V)`` (3 components) [m^4/s]."""
    others = tuple(a for a in range(3) if a != axis)
    open_volume = grid.open_fraction * grid.cell_volume
    eps_v = grid["void_fraction"] * open_volume
    flux = open_volume[..., None] * grid["superficial_velocity"]
    return (open_volume.sum(axis=others), eps_v.sum(axis=others),
            flux.sum(axis=others))


class GasPressureDrop(Analysis):
    summary = "gas pressure at planes across an axis, and the drop between them"
    needs = frozenset({"simulation"})

    class Config(AnalysisConfig):
        type: Literal["gas_pressure_drop"] = "gas_pressure_drop"
        axis: Literal["x", "y", "z"] = Field("z", description="the axis the planes cross")
        positions: list[float] = Field(min_length=2, description="plane positions along "
                                       "the axis, in increasing order [m]")

    def attach(self, sim: Any) -> None:
        grid = _grid_of(sim, "gas_pressure_drop")
        a = AXES.index(self.config.axis)
        pos = self.config.positions
        if any(q <= p for p, q in zip(pos, pos[1:], strict=False)):
            raise ValueError(f"positions: {pos} must increase")
        c = grid.centres(a)
        if pos[0] < c[0] or pos[-1] > c[-1]:
            raise ValueError(f"positions: {pos} must lie between the first and last cell "
                             f"centres along {self.config.axis}, [{c[0]:.6g}, {c[-1]:.6g}] m")

    def declare(self, view: ParticleView) -> OutputDeclaration:
        k = len(self.config.positions)
        return OutputDeclaration(
            variables=[
                OutputVariable("plane_position", ("planes",), "m", "position of the plane"),
                OutputVariable("pressure", ("time", "planes"), "Pa",
                               "mean gas pressure over the open cells of the plane"),
                OutputVariable("pressure_drop", ("time", "gaps"), "Pa",
                               "pressure of a plane less that of the next one")],
            dimensions=[OutputDimension("planes", k), OutputDimension("gaps", k - 1)],
            static={"plane_position": np.asarray(self.config.positions)})

    def compute(self, view: ParticleView) -> dict[str, Any]:
        grid = _grid_of(view.sim, "gas_pressure_drop")
        a = AXES.index(self.config.axis)
        others = tuple(b for b in range(3) if b != a)
        area = grid.open_fraction.sum(axis=others)
        weighted = (grid["pressure"] * grid.open_fraction).sum(axis=others)
        layer = np.where(area > 0, weighted / np.where(area > 0, area, 1.0), np.nan)
        p = np.interp(self.config.positions, grid.centres(a), layer)
        return {"pressure": p, "pressure_drop": p[:-1] - p[1:]}


class GasLayerVelocity(Analysis):
    summary = "mean gas velocity and void fraction per layer of cells across an axis"
    needs = frozenset({"simulation"})

    class Config(AnalysisConfig):
        type: Literal["gas_layer_velocity"] = "gas_layer_velocity"
        axis: Literal["x", "y", "z"] = Field("z", description="the axis the layers cross")

    def attach(self, sim: Any) -> None:
        _grid_of(sim, "gas_layer_velocity")

    def declare(self, view: ParticleView) -> OutputDeclaration:
        grid = _grid_of(view.sim, "gas_layer_velocity")
        a = AXES.index(self.config.axis)
        return OutputDeclaration(
            variables=[
                OutputVariable("layer_position", ("layers",), "m", "centre of the layer"),
                OutputVariable("interstitial_velocity", ("time", "layers", "spatial"),
                               "m s-1", "superficial velocity over the mean void fraction"),
                OutputVariable("superficial_velocity", ("time", "layers", "spatial"),
                               "m s-1", "gas flux per open area of the layer"),
                OutputVariable("void_fraction", ("time", "layers"), "1",
                               "mean void fraction of the layer's open volume")],
            dimensions=[OutputDimension("layers", grid.shape[a])],
            static={"layer_position": grid.centres(a)})

    def compute(self, view: ParticleView) -> dict[str, Any]:
        grid = _grid_of(view.sim, "gas_layer_velocity")
        open_v, eps_v, flux = layer_means(grid, AXES.index(self.config.axis))
        safe_open = np.where(open_v > 0, open_v, 1.0)
        safe_eps = np.where(eps_v > 0, eps_v, 1.0)
        closed = (open_v <= 0)[:, None]
        return {"interstitial_velocity": np.where(closed, np.nan, flux / safe_eps[:, None]),
                "superficial_velocity": np.where(closed, np.nan, flux / safe_open[:, None]),
                "void_fraction": np.where(open_v > 0, eps_v / safe_open, np.nan)}
