"""Where a dense P1 step goes, on one thread: the step's phases and the pair contact
kernel's parts.

The dense bed is P1 (``studies/p1_box_settle/box_settle.yaml``) after its 15,000 settle
steps, kept in a restart file (``--state``, written on the first call; later calls load
it, so each run times the same bed). Then, on that bed:

* **step phases**: ``--steps`` steps timed phase by phase (the fused kick-drift pass,
  the contact search update, each force stage, within the contacts stage the wall
  contacts, the closing kick, the guard and the accuracy figures), CPU time of the
  process, per step; with the law's pair kernel and with the two-pass kernel it replaced,
  ``--phase-rounds`` rounds alternating, each from the restart;
* **kernel parts**: the Hertz-Mindlin pair kernel over the whole neighbour list, and its
  passes cumulatively (the batched walk; + the rest of the gather; + the law's vector
  loop; the whole kernel, i.e. + the scatter), each call on the same inputs with the
  history restored before the clock starts, rounds alternating in order, ``--repeats``
  rounds; the part of each pass is the difference of the cumulative medians;
* with ``--ab`` instead: the pair kernel against the two-pass kernel it replaced (every
  touching pair found first, then gathered batch by batch; what the fused ledger kernels
  still run): the largest relative difference of their outputs, their CPU times, and
  whole steps with each (``--steps`` steps a round from the restart, ``--repeats`` / 3
  rounds, at least 5).

    python benchmarks/p1_dense_parts.py                    # 30 rounds; 6 x 200 steps
    python benchmarks/p1_dense_parts.py --ab --repeats 45 --steps 100

CPU time: on a shared machine other work moves it least; compare numbers of one
invocation.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

import granflow  # noqa: E402, F401, I001  (before numba: its threading-layer order)
import numba  # noqa: E402
import numpy as np  # noqa: E402

from granflow.contact.batch import (  # noqa: E402
    BATCH,
    batch_scratch,
    fill_parameters,
    gather,
    gather_rest,
    scatter,
    scratch,
    touching_pairs,
    walk_batch,
)

STUDY = ROOT / "studies" / "p1_box_settle" / "box_settle.yaml"
SETTLE_STEPS = 15000


def build():
    from granflow.engine.simulation import Simulation
    from granflow.io.study import load_study

    return Simulation.from_study(load_study(STUDY, ["output=null", "run.steps=1000000"]))


def dense_bed(state: Path):
    """The simulation at the dense bed: from ``state`` if it exists, else settled now and
    saved there."""
    from granflow.engine.checkpoint import load_checkpoint, save_checkpoint

    sim = build()
    if state.exists():
        load_checkpoint(sim, state)
    else:
        t0 = time.perf_counter()
        sim.total_steps = SETTLE_STEPS
        sim.run()
        print(f"settled {SETTLE_STEPS} steps in {time.perf_counter() - t0:.0f} s; "
              f"state saved to {state}")
        state.parent.mkdir(parents=True, exist_ok=True)
        save_checkpoint(sim, state)
    sim.total_steps = 10**9
    return sim


# ---- the step's phases -------------------------------------------------------------


class PhaseClock:
    """Wraps functions so that each call's CPU time is added to its phase."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}

    def wrap(self, name: str, fn):
        self.seconds.setdefault(name, 0.0)

        def timed(*args, **kwargs):
            t0 = time.process_time()
            try:
                return fn(*args, **kwargs)
            finally:
                self.seconds[name] += time.process_time() - t0

        return timed


