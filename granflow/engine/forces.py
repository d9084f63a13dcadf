"""The force pipeline: the forces of one step, as an ordered list of stages.

:func:`compute_forces` first brings the contact search up to date (the neighbour list is
rebuilt when a particle moved more than skin/2 since the last build or particles came or
went; periodic images follow), then runs :data:`FORCE_STAGES` in order:

1. ``reset_and_gravity`` — F = m g, T = 0 (skipped when the step's fused kick-drift pass
   has done it already);
2. ``contacts`` — particle–particle contacts (the contact law's pair kernel, on the worker
   threads) and, beside them on the calling thread, particle–wall contacts (each wall's
   detection, the per-contact history, the law's wall kernel, the force on each wall and,
   when asked for, its torque);
3. ``rolling`` — rolling resistance on the same contacts (only if the study chose a law);
4. ``energy_ledger`` — for every run's energy balance, the contacts' forces kept when a
   later stage adds forces too (:func:`forces_after_contacts`; otherwise the closing
   kick takes the forces as they are), or the half-step velocities for the separate
   dissipation pass of :mod:`granflow.engine.accuracy` (a law without ledger kernels whose
   study asked for the ledger; with ``run.energy_ledger`` or ``frictional_work`` the
   built-in laws sum the dissipated power in their own pass, the ``contacts`` stage
   running their ``ledger_kernels``, as it runs their ``balance_kernels`` for the
   balance);
5. ``periodic_fold`` — what the periodic ghosts received goes to their originals;
6. ``drag`` — the gas's force on each particle (only in a study with ``gas:``; see
   :mod:`granflow.engine.drag`);
7. ``bonds`` — every bond plugin's ``add_forces(sim)`` (joint springs ...);
8. ``operations`` — every operation's ``add_forces(sim)``, the work of what it adds
   booked for it in the energy ledger (:func:`operation_forces`).

A stage that runs the plugins of one kind is declared by that kind
(:data:`granflow.plugin.kinds.KINDS`, its ``stage``): a drag or fluid stage is one more
entry here and one more kind there. What a force pass computes beyond the forces is asked
for by name in ``sim.force_needs`` (the output streams and analyses due after this step
set it): ``"wall_torque"`` runs the wall kernel a second time to split each wall's torque.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from granflow.engine.drag import drag_stage
from granflow.engine.integrate_kernels import reset_forces
from granflow.engine.wall_kernels import gather_candidates, to_particle_index
from granflow.interfaces import Operation, WallContacts

#: cost of the wall contacts in listed pairs' worth of work, to balance the threads:
#: per contact (detection, history, force) and per pass (measured on P1's dense bed:
#: ~130 ns a wall contact and ~30 us a pass against ~27 ns a listed pair)
WALL_CONTACT_COST = 5.0
WALL_PASS_COST = 1000.0


@dataclass(frozen=True)
class ForceStage:
    """One stage of the force pipeline: ``run(sim, reset_done)``."""

    name: str
    run: Callable[[Any, bool], None]
    summary: str


def compute_forces(sim: Any, max_displacement_sq: float | None = None) -> None:
    """Forces at the current positions. ``max_displacement_sq`` given: the step's fused
    kick-drift pass has already reset the forces and measured the largest displacement
    since the last neighbour build."""
    update_contact_search(sim, max_displacement_sq)
    reset_done = max_displacement_sq is not None
    for stage in FORCE_STAGES:
        stage.run(sim, reset_done)


def update_contact_search(sim: Any, max_displacement_sq: float | None) -> None:
    st = sim.state
    nl = sim.neighbours
    pbc = sim.periodic
    if nl.needs_build or nl.moved_too_far(st, max_displacement_sq):
        started = time.perf_counter()
        if pbc is not None:
            # inserted or grown particles may need a deeper ghost layer
            reach = 2.0 * float(st.radius[: st.n].max(initial=0.0)) + nl.skin  # none yet: 0
            pbc.rebuild(st, max(reach, sim.ghost_reach))
        nl.build(st, pbc)
        wall_candidates(sim)
        nl.build_seconds += time.perf_counter() - started
    elif pbc is not None:
        pbc.update(st)


# ----------------------------------------------------------------------------- stages


def reset_and_gravity(sim: Any, reset_done: bool) -> None:
    if not reset_done:
        st = sim.state
        reset_forces(st.n, st.force, st.torque, st.mass, sim.gravity, st.flags)


def contacts(sim: Any, reset_done: bool) -> None:
    st = sim.state
    nl = sim.neighbours
    pbc = sim.periodic
    n = st.n + (pbc.n_ghosts if pbc is not None else 0)  # ghosts take pair forces
    m = nl.n_pairs
    if sim.pair_fn.shape[0] != m:
        sim.pair_fn = np.zeros(m)
        sim.pair_kn = np.zeros(m)
    # the pair list the normal forces in pair_fn belong to (an analysis' contact list)
    sim.pair_fn_version = nl.version
    params = pair_parameters(sim)
    kernels, velocities, kernel_params = contact_kernels(sim, n, params)
    kernel, threaded, wall_kernel = kernels
    # wall contacts: after the law's threaded kernel, or on this thread beside the
    # other threads' pair chunks (see ChunkedPairs.run_pairs)
    sim.chunks.run_pairs(
        kernel, nl.version, n, nl.row_start, nl.col,
        (st.position, *velocities, st.radius, st.contact_mass, st.material,
         kernel_params, sim.dt, nl.history["contact"], sim.pair_fn, sim.pair_kn),
        (sim.pair_stats,), st.force, st.torque, sim.pair_stats,
        caller_work=lambda: wall_contacts(sim, params, wall_kernel, velocities,
                                          kernel_params),
        caller_cost=WALL_CONTACT_COST * sim.wall_contacts.count + WALL_PASS_COST,
        threaded=threaded)


def contact_kernels(sim: Any, rows: int, params: np.ndarray
                    ) -> tuple[tuple[Any, Any, Any], tuple[np.ndarray, ...], np.ndarray]:
    """The law's (pair, threaded, wall) kernels this force pass runs, the velocity arrays
    they take and their parameters: the fused ledger's (velocities and each particle's
    half kick, the ledger's columns), the energy balance's (the balance's columns) or the
    plain ones, for the ``rows`` rows of particles and ghosts."""
    st = sim.state
    law = type(sim.contact_law)
    velocities: tuple[np.ndarray, ...] = (st.velocity, st.angular_velocity)
    fused = sim.accuracy.fused_inputs(sim, rows)
    if fused is not None:  # the same passes, summing the contacts' dissipated power too
        prev, ledger_params = fused
        return law.ledger_kernels, (*velocities, prev), ledger_params
    balance = sim.accuracy.balance_inputs(sim)
    if balance is not None:  # the same passes, summing the work into the normal springs
        return law.balance_kernels, velocities, balance
    plain = (law.pair_kernel, getattr(law, "threaded_pair_kernel", None), law.wall_kernel)
    return plain, velocities, params


def rolling(sim: Any, reset_done: bool) -> None:
    rl = sim.rolling_law
    if rl is None:
        return
    st = sim.state
    nl = sim.neighbours
    pbc = sim.periodic
    n = st.n + (pbc.n_ghosts if pbc is not None else 0)
    wc = sim.wall_contacts
    rparams = rolling_parameters(sim)
    ledger = sim.accuracy.keeps_rolling_torque
    # the torques before the pair and the wall kernels, for the power of what both add
    before = st.torque[:n].copy() if ledger else None
    sim.chunks.run_pairs(
        type(rl).pair_kernel, nl.version, n, nl.row_start, nl.col,
        (st.position, st.angular_velocity, st.radius, st.mass, st.inertia,
         st.material, rparams, sim.dt, sim.pair_fn, sim.pair_kn,
         nl.history["rolling"]), (), st.force, st.torque, None, torque_only=True)
    rhist = sim.wall_rolling_history.begin(wc, st.ids, sim.n_primitives)
    if wc.count:
        if wall_torque_due(sim):
            wall_torque_rolling(sim, wc, rhist, rparams)
        type(rl).wall_kernel(wc.count, wc.particle, wc.material, wc.normal, wc.overlap,
                             wc.wall_omega, st.position, st.angular_velocity, st.radius,
                             st.mass, st.inertia, st.material, rparams, sim.dt,
                             sim.wc_fn, sim.wc_kn, rhist, st.torque)
    sim.wall_rolling_history.end(wc.count, sim.wc_fn)
    if ledger:
        sim.accuracy.keep_rolling_torque(st.torque[:n] - before)


def energy_ledger(sim: Any, reset_done: bool) -> None:
    sim.accuracy.force_stage(sim)  # nothing unless a study asked for the ledger


def periodic_fold(sim: Any, reset_done: bool) -> None:
    if sim.periodic is not None:
        sim.periodic.fold(sim.state)  # what the ghosts received goes to their originals


def plugin_forces(attribute: str) -> Callable[[Any, bool], None]:
    """A stage that calls ``add_forces(sim)`` of each plugin in ``sim.<attribute>``."""

    def run(sim: Any, reset_done: bool) -> None:
        for plugin in getattr(sim, attribute):
            plugin.add_forces(sim)

    return run


def operation_forces(sim: Any, reset_done: bool) -> None:
    """Every operation's ``add_forces(sim)``, with the work of what it adds booked in the
    energy ledger for it (``sim.book_energy``): a force an operation adds does work on the
    particles, and the guard must count it as energy put in, not as an instability. The
    work over the step is F . v dt + T . omega dt with the velocities at the half step
    (where the force pass sits); operations that add nothing pay nothing."""
    st = sim.state
    for i, op in enumerate(sim.operations):
        if type(op).add_forces is Operation.add_forces:
            continue
        n = st.n
        force, torque = st.force[:n].copy(), st.torque[:n].copy()
        op.add_forces(sim)
        n = min(n, st.n)
        work = (float(((st.force[:n] - force[:n]) * st.velocity[:n]).sum())
                + float(((st.torque[:n] - torque[:n]) * st.angular_velocity[:n]).sum()))
        if work != 0.0:
            sim.book_energy(work * sim.dt, f"operations[{i}] ({op.type_name()})")


def forces_after_contacts(sim: Any) -> bool:
    """Whether a stage after the contacts and rolling resistance may add forces or
    torques this run (gas drag, bonds, operations that add forces, or a stage this test
    does not know): if none does, the forces after the kick are still the contacts' plus
    the weight, which every run's energy balance then takes as they are
    (:mod:`granflow.engine.accuracy`)."""
    names = [stage.name for stage in FORCE_STAGES]
    later = names[names.index("energy_ledger") + 1:]
    active = {
        "periodic_fold": False,  # moves the ghosts' forces to their originals
        "drag": sim.fluid_solver is not None,
        "bonds": bool(sim.bonds),
        "operations": any(type(op).add_forces is not Operation.add_forces
                          for op in sim.operations),
    }
    return any(active.get(name, True) for name in later)


#: the force stages of a step, in order (see the module docstring)
FORCE_STAGES: tuple[ForceStage, ...] = (
    ForceStage("reset_and_gravity", reset_and_gravity, "F = m g, T = 0"),
    ForceStage("contacts", contacts,
               "particle-particle contacts, and particle-wall contacts beside them"),
    ForceStage("rolling", rolling, "rolling resistance (if the study chose a law)"),
    ForceStage("energy_ledger", energy_ledger,
               "the energy balance's contact forces, or the ledger's velocities"),
    ForceStage("periodic_fold", periodic_fold, "periodic ghosts' forces to their originals"),
    ForceStage("drag", drag_stage, "the gas's force on the particles (only with `gas:`)"),
    ForceStage("bonds", plugin_forces("bonds"), "bond plugins' add_forces"),
    ForceStage("operations", operation_forces,
               "operations' add_forces, their work booked for them"),
)


# ----------------------------------------------------------------------------- walls


def wall_contacts(sim: Any, params: np.ndarray, kernel: Any,
                  velocities: tuple[np.ndarray, ...], kernel_params: np.ndarray) -> None:
    """Particle-wall contacts of the step: detection, history, the law's wall ``kernel``
    of :func:`contact_kernels` with its ``velocities`` and ``kernel_params`` (``params``:
    the law's own, for the walls' torque)."""
    st = sim.state
    wc = detect_walls(sim)
    hist = sim.wall_history.begin(wc, st.ids, sim.n_primitives)
    sim.wall_force[:] = 0.0
    sim.wall_stats[:] = 0.0
    torque = wall_torque_due(sim)
    if torque:
        wall_torque_begin(sim)
    if wc.count:
        if torque:  # before the kernel updates the contacts' history
            wall_torque_contacts(sim, wc, hist, params)
        kernel(wc.count, wc.particle, wc.material, wc.wall, wc.normal, wc.overlap,
               wc.point, wc.wall_vel, st.position, *velocities, st.radius, st.contact_mass,
               st.material, kernel_params, sim.dt, hist, sim.wc_fn, sim.wc_kn, st.force,
               st.torque, sim.wall_force, sim.wall_stats)
    sim.wall_history.end(wc.count, sim.wc_fn)
    wall_work(sim)


def wall_torque_due(sim: Any) -> bool:
    """Does this force pass feed an output that wants the walls' torque?"""
    return "wall_torque" in sim.force_needs and bool(sim.walls)


def wall_torque_begin(sim: Any) -> None:
    sim.wall_torque[:] = 0.0
    for wall in sim.walls:
        sim.wall_torque_point[wall.index] = wall.torque_reference()
    sim.wall_torque_step = sim.force_step


def _gather_contacts(wc: WallContacts) -> tuple[int, np.ndarray, np.ndarray]:
    k = wc.count
    return k, wc.particle[:k], np.arange(k, dtype=np.int64)


def _add_wall_moments(sim: Any, wc: WallContacts, centre: np.ndarray | None,
                      force: np.ndarray | None, torque: np.ndarray) -> None:
    """Minus the moment about each wall's point of what its contacts gave the particles:
    ``force`` (k, 3) at the particle centres ``centre`` (k, 3) and ``torque`` (k, 3) about
    them (None: a pure couple)."""
    w = wc.wall[: wc.count]
    m = torque
    if centre is not None and force is not None:
        m = np.cross(centre - sim.wall_torque_point[w], force) + torque
    n_walls = len(sim.walls)
    for c in range(3):
        sim.wall_torque[:, c] -= np.bincount(w, weights=m[:, c], minlength=n_walls)


def wall_torque_contacts(sim: Any, wc: WallContacts, hist: np.ndarray,
                         params: np.ndarray) -> None:
    """Torque on the walls, for an output: the contact law's wall kernel run once more
    with one particle row per contact (the contacts' particles gathered), so each
    contact's force and torque come out separately, then minus their moment. It sees the
    very inputs of the real pass (the history copied before that pass updates it), so the
    forces summed per wall equal ``wall_force``. Law-agnostic: whatever lever the law uses
    is in the torque it gives the particle."""
    st = sim.state
    k, p, rows = _gather_contacts(wc)
    pos = st.position[p]
    force = np.zeros((k, 3))
    torque = np.zeros((k, 3))
    type(sim.contact_law).wall_kernel(
        k, rows, wc.material, wc.wall, wc.normal, wc.overlap, wc.point, wc.wall_vel, pos,
        st.velocity[p], st.angular_velocity[p], st.radius[p], st.contact_mass[p],
        st.material[p], params, sim.dt, hist[:k].copy(), np.zeros(k),
        np.zeros(k), force, torque, np.zeros_like(sim.wall_force), np.zeros(4))
    _add_wall_moments(sim, wc, pos, force, torque)


def wall_torque_rolling(sim: Any, wc: WallContacts, rhist: np.ndarray,
                        rparams: np.ndarray) -> None:
    """The reaction of the rolling-resistance couples on the walls (a couple: the same
    about every point)."""
    st = sim.state
    k, p, rows = _gather_contacts(wc)
    torque = np.zeros((k, 3))
    type(sim.rolling_law).wall_kernel(
        k, rows, wc.material, wc.normal, wc.overlap, wc.wall_omega, st.position[p],
        st.angular_velocity[p], st.radius[p], st.mass[p], st.inertia[p], st.material[p],
        rparams, sim.dt, sim.wc_fn, sim.wc_kn, rhist[:k].copy(), torque)
    _add_wall_moments(sim, wc, None, None, torque)


def wall_work(sim: Any) -> None:
    """Energy moving walls put into the particles (for the guard's budget)."""
    for wall in sim.walls:
        v = wall.motion[:3]
        if v.any():
            sim.book_energy(-float(sim.wall_force[wall.index] @ v) * sim.dt,
                            f"walls[{wall.index}] ({wall.name})")


def pair_parameters(sim: Any) -> np.ndarray:
    p = sim.contact_params
    if p is None:
        p = sim.contact_params = np.ascontiguousarray(sim.contact_law.pair_parameters())
    return p


def rolling_parameters(sim: Any) -> np.ndarray:
    p = sim.rolling_params
    if p is None:
        p = sim.rolling_params = np.ascontiguousarray(sim.rolling_law.pair_parameters())
    return p


def wall_candidates(sim: Any) -> None:
    """At each neighbour build, the particles within ``r + skin`` of each static wall.

    Until the next build no particle moves more than skin/2 from where it was at the last
    build, so a particle further than ``r + skin`` from a wall that does not move cannot
    touch it before then: only the candidates are checked each step. Moving walls check
    every particle. The candidates are a filter valid whenever they are taken, so
    recomputing them (after a resume) changes no result.
    """
    st = sim.state
    n = st.n
    inflated = st.radius[:n] + sim.neighbours.skin
    probe = WallContacts(max(1024, n))
    sim.candidates = []
    for wall in sim.walls:
        while True:
            probe.count = 0
            needed = wall.detect(n, st.position, inflated, probe)
            if needed <= probe.capacity:
                break
            probe.allocate(2 * needed)
        sim.candidates.append(_distinct(probe.particle[: probe.count]))
    # what detect_walls gathers the candidates' positions and radii into each step
    sim.candidate_buffers = [(np.empty((len(c), 3)), np.empty(len(c)))
                             for c in sim.candidates]


def _distinct(particles: np.ndarray) -> np.ndarray:
    """The distinct particle indices of a wall's contacts, ascending. The built-in walls
    write their contacts in particle order, so dropping repeats suffices (np.unique's
    sort was a third of a build's wall candidates in a silo); another order is sorted."""
    if len(particles) > 1 and not (particles[1:] >= particles[:-1]).all():
        return np.unique(particles)
    keep = np.ones(len(particles), dtype=bool)
    keep[1:] = particles[1:] != particles[:-1]
    return particles[keep]


def detect_walls(sim: Any) -> WallContacts:
    wc = sim.wall_contacts
    st = sim.state
    while True:
        wc.count = 0
        needed = 0
        for w, wall in enumerate(sim.walls):
            # detect() advances wc.count when all fits, else returns what it needed
            if wall.motion.any():
                needed = wall.detect(st.n, st.position, st.radius, wc)
            else:
                cand = sim.candidates[w]
                cand_position, cand_radius = sim.candidate_buffers[w]
                gather_candidates(cand, st.position, st.radius, cand_position, cand_radius)
                start = wc.count
                needed = wall.detect(len(cand), cand_position, cand_radius, wc)
                if needed <= wc.capacity:
                    to_particle_index(wc.particle, start, needed, cand)
            if needed > wc.capacity:
                break
        if needed <= wc.capacity:
            break
        wc.allocate(2 * needed)
    if sim.wc_fn.shape[0] < wc.capacity:
        sim.wc_fn = np.zeros(wc.capacity)
        sim.wc_kn = np.zeros(wc.capacity)
    return wc
