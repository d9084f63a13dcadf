"""The simulation: state, walls, laws, operations and the time loop.

Step order (one call of :meth:`Simulation.step`)::

    for op in operations: op.before_step(sim)   # insert / remove / move boundaries
    kick-drift:  v(t+dt/2) = v(t) + dt/2 F(t)/m;  x(t+dt) = x(t) + dt v(t+dt/2)
                 (angular velocity likewise)
    for ext in extensions: ext.drift(sim)       # rigid bodies move their members
    neighbour list: rebuilt if a particle moved more than skin/2, or particles
                 were inserted / removed (per-pair history carried over)
    forces at t+dt:  F = m g;  particle-particle contacts (contact law);
                 particle-wall contacts (wall geometry, then contact law);
                 rolling resistance (if the study asks for it);
                 for bond in bonds: bond.add_forces(sim)      # joint springs ...
                 for op in operations: op.add_forces(sim)   # drag, fluid, servo ...
    kick:        v(t+dt) = v(t+dt/2) + dt/2 F(t+dt)/m   (+ energies, speed, NaN check)
    for ext in extensions: ext.kick(sim)        # rigid bodies: gather, kick, members
    t += dt; step += 1
    stability guard (NaN/Inf, overlap, kinetic energy; the bonds' elastic energy counts
                 as potential energy) -> InstabilityError
    for op in operations: op.after_step(sim)    # analyses
    output frame and checkpoint when due

The kernel only knows the plugin base classes of :mod:`granflow.interfaces`; every law
comes from the registry.
"""

from __future__ import annotations

import math
import os
import time as _time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
import numpy as np

from granflow.contact.neighbours import NeighbourList
from granflow.contact.parallel import ChunkedPairs
from granflow.contact.periodic import PeriodicDomain
from granflow.contact.wall_history import WallHistory
from granflow.engine.integrate_kernels import kick, kick_drift, kick_drift_reset, reset_forces
from granflow.engine.materials import MaterialTable
from granflow.engine.state import ParticleState
from granflow.engine.timestep import RAYLEIGH_WARN_FRACTION, TimeStepReport, assess
from granflow.interfaces import InsertionContext, ParticleBatch, PlannedParticles, WallContacts
from granflow.io.study import LoadedStudy, StudyError
from granflow.plugin.registry import Registry, load_registry

#: cost of the wall contacts in listed pairs' worth of work, to balance the threads:
#: per contact (detection, history, force) and per pass (measured on P1's dense bed:
#: ~130 ns a wall contact and ~30 us a pass against ~27 ns a listed pair)
WALL_CONTACT_COST = 5.0
WALL_PASS_COST = 1000.0


class InstabilityError(RuntimeError):
    """The run went unstable; the message is the diagnosis."""


def build_materials(study: Any) -> MaterialTable:
    names = tuple(study.materials)
    n = len(names)
    mats = [study.materials[k] for k in names]
    tables = {k: np.full((n, n), np.nan) for k in ("restitution", "friction",
                                                   "rolling_friction")}
    defaults = study.interaction_defaults
    if defaults is not None:
        for k, table in tables.items():
            v = getattr(defaults, k)
            if v is not None:
                table[:] = v
    problems = []
    for idx, inter in enumerate(study.interactions):
        ab = []
        for side, name in enumerate(inter.materials):
            if name not in names:
                problems.append(f"interactions[{idx}].materials[{side}]: {name!r} is not a "
                                f"defined material; defined: {', '.join(names)}")
            else:
                ab.append(names.index(name))
        if len(ab) != 2:
            continue
        a, b = ab
        for k, table in tables.items():
            v = getattr(inter, k)
            if v is None and k == "rolling_friction" and np.isnan(table[a, b]):
                v = 0.0
            if v is not None:
                table[a, b] = table[b, a] = v
    if problems:
        raise StudyError(problems)
    return MaterialTable(
        names=names,
        density=np.array([m.density for m in mats]),
        youngs_modulus=np.array([m.youngs_modulus for m in mats]),
        poissons_ratio=np.array([m.poissons_ratio for m in mats]),
        **tables)


def _plugin_error(where: str, exc: Exception) -> StudyError:
    text = str(exc)
    if isinstance(exc, FileNotFoundError) and exc.filename:
        text = f"file {str(exc.filename)!r} not found"
    if text.startswith(where):  # the plugin already said where
        return StudyError(text)
    return StudyError(f"{where}: {text}")