def time_phases(sim, steps: int) -> tuple[float, dict[str, float]]:
    from granflow.engine import forces, guard, simulation

    clock = PhaseClock()
    saved = (simulation.kick_drift_reset, simulation.kick, forces.update_contact_search,
             forces.FORCE_STAGES, guard.check, sim.accuracy.after_step, forces.wall_contacts,
             forces.detect_walls, forces.wall_work)
    simulation.kick_drift_reset = clock.wrap("kick-drift-reset pass", saved[0])
    simulation.kick = clock.wrap("closing kick", saved[1])
    forces.update_contact_search = clock.wrap("contact search update", saved[2])
    forces.FORCE_STAGES = tuple(
        forces.ForceStage(s.name, clock.wrap(f"stage {s.name}", s.run), s.summary)
        for s in saved[3])
    guard.check = clock.wrap("guard", saved[4])
    sim.accuracy.after_step = clock.wrap("accuracy figures", saved[5])
    # inside the contacts stage (on one thread after the pair kernel)
    forces.wall_contacts = clock.wrap("  of which wall contacts", saved[6])
    forces.detect_walls = clock.wrap("    of which wall detection", saved[7])
    forces.wall_work = clock.wrap("    of which wall work", saved[8])
    law_class = type(sim.contact_law)
    wall_kernel = law_class.__dict__["wall_kernel"]
    law_class.wall_kernel = staticmethod(clock.wrap("    of which the wall kernel",
                                                    wall_kernel.__func__))
    sim.wall_history.begin = clock.wrap("    of which wall history begin",
                                        sim.wall_history.begin)
    sim.wall_history.end = clock.wrap("    of which wall history end", sim.wall_history.end)
    try:
        for _ in range(3):
            sim.step()  # compiled / warm
        for name in clock.seconds:
            clock.seconds[name] = 0.0
        t0 = time.process_time()
        for _ in range(steps):
            sim.step()
        total = time.process_time() - t0
    finally:
        (simulation.kick_drift_reset, simulation.kick, forces.update_contact_search,
         forces.FORCE_STAGES, guard.check) = saved[:5]
        sim.accuracy.after_step = saved[5]
        forces.wall_contacts, forces.detect_walls, forces.wall_work = saved[6:]
        law_class.wall_kernel = wall_kernel
        del sim.wall_history.begin, sim.wall_history.end
    return total / steps, {k: v / steps for k, v in clock.seconds.items()}


# ---- the pair kernel's parts ---------------------------------------------------------


def law_batch_of(kernel):
    """The law's batch function the skeleton's pair kernel calls."""
    return kernel.py_func.__globals__["law_batch"]


def make_part_kernels(law_batch):
    """Kernels running the pair kernel's passes cumulatively: the batched walk; + the
    rest of the gather; + the law's vector loop (the whole kernel adds the scatter)."""

    @numba.njit(inline="always", error_model="numpy")
    def passes(upto, row_start, col, pos, vel, omega, radius, mass, material, params, dt,
               hist, fn_out, kn_out, force, torque):
        touch_k, touch_i, a, o = batch_scratch()
        fill_parameters(params, a)
        row = 0
        pair = row_start[0]
        acc = 0.0  # read from the scratch: keeps the passes from being dropped
        while True:
            row, pair, n_batch = walk_batch(row, pair, row_start, col, pos, radius, hist,
                                            fn_out, kn_out, touch_k, touch_i, a)
            if n_batch == 0:
                break
            if upto >= 1:
                gather_rest(n_batch, touch_k, touch_i, col, vel, omega, mass, material,
                            params, a, force, torque)
            if upto >= 2:
                law_batch(n_batch, a, o, dt)
                acc += o[0]
            acc += a[n_batch - 1]
            if n_batch < BATCH:
                break
        return acc

    @numba.njit(nogil=True, error_model="numpy")
    def walk(row_start, col, pos, vel, omega, radius, mass, material, params, dt, hist,
             fn_out, kn_out, force, torque):
        return passes(0, row_start, col, pos, vel, omega, radius, mass, material, params,
                      dt, hist, fn_out, kn_out, force, torque)

    @numba.njit(nogil=True, error_model="numpy")
    def walk_gather(row_start, col, pos, vel, omega, radius, mass, material, params, dt,
                    hist, fn_out, kn_out, force, torque):
        return passes(1, row_start, col, pos, vel, omega, radius, mass, material, params,
                      dt, hist, fn_out, kn_out, force, torque)

    @numba.njit(nogil=True, error_model="numpy")
    def walk_gather_law(row_start, col, pos, vel, omega, radius, mass, material, params,
                        dt, hist, fn_out, kn_out, force, torque):
        return passes(2, row_start, col, pos, vel, omega, radius, mass, material, params,
                      dt, hist, fn_out, kn_out, force, torque)

    return walk, walk_gather, walk_gather_law


