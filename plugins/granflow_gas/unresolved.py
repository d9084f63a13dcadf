"""Unresolved CFD-DEM: the transient volume-averaged gas on a staggered grid
(``gas: {type: unresolved, ...}``), coupled to the particles every ``coupling_interval``
DEM steps.

A coupling step (the force pass of every ``coupling_interval``-th DEM step, the first at
t = 0):

1. the particles are mapped on the grid (:mod:`granflow.fields.mapping`): the cells' new
   void fraction, each particle's void fraction and the gas velocity at it;
2. each particle's drag coefficient ``K`` (drag = ``K (u - v)``) is evaluated with the
   study's drag law at the present slip (:func:`granflow.engine.drag.drag_coefficients`,
   Model A or B); with two-way coupling ``K`` and ``K v`` are deposited on the cells with
   the mapping's weights;
3. the gas advances by the CFD step ``coupling_interval x dt`` with the drag implicit
   (:mod:`granflow_gas.staggered`: one pressure equation, solved by conjugate gradients
   with a kept preconditioner, :mod:`granflow_gas.pressure_solver`);
4. the particles get ``K (u_new - v)`` (plus the model's pressure-gradient or buoyancy
   term), applied by the kernel's drag stage and *held* over the next
   ``coupling_interval`` DEM steps; the gas lost exactly that drag (the same ``K``, the
   same weights).

The CFD step follows Yang and Ding's rule (seed 003): at most 100 DEM steps and at most
half a cell's transit time at the inlet's interstitial speed; the run reports it with the
time step and warns above it.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from granflow.engine.drag import drag_coefficients
from granflow.engine.drag_kernels import slip_speeds
from granflow.engine.guard import InstabilityError
from granflow.fields.grid import AXES
from granflow.interfaces import FluidSolver, GasAtParticles, OutputDeclaration, PluginConfig
from granflow.plugin.fields import Finite, Positive, PositiveInt, Vec2, Vec3

from .grid_config import GridConfig, build_grid
from .staggered import FaceBoundary, StaggeredGas

FACES = tuple(f"{axis}_{side}" for axis in AXES for side in ("min", "max"))
#: Yang and Ding's largest CFD step in DEM steps
MAX_DEM_STEPS_PER_CFD_STEP = 100


class Patch(BaseModel):
    """A rectangle on a face of the grid, in the face's two other coordinates (for
    z_min: x and y) [m]."""

    model_config = ConfigDict(extra="forbid")
    lower: Vec2 = Field(description="lower corner in the face's two other coordinates [m]")
    upper: Vec2 = Field(description="upper corner in the face's two other coordinates [m]")


class Boundary(BaseModel):
    """What one face of the grid box is."""

    model_config = ConfigDict(extra="forbid")
    kind: Literal["wall", "inlet", "outlet"] = Field(
        description="wall: no flow; inlet: gas in at a given superficial velocity or mass "
        "flow; outlet: a given pressure")
    superficial_velocity: Positive | None = Field(
        None, description="inlet: superficial gas speed into the grid [m/s], > 0")
    mass_flow: Positive | None = Field(
        None, description="inlet: gas mass flow into the grid [kg/s], > 0 (instead of "
        "superficial_velocity)")
    pressure: Finite = Field(0.0, description="outlet: gas pressure there [Pa]")
    patch: Patch | None = Field(
        None, description="inlet: only the cells whose centres lie in this rectangle take "
        "gas in (a tuyere); the rest of the face is wall. Where walls close the cells "
        "next to the face, the gas enters each row at its first open cell")

    @model_validator(mode="after")
    def _inlet(self) -> Boundary:
        if self.kind == "inlet" and (self.superficial_velocity is None) == (
                self.mass_flow is None):
            raise ValueError("an inlet needs one of superficial_velocity [m/s] and "
                             "mass_flow [kg/s]")
        if self.kind != "inlet" and (self.superficial_velocity is not None
                                     or self.mass_flow is not None or self.patch is not None):
            raise ValueError(f"superficial_velocity, mass_flow and patch belong to an "
                             f"inlet, not a {self.kind}")
        return self


class UnresolvedGas(FluidSolver):
    """Transient volume-averaged incompressible gas, Model A or B, one- or two-way."""

    class Config(PluginConfig):
        type: Literal["unresolved"] = "unresolved"
        density: Positive = Field(description="gas density [kg/m^3], > 0")
        viscosity: Positive = Field(description="gas dynamic viscosity [Pa s], > 0")
        model: Literal["A", "B"] = Field(
            "A", description="A: -eps grad p in the gas, F_d - V grad p on a particle; B: "
            "-grad p in the gas, F_d / eps and buoyancy on a particle")
        grid: GridConfig = Field(description="the gas grid and the particle mapping")
        boundaries: dict[Literal["x_min", "x_max", "y_min", "y_max", "z_min", "z_max"],
                         Boundary] = Field(
            {}, description="faces of the grid box by name (x_min ... z_max); a face not "
            "given is a wall, a face on a periodic axis is periodic")
        two_way: bool = Field(True, description="the gas feels the particles' drag (false: "
                              "one-way, the particles only block it by their volume)")
        coupling_interval: PositiveInt = Field(
            50, description="DEM steps per CFD step; the drag is evaluated once per CFD "
            "step and held [steps]")
        initial_velocity: Vec3 = Field((0.0, 0.0, 0.0),
                                       description="interstitial gas velocity at t = 0 [m/s]")
        convection: Literal["none", "upwind", "van_leer"] = Field(
            "none", description="the gas's convection div(eps rho u u), explicit: none (a "
            "drag-dominated bed), upwind (first order) or van_leer (second order, "
            "bounded by van Leer's limiter); a free jet (a tuyere's raceway) needs it")
        viscous_stress: bool = Field(
            False, description="the gas's viscous stress div(eps mu grad u), explicit, "
            "with the gas viscosity")
        wall_slip: Literal["no_slip", "free_slip"] = Field(
            "no_slip", description="the viscous stress at the walls: no_slip (the gas at "
            "rest on a wall) or free_slip (no shear on a wall); needs viscous_stress")

        @model_validator(mode="after")
        def _wall_slip(self) -> UnresolvedGas.Config:
            if self.wall_slip != "no_slip" and not self.viscous_stress:
                raise ValueError(f"wall_slip: {self.wall_slip!r} sets the walls of the "
                                 f"viscous stress, which is off; set viscous_stress: true "
                                 f"or leave wall_slip out")
            return self

    summary = "transient volume-averaged gas, staggered grid, implicit drag (Model A / B)"

    def __init__(self, config: Config) -> None:
        super().__init__(config)
        self.coupling_interval = config.coupling_interval
        self.viscosity = config.viscosity
        self.started = False

    # ---------------------------------------------------------------- set-up
    def attach(self, sim: Any) -> None:
        cfg = self.config
        self.grid, self.mapping = build_grid(cfg.grid, sim)
        g = self.grid
        for name in cfg.boundaries:
            a = AXES.index(name[0])
            if g.periodic[a]:
                raise ValueError(f"boundaries.{name}: {name[0]} is periodic; a periodic "
                                 f"face takes no boundary")
        boundaries = [[self._boundary(f"{axis}_{side}", a) for side in ("min", "max")]
                      for a, axis in enumerate(AXES)]
        self.gas = StaggeredGas(g, cfg.density, cfg.viscosity, cfg.model,
                                np.asarray(sim.gravity, np.float64), boundaries,
                                convection=cfg.convection,
                                viscous_stress=cfg.viscous_stress,
                                free_slip=cfg.wall_slip == "free_slip")
        for a in range(3):
            self.gas.face_velocity[a][...] = cfg.initial_velocity[a]
        g.register_field("void_fraction", 0, "1", "gas void fraction of the cell",
                         default=1.0)
        g.register_field("gas_velocity", 3, "m s-1", "interstitial gas velocity at the "
                         "cell centre")
        g.register_field("superficial_velocity", 3, "m s-1", "gas flux per unit area at "
                         "the cell centre (the mean of its two faces' eps u)")
        g.register_field("pressure", 0, "Pa", "gas pressure (relative to the outlets')")
        g.register_field("momentum_exchange", 3, "N m-3",
                         "force per unit volume the particles exert on the gas")
        g["gas_velocity"][...] = self.gas.cell_velocity()
        self.report_time_step(sim)

    def _boundary(self, name: str, a: int) -> FaceBoundary:
        cfg = self.config.boundaries.get(name)
        g = self.grid
        if g.periodic[a]:
            return FaceBoundary("periodic")
        if cfg is None:
            return FaceBoundary("wall")
        if cfg.kind == "outlet":
            return FaceBoundary("outlet", pressure=cfg.pressure)
        if cfg.kind == "wall":
            return FaceBoundary("wall")
        others = [b for b in range(3) if b != a]
        centres = np.meshgrid(g.centres(others[0]), g.centres(others[1]), indexing="ij")
        mask = np.ones(centres[0].shape, bool)
        if cfg.patch is not None:
            for k in range(2):
                mask &= (centres[k] >= cfg.patch.lower[k]) & (centres[k] <= cfg.patch.upper[k])
        # the gas enters each row of cells at its first open cell from the face
        mask &= (g.open_fraction > 0.0).any(axis=a)
        if not mask.any():
            raise ValueError(f"boundaries.{name}: the inlet has no open cell (its patch "
                             f"covers no cell centre, or walls close every cell behind "
                             f"it)")
        face_area = g.spacing[others[0]] * g.spacing[others[1]]
        velocity = (cfg.superficial_velocity if cfg.superficial_velocity is not None
                    else cfg.mass_flow / (self.config.density * face_area * mask.sum()))
        return FaceBoundary("inlet", velocity=float(velocity), mask=mask)

    def report_time_step(self, sim: Any) -> None:
        """Yang and Ding's CFD step: at most 100 DEM steps and half a cell's transit at
        the inlet speed (through a bed of void fraction 0.4 the gas is 2.5 x faster)."""
        dt_cfd = self.coupling_interval * sim.dt
        speeds = [b.velocity for side in self.gas.boundaries for b in side
                  if b.kind == "inlet"]
        bound = MAX_DEM_STEPS_PER_CFD_STEP * sim.dt
        why = f"{MAX_DEM_STEPS_PER_CFD_STEP} DEM steps"
        if speeds:
            transit = 0.5 * float(self.grid.spacing.min()) / (max(speeds) / 0.4)
            if transit < bound:
                bound, why = transit, "half a cell's transit at the inlet speed / 0.4"
        sim.messages.append(f"gas: CFD step {self.coupling_interval} x dt = {dt_cfd:.3g} s; "
                            f"Yang and Ding's bound {bound:.3g} s ({why})")
        if dt_cfd > bound * (1.0 + 1e-12):
            sim.messages.append(f"warning: the CFD step {dt_cfd:.3g} s is above that bound; "
                                f"lower gas.coupling_interval")
        if self.gas.has_momentum_terms:
            self.report_momentum_stability(sim, max(speeds, default=0.0))

    def report_momentum_stability(self, sim: Any, inlet_speed: float) -> None:
        """The explicit convection and viscous stress are stable while their stability
        number (:meth:`StaggeredGas._stability`) is at most 1: reported here for the
        inlet's speed in free gas (no drag), a warning above 1, and checked after every
        CFD step, where above 1 the run stops."""
        cfg = self.config
        dt_cfd = self.coupling_interval * sim.dt
        h = np.asarray(self.grid.spacing, np.float64)[~self.gas._flat_axis]
        if h.size == 0:  # one periodic cell along every axis: nothing can vary
            h = np.asarray([np.inf])
        courant = inlet_speed / float(h.min()) if cfg.convection != "none" else 0.0
        # three sides' weight beside a wall: 1/h^2 to the inner face, 2/h^2 to the wall
        diffusion = (3.0 * cfg.viscosity / cfg.density * float((1.0 / h**2).sum())
                     if cfg.viscous_stress else 0.0)
        number = dt_cfd * (courant + diffusion)
        terms = [f"convection {cfg.convection}"] if cfg.convection != "none" else []
        if cfg.viscous_stress:
            terms.append(f"viscous stress ({cfg.wall_slip.replace('_', '-')} walls)")
        sim.messages.append(f"gas: explicit {' and '.join(terms)}: stability number "
                            f"{number:.6g} at the inlet speed {inlet_speed:.3g} m/s in free "
                            f"gas (limit 1; checked every CFD step)")
        if number > 1.0:
            sim.messages.append(f"warning: that is above 1: a free jet at the inlet speed "
                                f"would be unstable; lower gas.coupling_interval to "
                                f"{self._stable_interval(number)} or less")

    def _stable_interval(self, number: float) -> int:
        """The coupling interval that brings a stability number down to 1."""
        return max(1, int(self.coupling_interval / number))

    def check_momentum_stability(self, sim: Any) -> None:
        """After a CFD step with the explicit terms: stop the run (an
        :class:`InstabilityError`) where their stability number is above 1."""
        gas = self.gas
        if gas.stability_number <= 1.0 and np.isfinite(gas.stability_number):
            return
        face = gas.stability_face
        axis = int(gas._face_axis[face])
        where = np.unravel_index(face - int(gas._face_offsets[axis]), gas._face_shapes[axis])
        g = self.grid
        point = [float(g.lower[b] + (where[b] + (0.0 if b == axis else 0.5)) * g.spacing[b])
                 for b in range(3)]
        raise InstabilityError(
            f"unstable at t = {sim.time:.6g} s: the gas's explicit convection / viscous "
            f"stress has stability number {gas.stability_number:.3g} > 1 on the face "
            f"normal to {AXES[axis]} at ({point[0]:.4g}, {point[1]:.4g}, {point[2]:.4g}) m; "
            f"lower gas.coupling_interval to {self._stable_interval(gas.stability_number)} "
            f"or less.")

    # ---------------------------------------------------------------- coupling step
    def gas_at_particles(self, sim: Any) -> GasAtParticles:
        st = sim.state
        n = st.n
        g = self.grid
        cfg = self.config
        eps_old = g["void_fraction"].copy()
        self.mapping.update(n, st.position, st.radius)
        eps_new = self.mapping.void_fraction(n, st.radius)
        if not self.started:  # the first step: the bed is where it is
            eps_old = eps_new
            self.started = True
        g["void_fraction"][...] = eps_new
        # the void fraction and the gas velocity at the particles in one pass
        at_particles = self.mapping.gather(n, np.column_stack(
            [g.flat("void_fraction"), g.flat("gas_velocity")]))
        eps_p = at_particles[:, 0]
        u_old = at_particles[:, 1:]
        velocity = st.velocity[:n]
        slip = np.empty(n)
        slip_speeds(n, u_old, velocity, slip)
        k = drag_coefficients(sim.drag_law, eps_p, slip, st.radius[:n], cfg.density,
                              cfg.viscosity, cfg.model)
        # K and K v in one deposit (one smoothing pass): columns 0 and 1-3
        exchange = np.zeros((g.n_cells, 4))
        if cfg.two_way and n:
            self.mapping.deposit(n, np.column_stack([k, k[:, None] * velocity]), exchange)
        exchange /= g.cell_volume
        dt_cfd = self.coupling_interval * sim.dt
        self.gas.step(dt_cfd, eps_old, eps_new, exchange[:, 0].reshape(g.shape),
                      exchange[:, 1:].reshape(*g.shape, 3))
        if self.gas.has_momentum_terms:
            self.check_momentum_stability(sim)
        g["gas_velocity"][...] = self.gas.cell_velocity()
        g["superficial_velocity"][...] = self.gas.cell_superficial_velocity(eps_new)
        g["pressure"][...] = self.gas.pressure
        at_particles = self.mapping.gather(n, np.column_stack(
            [g.flat("gas_velocity"), self.gas.cell_pressure_gradient().reshape(-1, 3)]))
        u_new = at_particles[:, :3]
        grad_p = at_particles[:, 3:]
        return GasAtParticles(eps_p, u_new, grad_p, cfg.density, cfg.viscosity, cfg.model,
                              drag_coefficient=k)

    def take_particle_forces(self, sim: Any, force: np.ndarray) -> None:
        sink = self.grid.flat("momentum_exchange")
        sink[...] = 0.0
        if self.config.two_way:
            self.mapping.deposit(sim.state.n, -force, sink)
            sink /= self.grid.cell_volume

    def gas_momentum(self) -> np.ndarray:
        """The gas's momentum sum over faces of eps rho u V [kg m/s] (each periodic face
        once)."""
        g = self.grid
        out = np.zeros(3)
        for a in range(3):
            eps = self.gas._face_mean(g["void_fraction"], a)
            m = eps * self.config.density * self.gas.face_velocity[a] * g.cell_volume
            if g.periodic[a]:
                m = np.take(m, np.arange(g.shape[a]), axis=a)
            out[a] = m.sum()
        return out

    # ---------------------------------------------------------------- output, restart
    def output_variables(self, sim: Any) -> OutputDeclaration | None:
        return self.grid.output_declaration("gas")

    def frame_output(self, sim: Any) -> dict[str, Any]:
        return self.grid.frame_values("gas")

    def state_arrays(self) -> dict[str, np.ndarray]:
        out = self.grid.state_arrays()
        for a, axis in enumerate(AXES):
            out[f"face_velocity_{axis}"] = self.gas.face_velocity[a]
        out["started"] = np.array(self.started)
        return out

    def load_state_arrays(self, data: dict[str, np.ndarray]) -> None:
        self.grid.load_state_arrays(data)
        for a, axis in enumerate(AXES):
            self.gas.face_velocity[a][...] = data[f"face_velocity_{axis}"]
        self.gas.pressure = self.grid["pressure"].copy()
        self.started = bool(data["started"])
