"""Building a simulation from a study, and checking it before it runs.

:func:`build` makes every part of a :class:`~granflow.engine.simulation.Simulation` in
this order: materials and their pair table; walls; the contact and rolling laws; the
particles of the ``particles:`` insertions; the operations and what they plan to charge;
the checks that need particles and walls (every particle inside every wall, an
interaction for every material pair present, no rolling friction without a rolling law);
the time step (reported for the particles present and planned, refused above its
stability bound); the neighbour search and contact buffers; the bonds, integrators and
analyses; then every plugin's ``attach(sim)`` (bonds, integrators, operations, in study
order) and, once all are attached, every plugin's ``check_setup(sim)``, so a plugin may check
what the others set up without importing them. A plugin's ``ValueError`` or ``OSError``
during any of that becomes a :class:`StudyError` naming its section (``operations[2]``).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
import numpy as np

from granflow.contact.neighbours import NeighbourList
from granflow.contact.parallel import ChunkedPairs
from granflow.contact.periodic import PeriodicDomain
from granflow.contact.wall_history import WallHistory
from granflow.engine.drag import attach_gas
from granflow.engine.materials import MaterialTable
from granflow.engine.state import ParticleState
from granflow.engine.timestep import RAYLEIGH_WARN_FRACTION, TimeStepReport, assess
from granflow.interfaces import InsertionContext, ParticleBatch, WallContacts
from granflow.io import plausibility
from granflow.io.study import LoadedStudy, StudyError
from granflow.plugin.registry import Registry, load_registry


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


def plugin_error(where: str, exc: Exception) -> StudyError:
    """A plugin's error during set-up as a study error naming its section."""
    text = str(exc)
    if isinstance(exc, FileNotFoundError) and exc.filename:
        text = f"file {str(exc.filename)!r} not found"
    if text.startswith(where):  # the plugin already said where
        return StudyError(text)
    return StudyError(f"{where}: {text}")


def guarded(where: str, call: Callable[[], Any]) -> Any:
    """``call()`` of a plugin during set-up: its ValueError / OSError (a problem with the
    study) becomes a StudyError naming the section; any other exception (a bug in the
    plugin) too, saying so, unless GRANFLOW_DEBUG is set (then it propagates, with its
    traceback)."""
    try:
        return call()
    except StudyError:
        raise
    except (ValueError, OSError) as exc:
        raise plugin_error(where, exc) from None
    except Exception as exc:
        if os.environ.get("GRANFLOW_DEBUG"):
            raise
        raise StudyError(f"{where}: the plugin failed while setting up the study: "
                         f"{type(exc).__name__}: {exc} (set GRANFLOW_DEBUG=1 to see the "
                         f"traceback)") from None