def make_two_pass_part_kernels(law_batch):
    """The two-pass kernel's passes cumulatively: the touching-pair walk over the whole
    list; + the gather; + the law's vector loop (its whole kernel adds the scatter)."""

    @numba.njit(inline="always", error_model="numpy")
    def passes(upto, row_start, col, pos, vel, omega, radius, mass, material, params, dt,
               hist, fn_out, kn_out):
        touch_k, touch_i, a, o = scratch(row_start)
        n_touch = touching_pairs(row_start, col, pos, radius, hist, fn_out, kn_out,
                                 touch_k, touch_i)
        acc = 0.0
        for first in range(0, n_touch if upto >= 1 else 0, BATCH):
            n_batch = min(BATCH, n_touch - first)
            gather(first, n_batch, touch_k, touch_i, col, pos, vel, omega, radius, mass,
                   material, params, hist, a)
            if upto >= 2:
                law_batch(n_batch, a, o, dt)
                acc += o[0]
            acc += a[n_batch - 1]
        return acc + n_touch

    @numba.njit(nogil=True, error_model="numpy")
    def walk(row_start, col, pos, vel, omega, radius, mass, material, params, dt, hist,
             fn_out, kn_out, force, torque):
        return passes(0, row_start, col, pos, vel, omega, radius, mass, material, params,
                      dt, hist, fn_out, kn_out)

    @numba.njit(nogil=True, error_model="numpy")
    def walk_gather(row_start, col, pos, vel, omega, radius, mass, material, params, dt,
                    hist, fn_out, kn_out, force, torque):
        return passes(1, row_start, col, pos, vel, omega, radius, mass, material, params,
                      dt, hist, fn_out, kn_out)

    @numba.njit(nogil=True, error_model="numpy")
    def walk_gather_law(row_start, col, pos, vel, omega, radius, mass, material, params,
                        dt, hist, fn_out, kn_out, force, torque):
        return passes(2, row_start, col, pos, vel, omega, radius, mass, material, params,
                      dt, hist, fn_out, kn_out)

    return walk, walk_gather, walk_gather_law


def make_two_pass_kernel(law_batch):
    """The pair kernel as it was before :func:`granflow.contact.batch.walk_batch` (and as
    the ledger kernels still run): every touching pair found in one pass over the whole
    list, then gathered, computed and scattered batch by batch."""

    @numba.njit(nogil=True, error_model="numpy")
    def two_pass(row_start, col, pos, vel, omega, radius, mass, material, params, dt, hist,
                 fn_out, kn_out, force, torque, stats):
        touch_k, touch_i, a, o = scratch(row_start)
        n_touch = touching_pairs(row_start, col, pos, radius, hist, fn_out, kn_out,
                                 touch_k, touch_i)
        deepest = (0.0, -1, -1)
        for first in range(0, n_touch, BATCH):
            n_batch = min(BATCH, n_touch - first)
            gather(first, n_batch, touch_k, touch_i, col, pos, vel, omega, radius, mass,
                   material, params, hist, a)
            law_batch(n_batch, a, o, dt)
            deepest = scatter(first, n_batch, touch_k, touch_i, col, o, hist, fn_out,
                              kn_out, force, torque, deepest)
        stats[0] = n_touch
        stats[1] = deepest[0]
        stats[2] = deepest[1]
        stats[3] = deepest[2]

    return two_pass


def relative_difference(a: np.ndarray, b: np.ndarray) -> float:
    """Largest |a - b| over the largest |b| of the array (per column for 2-D)."""
    scale = np.abs(b).max(axis=0)
    scale = np.where(scale > 0.0, scale, 1.0)
    return float((np.abs(a - b) / scale).max())


def compare_kernels(sim, repeats: int) -> None:
    """The law's pair kernel against the two-pass kernel on the dense bed: outputs and
    CPU time, rounds alternating (``--ab``)."""
    from granflow.engine.forces import pair_parameters

    st, nl, law = sim.state, sim.neighbours, type(sim.contact_law)
    n, m = st.position.shape[0], nl.n_pairs
    history = nl.history["contact"]
    params = pair_parameters(sim)
    two_pass = make_two_pass_kernel(law_batch_of(law.pair_kernel))
    outputs = {}
    for name, kernel in (("kernel", law.pair_kernel), ("two-pass", two_pass)):
        hist = history.copy()
        out = (hist, np.zeros(m), np.zeros(m), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(4))
        def call(kernel=kernel, out=out):
            kernel(nl.row_start, nl.col, st.position, st.velocity, st.angular_velocity,
                   st.radius, st.contact_mass, st.material, params, sim.dt, *out)
        outputs[name] = (out, call)
    for out, call in outputs.values():
        out[0][:] = history
        for x in out[3:5]:
            x[:] = 0.0
        call()
    new, old = outputs["kernel"][0], outputs["two-pass"][0]
    print("kernel against the two-pass kernel, largest relative difference:")
    for what, idx in (("history", 0), ("fn", 1), ("kn", 2), ("force", 3), ("torque", 4)):
        print(f"  {what:8s} {relative_difference(new[idx], old[idx]):.2e}")
    print(f"  stats    {new[5]} vs {old[5]}")
    seconds: dict[str, list[float]] = {k: [] for k in outputs}
    order = list(outputs.items())
    for r in range(repeats):
        for name, (out, call) in order if r % 2 == 0 else order[::-1]:
            out[0][:] = history
            t0 = time.process_time()
            call()
            seconds[name].append(time.process_time() - t0)
    ratios = [a / b for a, b in zip(seconds["kernel"], seconds["two-pass"], strict=True)]
    for name, v in seconds.items():
        print(f"  {name:9s} {1e6 * statistics.median(v):7.0f} us  "
              f"({1e6 * min(v):.0f} .. {1e6 * max(v):.0f})")
    print(f"  kernel / two-pass: median {statistics.median(ratios):.3f} "
          f"({min(ratios):.3f} .. {max(ratios):.3f}), {repeats} rounds")


