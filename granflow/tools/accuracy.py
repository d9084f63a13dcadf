"""Speed against error on a user's own study: ``granflow accuracy STUDY``.

The settings that make a DEM run cheap — a large time step, a reduced stiffness (Lommen
et al. 2014, *DEM speedup: stiffness effects on behavior of bulk material*, Particuology
12), a neighbour skin — each trade accuracy for speed in a way that depends on the case.
:func:`sweep` runs the study once per setting (through the same ``--set`` overrides a user
would type, :func:`granflow.io.study.apply_overrides`) and measures, for each, the wall time
of the time loop and the error of what the study is for against a reference:

* **settled bed** (any study with more than two particles): the metrics of
  :func:`bed_metrics` at the end of the run — solid fraction of a central region, bed
  height, mean coordination number — and the force on the floor, each compared with a
  **reference run** at a very small time step (``reference_fraction`` of the Rayleigh
  time, unreduced stiffness, default skin). A granular bed settles chaotically: two runs
  that differ in anything end in different micro-states, so even a perfect integrator
  shows a scatter floor (of the order of 1/sqrt(particles in the region)) below which
  errors mean nothing.
* **two-sphere impact** (a study with exactly two particles): contact duration, largest
  overlap and coefficient of restitution, compared with the contact law's analytic values
  for the *unreduced* stiffness (``contact_time``, ``max_overlap``, the study's
  restitution); the reference run is also reported, to show the floor of the method.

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
the Rayleigh time, some 40 study runs, half of them in the reference (0.5 %). For a large
study shorten it (``--set run.steps=...`` or ``run.duration``) or sweep a smaller copy
of the case; the errors of a cheap setting on a small copy are a fair guide.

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
    wall_seconds: float = math.nan
    metrics: dict[str, float] = field(default_factory=dict)
    errors: dict[str, float] = field(default_factory=dict)

    @property
    def error(self) -> float:
        """The largest relative error of the metrics (NaN if none)."""
        vals = [v for v in self.errors.values() if math.isfinite(v)]
        return max(vals) if vals else math.nan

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

    @property
    def all_results(self) -> list[Result]:
        return [self.reference, *self.results]


def _num(v: float) -> str:
    return repr(float(v))


def _overrides(setting: Setting, duration: float, materials: dict[str, float]) -> list[str]:
    out = ["output=null", "run.dt=null", f"run.dt_rayleigh_fraction={_num(setting.dt_fraction)}",
           "run.steps=null", f"run.duration={_num(duration)}"]
    if setting.modulus_factor != 1.0:
        for name, e in materials.items():
            out.append(f"materials.{name}.youngs_modulus={_num(e * setting.modulus_factor)}")
    if setting.skin is not None:
        out.append(f"run.skin={_num(setting.skin)}")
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
                duration: float, materials: dict[str, float], case: str) -> Result:
    """Run one setting of the sweep and measure it (wall time of the time loop only)."""
    from granflow.engine.simulation import InstabilityError, Simulation
    from granflow.io.study import StudyError, load_study

    res = Result(setting)
    try:
        loaded = load_study(path, [*overrides, *_overrides(setting, duration, materials)])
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
    if probe is not None:
        res.metrics = probe.metrics()
    else:
        pos, rad = st.live("position"), st.live("radius")
        bm = bed_metrics(pos, rad)
        weight = float(st.live("mass").sum() * np.linalg.norm(sim.gravity))
        res.metrics = {k: bm[k] for k in ("solid_fraction", "bed_height", "coordination")}
        res.metrics["floor_force"] = (floor_sum / floor_n / weight if floor_n and weight > 0
                                      else math.nan)
    res.metrics["kinetic_energy"] = ke
    return res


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
          progress: Callable[[Result], None] | None = None) -> SweepReport:
    """Run the sweep on the study at ``path`` (with ``overrides``); see the module doc."""
    from granflow.engine.simulation import Simulation
    from granflow.io.study import StudyError, load_study

    overrides = list(overrides)
    base_loaded = load_study(path, [*overrides, "output=null"])
    base = Simulation.from_study(base_loaded)
    base.step()  # compile the step kernels once, so that no timed run pays for them
    st = base.state
    if case == "auto":
        case = "impact" if st.n == 2 else "bed"
    if case not in ("bed", "impact"):
        raise StudyError(f"case: {case!r} is not auto, bed or impact")
    if case == "impact" and st.n != 2:
        raise StudyError(f"case impact needs a study of two particles; this one has {st.n}")
    t_r = base.dt_report.rayleigh_time
    duration = base.dt * base.total_steps
    study_fraction = base.dt / t_r
    min_diameter = 2.0 * float(st.live("radius").min())
    materials = {name: float(m.youngs_modulus) for name, m in base.study.materials.items()}
    analytic = _impact_analytic(base) if case == "impact" else {}
    notes = []
    if case == "bed" and np.linalg.norm(base.gravity[:2]) > 1e-12:
        notes.append("bed metrics assume gravity along -z; this study's is not")
    names = IMPACT_METRICS if case == "impact" else BED_METRICS

    ref = run_setting(path, overrides, Setting(f"reference {100 * reference_fraction:g} %",
                                               reference_fraction, 1.0, None, "reference"),
                      duration, materials, case)
    if progress:
        progress(ref)
    if ref.status != "ok":
        raise StudyError(f"the reference run ({100 * reference_fraction:g} % of the Rayleigh "
                         f"time) did not finish: {ref.status}: {ref.message}")
    target = analytic if case == "impact" else ref.metrics
    ref.errors = ({k: _relative(ref.metrics[k], analytic[k]) for k in names}
                  if case == "impact" else {k: 0.0 for k in names})
    results = []
    for setting in plan(dt_fractions, moduli, skins, study_fraction, min_diameter):
        res = run_setting(path, overrides, setting, duration, materials, case)
        if res.status == "refused":
            # the dt asked for (every modulus scaled alike: T_R goes as 1/sqrt(G))
            res.dt = setting.dt_fraction * t_r / math.sqrt(setting.modulus_factor)
        if res.status == "ok":
            res.errors = {k: _relative(res.metrics[k], target[k]) for k in names}
        results.append(res)
        if progress:
            progress(res)
    return SweepReport(str(path), case, t_r, duration, base.dt, min_diameter, names, ref,
                       results, analytic, notes)


# ----------------------------------------------------------------------------- reporting

_SHORT = {"solid_fraction": "phi", "bed_height": "H [m]", "coordination": "Z",
          "floor_force": "F_floor/W", "contact_duration": "t_c [s]",
          "max_overlap": "d_max [m]", "restitution": "e"}


def format_table(report: SweepReport) -> str:
    head = ["setting", "dt %T_R", "dt [s]", "E x", "skin [d]", "status", "wall [s]",
            "M p-steps/s"] + [_SHORT[k] for k in report.metric_names] + ["max rel err"]
    rows = [head]
    if report.case == "impact":
        rows.append(["analytic", "", "", "", "", "", "", ""]
                    + [f"{report.analytic[k]:.5g}" for k in report.metric_names] + [""])
    for r in report.all_results:
        s = r.setting
        skin = "" if s.skin is None else f"{s.skin / report.min_diameter:.3g}"
        row = [s.label, f"{100 * s.dt_fraction:.3g}",
               "" if math.isnan(r.dt) else f"{r.dt:.3g}", f"{s.modulus_factor:g}", skin,
               r.status, "" if math.isnan(r.wall_seconds) else f"{r.wall_seconds:.3g}",
               "" if math.isnan(r.particle_steps_per_second)
               else f"{r.particle_steps_per_second / 1e6:.3g}"]
        for k in report.metric_names:
            v = r.metrics.get(k, math.nan)
            e = r.errors.get(k, math.nan)
            row.append("" if math.isnan(v) else
                       (f"{v:.4g}" if math.isnan(e) else f"{v:.4g} ({100 * e:.2g}%)"))
        row.append("" if math.isnan(r.error) else f"{100 * r.error:.3g} %")
        rows.append(row)
    widths = [max(len(row[c]) for row in rows) for c in range(len(head))]
    lines = ["  ".join(v.ljust(w) for v, w in zip(row, widths, strict=True)).rstrip()
             for row in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    ref = ("analytic values of the contact law (unreduced stiffness)" if report.case == "impact"
           else f"the reference run ({report.reference.setting.label})")
    lines.append(f"case {report.case}; errors relative to {ref}; Rayleigh time "
                 f"{report.rayleigh_time:.4g} s; simulated {report.duration:.4g} s each")
    for r in report.results:
        if r.status != "ok":
            lines.append(f"{r.setting.label}: {r.status}: {r.message.splitlines()[0][:300]}")
    lines.extend(report.notes)
    return "\n".join(lines)


def write_csv(report: SweepReport, path: str | Path) -> None:
    names = list(report.metric_names) + ["kinetic_energy"]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["setting", "kind", "dt_rayleigh_fraction", "dt_s", "modulus_factor",
                    "skin_m", "status", "steps", "steps_done", "wall_seconds",
                    "particle_steps_per_second", *names,
                    *[f"rel_error_{k}" for k in report.metric_names], "max_rel_error",
                    "message"])
        for r in report.all_results:
            s = r.setting
            w.writerow([s.label, s.kind, s.dt_fraction, r.dt, s.modulus_factor,
                        "" if s.skin is None else s.skin, r.status, r.steps, r.steps_done,
                        r.wall_seconds, r.particle_steps_per_second,
                        *[r.metrics.get(k, "") for k in names],
                        *[r.errors.get(k, "") for k in report.metric_names], r.error,
                        r.message.replace("\n", " ")])


def plot(report: SweepReport, path: str | Path) -> str | None:
    """Write a PNG of wall time against error; returns a note instead if matplotlib (the
    ``plot`` extra) is missing."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return ("matplotlib is not installed (pip install 'granflow[plot]'): "
                f"no plot written to {path}")
    fig, ax = plt.subplots(figsize=(7, 5))
    ok = [r for r in report.results if r.status == "ok"]
    errs = [r.error for r in ok if r.error > 0] or [1e-3]
    floor_y = min(errs) / 3  # where errors of zero (the reference) are drawn
    top_y = max(max(errs) * 3, 1.0)
    walls = [r.wall_seconds for r in report.all_results if r.wall_seconds > 0] or [1.0]

    def y(r: Result) -> float:
        return max(r.error, floor_y)

    moduli = sorted({r.setting.modulus_factor for r in report.results
                     if r.setting.kind == "dt"}, reverse=True)
    for f in moduli:
        series = [r for r in ok if r.setting.kind == "dt" and r.setting.modulus_factor == f]
        series.sort(key=lambda r: r.setting.dt_fraction)
        if not series:
            continue
        ax.plot([r.wall_seconds for r in series], [y(r) for r in series], "o-",
                label=f"dt sweep, E x {f:g}")
        for r in series:
            ax.annotate(f"{100 * r.setting.dt_fraction:g}%", (r.wall_seconds, y(r)),
                        fontsize=7, xytext=(3, 3), textcoords="offset points")
    skins = [r for r in ok if r.setting.kind == "skin"]
    if skins:
        ax.plot([r.wall_seconds for r in skins], [y(r) for r in skins], "s", mfc="none",
                label="skin sweep (study dt)")
        for r in skins:
            ax.annotate(f"{r.setting.skin / report.min_diameter:g} d", (r.wall_seconds, y(r)),
                        fontsize=7, xytext=(3, -9), textcoords="offset points")
    for r in ok:
        if r.setting.kind == "study":
            ax.plot([r.wall_seconds], [y(r)], "*", ms=14, label="study as given")
    ref = report.reference
    ax.plot([ref.wall_seconds], [max(ref.error, floor_y) if report.case == "impact"
                                 else floor_y], "kD", label=ref.setting.label)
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
    ax.set_xlabel("wall time of the time loop [s]")
    ax.set_ylabel("largest relative error of " + ", ".join(_SHORT[k] for k in
                                                          report.metric_names))
    against = "analytic" if report.case == "impact" else "reference run"
    ax.set_title(f"{Path(report.study).name}: speed against error ({against})", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return None
