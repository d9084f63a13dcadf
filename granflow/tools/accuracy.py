"""Speed against error on a user's own study: ``granflow accuracy STUDY``.

The settings that make a DEM run cheap — a large time step, a reduced stiffness (Lommen
et al. 2014, *DEM speedup: stiffness effects on behavior of bulk material*, Particuology
12), a neighbour skin — each trade accuracy for speed in a way that depends on the case.
:func:`sweep` runs the study once per setting (through the same ``--set`` overrides a user
would type, :func:`granflow.io.study.apply_overrides`) and measures, for each, the wall time
of the time loop and the error of what the study is for against a reference.

**Cases.** Two, each with conditions that are checked; a study that meets neither is
refused with what failed and what would fit (:class:`~granflow.io.study.StudyError`):

* **bed**: a bed settled under gravity. Needs gravity; at the end of the run of the study
  as given (checked first: it is the cheapest run) and of every reference run, particles
  present, a floor (wall faces within 25 degrees of "up" carrying part of the weight) and
  a bed at rest: kinetic energy per particle below ``settled_below`` (default
  :data:`SETTLED_BELOW` = 0.01) times ``m g d`` (mean particle mass and diameter). Why
  0.01: that energy could lift each particle by at most 1 % of a diameter, below what the
  bed metrics resolve (heights of whole particles, contacts from overlaps), while a bed
  still falling or flowing has particles that have fallen diameters (0.1 and above); the
  settled beds we measured end at 1e-6 (P1) to 1e-4 (``studies/cylinder_pour.yaml``).
  Metrics: those of :func:`bed_metrics` at the end — solid fraction of a central region,
  bed height, mean coordination number — and the force on the floor, compared with the
  **reference**: the mean of ``replicates`` runs at a very small time step
  (``reference_fraction`` of the Rayleigh time, unreduced stiffness, default skin).
* **impact**: exactly two particles at the start, approaching and not yet touching, that
  collide within the run (it may go on to 20 x its duration) with no wall touched during
  the contact. Metrics: contact duration, largest overlap and coefficient of restitution,
  compared with the contact law's analytic values for the *unreduced* stiffness
  (``contact_time``, ``max_overlap``, the study's restitution); the reference run is
  reported too, to show the floor of the method.

``case="auto"`` picks impact for exactly two particles at the start and bed otherwise, then
checks the case like one named; the report says which and why.

**Scatter.** A granular bed settles chaotically: two runs that differ in anything end in
different micro-states, so even a perfect integrator shows a scatter (of the order of
1/sqrt(particles in the region)) below which errors mean nothing. The reference is run
``replicates`` times with the seed of every random choice (the ``seed`` override, so the
insertion) set to the study's seed + 0, 1, ...; a metric's **scatter** is the sample
standard deviation of those runs relative to the target, and an error below it reads
"within scatter". With ``replicate_settings`` every setting runs as many replicates and is
reported by their mean. A study whose seed changes nothing (explicit positions) gives two
identical runs; the replicates stop there, and a bed then has no scatter estimate (NaN:
its errors still include the chaos of the packing), an impact a scatter of 0 (a
collision of two spheres is not chaotic).

The sweep: every dt fraction of ``dt_fractions`` for every stiffness factor of
``moduli`` (dt as a fraction of the Rayleigh time of the *reduced* stiffness, so a softer
material runs with a larger dt, which is where the speed-up comes from), then every skin
of ``skins`` (in smallest diameters) at the study's own dt, and the study's own setting.
The simulated duration is the study's (``run.steps`` x its dt, or ``run.duration``).
Settings that stop are kept and marked: ``refused`` (the study was rejected at start,
e.g. ``run.dt`` above the stability bound: :class:`~granflow.io.study.StudyError`) or
``unstable`` (:class:`~granflow.engine.simulation.InstabilityError` during the run).

Cost: each run simulates the study's full duration, so the sweep costs about
``sum(study dt / dt of each run)`` study runs -- with the defaults, for a study at 8 % of
the Rayleigh time, some 20 study runs for the settings and 16 per reference replicate
(0.5 %): about 70 with three replicates. For a large study shorten it (``--set
run.steps=...`` or ``run.duration``, as long as the bed still settles) or sweep a smaller
copy of the case; the errors of a cheap setting on a small copy are a fair guide.

**Each run's own figures.** Beside the errors, every run reports the accuracy figures
it shows of itself (:mod:`granflow.engine.accuracy`), no reference needed: the energy
balance's residual relative to the energy put in (NaN for a contact law without the
spring-dashpot form or with ``run.energy_balance: false``) and the largest overlap /
radius; a setting with replicates reports the worst of them. A residual that grows as dt
does is the time step costing accuracy even where the bed's metrics stay within their
scatter.

Metric definitions: those of :mod:`granflow_analyses.bed` (the same functions record
them as analyses during a run or on a written trajectory, and ``benchmarks/`` use them
on the output of other codes, so that the numbers compare). Gravity is assumed along -z:

* **bed height** ``H``: mean over lateral columns (side 2 mean diameters) of the highest
  sphere top, minus the floor (default: the lowest sphere bottom);
* **central region**: the bed's lateral extent and height, less a margin of 4 mean
  diameters on every side;
* **solid fraction**: the volume of the spheres inside the central region over its
  volume, each sphere's part inside computed exactly (cut spheres too);
* **coordination number**: the mean number of particle contacts (centre distance below
  r_i + r_j, from positions) of the particles whose centres lie in the central region;
* **floor force** (of a simulation): the sum over particle-wall contacts whose wall
  normal lies within 25 degrees of "up" of the normal force times n . up, averaged over
  the last 2 % of the steps, reported as a fraction of the particles' weight (below 1
  where side walls carry part of the weight by friction).
"""