def compare_steps(sim, state: Path, steps: int, repeats: int) -> None:
    """Whole steps with the law's pair kernel against the same with the two-pass kernel,
    each round from the restart ``state``, rounds alternating (``--ab``)."""
    from granflow.engine.checkpoint import load_checkpoint

    law_class = type(sim.contact_law)
    kernel = law_class.__dict__["pair_kernel"]
    two_pass = staticmethod(make_two_pass_kernel(law_batch_of(law_class.pair_kernel)))
    variants = {"kernel": kernel, "two-pass": two_pass}
    seconds: dict[str, list[float]] = {k: [] for k in variants}
    order = list(variants.items())
    try:
        for r in range(-1, repeats):  # round -1 untimed: compiled, caches warm
            for name, variant in order if r % 2 == 0 else order[::-1]:
                load_checkpoint(sim, state)
                sim.total_steps = 10**9
                law_class.pair_kernel = variant
                t0 = time.process_time()
                for _ in range(steps if r >= 0 else 2):
                    sim.step()
                if r >= 0:
                    seconds[name].append((time.process_time() - t0) / steps)
    finally:
        law_class.pair_kernel = kernel
    ratios = [a / b for a, b in zip(seconds["kernel"], seconds["two-pass"], strict=True)]
    print(f"whole steps ({steps} a round from the restart), us a step:")
    for name, v in seconds.items():
        print(f"  {name:9s} {1e6 * statistics.median(v):7.0f} us  "
              f"({1e6 * min(v):.0f} .. {1e6 * max(v):.0f}), "
              f"{sim.state.n / statistics.median(v) / 1e6:.2f} M particle-steps/s CPU")
    print(f"  kernel / two-pass: median {statistics.median(ratios):.3f} "
          f"({min(ratios):.3f} .. {max(ratios):.3f}), {repeats} rounds")


def time_parts(sim, repeats: int) -> dict[str, tuple[float, float, float]]:
    from granflow.engine.forces import pair_parameters

    st, nl, law = sim.state, sim.neighbours, type(sim.contact_law)
    n, m = st.position.shape[0], nl.n_pairs
    history = nl.history["contact"]
    hist = history.copy()
    fn_out, kn_out = np.zeros(m), np.zeros(m)
    force, torque = np.zeros((n, 3)), np.zeros((n, 3))
    params = pair_parameters(sim)
    args = (nl.row_start, nl.col, st.position, st.velocity, st.angular_velocity, st.radius,
            st.contact_mass, st.material, params, sim.dt, hist, fn_out, kn_out, force,
            torque)
    law_batch = law_batch_of(law.pair_kernel)
    walk, walk_gather, walk_gather_law = make_part_kernels(law_batch)
    old_walk, old_gather, old_law = make_two_pass_part_kernels(law_batch)
    two_pass = make_two_pass_kernel(law_batch)
    calls = {
        "batched walk": lambda: walk(*args),
        "+ gather_rest": lambda: walk_gather(*args),
        "+ law": lambda: walk_gather_law(*args),
        "whole kernel": lambda: law.pair_kernel(*args, np.zeros(4)),
        "two-pass: walk": lambda: old_walk(*args),
        "+ gather": lambda: old_gather(*args),
        "+ law ": lambda: old_law(*args),
        "whole two-pass": lambda: two_pass(*args, np.zeros(4)),
    }
    seconds: dict[str, list[float]] = {k: [] for k in calls}
    for call in calls.values():
        hist[:] = history
        call()
    order = list(calls.items())
    for r in range(repeats):
        for name, call in order if r % 2 == 0 else order[::-1]:
            hist[:] = history
            t0 = time.process_time()
            call()
            seconds[name].append(time.process_time() - t0)
    return {k: (statistics.median(v), min(v), max(v)) for k, v in seconds.items()}