def build(sim: Any, loaded: LoadedStudy, registry: Registry | None = None,
          output_path: str | Path | None = None) -> Any:
    """Make ``sim`` (a new Simulation) ready to run the study ``loaded``."""
    registry = registry or load_registry()
    study = loaded.model
    sim.loaded = loaded
    sim.study = study
    sim.registry = registry
    sim.materials = build_materials(study)
    sim.gravity = np.array(study.gravity, dtype=np.float64)
    build_walls(sim)
    build_laws(sim)
    radii = build_particles(sim)
    radii.update(build_operations(sim))
    if sim.state.n == 0 and not sim.planned:
        raise StudyError("particles: the study inserts no particle (no `particles:` "
                         "entry gives any, and no operation charges any later)")
    # radii no granular material has (5 meant in mm) are most often why the checks
    # below fail: say so beside their message
    unusual = plausibility.unusual_values(study, radii)
    try:
        check_inside_walls(sim)
        check_pairs(sim)
        radius = choose_time_step(sim)
    except StudyError as exc:
        if unusual:
            raise StudyError(exc.problems + unusual) from None
        raise
    sim.messages += unusual  # after the time-step report, which is messages[0]
    build_contact_search(sim, radius)
    sim.bonds = [guarded(f"bonds[{i}]",
                         lambda cfg=cfg: registry.get("bond", cfg.type)(cfg, sim.materials))
                 for i, cfg in enumerate(getattr(study, "bonds", []))]
    sim.integrators = [guarded(f"integration[{i}]", lambda cfg=cfg: registry.get(
        "integration", cfg.type)(cfg)) for i, cfg in enumerate(getattr(study, "integration", []))]
    sim.analyses = [guarded(f"analyses[{i}]", lambda cfg=cfg: registry.get(
        "analysis", cfg.type)(cfg)) for i, cfg in enumerate(getattr(study, "analyses", []))]
    sim.output.configure(sim, output_path)
    sim.messages += plausibility.output_cadence(study, sim.dt, sim.total_steps,
                                                sim.output.every, sim.state.n)
    sim.set_energy_reference()
    for i, bond in enumerate(sim.bonds):
        guarded(f"bonds[{i}]", lambda bond=bond: bond.attach(sim))
    for i, integrator in enumerate(sim.integrators):
        guarded(f"integration[{i}]", lambda integrator=integrator: integrator.attach(sim))
    for i, op in enumerate(sim.operations):
        guarded(f"operations[{i}]", lambda op=op: op.attach(sim))
    if sim.fluid_solver is not None:
        guarded("gas", lambda: attach_gas(sim))
    names: dict[str, int] = {}
    for i, analysis in enumerate(sim.analyses):
        if analysis.group in names:
            raise StudyError(f"analyses[{i}].name: {analysis.group!r} is the output group of "
                             f"analyses[{names[analysis.group]}] too; give each a name")
        names[analysis.group] = i
        guarded(f"analyses[{i}]", lambda analysis=analysis: analysis.attach(sim))
        sim.output.add_analysis(analysis)
    # every plugin attached: now each may check what the others set up
    for where, plugin in sim.plugin_sections():
        guarded(where, lambda plugin=plugin: plugin.check_setup(sim))
    sim.output.prepare_first_forces(sim)
    sim.compute_forces()  # forces at t = 0 so that the first kick is right
    sim.accuracy.start(sim)  # the reference of the run's energy balance
    return sim


def build_walls(sim: Any) -> None:
    names = sim.materials.names
    sim.walls = []
    offset = 0
    problems = []
    for i, cfg in enumerate(getattr(sim.study, "walls", [])):
        where = f"walls[{i}]"
        if cfg.material not in names:
            problems.append(f"{where}.material: {cfg.material!r} is not a defined "
                            f"material; defined: {', '.join(names)}")
            continue
        try:
            wall = sim.registry.get("wall", cfg.type)(cfg, sim.loaded.directory)
        except (ValueError, OSError) as exc:
            problems.append(str(plugin_error(where, exc)))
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


def build_laws(sim: Any) -> None:
    study, registry, materials = sim.study, sim.registry, sim.materials
    sim.contact_law = guarded("contact", lambda: registry.get("contact", study.contact.type)(
        study.contact, materials))
    rolling_cfg = getattr(study, "rolling", None)
    sim.rolling_law = (None if rolling_cfg is None else guarded(
        "rolling", lambda: registry.get("rolling", rolling_cfg.type)(rolling_cfg, materials)))
    build_gas(sim)


def build_gas(sim: Any) -> None:
    """The drag law and the fluid solver: both or neither."""
    study, registry = sim.study, sim.registry
    drag_cfg, gas_cfg = getattr(study, "drag", None), getattr(study, "gas", None)
    if (drag_cfg is None) != (gas_cfg is None):
        raise StudyError("drag: a study with gas needs a drag law (drag: {type: ...}) and "
                         "gas: {type: ...} both" if drag_cfg is None else
                         "gas: a drag law needs the gas it acts in; add gas: {type: "
                         "prescribed, ...} or remove drag:")
    sim.drag_law = None if drag_cfg is None else guarded(
        "drag", lambda: registry.get("drag", drag_cfg.type)(drag_cfg))
    sim.fluid_solver = None if gas_cfg is None else guarded(
        "gas", lambda: registry.get("fluid_solver", gas_cfg.type)(gas_cfg))


def build_particles(sim: Any) -> dict[str, np.ndarray]:
    """The particles of the study's ``particles:`` insertions, in order (each sees the
    ones before it, to keep clear of them); returns their radii by section."""
    study, materials = sim.study, sim.materials
    rng = np.random.default_rng(study.seed)
    sim.state = ParticleState(1024)
    existing = ParticleBatch(np.zeros((0, 3)), np.zeros(0), np.zeros(0, np.int32))
    radii: dict[str, np.ndarray] = {}
    for i, cfg in enumerate(getattr(study, "particles", [])):
        where = f"particles[{i}]"
        ctx = InsertionContext(materials, sim.walls, existing, rng, sim.loaded.directory,
                               where, resources=sim.resources)
        batch = guarded(where, lambda cfg=cfg, ctx=ctx: sim.registry.get(
            "insertion", cfg.type)(cfg).generate(ctx))
        existing = ParticleBatch(
            np.concatenate([existing.position, batch.position]),
            np.concatenate([existing.radius, batch.radius]),
            np.concatenate([existing.material, batch.material]))
        sim.state.add(batch, materials.density, 0.0)
        radii[where] = batch.radius
    return radii