from __future__ import annotations

import csv
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

#: default sweep values
DT_FRACTIONS = (0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.4)
MODULI = (1.0, 0.1, 0.01)
SKINS = (0.05, 0.1, 0.2, 0.4)
REFERENCE_FRACTION = 0.005
REPLICATES = 3
#: a bed is settled when its kinetic energy per particle is below this times m g d
SETTLED_BELOW = 0.01
CASES = ("auto", "bed", "impact")

BED_METRICS = ("solid_fraction", "bed_height", "coordination", "floor_force")
IMPACT_METRICS = ("contact_duration", "max_overlap", "restitution")


# ----------------------------------------------------------------------------- bed metrics
# one definition of each, in the analyses plugin (also recorded by its analyses)
from granflow_analyses.bed import (  # noqa: E402
    bed_height,
    bed_metrics,
    box_solid_fraction,
    central_region,
    contact_counts,
    floor_normal_force,
    hertz_floor_force,
)

#: the solid fraction of a box [lo, hi] (exact sphere volumes)
solid_fraction = box_solid_fraction

__all__ = ["bed_height", "bed_metrics", "central_region", "contact_counts",
           "floor_normal_force", "hertz_floor_force", "solid_fraction", "sweep"]


# ----------------------------------------------------------------------------- the sweep

@dataclass
class Setting:
    label: str
    dt_fraction: float
    modulus_factor: float = 1.0
    skin: float | None = None          # [m]; None: the study's (or granflow's default)
    kind: str = "dt"                   # reference, study, dt, skin


@dataclass
class Result:
    setting: Setting
    status: str = "ok"                 # ok, unstable, refused
    message: str = ""
    dt: float = math.nan
    steps: int = 0
    steps_done: int = 0
    particles: int = 0
    wall_seconds: float = math.nan     # of one run (the mean over replicates)
    metrics: dict[str, float] = field(default_factory=dict)   # mean over replicates
    errors: dict[str, float] = field(default_factory=dict)    # relative to the target
    #: the reference's replicate scatter relative to the target: what an error is held to
    scatter: dict[str, float] = field(default_factory=dict)
    #: sample standard deviation of this result's own replicates (absolute; NaN for one)
    spread: dict[str, float] = field(default_factory=dict)
    seeds: list[int] = field(default_factory=list)
    replicate_metrics: list[dict[str, float]] = field(default_factory=list)
    #: what the case checks look at: particles and energies at the end, contact events
    facts: dict[str, float] = field(default_factory=dict)

    @property
    def error(self) -> float:
        """The largest relative error of the metrics (NaN if none)."""
        vals = [v for v in self.errors.values() if math.isfinite(v)]
        return max(vals) if vals else math.nan

    @property
    def worst(self) -> str | None:
        """The metric with the largest relative error."""
        vals = {k: v for k, v in self.errors.items() if math.isfinite(v)}
        return max(vals, key=vals.__getitem__) if vals else None

    def within_scatter(self, metric: str) -> bool:
        """Whether this metric's error is no larger than the reference's scatter."""
        e, s = self.errors.get(metric, math.nan), self.scatter.get(metric, math.nan)
        return math.isfinite(e) and math.isfinite(s) and e <= s

    @property
    def beyond_scatter(self) -> list[str]:
        """The metrics whose error exceeds the scatter (or has no scatter to compare)."""
        return [k for k, e in self.errors.items()
                if math.isfinite(e) and not self.within_scatter(k)]

    @property
    def particle_steps_per_second(self) -> float:
        if not self.wall_seconds > 0:
            return math.nan
        return self.particles * self.steps_done / self.wall_seconds