class Simulation:
    """A study made ready to run. Build with :meth:`from_study`."""

    def __init__(self) -> None:
        self.time = 0.0
        self.step_count = 0
        self.messages: list[str] = []
        self.energy_injected = 0.0
        self.operations: list[Any] = []
        #: what the operations plan to charge during the run (time step, skin, speed)
        self.planned: list[PlannedParticles] = []
        #: kernel extensions with drift(sim) / kick(sim) phases (rigid bodies)
        self.extensions: list[Any] = []
        #: (time, particle id, material, mass, reason) of every particle removed
        self.removed: list[tuple[float, int, int, float, int]] = []
        self.writer = None
        self.checkpoint_path: Path | None = None
        self.frames_written = 0
        self.last_stats = np.zeros(6)
        self.pair_stats = np.zeros(4)
        self.wall_stats = np.zeros(4)
        self.wall_force = np.zeros((0, 3))
        #: torque on each wall about wall_torque_point, from the force evaluation of the
        #: step given by wall_torque_step (computed only for output frames: it needs a
        #: second pass of the wall contact kernel)
        self.wall_torque = np.zeros((0, 3))
        self.wall_torque_point = np.zeros((0, 3))
        self.wall_torque_step = -1
        #: step number of the output frame the coming force pass is for (None: no frame)
        self._torque_due: int | None = None
        #: objects that declared variables through the output hook (see _open_output)
        self._output_sources: list[Any] = []
        self._last_checkpoint = -np.inf

    # ------------------------------------------------------------------ setup
    @classmethod
    def from_study(cls, loaded: LoadedStudy, registry: Registry | None = None,
                   output_path: str | Path | None = None) -> Simulation:
        sim = cls()
        registry = registry or load_registry()
        study = loaded.model
        sim.loaded = loaded
        sim.study = study
        sim.registry = registry
        sim.materials = materials = build_materials(study)
        names = materials.names
        sim.gravity = np.array(study.gravity, dtype=np.float64)

        # walls
        sim.walls = []
        offset = 0
        problems = []
        for i, cfg in enumerate(getattr(study, "walls", [])):
            where = f"walls[{i}]"
            if cfg.material not in names:
                problems.append(f"{where}.material: {cfg.material!r} is not a defined "
                                f"material; defined: {', '.join(names)}")
                continue
            try:
                wall = registry.get("wall", cfg.type)(cfg, loaded.directory)
            except (ValueError, OSError) as exc:
                problems.append(str(_plugin_error(where, exc)))
                continue
            wall.index = len(sim.walls)
            wall.material_index = names.index(cfg.material)
            wall.primitive_offset = offset
            offset += wall.n_primitives
            sim.walls.append(wall)
        if problems:
            raise StudyError(problems)
        sim.n_primitives = max(offset, 1)
        sim.wall_force = np.zeros((len(sim.walls), 3))
        sim.wall_torque = np.full((len(sim.walls), 3), np.nan)
        sim.wall_torque_point = np.full((len(sim.walls), 3), np.nan)

        # laws
        sim.contact_law = registry.get("contact", study.contact.type)(study.contact, materials)
        rolling_cfg = getattr(study, "rolling", None)
        sim.rolling_law = (None if rolling_cfg is None
                           else registry.get("rolling", rolling_cfg.type)(rolling_cfg, materials))

        # particles
        rng = np.random.default_rng(study.seed)
        sim.state = ParticleState(1024)
        existing = ParticleBatch(np.zeros((0, 3)), np.zeros(0), np.zeros(0, np.int32))
        for i, cfg in enumerate(getattr(study, "particles", [])):
            where = f"particles[{i}]"
            ctx = InsertionContext(materials, sim.walls, existing, rng, loaded.directory,
                                   where)
            try:
                batch = registry.get("insertion", cfg.type)(cfg).generate(ctx)
            except (ValueError, OSError) as exc:
                raise _plugin_error(where, exc) from None
            existing = ParticleBatch(
                np.concatenate([existing.position, batch.position]),
                np.concatenate([existing.radius, batch.radius]),
                np.concatenate([existing.material, batch.material]))
            sim.state.add(batch, materials.density, 0.0)
        # operations (movers, outlets, charging, analyses ... from later plugins)
        for i, cfg in enumerate(getattr(study, "operations", [])):
            try:
                sim.operations.append(registry.get("operation", cfg.type)(cfg))
            except (ValueError, OSError) as exc:
                raise _plugin_error(f"operations[{i}]", exc) from None
        for i, op in enumerate(sim.operations):
            try:
                sim.planned += op.planned_particles(materials)
            except ValueError as exc:
                raise _plugin_error(f"operations[{i}]", exc) from None
        if sim.state.n == 0 and not sim.planned:
            raise StudyError("particles: the study inserts no particle (no `particles:` "
                             "entry gives any, and no operation charges any later)")
        sim._check_inside_walls()
        sim._check_pairs()

        # time step: for the particles present and those operations will charge
        run = study.run
        sim.impact_speed = run.impact_speed or sim._expected_impact_speed()
        st = sim.state
        radius, mass, material = sim._sizes_for_time_step()
        sim.dt_report = assess(sim.contact_law, materials, radius, mass, material,
                               [w.material_index for w in sim.walls], sim.impact_speed)
        sim.dt = run.dt if run.dt is not None else (run.dt_rayleigh_fraction
                                                    * sim.dt_report.rayleigh_time)
        sim._check_dt()
        sim.total_steps = (run.steps if run.steps is not None
                           else max(1, int(round(run.duration / sim.dt))))

        # neighbour search and contact buffers
        skin = run.skin if run.skin is not None else 0.4 * float(radius.min())
        sim.periodic = None
        if study.periodic:
            problems = []
            for axis, (lo, hi) in study.periodic.items():
                if not hi > lo:
                    problems.append(f"periodic.{axis}: [{lo}, {hi}] needs upper > lower")
            if problems:
                raise StudyError(problems)
            sim.periodic = PeriodicDomain(dict(study.periodic))
            sim.ghost_reach = 2.0 * float(radius.max()) + skin
            problem = sim.periodic.check_reach(sim.ghost_reach)
            if problem:
                raise StudyError(f"periodic: {problem}")
        sim.neighbours = NeighbourList(skin)
        sim.neighbours.register_history("contact", sim.contact_law.history_width)
        if sim.rolling_law is not None:
            sim.neighbours.register_history("rolling", sim.rolling_law.history_width)
        sim.chunks = ChunkedPairs(numba.get_num_threads())
        sim.pair_fn = np.zeros(0)
        sim.pair_kn = np.zeros(0)
        sim.wall_contacts = WallContacts(max(1024, st.n))
        sim.wall_history = WallHistory(sim.contact_law.history_width)
        sim.wall_rolling_history = WallHistory(
            sim.rolling_law.history_width if sim.rolling_law else 0)
        sim.wc_fn = np.zeros(sim.wall_contacts.capacity)
        sim.wc_kn = np.zeros(sim.wall_contacts.capacity)

        # bonds (joint springs, bonded beds)
        sim.bonds = []
        for i, cfg in enumerate(getattr(study, "bonds", [])):
            try:
                sim.bonds.append(registry.get("bond", cfg.type)(cfg, materials))
            except (ValueError, OSError) as exc:
                raise _plugin_error(f"bonds[{i}]", exc) from None

        # output cadence
        out = study.output
        sim.output_path = Path(output_path) if output_path else (
            Path(out.path) if out else None)
        if out is not None and out.every_steps is not None:
            sim.output_every = out.every_steps
        elif out is not None and out.every is not None:
            sim.output_every = max(1, int(round(out.every / sim.dt)))
        else:
            sim.output_every = max(1, sim.total_steps // 100)
        sim.checkpoint_enabled = bool(out.checkpoint) if out else False
        sim._energy_reference()
        for bond in sim.bonds:
            bond.attach(sim)
        for op in sim.operations:
            op.attach(sim)
        sim._torque_due = 0 if sim.output_path is not None else None  # frame 0's forces
        sim._forces()  # forces at t = 0 so that the first kick is right
        return sim

    def _check_inside_walls(self) -> None:
        st = self.state
        pos, r = st.live("position"), st.live("radius")
        problems = []
        for wall in self.walls:
            d = wall.signed_distance(pos)
            if d is None:
                continue
            outside = np.flatnonzero(d < 0.0)
            if len(outside):
                k = int(outside[0])
                problems.append(
                    f"particles: {len(outside)} particle(s) lie outside wall "
                    f"{wall.name!r}, e.g. particle {k} at {pos[k].tolist()} "
                    f"({-d[k]:.3g} m beyond it)")
                continue
            deep = np.flatnonzero(r - d > self.study.guard.max_overlap_fraction * r)
            if len(deep):
                k = int(deep[0])
                problems.append(
                    f"particles: {len(deep)} particle(s) overlap wall {wall.name!r} by more "
                    f"than guard.max_overlap_fraction of their radius, e.g. particle {k} "
                    f"(overlap {r[k] - d[k]:.3g} m, radius {r[k]:.3g} m)")
        if problems:
            raise StudyError(problems)

    def _check_pairs(self) -> None:
        mats = set(np.unique(self.state.live("material")).tolist())
        pairs = {(min(a, b), max(a, b)) for a in mats for b in mats}
        pairs |= {(min(a, w.material_index), max(a, w.material_index))
                  for a in mats for w in self.walls}
        missing = self.materials.missing_pairs(pairs)
        if missing:
            listed = ", ".join(f"[{a}, {b}]" for a, b in missing)
            raise StudyError(
                f"interactions: no restitution and friction for the material pair(s) "
                f"{listed}; add them to interactions or set interaction_defaults")
        if self.rolling_law is None:
            for a, b in pairs:
                mu_r = self.materials.rolling_friction[a, b]
                if np.isfinite(mu_r) and mu_r > 0:
                    raise StudyError(
                        f"interactions: rolling_friction {mu_r} is set for "
                        f"[{self.materials.names[a]}, {self.materials.names[b]}] but the "
                        f"study chooses no rolling law; add `rolling: {{type: "
                        f"constant_torque}}` (or epsd), or set rolling_friction to 0")

    def _sizes_for_time_step(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Radii, masses and materials of the particles present plus, for each particle
        kind operations plan to charge, its smallest and its largest."""
        st = self.state
        radius, material = [st.live("radius")], [st.live("material")]
        for p in self.planned:
            radius.append(np.array([p.min_radius, p.max_radius]))
            material.append(np.array([p.material, p.material]))
        r = np.concatenate(radius)
        m = np.concatenate(material).astype(np.int64)
        mass = 4.0 / 3.0 * math.pi * r**3 * self.materials.density[m]
        mass[: st.n] = st.live("mass")  # as inserted (bodies' members carry their own)
        return r, mass, m

    def _expected_impact_speed(self) -> float:
        """Twice the fastest particle's speed, or the speed of a fall from the highest
        particle (or planned insertion point) to the lowest wall, whichever is larger."""
        st = self.state
        v = st.live("velocity")
        speeds = [2.0 * float(np.sqrt((v**2).sum(axis=1)).max()) if st.n else 0.0]
        speeds += [2.0 * p.speed for p in self.planned]
        g = float(np.linalg.norm(self.gravity))
        if g > 0:
            up = -self.gravity / g
            heights = list(st.live("position") @ up)
            lows = list(st.live("position") @ up - st.live("radius"))
            wall_tops = []
            for wall in self.walls:
                b = wall.bounds()
                if b is not None:
                    lows.append(float(min(b[0] @ up, b[1] @ up)))
                    wall_tops.append(float(max(b[0] @ up, b[1] @ up)))
                elif hasattr(wall.config, "point"):
                    lows.append(float(np.asarray(wall.config.point) @ up))
            heights += [float((np.reshape(p.top, (-1, 3)) @ up).max()) for p in self.planned
                        if p.top is not None]
            if not heights:
                heights = wall_tops  # an empty start charged onto the floor: from the top
            if heights and lows:
                fall = max(max(heights) - min(lows), 0.0)
                speeds.append(math.sqrt(2.0 * g * fall))
        return max(max(speeds), 1e-3)

    def _check_dt(self) -> None:
        rep: TimeStepReport = self.dt_report
        text = rep.describe(self.dt)
        self.messages.append(text)
        bound = rep.stability_bound
        if self.dt > bound:
            raise StudyError(
                f"run.dt: {self.dt:.4g} s is above the stability bound {bound:.4g} s "
                f"(the smaller of 2/omega of the stiffest contact and the Rayleigh time); "
                f"{text}. Use dt <= {RAYLEIGH_WARN_FRACTION * rep.rayleigh_time:.3g} s "
                f"(20 % of the Rayleigh time) or run.dt_rayleigh_fraction: 0.1")
        if self.dt > RAYLEIGH_WARN_FRACTION * rep.rayleigh_time:
            self.messages.append(
                f"warning: dt is {100 * self.dt / rep.rayleigh_time:.3g} % of the Rayleigh "
                f"time (above 20 %); packings may not be resolved")

    def _energy_reference(self) -> None:
        st = self.state
        self.last_stats = np.zeros(6)
        kick(st.n, 0.0, st.position, st.velocity, st.angular_velocity, st.force, st.torque,
             st.mass, st.inertia, st.inv_mass, st.inv_inertia, st.flags, self.gravity,
             self.last_stats)
        self.energy_reference = self.mechanical_energy

    # ------------------------------------------------------------------ forces
    def _forces(self, max_displacement_sq: float | None = None) -> None:
        """Forces at the current positions. ``max_displacement_sq`` given: the step's
        fused kick-drift pass has already reset the forces and measured the largest
        displacement since the last neighbour build."""
        st = self.state
        nl = self.neighbours
        pbc = self.periodic
        if nl.needs_build or nl.moved_too_far(st, max_displacement_sq):
            if pbc is not None:
                # inserted or grown particles may need a deeper ghost layer
                reach = 2.0 * float(st.radius[: st.n].max()) + nl.skin
                pbc.rebuild(st, max(reach, self.ghost_reach))
            nl.build(st, pbc)
            self._wall_candidates()
        elif pbc is not None:
            pbc.update(st)
        if max_displacement_sq is None:
            reset_forces(st.n, st.force, st.torque, st.mass, self.gravity, st.flags)
        n = st.n + (pbc.n_ghosts if pbc is not None else 0)  # ghosts take pair forces
        m = nl.n_pairs
        if self.pair_fn.shape[0] != m:
            self.pair_fn = np.zeros(m)
            self.pair_kn = np.zeros(m)
        law = self.contact_law
        params = self._params()
        # wall contacts: after the law's threaded kernel, or on this thread beside the
        # other threads' pair chunks (see ChunkedPairs.run_pairs)
        self.chunks.run_pairs(
            type(law).pair_kernel, nl.version, n, nl.row_start, nl.col,
            (st.position, st.velocity, st.angular_velocity, st.radius, st.contact_mass,
             st.material, params, self.dt, nl.history["contact"], self.pair_fn,
             self.pair_kn), (self.pair_stats,), st.force, st.torque, self.pair_stats,
            caller_work=lambda: self._wall_contacts(params),
            caller_cost=WALL_CONTACT_COST * self.wall_contacts.count + WALL_PASS_COST,
            threaded=getattr(type(law), "threaded_pair_kernel", None))
        wc = self.wall_contacts
        torque = self._wall_torque_due
        if self.rolling_law is not None:
            rl = self.rolling_law
            rparams = self._rolling_params()
            self.chunks.run_pairs(
                type(rl).pair_kernel, nl.version, n, nl.row_start, nl.col,
                (st.position, st.angular_velocity, st.radius, st.mass, st.inertia,
                 st.material, rparams, self.dt, self.pair_fn, self.pair_kn,
                 nl.history["rolling"]), (), st.force, st.torque, None, torque_only=True)
            rhist = self.wall_rolling_history.begin(wc, st.ids, self.n_primitives)
            if wc.count:
                if torque:
                    self._wall_torque_rolling(wc, rhist, rparams)
                type(rl).wall_kernel(wc.count, wc.particle, wc.material, wc.normal, wc.overlap,
                               wc.wall_omega, st.position, st.angular_velocity, st.radius,
                               st.mass, st.inertia, st.material, rparams, self.dt,
                               self.wc_fn, self.wc_kn, rhist, st.torque)
            self.wall_rolling_history.end(wc.count, self.wc_fn)
        if pbc is not None:
            pbc.fold(st)  # what the ghosts received goes to their originals
        for bond in self.bonds:
            bond.add_forces(self)
        for op in self.operations:
            op.add_forces(self)

    def _wall_contacts(self, params: np.ndarray) -> None:
        """Particle-wall contacts of the step: detection, history, the law's wall kernel."""
        st = self.state
        law = self.contact_law
        wc = self._detect_walls()
        hist = self.wall_history.begin(wc, st.ids, self.n_primitives)
        self.wall_force[:] = 0.0
        self.wall_stats[:] = 0.0
        torque = self._wall_torque_due
        if torque:
            self._wall_torque_begin()
        if wc.count:
            if torque:  # before the kernel updates the contacts' history
                self._wall_torque_contacts(wc, hist, params)
            type(law).wall_kernel(wc.count, wc.particle, wc.material, wc.wall, wc.normal,
                            wc.overlap, wc.point, wc.wall_vel, st.position, st.velocity,
                            st.angular_velocity, st.radius, st.contact_mass, st.material, params,
                            self.dt, hist, self.wc_fn, self.wc_kn, st.force, st.torque,
                            self.wall_force, self.wall_stats)
        self.wall_history.end(wc.count, self.wc_fn)
        self._wall_work()

    @property
    def _wall_torque_due(self) -> bool:
        """Does this force pass feed an output frame, so the walls' torque is wanted?"""
        return self._torque_due is not None and bool(self.walls)

    def _wall_torque_begin(self) -> None:
        self.wall_torque[:] = 0.0
        for wall in self.walls:
            self.wall_torque_point[wall.index] = wall.torque_reference()
        self.wall_torque_step = self._torque_due

    def _gather_contacts(self, wc: WallContacts) -> tuple[int, np.ndarray, np.ndarray]:
        k = wc.count
        return k, wc.particle[:k], np.arange(k, dtype=np.int64)

    def _add_wall_moments(self, wc: WallContacts, centre: np.ndarray | None,
                          force: np.ndarray | None, torque: np.ndarray) -> None:
        """Minus the moment about each wall's point of what its contacts gave the
        particles: ``force`` (k, 3) at the particle centres ``centre`` (k, 3) and
        ``torque`` (k, 3) about them (None: a pure couple)."""
        w = wc.wall[: wc.count]
        m = torque
        if centre is not None and force is not None:
            m = np.cross(centre - self.wall_torque_point[w], force) + torque
        n_walls = len(self.walls)
        for c in range(3):
            self.wall_torque[:, c] -= np.bincount(w, weights=m[:, c], minlength=n_walls)

    def _wall_torque_contacts(self, wc: WallContacts, hist: np.ndarray,
                              params: np.ndarray) -> None:
        """Torque on the walls, for an output frame: the contact law's wall kernel run
        once more with one particle row per contact (the contacts' particles gathered),
        so each contact's force and torque come out separately, then minus their moment.
        It sees the very inputs of the real pass (the history copied before that pass
        updates it), so the forces summed per wall equal ``wall_force``. Law-agnostic:
        whatever lever the law uses is in the torque it gives the particle."""
        st = self.state
        k, p, rows = self._gather_contacts(wc)
        pos = st.position[p]
        force = np.zeros((k, 3))
        torque = np.zeros((k, 3))
        type(self.contact_law).wall_kernel(
            k, rows, wc.material, wc.wall, wc.normal, wc.overlap, wc.point, wc.wall_vel, pos,
            st.velocity[p], st.angular_velocity[p], st.radius[p], st.contact_mass[p],
            st.material[p], params, self.dt, hist[:k].copy(), np.zeros(k),
            np.zeros(k), force, torque, np.zeros_like(self.wall_force), np.zeros(4))
        self._add_wall_moments(wc, pos, force, torque)

    def _wall_torque_rolling(self, wc: WallContacts, rhist: np.ndarray,
                             rparams: np.ndarray) -> None:
        """The reaction of the rolling-resistance couples on the walls (a couple: the
        same about every point)."""
        st = self.state
        k, p, rows = self._gather_contacts(wc)
        torque = np.zeros((k, 3))
        type(self.rolling_law).wall_kernel(
            k, rows, wc.material, wc.normal, wc.overlap, wc.wall_omega, st.position[p],
            st.angular_velocity[p], st.radius[p], st.mass[p], st.inertia[p], st.material[p],
            rparams, self.dt, self.wc_fn, self.wc_kn, rhist[:k].copy(), torque)
        self._add_wall_moments(wc, None, None, torque)

    def _wall_work(self) -> None:
        """Energy moving walls put into the particles (for the guard's budget)."""
        for wall in self.walls:
            v = wall.motion[:3]
            if v.any():
                self.energy_injected -= float(self.wall_force[wall.index] @ v) * self.dt

    def _params(self) -> np.ndarray:
        p = getattr(self, "_pair_params", None)
        if p is None:
            p = self._pair_params = np.ascontiguousarray(self.contact_law.pair_parameters())
        return p

    def _rolling_params(self) -> np.ndarray:
        p = getattr(self, "_rolling_pair_params", None)
        if p is None:
            p = self._rolling_pair_params = np.ascontiguousarray(
                self.rolling_law.pair_parameters())
        return p

    def _wall_candidates(self) -> None:
        """At each neighbour build, the particles within ``r + skin`` of each static wall.

        Until the next build no particle moves more than skin/2 from where it was at the
        last build, so a particle further than ``r + skin`` from a wall that does not move
        cannot touch it before then: only the candidates are checked each step. Moving
        walls check every particle.
        """
        st = self.state
        n = st.n
        inflated = st.radius[:n] + self.neighbours.skin
        probe = WallContacts(max(1024, n))
        self.candidates = []
        for wall in self.walls:
            while True:
                probe.count = 0
                needed = wall.detect(n, st.position, inflated, probe)
                if needed <= probe.capacity:
                    break
                probe.allocate(2 * needed)
            self.candidates.append(np.unique(probe.particle[: probe.count]))

    def _detect_walls(self) -> WallContacts:
        wc = self.wall_contacts
        st = self.state
        while True:
            wc.count = 0
            needed = 0
            for w, wall in enumerate(self.walls):
                # detect() advances wc.count when all fits, else returns what it needed
                if wall.motion.any():
                    needed = wall.detect(st.n, st.position, st.radius, wc)
                else:
                    cand = self.candidates[w]
                    start = wc.count
                    needed = wall.detect(len(cand), st.position[cand], st.radius[cand], wc)
                    if needed <= wc.capacity:
                        wc.particle[start:needed] = cand[wc.particle[start:needed]]
                if needed > wc.capacity:
                    break
            if needed <= wc.capacity:
                break
            wc.allocate(2 * needed)
        if self.wc_fn.shape[0] < wc.capacity:
            self.wc_fn = np.zeros(wc.capacity)
            self.wc_kn = np.zeros(wc.capacity)
        return wc

    # ------------------------------------------------------------------ stepping
    def step(self) -> None:
        st = self.state
        for op in self.operations:
            op.before_step(self)
        self._torque_due = (self.step_count + 1 if self.writer is not None
                            and self._frame_due(self.step_count + 1) else None)
        if self.extensions:
            kick_drift(st.n, self.dt, st.position, st.velocity, st.angular_velocity,
                       st.force, st.torque, st.inv_mass, st.inv_inertia, st.flags)
            for ext in self.extensions:
                ext.drift(self)  # may read the members' forces, so reset after it
            self._forces()
        else:  # nothing moves particles between the drift and the forces: one pass
            moved = kick_drift_reset(
                st.n, self.dt, st.position, st.velocity, st.angular_velocity, st.force,
                st.torque, st.inv_mass, st.inv_inertia, st.flags, st.mass, self.gravity,
                st.position_at_build)
            self._forces(moved)
        kick(st.n, self.dt, st.position, st.velocity, st.angular_velocity, st.force,
             st.torque, st.mass, st.inertia, st.inv_mass, st.inv_inertia, st.flags,
             self.gravity, self.last_stats)
        for ext in self.extensions:
            ext.kick(self)
        self.time += self.dt
        self.step_count += 1
        self._guard()
        for op in self.operations:
            op.after_step(self)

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
        self.energy_injected += self._mechanical_energy(sl)
        self.neighbours.particles_added(st.n)
        if self.writer is not None:
            self.writer.add_particles(ids, st.radius[sl], m, st.material[sl], self.time)
        return ids

    def remove(self, mask: np.ndarray, reason: int) -> int:
        """Remove live particles where ``mask`` (n,) is True, recording why
        (:class:`granflow.io.output.RemovalReason`). Returns how many were removed."""
        st = self.state
        idx = np.flatnonzero(mask[: st.n])
        if len(idx) == 0:
            return 0
        self.energy_injected -= self._mechanical_energy(idx)  # it leaves with them
        for k in idx:
            self.removed.append((self.time, int(st.ids[k]), int(st.material[k]),
                                 float(st.mass[k]), int(reason)))
        if self.writer is not None:
            self.writer.mark_removed(st.ids[idx], self.time, int(reason))
        n_old = st.n
        new_index = st.remove(np.asarray(mask[: st.n], bool))
        if self.periodic is None:
            self.neighbours.particles_removed(new_index, st.n)
        else:
            ext = self.periodic.particles_removed(new_index, n_old, st.n)
            self.neighbours.particles_removed(ext, st.n + self.periodic.n_ghosts)
            self.periodic.remember_list(self.neighbours.row_start, self.neighbours.col, st)
        return len(idx)

    def _mechanical_energy(self, which) -> float:
        """Kinetic + gravitational energy of the particles ``which`` (slice or indices)."""
        st = self.state
        m = st.mass[which]
        ke = 0.5 * float((m[:, None] * st.velocity[which] ** 2).sum()
                         + (st.inertia[which, None] * st.angular_velocity[which] ** 2).sum())
        return ke - float((m[:, None] * st.position[which] * self.gravity).sum())

    def _bond_energy(self) -> float:
        """Elastic energy of all bonds at the last force evaluation [J]."""
        return float(sum(bond.potential_energy() for bond in self.bonds)) if self.bonds else 0.0

    @property
    def mechanical_energy(self) -> float:
        """Kinetic + gravitational + bond energy at the last step [J]; minus what was put
        in (``energy_injected``) it stays at ``energy_reference`` without dissipation."""
        s = self.last_stats
        return float(s[0] + s[1] + s[2]) + self._bond_energy()

    def radii_changed(self) -> None:
        """Call after changing radii during a run: the neighbour list is rebuilt."""
        self.neighbours.needs_build = True

    def walls_changed(self) -> None:
        """Call after changing a wall's geometry other than through its ``motion`` (an
        opening opened, a wall teleported or stopped): the particles each wall is
        checked against are found again at the next step."""
        self.neighbours.needs_build = True

    @property
    def kinetic_energy(self) -> tuple[float, float]:
        return float(self.last_stats[0]), float(self.last_stats[1])

    @property
    def contact_count(self) -> int:
        return int(np.count_nonzero(self.pair_fn > 0.0)) if self.pair_fn.size else 0

    @property
    def wall_contact_count(self) -> int:
        return int(np.count_nonzero(self.wc_fn[: self.wall_contacts.count] > 0.0))

    # ------------------------------------------------------------------ guard
    def _guard(self) -> None:
        s = self.last_stats
        st = self.state
        guard = self.study.guard
        if s[5] > 0:  # the kick's sums are not finite
            n = st.n
            # a NaN spreads through the contacts within one step: name a particle whose
            # position went bad first, those are the ones it started from
            pos_ok = np.isfinite(st.position[:n]).all(axis=1)
            finite = (pos_ok & np.isfinite(st.velocity[:n]).all(axis=1)
                      & np.isfinite(st.angular_velocity[:n]).all(axis=1))
            n_bad = int(np.count_nonzero(~finite))
            if n_bad == 0:  # every value finite, their sum is not
                raise InstabilityError(
                    f"unstable {self._where()}: the kinetic or potential energy overflows "
                    f"({s[0]:.4g} + {s[1]:.4g} J kinetic). {self._dt_advice()}")
            bad = int(np.flatnonzero(~pos_ok)[0] if (~pos_ok).any()
                      else np.flatnonzero(~finite)[0])
            raise InstabilityError(
                f"unstable {self._where()}: {n_bad} particle(s) have a non-finite position or "
                f"velocity, first particle {int(st.ids[bad])}. {self._dt_advice()}")
        for stats in (self.pair_stats, self.wall_stats):
            if stats[1] > guard.max_overlap_fraction:
                i, j = int(stats[2]), int(stats[3])
                other = (f"particle {int(st.ids[j])}" if j >= 0
                         else f"wall {self.walls[-1 - j].name!r}")
                raise InstabilityError(
                    f"unstable {self._where()}: contact between particle {int(st.ids[i])} and "
                    f"{other} overlaps by {100 * stats[1]:.3g} % of the smaller radius "
                    f"(guard.max_overlap_fraction = {guard.max_overlap_fraction}). "
                    f"{self._contact_advice(i, j, stats[1])}{self._dt_advice()}")
        ke = s[0] + s[1]
        # the bonds' elastic energy is potential energy: a spring that lets go turns it
        # into kinetic energy
        available = self.energy_reference - s[2] - self._bond_energy() + self.energy_injected
        if ke > guard.energy_factor * max(available, 0.0) + 1e-300 and ke > 1e-12:
            k = int(np.argmax((st.velocity[: st.n] ** 2).sum(axis=1)))
            raise InstabilityError(
                f"unstable {self._where()}: kinetic energy {ke:.4g} J exceeds "
                f"{guard.energy_factor} x the energy available ({available:.4g} J); fastest "
                f"particle {int(st.ids[k])} at {s[3]:.4g} m/s. {self._dt_advice()}")

    def _where(self) -> str:
        return f"at step {self.step_count} (t = {self.time:.6g} s)"

    def _contact_advice(self, i: int, j: int, ratio: float) -> str:
        st = self.state
        ri = st.radius[i]
        if j >= 0:
            rj = st.radius[j]
            r_eff = ri * rj / (ri + rj)
            m_eff = st.mass[i] * st.mass[j] / (st.mass[i] + st.mass[j])
            mj = int(st.material[j])
            overlap = ratio * min(ri, rj)
        else:
            r_eff, m_eff = ri, st.mass[i]
            mj = self.walls[-1 - j].material_index
            overlap = ratio * ri
        crit = self.contact_law.critical_time_step(int(st.material[i]), mj, r_eff, m_eff,
                                                   overlap)
        if self.dt < 0.1 * crit:
            return (f"The time step is not the cause (its bound at that overlap is "
                    f"{crit:.3g} s): the contact is too soft for the load; raise the "
                    f"Young's modulus or guard.max_overlap_fraction. ")
        return (f"At that overlap the contact's stability bound is {crit:.3g} s; "
                f"a dt below {0.1 * crit:.3g} s would resolve it. ")

    def _dt_advice(self) -> str:
        rep = self.dt_report
        frac = self.dt / rep.rayleigh_time
        suggest = min(0.1, 0.5 * frac)  # never advise the dt that just failed
        return (f"dt = {self.dt:.4g} s is {100 * frac:.3g} % of the Rayleigh time; try "
                f"dt <= {suggest * rep.rayleigh_time:.3g} s ({100 * suggest:.3g} %) or a "
                f"smaller stiffness.")

    # ------------------------------------------------------------------ running
    def run(self, progress: Callable[[Simulation], None] | None = None,
            progress_every: float = 0.5) -> dict:
        """Run to the end, writing output as it goes. Returns a summary."""
        if self.output_path is not None and self.writer is None:
            self._open_output()
        t0 = _time.perf_counter()
        last = t0
        start_step = self.step_count
        particle_steps = 0
        try:
            while self.step_count < self.total_steps:
                self.step()
                particle_steps += self.state.n
                if self.writer is not None and self._frame_due(self.step_count):
                    self.write_frame()  # and always the final state
                now = _time.perf_counter()
                if progress is not None and now - last >= progress_every:
                    last = now
                    progress(self)
        finally:
            if self.writer is not None and self.step_count == self.total_steps:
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
            "output": str(self.output_path) if self.output_path else None,
        }

    # ------------------------------------------------------------------ output
    def _frame_due(self, step: int) -> bool:
        return step % self.output_every == 0 or step == self.total_steps

    def output_sources(self) -> list[Any]:
        """Every object that may add variables to the output (the output hook of
        :mod:`granflow.interfaces`): laws, walls, kernel extensions, bonds, operations."""
        objects = [self.contact_law, self.rolling_law, *self.walls, *self.extensions,
                   *self.bonds, *self.operations]
        return [o for o in objects if o is not None and hasattr(o, "output_variables")]

    def plugin_listing(self) -> str:
        return "\n".join(f"{p.name} ({p.kind}) from {p.distribution} {p.version}"
                         for p in self.registry.all())

    def _open_output(self, resume_frames: int | None = None) -> None:
        from granflow.io.output import TrajectoryWriter

        self.output_path.parent.mkdir(parents=True, exist_ok=True)
        kwargs = dict(
            study_text=self.loaded.text, study_name=self.study.name, seed=self.study.seed,
            plugins=self.plugin_listing(), material_names=list(self.materials.names),
            wall_names=[w.name for w in self.walls],
            extra_attrs={"dt": self.dt,
                         "time_step_report": self.messages[0] if self.messages else ""})
        # the output hook: what each plugin adds is declared now, so the file's layout is
        # fixed before the first frame; an object that declares nothing is never asked
        # again, so a study without bodies or shrinking pays nothing per frame
        declarations, self._output_sources = [], []
        for obj in self.output_sources():
            decl = obj.output_variables(self)
            if decl:
                declarations.append(decl)
                self._output_sources.append(obj)
        kwargs["outputs"] = declarations
        if resume_frames is None:
            self.writer = TrajectoryWriter(self.output_path, **kwargs)
            st = self.state
            self.writer.add_particles(st.live("ids"), st.live("radius"), st.live("mass"),
                                      st.live("material"), 0.0)
            self.write_frame()
        else:
            self.writer = TrajectoryWriter(self.output_path, mode="a",
                                           keep_frames=resume_frames,
                                           next_id=self.state.next_id, **kwargs)
        if self.checkpoint_enabled:
            self.checkpoint_path = self.output_path.with_suffix(".restart.npz")

    def write_frame(self) -> None:
        st = self.state
        ke_t, ke_r = self.kinetic_energy
        extra: dict[str, Any] = {}
        for obj in self._output_sources:
            extra.update(obj.frame_output(self))
        # the torque is computed in the force pass of frame steps only: a frame written
        # at another step (by hand) has none
        fresh = self.wall_torque_step == self.step_count
        self.writer.write_frame(
            time=self.time, step=self.step_count, ids=st.live("ids"),
            position=st.live("position"), velocity=st.live("velocity"),
            angular_velocity=st.live("angular_velocity"), ke_translational=ke_t,
            ke_rotational=ke_r, contact_count=self.contact_count,
            wall_contact_count=self.wall_contact_count, wall_force=self.wall_force,
            wall_torque=self.wall_torque if fresh else None,
            wall_torque_point=self.wall_torque_point if fresh else None, extra=extra)
        self.frames_written += 1
        now = _time.monotonic()
        if (self.checkpoint_path is not None and self.step_count < self.total_steps
                and now - self._last_checkpoint >= self.study.output.checkpoint_interval):
            from granflow.engine.checkpoint import save_checkpoint

            save_checkpoint(self, self.checkpoint_path)
            self._last_checkpoint = now

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
            self.writer = None
        if self.checkpoint_path is not None and self.step_count >= self.total_steps:
            try:
                os.remove(self.checkpoint_path)
            except FileNotFoundError:
                pass