def build_operations(sim: Any) -> dict[str, list[float]]:
    """Operations (movers, outlets, charging ...) and what they plan to charge; returns
    the smallest and largest radius each plans, by section."""
    registry = sim.registry
    for i, cfg in enumerate(getattr(sim.study, "operations", [])):
        sim.operations.append(guarded(f"operations[{i}]", lambda cfg=cfg: registry.get(
            "operation", cfg.type)(cfg)))
    radii: dict[str, list[float]] = {}
    for i, op in enumerate(sim.operations):
        planned = guarded(f"operations[{i}]", lambda op=op: op.planned_particles(sim.materials))
        sim.planned += planned
        if planned:
            radii[f"operations[{i}]"] = [r for p in planned for r in (p.min_radius,
                                                                       p.max_radius)]
    return radii


def choose_time_step(sim: Any) -> np.ndarray:
    """Impact speed, time-step report, dt and step count; returns the radii the time step
    was judged for (present and planned particles)."""
    run = sim.study.run
    sim.impact_speed = run.impact_speed or expected_impact_speed(sim)
    radius, mass, material = sizes_for_time_step(sim)
    sim.dt_report = assess(sim.contact_law, sim.materials, radius, mass, material,
                           [w.material_index for w in sim.walls], sim.impact_speed)
    sim.dt = run.dt if run.dt is not None else (run.dt_rayleigh_fraction
                                                * sim.dt_report.rayleigh_time)
    check_time_step(sim)
    sim.total_steps = (run.steps if run.steps is not None
                       else max(1, int(round(run.duration / sim.dt))))
    return radius


def build_contact_search(sim: Any, radius: np.ndarray) -> None:
    """Neighbour list (skin from the smallest radius), periodic images, contact buffers."""
    run, study = sim.study.run, sim.study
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
    sim.neighbours.register_history("contact", sim.contact_law)
    if sim.rolling_law is not None:
        sim.neighbours.register_history("rolling", sim.rolling_law)
    sim.chunks = ChunkedPairs(numba.get_num_threads())
    sim.pair_fn = np.zeros(0)
    sim.pair_kn = np.zeros(0)
    sim.wall_contacts = WallContacts(max(1024, sim.state.n))
    sim.wall_history = WallHistory(sim.contact_law.history_width)
    sim.wall_rolling_history = WallHistory(
        sim.rolling_law.history_width if sim.rolling_law else 0)
    sim.wc_fn = np.zeros(sim.wall_contacts.capacity)
    sim.wc_kn = np.zeros(sim.wall_contacts.capacity)


def _wall_problem(name: str, d: np.ndarray, pos: np.ndarray, r: np.ndarray,
                  limit: float) -> str | None:
    """What is wrong with the particles (signed distances ``d`` from wall ``name``):
    some outside it, else some overlapping it by more than ``limit`` of their radius."""
    outside = np.flatnonzero(d < 0.0)
    if len(outside):
        k = int(outside[0])
        return (f"particles: {len(outside)} particle(s) lie outside wall {name!r}, e.g. "
                f"particle {k} at {pos[k].tolist()} ({-d[k]:.3g} m beyond it)")
    deep = np.flatnonzero(r - d > limit * r)
    if len(deep):
        k = int(deep[0])
        return (f"particles: {len(deep)} particle(s) overlap wall {name!r} by more than "
                f"guard.max_overlap_fraction of their radius, e.g. particle {k} "
                f"(overlap {r[k] - d[k]:.3g} m, radius {r[k]:.3g} m)")
    return None


def check_inside_walls(sim: Any) -> None:
    st = sim.state
    pos, r = st.live("position"), st.live("radius")
    problems = []
    for wall in sim.walls:
        d = wall.signed_distance(pos)
        problem = None if d is None else _wall_problem(
            wall.name, d, pos, r, sim.study.guard.max_overlap_fraction)
        if problem:
            problems.append(problem)
    if problems:
        raise StudyError(problems)