def main(argv: list[str] | None = None) -> int:
    from _common import at_least_one  # the benchmarks' folder is on sys.path above

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--state", type=Path, default=ROOT / "out" / "p1_dense_state.npz",
                        help="restart file of the dense bed (written if missing)")
    parser.add_argument("--steps", type=at_least_one, default=200,
                        help="steps a round of the step phases (200)")
    parser.add_argument("--repeats", type=at_least_one, default=30,
                        help="rounds of the pair kernel's parts (30)")
    parser.add_argument("--phase-rounds", type=at_least_one, default=6,
                        help="rounds of --steps steps for the step phases (alternating)")
    parser.add_argument("--ab", action="store_true",
                        help="only the pair kernel against the two-pass kernel")
    args = parser.parse_args(argv)
    numba.set_num_threads(1)
    args.state.parent.mkdir(parents=True, exist_ok=True)
    sim = dense_bed(args.state)
    nl = sim.neighbours
    print(f"dense P1 bed: {sim.state.n} spheres, {nl.n_pairs} listed pairs, step "
          f"{sim.step_count}; one thread, CPU time")
    if args.ab:
        compare_kernels(sim, args.repeats)
        compare_steps(sim, args.state, args.steps, max(5, args.repeats // 3))
        return 0
    parts = time_parts(sim, args.repeats)
    print(f"pair kernel over the whole list, us (median, range; {args.repeats} rounds):")
    previous = 0.0
    for name, (median, low, high) in parts.items():
        if name.startswith("two-pass"):
            previous = 0.0
        print(f"  {name:18s} {1e6 * median:8.0f}  ({1e6 * low:.0f} .. {1e6 * high:.0f})  "
              f"this pass {1e6 * (median - previous):6.0f}")
        previous = median
    report_phases(sim, args.state, args.steps, args.phase_rounds)
    return 0


def report_phases(sim, state: Path, steps: int, rounds: int) -> None:
    """The step phases with the law's pair kernel and with the two-pass kernel, each
    round from the restart, rounds alternating; medians over the rounds."""
    from granflow.engine.checkpoint import load_checkpoint

    law_class = type(sim.contact_law)
    kernel = law_class.__dict__["pair_kernel"]
    variants = {"kernel": kernel,
                "two-pass": staticmethod(make_two_pass_kernel(law_batch_of(law_class.pair_kernel)))}
    per_step: dict[str, list[float]] = {k: [] for k in variants}
    phases: dict[str, dict[str, list[float]]] = {k: {} for k in variants}
    builds: dict[str, int] = dict.fromkeys(variants, 0)
    order = list(variants.items())
    try:
        for r in range(rounds):
            for name, variant in order if r % 2 == 0 else order[::-1]:
                load_checkpoint(sim, state)
                sim.total_steps = 10**9
                law_class.pair_kernel = variant
                before = sim.neighbours.builds
                step, parts = time_phases(sim, steps)
                builds[name] += sim.neighbours.builds - before
                per_step[name].append(step)
                for phase, seconds in parts.items():
                    phases[name].setdefault(phase, []).append(seconds)
    finally:
        law_class.pair_kernel = kernel
    med = {k: statistics.median(v) for k, v in per_step.items()}
    print(f"step phases, us a step (median of {rounds} rounds of {steps} steps from the "
          f"restart; neighbour builds: {builds['kernel']} and {builds['two-pass']}):")
    print(f"  {'':30s} {'kernel':>8s} {'':6s} {'two-pass':>8s}")
    for phase in phases["kernel"]:
        a = statistics.median(phases["kernel"][phase])
        b = statistics.median(phases["two-pass"][phase])
        if max(a, b) < 3e-6:
            continue  # stages that do nothing in this study
        print(f"  {phase:30s} {1e6 * a:8.0f} {100 * a / med['kernel']:5.1f}% "
              f"{1e6 * b:8.0f} {100 * b / med['two-pass']:5.1f}%")
    print(f"  {'whole step':30s} {1e6 * med['kernel']:8.0f} {'':6s} "
          f"{1e6 * med['two-pass']:8.0f}   ratio {med['kernel'] / med['two-pass']:.3f}")
    print(f"  {'M particle-steps/s (CPU)':30s} {sim.state.n / med['kernel'] / 1e6:8.2f} "
          f"{'':6s} {sim.state.n / med['two-pass'] / 1e6:8.2f}")


if __name__ == "__main__":
    raise SystemExit(main())
