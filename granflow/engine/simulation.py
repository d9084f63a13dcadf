"""The simulation: its state, one step, insertion and removal, and the energy ledger.

Step order (one call of :meth:`Simulation.step`)::

    for op in operations: op.before_step(sim)   # insert / remove / move boundaries
    kick-drift:  v(t+dt/2) = v(t) + dt/2 F(t)/m;  x(t+dt) = x(t) + dt v(t+dt/2)
                 (angular velocity likewise; with the fused energy ledger v(t) and w(t)
                 kept in the same pass)
    for ext in extensions: ext.drift(sim)       # integrators: rigid bodies move members
    forces at t+dt (granflow.engine.forces, the stages in this order):
                 neighbour list rebuilt if a particle moved more than skin/2, or particles
                 were inserted / removed (per-pair history carried over);
                 reset and gravity F = m g; particle-particle and particle-wall contacts
                 (contact law, wall geometry); rolling resistance (if the study asks for
                 it); periodic ghosts folded back; bonds' add_forces (joint springs ...);
                 operations' add_forces (servo plates ...)
    kick:        v(t+dt) = v(t+dt/2) + dt/2 F(t+dt)/m   (+ energies, speed, NaN check)
    for ext in extensions: ext.kick(sim)        # rigid bodies: gather, kick, members
    dissipation ledger (granflow.engine.accuracy; only if a study asked for it)
    t += dt; step += 1
    stability guard (granflow.engine.guard: NaN/Inf, overlap, kinetic energy; the bonds'
                 elastic energy counts as potential energy) -> InstabilityError
    accuracy figures (granflow.engine.accuracy): the deepest contact; at output frames
                 the overlaps, Coulomb share and elastic energy of the contacts
    for op in operations: op.after_step(sim)
    output (granflow.io.recorder): the streams due at this step (trajectory frames,
                 analyses), then the restart file when due

Building the simulation from a study (and the checks before it runs) is
:mod:`granflow.engine.setup`; the force pipeline is :mod:`granflow.engine.forces`; the
stability guard :mod:`granflow.engine.guard`; output :mod:`granflow.io.recorder`. The
kernel only knows the plugin base classes of :mod:`granflow.interfaces`; every law comes
from the registry. What plugins may use of a simulation is
:class:`granflow.interfaces.SimulationSurface`.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from granflow.engine import forces, guard
from granflow.engine.accuracy import RunAccuracy
from granflow.engine.guard import InstabilityError
from granflow.engine.integrate_kernels import kick, kick_drift, kick_drift_reset
from granflow.engine.setup import build, build_materials, plugin_error
from granflow.interfaces import ParticleBatch, PlannedParticles
from granflow.io.recorder import Recorder
from granflow.io.study import LoadedStudy
from granflow.plugin.registry import Registry

__all__ = ["InstabilityError", "Simulation", "build_materials", "plugin_error"]


class Simulation:
    """A study made ready to run. Build with :meth:`from_study`."""

    def __init__(self) -> None:
        self.time = 0.0
        self.step_count = 0
        self.messages: list[str] = []
        #: energy put in (positive) or taken out since the start, beyond the reference
        #: [J]: operations, moving walls, insertions and removals (see book_energy)
        self.energy_injected = 0.0
        #: the part of energy_injected each source booked through book_energy [J]
        self.energy_by_source: dict[str, float] = {}
        #: energy a force stage after the contacts took from the motion and says so
        #: (``book_dissipation``: bonds' dashpots) [J], by source
        self.dissipated_by_source: dict[str, float] = {}
        self.operations: list[Any] = []
        self.bonds: list[Any] = []
        self.integrators: list[Any] = []
        self.analyses: list[Any] = []
        #: what the operations plan to charge during the run (time step, skin, speed)
        self.planned: list[PlannedParticles] = []
        #: objects with drift(sim) / kick(sim) phases (rigid bodies)
        self.extensions: list[Any] = []
        #: state plugins share, by name (see resource)
        self.resources: dict[str, Any] = {}
        #: (time, particle id, material, mass, reason) of every particle removed
        self.removed: list[tuple[float, int, int, float, int]] = []
        self.last_stats = np.zeros(6)
        self.pair_stats = np.zeros(4)
        self.wall_stats = np.zeros(4)
        self.wall_force = np.zeros((0, 3))
        #: torque on each wall about wall_torque_point, from the force evaluation of the
        #: step given by wall_torque_step (computed only when an output asks for it: it
        #: needs a second pass of the wall contact kernel)
        self.wall_torque = np.zeros((0, 3))
        self.wall_torque_point = np.zeros((0, 3))
        self.wall_torque_step = -1
        #: what the coming force pass must compute beyond the forces (see forces.py)
        self.force_needs: frozenset[str] = frozenset()
        #: the step number the coming force pass is for
        self.force_step = 0
        self.contact_params: np.ndarray | None = None
        #: the gas (granflow.engine.drag): both None in a study without ``gas:``
        self.drag_law: Any = None
        self.fluid_solver: Any = None
        self.rolling_params: np.ndarray | None = None
        #: output: trajectory frames, analyses and operations' records, restart files
        self.output = Recorder()
        #: overlap, Coulomb share, dt fractions and the energy balance of the run
        self.accuracy = RunAccuracy()
        #: who shows what a plugin busy for minutes inside a step is doing (the CLI's
        #: progress display; see ParticleView.busy); None: nobody
        self.on_busy: Callable[[str], None] | None = None

    # ------------------------------------------------------------------ setup
    @classmethod
    def from_study(cls, loaded: LoadedStudy, registry: Registry | None = None,
                   output_path: str | Path | None = None) -> Simulation:
        """Build and check the study (see :mod:`granflow.engine.setup`)."""
        return build(cls(), loaded, registry, output_path)

    def plugin_sections(self) -> Iterator[tuple[str, Any]]:
        """(study section, plugin) of every plugin the study chose."""
        yield "contact", self.contact_law
        if self.rolling_law is not None:
            yield "rolling", self.rolling_law
        if self.fluid_solver is not None:
            yield "drag", self.drag_law
            yield "gas", self.fluid_solver
        for section, plugins in (("walls", self.walls), ("bonds", self.bonds),
                                 ("integration", self.integrators),
                                 ("operations", self.operations),
                                 ("analyses", self.analyses)):
            for i, plugin in enumerate(plugins):
                yield f"{section}[{i}]", plugin

    def register_field(self, name: str, width: int = 0, dtype: Any = np.float64,
                       default: float | int = 0, checkpoint: bool = True,
                       units: str | None = None, long_name: str = "") -> np.ndarray:
        """A per-particle field (see :meth:`granflow.engine.state.ParticleState.register_field`);
        with ``units`` it is written at every output frame. Register before the output
        opens (in ``attach``)."""
        return self.state.register_field(name, width, dtype, default, checkpoint, units,
                                         long_name)

    def resource(self, name: str, factory: Callable[[], Any] | None = None) -> Any:
        """The shared resource ``name`` (the mass ledger, the body layouts), made by
        ``factory()`` the first time it is asked for; None if absent and no factory."""
        if name not in self.resources and factory is not None:
            self.resources[name] = factory()
        return self.resources.get(name)

    def compute_forces(self, max_displacement_sq: float | None = None) -> None:
        forces.compute_forces(self, max_displacement_sq)

    def set_energy_reference(self) -> None:
        """The energy the guard measures against: this state's mechanical energy."""
        st = self.state
        self.last_stats = np.zeros(6)
        kick(st.n, 0.0, st.position, st.velocity, st.angular_velocity, st.force, st.torque,
             st.mass, st.inertia, st.inv_mass, st.inv_inertia, st.flags, self.gravity,
             self.last_stats)
        self.energy_reference = self.mechanical_energy

    # ------------------------------------------------------------------ stepping
    def step(self) -> None:
        st = self.state
        for op in self.operations:
            op.before_step(self)
        self.force_step = self.step_count + 1
        self.force_needs = self.output.needs_at(self, self.force_step)
        keep = self.accuracy.velocities_to_keep(st)  # the fused energy ledger's v(t)
        if self.extensions:
            kick_drift(st.n, self.dt, st.position, st.velocity, st.angular_velocity,
                       st.force, st.torque, st.inv_mass, st.inv_inertia, st.flags, keep)
            for ext in self.extensions:
                ext.drift(self)  # may read the members' forces, so reset after it
            forces.compute_forces(self)
        else:  # nothing moves particles between the drift and the forces: one pass
            moved = kick_drift_reset(
                st.n, self.dt, st.position, st.velocity, st.angular_velocity, st.force,
                st.torque, st.inv_mass, st.inv_inertia, st.flags, st.mass, self.gravity,
                st.position_at_build, keep)
            forces.compute_forces(self, moved)
        kick(st.n, self.dt, st.position, st.velocity, st.angular_velocity, st.force,
             st.torque, st.mass, st.inertia, st.inv_mass, st.inv_inertia, st.flags,
             self.gravity, self.last_stats, self.accuracy.kick_power(self))
        for ext in self.extensions:
            ext.kick(self)
        if self.accuracy.ledger or self.accuracy.balance:
            self.accuracy.after_kick(self)
        self.time += self.dt
        self.step_count += 1
        guard.check(self)
        self.accuracy.after_step(self)
        for op in self.operations:
            op.after_step(self)

    def is_frame_step(self, step: int | None = None) -> bool:
        """Is the state after ``step`` (default: now) an output frame? The one
        definition: every ``output.every`` and always the last step."""
        return self.output.is_frame_step(self, self.step_count if step is None else step)

    # ------------------------------------------------------------------ insert / remove
    def insert(self, batch: ParticleBatch) -> np.ndarray:
        """Add particles during the run (before the step's forces); returns their ids.

        Their kinetic and gravitational energy count as energy put in, for the guard.
        """
        st = self.state
        first = st.n
        ids = st.add(batch, self.materials.density, self.time)
        sl = slice(first, st.n)
        m = st.mass[sl]
        # their weight acts from the first half kick on (the step's force pass comes later)
        st.force[sl] = m[:, None] * self.gravity
        self.energy_injected += self.particle_energy(sl)
        self.accuracy.particles_inserted(self, sl)
        self.neighbours.particles_added(st.n)
        self.output.particles_added(self, ids, sl)
        return ids

    def remove(self, mask: np.ndarray, reason: int) -> int:
        """Remove live particles where ``mask`` (n,) is True, recording why
        (:class:`granflow.io.output.RemovalReason`). Returns how many were removed."""
        st = self.state
        idx = np.flatnonzero(mask[: st.n])
        if len(idx) == 0:
            return 0
        self.energy_injected -= self.particle_energy(idx)  # it leaves with them
        self.accuracy.particles_removed(self, idx)
        for k in idx:
            self.removed.append((self.time, int(st.ids[k]), int(st.material[k]),
                                 float(st.mass[k]), int(reason)))
        self.output.particles_removed(self, st.ids[idx], int(reason))
        n_old = st.n
        new_index = st.remove(np.asarray(mask[: st.n], bool))
        if self.periodic is None:
            self.neighbours.particles_removed(new_index, st.n)
        else:
            ext = self.periodic.particles_removed(new_index, n_old, st.n)
            self.neighbours.particles_removed(ext, st.n + self.periodic.n_ghosts)
            self.periodic.remember_list(self.neighbours.row_start, self.neighbours.col, st)
        return len(idx)

    def radii_changed(self) -> None:
        """Call after changing radii during a run: the neighbour list is rebuilt."""
        self.neighbours.needs_build = True

    def walls_changed(self) -> None:
        """Call after changing a wall's geometry other than through its ``motion`` (an
        opening opened, a wall teleported or stopped): the particles each wall is
        checked against are found again at the next step."""
        self.neighbours.needs_build = True

    # ------------------------------------------------------------------ energy ledger
    def book_energy(self, joules: float, source: str) -> None:
        """Energy ``source`` (an operation's name) put in (positive) or took out: the
        guard counts it as available, and names the sources when energy grows."""
        self.energy_injected += joules
        self.energy_by_source[source] = self.energy_by_source.get(source, 0.0) + joules

    def book_dissipation(self, joules: float, source: str) -> None:
        """Energy ``source`` (a force stage after the contacts: bonds' dashpots) took
        from the particles' motion: the energy balance counts it as dissipated."""
        if joules:
            self.dissipated_by_source[source] = (self.dissipated_by_source.get(source, 0.0)
                                                 + joules)

    def particle_energy(self, which: slice | np.ndarray) -> float:
        """Kinetic + gravitational energy of the particles ``which`` (slice or indices)."""
        st = self.state
        m = st.mass[which]
        ke = 0.5 * float((m[:, None] * st.velocity[which] ** 2).sum()
                         + (st.inertia[which, None] * st.angular_velocity[which] ** 2).sum())
        return ke - float((m[:, None] * st.position[which] * self.gravity).sum())

    def bond_energy(self) -> float:
        """Elastic energy of all bonds at the last force evaluation [J]."""
        return float(sum(bond.potential_energy() for bond in self.bonds)) if self.bonds else 0.0

    @property
    def mechanical_energy(self) -> float:
        """Kinetic + gravitational + bond energy at the last step [J]; minus what was put
        in (``energy_injected``) it stays at ``energy_reference`` without dissipation."""
        s = self.last_stats
        return float(s[0] + s[1] + s[2]) + self.bond_energy()

    @property
    def kinetic_energy(self) -> tuple[float, float]:
        return float(self.last_stats[0]), float(self.last_stats[1])

    @property
    def contact_count(self) -> int:
        return int(np.count_nonzero(self.pair_fn > 0.0)) if self.pair_fn.size else 0

    @property
    def wall_contact_count(self) -> int:
        return int(np.count_nonzero(self.wc_fn[: self.wall_contacts.count] > 0.0))

    # ------------------------------------------------------------------ running
    def run(self, progress: Callable[[Simulation], None] | None = None,
            progress_every: float = 0.5) -> dict:
        """Run to the end, writing output as it goes. Returns a summary."""
        self.output.open(self)
        t0 = _time.perf_counter()
        last = t0
        start_step = self.step_count
        builds_before = self.neighbours.builds
        build_seconds_before = self.neighbours.build_seconds
        particle_steps = 0
        try:
            while self.step_count < self.total_steps:
                self.step()
                particle_steps += self.state.n
                self.output.after_step(self)
                now = _time.perf_counter()
                if progress is not None and now - last >= progress_every:
                    last = now
                    progress(self)
        finally:
            if self.step_count == self.total_steps:
                self.close()
        wall = _time.perf_counter() - t0
        return {
            "steps": self.step_count - start_step,
            "particle_steps": particle_steps,
            "wall_seconds": wall,
            "particle_steps_per_second": particle_steps / wall if wall > 0 else float("nan"),
            "contacts": self.contact_count,
            "wall_contacts": self.wall_contact_count,
            "neighbour_builds": self.neighbours.builds,
            # this run's (since a resume: the part run now), for the advice on the skin
            "run_builds": self.neighbours.builds - builds_before,
            "build_seconds": self.neighbours.build_seconds - build_seconds_before,
            "output": str(self.output.path) if self.output.path else None,
        }

    # ------------------------------------------------------------------ output
    @property
    def output_path(self) -> Path | None:
        return self.output.path

    @property
    def output_every(self) -> int:
        return self.output.every

    def write_frame(self) -> None:
        """Write a trajectory frame of the state now (the run does it when due)."""
        self.output.write_frame(self)

    def checkpoint(self) -> Path | None:
        """Write the restart file now (the run writes one at frames, by its interval, and
        the CLI when interrupted); returns its path (None without output)."""
        return self.output.checkpoint(self)

    def close(self) -> None:
        self.output.close(self)

    def plugin_listing(self) -> str:
        return "\n".join(f"{p.name} ({p.kind}) from {p.distribution} {p.version}"
                         for p in self.registry.all())