def check_pairs(sim: Any) -> None:
    mats = set(np.unique(sim.state.live("material")).tolist())
    pairs = {(min(a, b), max(a, b)) for a in mats for b in mats}
    pairs |= {(min(a, w.material_index), max(a, w.material_index))
              for a in mats for w in sim.walls}
    missing = sim.materials.missing_pairs(pairs)
    if missing:
        listed = ", ".join(f"[{a}, {b}]" for a, b in missing)
        raise StudyError(
            f"interactions: no restitution and friction for the material pair(s) "
            f"{listed}; add them to interactions or set interaction_defaults")
    if sim.rolling_law is None:
        for a, b in pairs:
            mu_r = sim.materials.rolling_friction[a, b]
            if np.isfinite(mu_r) and mu_r > 0:
                raise StudyError(
                    f"interactions: rolling_friction {mu_r} is set for "
                    f"[{sim.materials.names[a]}, {sim.materials.names[b]}] but the "
                    f"study chooses no rolling law; add `rolling: {{type: "
                    f"constant_torque}}` (or epsd), or set rolling_friction to 0")

def sizes_for_time_step(sim: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Radii, masses and materials of the particles present plus, for each particle
    kind operations plan to charge, its smallest and its largest."""
    st = sim.state
    radius, material = [st.live("radius")], [st.live("material")]
    for p in sim.planned:
        radius.append(np.array([p.min_radius, p.max_radius]))
        material.append(np.array([p.material, p.material]))
    r = np.concatenate(radius)
    m = np.concatenate(material).astype(np.int64)
    mass = 4.0 / 3.0 * math.pi * r**3 * sim.materials.density[m]
    mass[: st.n] = st.live("mass")  # as inserted (bodies' members carry their own)
    return r, mass, m

def expected_impact_speed(sim: Any) -> float:
    """Twice the fastest particle's speed, or the speed of a fall from the highest
    particle (or planned insertion point) to the lowest wall, whichever is larger."""
    st = sim.state
    v = st.live("velocity")
    speeds = [2.0 * float(np.sqrt((v**2).sum(axis=1)).max()) if st.n else 0.0]
    speeds += [2.0 * p.speed for p in sim.planned]
    g = float(np.linalg.norm(sim.gravity))
    if g > 0:
        up = -sim.gravity / g
        heights = list(st.live("position") @ up)
        lows = list(st.live("position") @ up - st.live("radius"))
        wall_tops = []
        for wall in sim.walls:
            b = wall.bounds()
            if b is not None:
                lows.append(float(min(b[0] @ up, b[1] @ up)))
                wall_tops.append(float(max(b[0] @ up, b[1] @ up)))
            elif hasattr(wall.config, "point"):
                lows.append(float(np.asarray(wall.config.point) @ up))
        heights += [float((np.reshape(p.top, (-1, 3)) @ up).max()) for p in sim.planned
                    if p.top is not None]
        if not heights:
            heights = wall_tops  # an empty start charged onto the floor: from the top
        if heights and lows:
            fall = max(max(heights) - min(lows), 0.0)
            speeds.append(math.sqrt(2.0 * g * fall))
    return max(max(speeds), 1e-3)

def check_time_step(sim: Any) -> None:
    """Report the time step; refuse one above its stability bound, warn above 20 % of
    the Rayleigh time."""
    rep: TimeStepReport = sim.dt_report
    text = rep.describe(sim.dt)
    sim.messages.append(text)
    bound = rep.stability_bound
    if sim.dt > bound:
        raise StudyError(
            f"run.dt: {sim.dt:.4g} s is above the stability bound {bound:.4g} s "
            f"(the smaller of 2/omega of the stiffest contact and the Rayleigh time); "
            f"{text}. Use dt <= {RAYLEIGH_WARN_FRACTION * rep.rayleigh_time:.3g} s "
            f"(20 % of the Rayleigh time) or run.dt_rayleigh_fraction: 0.1")
    if sim.dt > RAYLEIGH_WARN_FRACTION * rep.rayleigh_time:
        sim.messages.append(
            f"warning: dt is {100 * sim.dt / rep.rayleigh_time:.3g} % of the Rayleigh "
            f"time (above 20 %); packings may not be resolved")