@dataclass
class SweepReport:
    study: str
    case: str                          # bed or impact
    rayleigh_time: float
    duration: float
    study_dt: float
    min_diameter: float
    metric_names: tuple[str, ...]
    reference: Result
    results: list[Result]
    analytic: dict[str, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    case_reason: str = ""              # why this case: named, or what auto saw
    #: the reference's scatter relative to the target, per metric (NaN: no estimate)
    scatter: dict[str, float] = field(default_factory=dict)

    @property
    def all_results(self) -> list[Result]:
        return [self.reference, *self.results]


def _num(v: float) -> str:
    return repr(float(v))


def _overrides(setting: Setting, duration: float, materials: dict[str, float],
               seed: int | None = None) -> list[str]:
    out = ["output=null", "run.dt=null", f"run.dt_rayleigh_fraction={_num(setting.dt_fraction)}",
           "run.steps=null", f"run.duration={_num(duration)}"]
    if setting.modulus_factor != 1.0:
        for name, e in materials.items():
            out.append(f"materials.{name}.youngs_modulus={_num(e * setting.modulus_factor)}")
    if setting.skin is not None:
        out.append(f"run.skin={_num(setting.skin)}")
    if seed is not None:
        out.append(f"seed={int(seed)}")
    return out


def _relative(value: float, ref: float) -> float:
    if not (math.isfinite(value) and math.isfinite(ref)):
        return math.nan
    scale = abs(ref)
    return abs(value - ref) / scale if scale > 0 else abs(value - ref)


class _ImpactProbe:
    """Contact duration, largest overlap and restitution of a two-particle collision."""

    def __init__(self, sim: Any) -> None:
        self.sim = sim
        self.prev_overlap = None
        self.prev_time = 0.0
        self.start = math.nan
        self.end = math.nan
        self.fn_last = (0.0, 0.0)      # the last two positive normal forces
        self.max_overlap = 0.0
        self.v_before = self._vn()
        self.v_after = math.nan
        self.in_contact = False
        self.wall_touched = False

    def _geometry(self) -> tuple[float, np.ndarray]:
        st = self.sim.state
        p, r = st.live("position"), st.live("radius")
        d = p[0] - p[1]
        dist = float(np.linalg.norm(d))
        return float(r[0] + r[1] - dist), d / dist

    def _vn(self) -> float:
        st = self.sim.state
        v = st.live("velocity")
        _, n = self._geometry()
        return float((v[0] - v[1]) @ n)

    def after_step(self) -> None:
        sim = self.sim
        overlap, _ = self._geometry()
        fn = float(sim.pair_fn.max()) if sim.pair_fn.size else 0.0
        t = sim.time
        if fn > 0.0 and not self.in_contact and math.isnan(self.start):
            self.in_contact = True
            # contact began where the overlap crossed zero (linear in the last step)
            po = self.prev_overlap if self.prev_overlap is not None else 0.0
            frac = -po / (overlap - po) if overlap != po and po < 0 else 0.0
            self.start = self.prev_time + min(max(frac, 0.0), 1.0) * (t - self.prev_time)
        if self.in_contact:
            self.max_overlap = max(self.max_overlap, overlap)
            nw = sim.wall_contacts.count
            if nw and bool((sim.wc_fn[:nw] > 0.0).any()):
                self.wall_touched = True
            if fn > 0.0:
                self.fn_last = (self.fn_last[1], fn)
            else:
                # the force vanished in the last step: extrapolate the last two forces
                f1, f2 = self.fn_last
                dt = t - self.prev_time
                slope = (f2 - f1) / dt if f1 > 0 else -f2 / dt
                extra = min(-f2 / slope, dt) if slope < 0 else dt
                self.end = self.prev_time + extra
                self.in_contact = False
                self.v_after = self._vn()
        self.prev_overlap = overlap
        self.prev_time = t

    @property
    def done(self) -> bool:
        return not self.in_contact and math.isfinite(self.end)

    def metrics(self) -> dict[str, float]:
        duration = self.end - self.start
        e = -self.v_after / self.v_before if self.v_before != 0 else math.nan
        return {"contact_duration": duration, "max_overlap": self.max_overlap,
                "restitution": e}


def _impact_analytic(sim: Any) -> dict[str, float]:
    st = sim.state
    r, m, mat = st.live("radius"), st.live("mass"), st.live("material")
    v = st.live("velocity")
    p = st.live("position")
    n = (p[0] - p[1]) / np.linalg.norm(p[0] - p[1])
    speed = abs(float((v[0] - v[1]) @ n))
    r_eff = float(r[0] * r[1] / (r[0] + r[1]))
    m_eff = float(m[0] * m[1] / (m[0] + m[1]))
    a, b = int(mat[0]), int(mat[1])
    law = sim.contact_law
    return {"contact_duration": law.contact_time(a, b, r_eff, m_eff, speed),
            "max_overlap": law.max_overlap(a, b, r_eff, m_eff, speed),
            "restitution": float(sim.materials.restitution[a, b]),
            "impact_speed": speed}




def run_setting(path: str | Path, overrides: Sequence[str], setting: Setting,
                duration: float, materials: dict[str, float], case: str,
                seed: int | None = None) -> Result:
    """Run one setting of the sweep once and measure it (wall time of the time loop only);
    ``seed``: the study's seed replaced (a replicate)."""
    from granflow.engine.simulation import InstabilityError, Simulation
    from granflow.io.study import StudyError, load_study

    res = Result(setting)
    if seed is not None:
        res.seeds = [int(seed)]
    try:
        loaded = load_study(path, [*overrides, *_overrides(setting, duration, materials, seed)])
        sim = Simulation.from_study(loaded)
    except StudyError as exc:
        res.status, res.message = "refused", str(exc)
        return res
    res.dt, res.steps, res.particles = sim.dt, sim.total_steps, sim.state.n
    probe = _ImpactProbe(sim) if case == "impact" else None
    average_from = sim.total_steps - max(1, sim.total_steps // 50)
    floor_sum, floor_n = 0.0, 0
    # an impact runs on past the study's duration until the contact has ended (a softer
    # material touches for longer), up to 20 times that duration
    limit = sim.total_steps if probe is None else 20 * sim.total_steps
    t0 = time.perf_counter()
    try:
        for k in range(limit):
            if probe is not None:
                if k >= sim.total_steps and probe.done:
                    break
                sim.step()
                probe.after_step()
                continue
            sim.step()
            if k >= average_from:
                floor_sum += floor_normal_force(sim)
                floor_n += 1
    except InstabilityError as exc:
        res.status, res.message = "unstable", str(exc)
    res.wall_seconds = time.perf_counter() - t0
    res.steps_done = sim.step_count
    if res.status != "ok":
        return res
    st = sim.state
    ke = sum(sim.kinetic_energy)
    res.facts = {"time": sim.time, "particles_end": float(st.n)}
    # the run's own accuracy figures (granflow.engine.accuracy), no reference needed
    res.facts["energy_residual"] = float(
        sim.accuracy.energy_balance(sim).get("residual_relative", math.nan))
    res.facts["max_overlap_fraction"] = float(sim.accuracy.max_overlap)
    if st.n:
        # the energy scale of a settled bed: lifting a mean particle by a mean diameter
        g = float(np.linalg.norm(sim.gravity))
        res.facts["energy_per_particle"] = ke / st.n
        res.facts["energy_scale"] = (float(st.live("mass").mean()) * g
                                     * 2.0 * float(st.live("radius").mean()))
    if probe is not None:
        res.metrics = probe.metrics()
        res.facts.update(contact_started=float(math.isfinite(probe.start)),
                         contact_ended=float(math.isfinite(probe.end)),
                         wall_touched=float(probe.wall_touched))
    elif st.n:
        pos, rad = st.live("position"), st.live("radius")
        bm = bed_metrics(pos, rad)
        weight = float(st.live("mass").sum() * np.linalg.norm(sim.gravity))
        res.metrics = {k: bm[k] for k in ("solid_fraction", "bed_height", "coordination")}
        res.metrics["floor_force"] = (floor_sum / floor_n / weight if floor_n and weight > 0
                                      else math.nan)
        res.facts["floor_force"] = floor_sum / floor_n if floor_n else 0.0
    else:
        res.metrics = {k: math.nan for k in BED_METRICS}
        res.facts["floor_force"] = 0.0
    res.metrics["kinetic_energy"] = ke
    return res


def _run_setting_task(args: tuple) -> Result:
    """:func:`run_setting` of one tuple of its arguments (what a Dask worker is sent)."""
    return run_setting(*args)


def run_replicates(path: str | Path, overrides: Sequence[str], setting: Setting,
                   duration: float, materials: dict[str, float], case: str,
                   seeds: Sequence[int], check: Callable[[Result], None] | None = None,
                   pool: Callable[[Callable, list], list] | None = None) -> Result:
    """Run a setting once per seed (stopping after two identical runs: the seed then
    changes nothing) and combine: the mean of each metric, its sample standard deviation
    in ``spread`` (0 for identical runs, NaN for one run), the mean wall time. ``check``
    sees each replicate as it finishes (and may refuse the case). A replicate that does
    not finish makes the result that replicate's. ``pool(fn, args)``: runs ``fn`` over
    ``args`` side by side (a Dask cluster, :class:`granflow.sweep.cluster.DaskPool`):
    every seed is run then, and only the first two kept if those are identical."""
    if pool is not None:
        ran = pool(_run_setting_task, [(path, overrides, setting, duration, materials,
                                        case, seed) for seed in seeds])
        return combine_replicates(ran, seeds, check)
    runs: list[Result] = []
    for seed in seeds:
        res = run_setting(path, overrides, setting, duration, materials, case, seed)
        runs.append(res)
        if res.status != "ok":
            break
        if check is not None:  # at once: a refused case runs no more replicates
            check(res)
        if len(runs) == 2 and runs[0].metrics == runs[1].metrics:
            break
    return combine_replicates(runs, seeds)


def combine_replicates(ran: Sequence[Result], seeds: Sequence[int],
                       check: Callable[[Result], None] | None = None) -> Result:
    """One result of the replicates ``ran`` of a setting (in the order of their seeds;
    see :func:`run_replicates`)."""
    runs: list[Result] = []
    for seed, res in zip(seeds, ran, strict=False):
        if res.status != "ok":
            if len(seeds) > 1:
                res.message = f"seed {seed}: {res.message}"
            return res
        if check is not None:
            check(res)
        runs.append(res)
        if len(runs) == 2 and runs[0].metrics == runs[1].metrics:
            break
    values = {k: [r.metrics[k] for r in runs] for k in runs[0].metrics}
    identical = len(runs) == 2 and runs[0].metrics == runs[1].metrics
    out = runs[0]
    out.seeds = [s for r in runs for s in r.seeds]
    out.replicate_metrics = [r.metrics for r in runs]
    out.facts["identical_replicates"] = float(identical)
    out.metrics = {k: float(np.mean(v)) for k, v in values.items()}
    out.spread = {k: (0.0 if identical else float(np.std(v, ddof=1)) if len(v) > 1
                      else math.nan) for k, v in values.items()}
    out.wall_seconds = float(np.mean([r.wall_seconds for r in runs]))
    # the replicates' worst own figures
    residuals = [r.facts.get("energy_residual", math.nan) for r in runs]
    out.facts["energy_residual"] = max(residuals, key=lambda v: abs(v) if v == v else -1.0)
    out.facts["max_overlap_fraction"] = max(r.facts.get("max_overlap_fraction", math.nan)
                                            for r in runs)
    return out


def _fails_bed(res: Result, what: str, settled_below: float) -> str | None:
    """Why the end of this run is no settled bed on a floor (None: it is)."""
    f = res.facts
    t = f.get("time", math.nan)
    if not f.get("particles_end"):
        return (f"no particles are left at the end of {what} (t = {t:.4g} s): nothing to "
                "measure (none were inserted, or they all left through an outlet)")
    ratio = f["energy_per_particle"] / f["energy_scale"] if f["energy_scale"] > 0 else math.inf
    if not ratio < settled_below:
        return (f"the bed has not settled at the end of {what} (t = {t:.4g} s): kinetic "
                f"energy {f['energy_per_particle']:.3g} J per particle = {ratio:.3g} m g d "
                f"(m, d: mean particle mass and diameter; m g d = {f['energy_scale']:.3g} J), "
                f"not below the {settled_below:g} m g d of a bed at rest. What fits: a run "
                "that ends with the bed at rest (a longer run.duration, --set "
                "run.duration=...), or a copy of the study that stops once it has settled")
    if not f.get("floor_force", 0.0) > 0.0:
        return (f"no floor carries the bed at the end of {what} (t = {t:.4g} s): no wall "
                "face within 25 degrees of up pushes on the particles, so there is no floor "
                "force and no bed resting on a floor to measure. What fits: a bed on a "
                "floor wall (a plane with normal +z, a box, a cylinder with bottom: true)")
    return None


def _fails_impact(res: Result, duration: float) -> str | None:
    """Why this run is no two-sphere collision (None: it is)."""
    f = res.facts
    if not f.get("contact_started"):
        return (f"the two particles never touched within {20 * duration:.4g} s (20 x the "
                "study's duration): they miss each other or start too far apart")
    if not f.get("contact_ended"):
        return (f"the two particles were still in contact after {20 * duration:.4g} s (20 x "
                "the study's duration): no rebound to measure (do they stick?)")
    if f.get("wall_touched"):
        return ("a particle touched a wall during the collision: its contact time, overlap "
                "and restitution are no longer those of the pair alone that the analytic "
                "values describe; move the walls away or remove them")
    return None


def choose_case(case: str, sim: Any) -> tuple[str, str]:
    """The case of the sweep for the simulation at its start, and why; the conditions
    that can be checked before any run (:class:`StudyError` when they fail)."""
    from granflow.io.study import StudyError

    if case not in CASES:
        raise StudyError(f"case: {case!r} is not one of {', '.join(CASES)}")
    st = sim.state
    n = st.n
    if case == "auto":
        case = "impact" if n == 2 else "bed"
        why = (f"auto: {n} particles at the start"
               + (" (exactly two: an impact)" if n == 2 else ", not two: a bed"))
    else:
        why = "as asked"
    if case == "impact":
        if n != 2:
            raise StudyError(
                f"case impact needs exactly two particles at the start (a two-sphere "
                f"collision); this study has {n} (particles inserted later by operations do "
                "not count). What fits: a study of two particles moving towards each other; "
                "a bed that settles under gravity fits case bed")
        p, r, v = st.live("position"), st.live("radius"), st.live("velocity")
        d = p[0] - p[1]
        gap = float(np.linalg.norm(d) - r[0] - r[1])
        if gap <= 0.0:
            raise StudyError(
                f"case impact: the two particles already touch at the start (overlap "
                f"{-gap:.3g} m); the collision must begin during the run: start them apart")
        vn = float((v[0] - v[1]) @ (d / np.linalg.norm(d)))
        if not vn < 0.0:
            raise StudyError(
                f"case impact: the two particles do not approach each other (normal "
                f"relative velocity {vn:.3g} m/s, >= 0): give them velocities towards "
                "each other")
    else:
        g = float(np.linalg.norm(sim.gravity))
        if not g > 0.0:
            raise StudyError(
                f"case bed needs gravity (a bed settles under its weight); this study's "
                f"gravity is {list(map(float, sim.gravity))} m/s^2. What fits: gravity such "
                "as [0, 0, -9.81]; a collision of exactly two particles fits case impact")
    return case, why


def plan(dt_fractions: Sequence[float], moduli: Sequence[float], skins: Sequence[float],
         study_fraction: float, min_diameter: float) -> list[Setting]:
    """The settings of a sweep (without the reference)."""
    out = [Setting("study", study_fraction, 1.0, None, "study")]
    for f in moduli:
        for fr in dt_fractions:
            out.append(Setting(f"dt {100 * fr:g} % E x{f:g}", fr, f, None, "dt"))
    for s in skins:
        out.append(Setting(f"skin {s:g} d", study_fraction, 1.0, s * min_diameter, "skin"))
    return out


def sweep(path: str | Path, overrides: Sequence[str] = (),
          dt_fractions: Sequence[float] = DT_FRACTIONS, moduli: Sequence[float] = MODULI,
          skins: Sequence[float] = SKINS, reference_fraction: float = REFERENCE_FRACTION,
          case: str = "auto",
          progress: Callable[[Result], None] | None = None,
          replicates: int = REPLICATES, replicate_settings: bool = False,
          settled_below: float = SETTLED_BELOW,
          pool: Callable[[Callable, list], list] | None = None) -> SweepReport:
    """Run the sweep on the study at ``path`` (with ``overrides``); see the module doc.
    ``pool(fn, args)`` runs ``fn`` over ``args`` side by side, in order (the Dask cluster
    of ``granflow sweep``: :class:`granflow.sweep.cluster.DaskPool`); without it the runs
    follow one another in this process. With a pool the runs of the settings go out
    together once the reference has run, and share the machine: their wall times are
    those of runs side by side."""
    from granflow.engine.simulation import Simulation
    from granflow.io.study import StudyError, load_study

    if not (isinstance(replicates, int) and replicates >= 1):
        raise StudyError(f"replicates: {replicates!r} is not a whole number >= 1")
    if not settled_below > 0:
        raise StudyError(f"settled_below: {settled_below!r} is not > 0")
    overrides = list(overrides)
    base_loaded = load_study(path, [*overrides, "output=null"])
    base = Simulation.from_study(base_loaded)
    case, why = choose_case(case, base)  # before the first step: the state at the start
    base.step()  # compile the step kernels once, so that no timed run pays for them
    st = base.state
    t_r = base.dt_report.rayleigh_time
    duration = base.dt * base.total_steps
    study_fraction = base.dt / t_r
    min_diameter = 2.0 * float(st.live("radius").min()) if st.n else math.nan
    materials = {name: float(m.youngs_modulus) for name, m in base.study.materials.items()}
    analytic = _impact_analytic(base) if case == "impact" else {}
    seeds = [int(base.study.seed) + i for i in range(replicates)]
    notes = []
    if case == "bed" and np.linalg.norm(base.gravity[:2]) > 1e-12:
        notes.append("bed metrics assume gravity along -z; this study's is not")
    names = IMPACT_METRICS if case == "impact" else BED_METRICS
    if skins and not math.isfinite(min_diameter):
        notes.append("no particles at the start: the skin sweep (in smallest diameters) "
                     "was left out")
        skins = ()
    setting_seeds = seeds if replicate_settings else seeds[:1]

    def refuse(reason: str) -> None:
        raise StudyError(f"case {case} ({why}): {reason}")

    def check_bed(what: str) -> Callable[[Result], None]:
        def check(res: Result) -> None:
            reason = _fails_bed(res, f"{what} (seed {res.seeds[0]})", settled_below)
            if reason:
                refuse(reason)
        return check

    def check_impact(res: Result) -> None:
        reason = _fails_impact(res, duration)
        if reason:
            refuse(reason)

    settings = plan(dt_fractions, moduli, skins, study_fraction, min_diameter)
    done: dict[int, Result] = {}
    if case == "bed":
        # the cheapest run first: a study that does not end settled is refused before the
        # reference is paid for
        done[0] = run_replicates(path, overrides, settings[0], duration, materials, case,
                                 setting_seeds, check_bed("the run of the study as given"),
                                 pool=pool)
        if progress:
            progress(done[0])
    ref_setting = Setting(f"reference {100 * reference_fraction:g} %", reference_fraction,
                          1.0, None, "reference")
    ref = run_replicates(path, overrides, ref_setting, duration, materials, case, seeds,
                         check_bed("the reference run") if case == "bed" else check_impact,
                         pool=pool)
    if progress:
        progress(ref)
    if ref.status != "ok":
        raise StudyError(f"the reference run ({100 * reference_fraction:g} % of the Rayleigh "
                         f"time) did not finish: {ref.status}: {ref.message}")
    target = analytic if case == "impact" else ref.metrics
    identical = bool(ref.facts.get("identical_replicates"))
    if identical and case == "bed":
        scatter = {k: math.nan for k in names}
        notes.append("the seed changes nothing in this study (no random insertion): two "
                     "replicates were identical, so there is no scatter estimate; a bed's "
                     "errors still include the scatter of its chaotic packing")
    else:
        scatter = {k: _relative(target[k] + ref.spread[k], target[k]) for k in names}
        if identical:
            notes.append("the seed changes nothing in this study: the replicates were "
                         "identical (scatter 0)")
    ref.errors = ({k: _relative(ref.metrics[k], analytic[k]) for k in names}
                  if case == "impact" else {k: 0.0 for k in names})
    ref.scatter = dict(scatter)
    each_seeds = setting_seeds[:1] if identical else setting_seeds
    if pool is not None:
        # every setting's runs at once: the cluster runs them side by side
        todo = [i for i in range(len(settings)) if i not in done]
        calls = [(path, overrides, settings[i], duration, materials, case, seed)
                 for i in todo for seed in each_seeds]
        ran = pool(_run_setting_task, calls)
        for k, i in enumerate(todo):
            done[i] = combine_replicates(
                ran[k * len(each_seeds):(k + 1) * len(each_seeds)], each_seeds)
            if progress:
                progress(done[i])
    results = []
    for i, setting in enumerate(settings):
        res = done.get(i)
        if res is None:
            res = run_replicates(path, overrides, setting, duration, materials, case,
                                 each_seeds)
            if progress:
                progress(res)
        if res.status == "refused":
            # the dt asked for (every modulus scaled alike: T_R goes as 1/sqrt(G))
            res.dt = setting.dt_fraction * t_r / math.sqrt(setting.modulus_factor)
        if res.status == "ok":
            res.errors = {k: _relative(res.metrics[k], target[k]) for k in names}
            res.scatter = dict(scatter)
        results.append(res)
    return SweepReport(str(path), case, t_r, duration, base.dt, min_diameter, names, ref,
                       results, analytic, notes, why, scatter)


# ----------------------------------------------------------------------------- reporting

_SHORT = {"solid_fraction": "phi", "bed_height": "H [m]", "coordination": "Z",
          "floor_force": "F_floor/W", "contact_duration": "t_c [s]",
          "max_overlap": "d_max [m]", "restitution": "e"}


def _pct(v: float) -> str:
    return f"{100 * v:.2g}%"


def _cell(report: SweepReport, r: Result, k: str) -> str:
    """A metric of a result: its value, its error and the scatter it is held to."""
    v = r.metrics.get(k, math.nan)
    if math.isnan(v):
        return ""
    e, s = r.errors.get(k, math.nan), r.scatter.get(k, math.nan)
    if r is report.reference and report.case == "bed":
        # the reference is the target: show its own replicate scatter
        return f"{v:.4g} ±{_pct(s)}" if math.isfinite(s) else f"{v:.4g}"
    if math.isnan(e):
        return f"{v:.4g}"
    if r.within_scatter(k):
        return f"{v:.4g} (within ±{_pct(s)})"
    return f"{v:.4g} ({_pct(e)} ±{_pct(s)})" if math.isfinite(s) else f"{v:.4g} ({_pct(e)})"


def _verdict(report: SweepReport, r: Result) -> str:
    if r.status != "ok" or not r.errors:
        return ""
    if r is report.reference and report.case == "bed":
        return "(target)"
    if not any(math.isfinite(s) for s in r.scatter.values()):
        return "no scatter estimate"
    beyond = r.beyond_scatter
    return "within scatter" if not beyond else ", ".join(_SHORT[k] for k in beyond)


def _figure(value: float | None, spec: str) -> str:
    return "" if value is None or not math.isfinite(value) else format(value, spec)


def format_table(report: SweepReport) -> str:
    head = ["setting", "runs", "dt %T_R", "dt [s]", "E x", "skin [d]", "status", "wall [s]",
            "M p-steps/s", "residual", "overlap/r"] + [
            _SHORT[k] for k in report.metric_names] + ["max rel err", "beyond scatter"]
    rows = [head]
    if report.case == "impact":
        rows.append(["analytic"] + [""] * 10
                    + [f"{report.analytic[k]:.5g}" for k in report.metric_names] + ["", ""])
    for r in report.all_results:
        s = r.setting
        skin = "" if s.skin is None else f"{s.skin / report.min_diameter:.3g}"
        row = [s.label, str(len(r.seeds)) if r.seeds else "", f"{100 * s.dt_fraction:.3g}",
               "" if math.isnan(r.dt) else f"{r.dt:.3g}", f"{s.modulus_factor:g}", skin,
               r.status, "" if math.isnan(r.wall_seconds) else f"{r.wall_seconds:.3g}",
               "" if math.isnan(r.particle_steps_per_second)
               else f"{r.particle_steps_per_second / 1e6:.3g}",
               _figure(r.facts.get("energy_residual"), "+.2e"),
               _figure(r.facts.get("max_overlap_fraction"), ".3g")]
        row += [_cell(report, r, k) for k in report.metric_names]
        row.append("" if math.isnan(r.error) else f"{100 * r.error:.3g} %")
        row.append(_verdict(report, r))
        rows.append(row)
    widths = [max(len(row[c]) for row in rows) for c in range(len(head))]
    lines = ["  ".join(v.ljust(w) for v, w in zip(row, widths, strict=True)).rstrip()
             for row in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    ref = report.reference
    against = ("analytic values of the contact law (unreduced stiffness)"
               if report.case == "impact"
               else f"the reference ({ref.setting.label}, mean of {len(ref.seeds)} runs)")
    lines.append(f"case {report.case} ({report.case_reason}); errors relative to {against}; "
                 f"Rayleigh time {report.rayleigh_time:.4g} s; simulated "
                 f"{report.duration:.4g} s each")
    lines.append("residual, overlap/r: each run's own energy-balance residual (of the energy "
                 "put in) and largest overlap / radius (the worst of its replicates): what "
                 "a run shows of its resolution without a reference")
    lines.append(f"(error ±scatter): the scatter is the sample standard deviation of the "
                 f"reference's {len(ref.seeds)} runs with seeds {', '.join(map(str, ref.seeds))}"
                 " (they differ in nothing else), relative; an error no larger reads 'within'")
    for r in report.results:
        if r.status != "ok":
            lines.append(f"{r.setting.label}: {r.status}: {r.message.splitlines()[0][:300]}")
    lines.extend(report.notes)
    return "\n".join(lines)


def write_csv(report: SweepReport, path: str | Path) -> None:
    names = list(report.metric_names)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["setting", "kind", "dt_rayleigh_fraction", "dt_s", "modulus_factor",
                    "skin_m", "status", "replicates", "seeds", "steps", "steps_done",
                    "wall_seconds", "particle_steps_per_second", *names, "kinetic_energy",
                    "energy_residual_relative", "max_overlap_fraction",
                    *[f"rel_error_{k}" for k in names],
                    *[f"rel_scatter_{k}" for k in names],
                    *[f"within_scatter_{k}" for k in names],
                    *[f"std_{k}" for k in names], "max_rel_error", "beyond_scatter",
                    "message"])
        for r in report.all_results:
            s = r.setting
            ok = r.status == "ok"
            w.writerow([s.label, s.kind, s.dt_fraction, r.dt, s.modulus_factor,
                        "" if s.skin is None else s.skin, r.status, len(r.seeds),
                        " ".join(map(str, r.seeds)), r.steps, r.steps_done,
                        r.wall_seconds, r.particle_steps_per_second,
                        *[r.metrics.get(k, "") for k in [*names, "kinetic_energy"]],
                        r.facts.get("energy_residual", ""),
                        r.facts.get("max_overlap_fraction", ""),
                        *[r.errors.get(k, "") for k in names],
                        *[r.scatter.get(k, "") for k in names],
                        *[int(r.within_scatter(k)) if ok and k in r.errors else ""
                          for k in names],
                        *[r.spread.get(k, "") for k in names], r.error,
                        " ".join(r.beyond_scatter) if ok else "",
                        r.message.replace("\n", " ")])


def plot(report: SweepReport, path: str | Path) -> str | None:
    """Write a PNG of wall time against error, each point with the reference's scatter of
    its worst metric as an error bar; returns a note instead if matplotlib is missing."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return f"matplotlib is not installed (pip install matplotlib): no plot written to {path}"
    fig, ax = plt.subplots(figsize=(7, 5))
    ok = [r for r in report.results if r.status == "ok"]
    scat = [s for s in report.scatter.values() if math.isfinite(s) and s > 0]
    errs = [r.error for r in ok if r.error > 0] + scat or [1e-3]
    floor_y = min(errs) / 3  # where errors of zero (the reference) are drawn
    top_y = max(max(errs) * 3, 1.0)
    walls = [r.wall_seconds for r in report.all_results if r.wall_seconds > 0] or [1.0]

    def y(r: Result) -> float:
        return max(r.error, floor_y)

    def bar(r: Result) -> float:
        s = r.scatter.get(r.worst or "", math.nan)
        return s if math.isfinite(s) else 0.0

    def points(series: list[Result], fmt: str, **kw: Any) -> None:
        ys = [y(r) for r in series]
        bars = [bar(r) for r in series]
        # on the log axis a bar reaching zero is cut at a tenth of the value
        lower = [min(b, 0.9 * v) for b, v in zip(bars, ys, strict=True)]
        ax.errorbar([r.wall_seconds for r in series], ys, yerr=[lower, bars], fmt=fmt,
                    capsize=2, **kw)

    if scat:
        ax.axhspan(floor_y / 3, max(scat), color="0.85", zorder=0,
                   label=f"reference scatter ({len(report.reference.seeds)} seeds), "
                   "largest of the metrics")
    moduli = sorted({r.setting.modulus_factor for r in report.results
                     if r.setting.kind == "dt"}, reverse=True)
    for f in moduli:
        series = [r for r in ok if r.setting.kind == "dt" and r.setting.modulus_factor == f]
        series.sort(key=lambda r: r.setting.dt_fraction)
        if not series:
            continue
        points(series, "o-", label=f"dt sweep, E x {f:g}")
        for r in series:
            ax.annotate(f"{100 * r.setting.dt_fraction:g}%", (r.wall_seconds, y(r)),
                        fontsize=7, xytext=(3, 3), textcoords="offset points")
    skins = [r for r in ok if r.setting.kind == "skin"]
    if skins:
        points(skins, "s", mfc="none", label="skin sweep (study dt)")
        for r in skins:
            ax.annotate(f"{r.setting.skin / report.min_diameter:g} d", (r.wall_seconds, y(r)),
                        fontsize=7, xytext=(3, -9), textcoords="offset points")
    for r in ok:
        if r.setting.kind == "study":
            points([r], "*", ms=14, label="study as given")
    ref = report.reference
    ref_y = (max(ref.error, floor_y) if report.case == "impact"
             else max(scat) if scat else floor_y)
    ax.plot([ref.wall_seconds], [ref_y], "kD", label=ref.setting.label)
    unstable = [r for r in report.results if r.status == "unstable"]
    for r in unstable:
        x = r.wall_seconds if r.wall_seconds > 0 else min(walls)
        ax.plot([x], [top_y], "rx", ms=9)
        ax.annotate(r.setting.label, (x, top_y), fontsize=6, rotation=20, xytext=(2, -10),
                    textcoords="offset points", color="r")
    if unstable:
        ax.plot([], [], "rx", label="went unstable (at its wall time until the stop)")
    refused = [r.setting.label for r in report.results if r.status == "refused"]
    if refused:
        ax.text(0.01, 0.01, "refused at start (dt above the stability bound):\n"
                + "\n".join(", ".join(refused[i:i + 4]) for i in range(0, len(refused), 4)),
                transform=ax.transAxes, fontsize=6, color="r", va="bottom")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_ylim(bottom=floor_y / 3)
    ax.set_xlabel("wall time of the time loop [s]")
    ax.set_ylabel("largest relative error of " + ", ".join(_SHORT[k] for k in
                                                          report.metric_names)
                  + "\n(bars: reference scatter of that metric)", fontsize=8)
    against = "analytic" if report.case == "impact" else "reference runs"
    ax.set_title(f"{Path(report.study).name}: speed against error ({against})", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return None
