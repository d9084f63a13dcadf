"""The ``porous_bed_flow`` analysis: the pressure drop the bed gives to a gas blown
through it, from the volume-averaged Darcy-Forchheimer / Ergun equation::

    analyses:
      - type: porous_bed_flow
        region: {lower: [0.0, 0.0, 0.0], upper: [0.1, 0.1, 0.3]}   # the gas domain [m]
        cells: [10, 10, 30]             # cells per axis
        axis: z                         # flow along +z: inlet at the low face
        superficial_velocity: 0.5       # at the inlet [m/s]
        gas: {density: 1.204, viscosity: 1.81e-5}
        recompute_above: 0.001          # skip the solve while no cell's void fraction
                                        # moved more than this since the last solve
        when: {kind: every, interval: 0.1}

On every state its ``when`` selects, the void fraction and Sauter diameter of each cell
come from exact sphere volumes (:mod:`granflow_gas.porous_grid`) and the steady pressure
equation is solved (:mod:`granflow_gas.porous_solver`, equations and boundary conditions
there). The record (group ``name``, default ``porous_bed_flow``):

* ``pressure_drop`` [Pa]: mean pressure at the inlet face minus that at the outlet face;
* ``ergun_pressure_drop`` [Pa]: Ergun's equation for the region's length with its mean void
  fraction and Sauter diameter (what a uniform bed would give);
* ``superficial_velocity`` [m/s], ``mean_void_fraction`` [1], ``sauter_diameter`` [m];
* ``picard_iterations``, ``residual`` (relative, of the nonlinear equations),
  ``mass_error`` (largest net outflow of a cell over the inlet flow), ``recomputed`` (1
  when the bed was solved, 0 when it had not changed enough and the last solution stands);
* per layer along the flow axis (dimension ``layer``, heights ``layer_center``): the mean
  ``layer_pressure`` [Pa] and ``layer_void_fraction`` [1].

A bed with no open path from inlet to outlet (cells of void fraction 0 across it) records
an infinite ``pressure_drop`` and NaN residual and mass error. The gas sees the spheres
inside the region only. It reads positions, radii, masses and
materials, so it runs on a written trajectory too (``granflow analyse``).
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import Field

from granflow.geometry.regions import BoxRegion
from granflow.interfaces import (
    Analysis,
    AnalysisConfig,
    OutputDeclaration,
    OutputDimension,
    OutputVariable,
    ParticleView,
)
from granflow.plugin.fields import NonNegative, Positive, PositiveInt
from granflow_analyses.solid_volume import SolidVolumeRule, particle_solid_volume

from .porous_grid import AXES, FlowAxis, GasProperties, InletVelocity, cell_fields


class PorousBedFlow(Analysis):
    summary = "pressure drop of steady gas flow through the bed (Darcy-Forchheimer, Ergun)"

    class Config(AnalysisConfig):
        type: Literal["porous_bed_flow"] = "porous_bed_flow"
        region: BoxRegion = Field(description="the gas domain, a box: lower, upper [m] "
                                  "(shape: box may be left out)")
        cells: tuple[PositiveInt, PositiveInt, PositiveInt] = Field(
            description="cells along x, y, z [1], each >= 1")
        axis: FlowAxis = "z"
        superficial_velocity: InletVelocity
        gas: GasProperties
        ergun_viscous: Positive = Field(150.0, description="Ergun's viscous constant [1] "
                                        "(Macdonald et al.: 180)")
        ergun_inertial: Positive = Field(1.75, description="Ergun's inertial constant [1] "
                                         "(Macdonald et al.: 1.8)")
        volume: SolidVolumeRule = "mass"
        recompute_above: NonNegative = Field(
            0.0, description="solve again only when some cell's void fraction moved more "
            "than this since the last solve [1]; 0: whenever the bed moved at all")
        tolerance: Positive = Field(1e-8, description="relative residual of the nonlinear "
                                    "equations the Picard iteration stops at [1]")

    def __init__(self, config: Config) -> None:
        super().__init__(config)
        lo, hi = config.region.bounds()
        self.lower = lo
        self.shape = tuple(int(c) for c in config.cells)
        self.spacing = (hi - lo) / np.array(self.shape)
        self.axis = AXES[config.axis]
        # scipy.sparse, pyamg: imported by the analysis that uses them, not at start-up
        from .porous_solver import PorousSolver
        self.solver = PorousSolver(self.spacing, self.axis, tolerance=config.tolerance)
        self._last_void: np.ndarray | None = None
        self._last_record: dict[str, Any] | None = None

    def declare(self, view: ParticleView) -> OutputDeclaration:
        n_layers = self.shape[self.axis]
        lo = self.lower[self.axis]
        h = self.spacing[self.axis]
        t, tl = ("time",), ("time", "layer")
        variables = [
            OutputVariable("layer_center", ("layer",), "m",
                           f"{self.config.axis} of the layer's centre"),
            OutputVariable("pressure_drop", t, "Pa", "inlet minus outlet pressure"),
            OutputVariable("ergun_pressure_drop", t, "Pa",
                           "Ergun pressure drop of a uniform bed of the region's mean void "
                           "fraction and Sauter diameter"),
            OutputVariable("superficial_velocity", t, "m s-1",
                           "gas flow per bed area at the inlet"),
            OutputVariable("mean_void_fraction", t, "1", "void fraction of the region"),
            OutputVariable("sauter_diameter", t, "m", "Sauter mean diameter of the solid "
                           "in the region"),
            OutputVariable("picard_iterations", t, "1", "Picard iterations of the solve",
                           "i8"),
            OutputVariable("residual", t, "1",
                           "relative residual of the nonlinear pressure equations"),
            OutputVariable("mass_error", t, "1",
                           "largest net outflow of a cell over the inlet flow"),
            OutputVariable("recomputed", t, "1",
                           "1: solved on this state; 0: the last solution stands", "i1"),
            OutputVariable("layer_pressure", tl, "Pa",
                           "mean pressure of the layer's cells"),
            OutputVariable("layer_void_fraction", tl, "1", "void fraction of the layer"),
        ]
        return OutputDeclaration(
            variables=variables, dimensions=[OutputDimension("layer", n_layers)],
            static={"layer_center": lo + h * (np.arange(n_layers) + 0.5)})

    def fields(self, view: ParticleView) -> tuple[np.ndarray, np.ndarray]:
        """Void fraction and Sauter diameter per cell of this state."""
        volume = particle_solid_volume(view, self.config.volume)
        return cell_fields(view.position, view.radius, self.lower, self.spacing,
                           self.shape, volume)

    def compute(self, view: ParticleView) -> dict[str, Any]:
        from .pore_stokes import layer_mean_pressure
        from .porous_solver import ImpermeableBedError, ergun_pressure_drop

        void, diameter = self.fields(view)
        if (self._last_void is not None and self._last_record is not None
                and float(np.abs(void - self._last_void).max())
                <= self.config.recompute_above
                and (self.config.recompute_above > 0
                     or np.array_equal(void, self._last_void))):
            return dict(self._last_record, recomputed=0)
        cfg = self.config
        try:
            res = self.solver.solve(void, diameter, cfg.superficial_velocity,
                                    cfg.gas.density, cfg.gas.viscosity, cfg.ergun_viscous,
                                    cfg.ergun_inertial)
        except ImpermeableBedError:
            res = None      # no open path: no flow, an infinite pressure drop
        other = tuple(a for a in range(3) if a != self.axis)
        mean_void = float(void.mean())
        solid = 1.0 - void
        # the region's Sauter diameter: solid volume over the sum of solid volume / d
        with np.errstate(invalid="ignore", divide="ignore"):
            d32 = float(solid.sum() / (solid / diameter).sum())
        length = self.spacing[self.axis] * self.shape[self.axis]
        ergun = (ergun_pressure_drop(length, mean_void, d32, cfg.superficial_velocity,
                                     cfg.gas.density, cfg.gas.viscosity, cfg.ergun_viscous,
                                     cfg.ergun_inertial) if solid.sum() > 0 else 0.0)
        if res is None:
            solved = {"pressure_drop": np.inf, "picard_iterations": 0, "residual": np.nan,
                      "mass_error": np.nan,
                      "layer_pressure": np.full(self.shape[self.axis], np.nan)}
        else:
            pressure = np.transpose(res.pressure, self.solver.order)   # flow axis last
            solved = {"pressure_drop": res.pressure_drop,
                      "picard_iterations": res.picard_iterations,
                      "residual": res.residual, "mass_error": res.mass_error,
                      "layer_pressure": layer_mean_pressure(np.nan_to_num(pressure),
                                                            np.isfinite(pressure))}
        record = {
            **solved, "ergun_pressure_drop": ergun,
            "superficial_velocity": cfg.superficial_velocity,
            "mean_void_fraction": mean_void, "sauter_diameter": d32,
            "recomputed": 1,
            "layer_void_fraction": void.mean(axis=other),
        }
        self._last_void = void
        self._last_record = record
        return record
