"""The simplest fluid solver: a prescribed gas (``gas: {type: prescribed, ...}``).

The gas has a given interstitial velocity, density and viscosity and a given pressure
gradient (default: hydrostatic, ``grad p = rho g``: still gas). Its void fraction is a
given number, or is mapped from the particles on a grid (``grid:``) at every coupling
step. The gas does not respond to the particles (one-way coupling); with a grid, the
momentum the particles give the gas is still deposited on the grid (``momentum_exchange``,
per unit volume), so that it can be looked at and checked. Enough for a single sphere
settling in still gas, a bed in a uniform up-flow of known pressure gradient, or a
frozen-gas test of a drag law.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import Field

from granflow.interfaces import FluidSolver, GasAtParticles, OutputDeclaration, PluginConfig
from granflow.plugin.fields import Positive, PositiveInt, Vec3

from .grid_config import GridConfig, build_grid, void_fraction_at_particles


class PrescribedGas(FluidSolver):
    """A gas of given velocity, properties and pressure gradient (one-way coupling)."""

    class Config(PluginConfig):
        type: Literal["prescribed"] = "prescribed"
        density: Positive = Field(description="gas density [kg/m^3], > 0")
        viscosity: Positive = Field(description="gas dynamic viscosity [Pa s], > 0")
        velocity: Vec3 = Field((0.0, 0.0, 0.0),
                               description="interstitial gas velocity [m/s]")
        pressure_gradient: Vec3 | None = Field(
            None, description="gas pressure gradient [Pa/m]; default: hydrostatic, "
            "density x gravity (still gas)")
        model: Literal["A", "B"] = Field(
            "A", description="A: the particle feels F_d - V grad p; B: F_d / eps plus "
            "buoyancy (see granflow.engine.drag)")
        void_fraction: float = Field(
            1.0, gt=0.0, le=1.0, description="void fraction at every particle [1], in "
            "(0, 1], when no grid is given")
        grid: GridConfig | None = Field(
            None, description="map the void fraction from the particles on this grid "
            "(instead of void_fraction)")
        coupling_interval: PositiveInt = Field(
            1, description="steps from one evaluation of the drag to the next (held in "
            "between) [steps]")

    summary = "gas of given velocity and pressure gradient, void fraction given or mapped"

    def __init__(self, config: Config) -> None:
        super().__init__(config)
        self.coupling_interval = config.coupling_interval
        self.viscosity = config.viscosity
        self.grid = None
        self.mapping = None

    def attach(self, sim: Any) -> None:
        cfg = self.config
        if cfg.grid is not None:
            if "void_fraction" in cfg.model_fields_set:
                raise ValueError("void_fraction: give a void fraction or a grid to map it "
                                 "from the particles, not both")
            self.grid, self.mapping = build_grid(cfg.grid, sim)
            self.grid.register_field("void_fraction", 0, "1", "gas void fraction of the "
                                     "cell", default=1.0)
            self.grid.register_field("momentum_exchange", 3, "N m-3",
                                     "force per unit volume the particles exert on the gas "
                                     "(minus the fluid force on them, mapped)")
        self.pressure_gradient = np.asarray(
            cfg.pressure_gradient if cfg.pressure_gradient is not None
            else cfg.density * sim.gravity, np.float64)

    def gas_at_particles(self, sim: Any) -> GasAtParticles:
        n = sim.state.n
        if self.grid is not None:
            eps = void_fraction_at_particles(self.grid, self.mapping, sim)
        else:
            eps = np.full(n, self.config.void_fraction)
        return GasAtParticles(
            void_fraction=eps,
            velocity=np.broadcast_to(np.asarray(self.config.velocity, np.float64), (n, 3)),
            pressure_gradient=np.broadcast_to(self.pressure_gradient, (n, 3)),
            density=self.config.density, viscosity=self.config.viscosity,
            model=self.config.model)

    def take_particle_forces(self, sim: Any, force: np.ndarray) -> None:
        if self.grid is None:
            return
        sink = self.grid.flat("momentum_exchange")
        sink[...] = 0.0
        self.mapping.deposit(sim.state.n, -force, sink)
        sink /= self.grid.cell_volume

    # ---------------------------------------------------------------- output, restart
    def output_variables(self, sim: Any) -> OutputDeclaration | None:
        return None if self.grid is None else self.grid.output_declaration("gas")

    def frame_output(self, sim: Any) -> dict[str, Any]:
        return {} if self.grid is None else self.grid.frame_values("gas")

    def state_arrays(self) -> dict[str, np.ndarray]:
        return {} if self.grid is None else self.grid.state_arrays()

    def load_state_arrays(self, data: dict[str, np.ndarray]) -> None:
        if self.grid is not None:
            self.grid.load_state_arrays(data)
