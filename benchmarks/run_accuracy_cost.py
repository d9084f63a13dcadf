"""What the run's accuracy figures cost per step (granflow.engine.accuracy).

Five variants of the same steps, in one process, on the same state:

* ``without``: the accuracy hooks taken out (the per-step deepest-overlap note, the frame
  sampling and the force pipeline's ``energy_ledger`` stage) and the law's plain kernels:
  the step as it was before the figures existed;
* ``figures``: the plain kernels, overlap, Coulomb share and elastic energy sampled at
  the output frames (here every ``--every`` steps): what a run with
  ``run.energy_balance: false`` does;
* ``balance``: those figures and the energy balance's dissipated energy apart from its
  residual (the law's balance kernels, the contact forces kept after the force pass and
  their power at the full-step velocities after the kick): what every run does by
  default;
* ``fused``: the law's ledger kernels sum the dissipated power by mechanism and the
  sampled figures in the contact pass itself (granflow.engine.contact_energy_kernels):
  what a study with ``run.energy_ledger: true`` pays;
* ``fused_f64``: the same with the half kicks the kick-drift pass keeps for it in double
  precision (the layout before they were single precision,
  granflow.engine.accuracy._PREVIOUS_DTYPE);
* ``ledger``: the separate pass over the contacts every step (what a study with the
  ``frictional_work`` analysis and without ``run.energy_ledger`` pays).

Two states: P1 (``studies/p1_box_settle``, 19,360 spheres) after ``--settle`` steps from
its start, and the dense mono bed of ``benchmarks/scaling.py`` at P1's size (19,360
spheres squeezed into load-bearing contact, about 2.4 contacts per particle like the
settled P1 bed, without its 15,000 settling steps). Each variant times ``--steps`` steps
from a checkpoint of the state, repeated ``--repeats`` times in turn with the others (so
a burst of other work on a shared machine hits all variants alike, every other round in
reverse order); the median is reported, in CPU time of the process (with one thread, what
a shared machine's other work moves least; compare within one invocation), and the cost
against ``without`` as the median of each round's ratio with the range of the rounds::

    python benchmarks/run_accuracy_cost.py               # 300 steps, 3 repeats
    python benchmarks/run_accuracy_cost.py --threads 1 --steps 200
    python benchmarks/run_accuracy_cost.py --threads 1 --parts --repeats 50

``--parts`` times the fused ledger's and the balance's parts alone on the same two
states (the law's balance and ledger pair and wall kernels against its plain ones, the
ledger's pair kernel also with double-precision rows and with every partner's row at one
address, i.e. without their cache misses; the kick-drift pass without and with keeping
the rows of half kicks; the bookkeeping after the kick).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

VARIANTS = ("without", "figures", "balance", "fused", "fused_f64", "ledger")


def set_variant(sim, variant: str, original_stages, original_after_step) -> None:
    from granflow.engine import forces

    if variant == "without":
        forces.FORCE_STAGES = tuple(s for s in original_stages if s.name != "energy_ledger")
        sim.accuracy.after_step = lambda sim: None
    else:
        forces.FORCE_STAGES = original_stages
        sim.accuracy.after_step = original_after_step
    sim.accuracy.fused = variant.startswith("fused")
    sim.accuracy.ledger = variant not in ("without", "figures", "balance")
    sim.accuracy.balance = variant == "balance"
    sim.accuracy.ledger_from_step = sim.step_count


def time_variants(sim, steps: int, repeats: int,
                  every: int) -> tuple[dict[str, float], dict[str, list[float]]]:
    """Median CPU seconds a step of each variant (and of one frame's sample), and each
    variant's seconds a step of every round."""
    import numpy as np

    from granflow.engine import accuracy, forces
    from granflow.engine.checkpoint import load_checkpoint, save_checkpoint

    sim.output.every = every
    sim.total_steps = sim.step_count + steps + 1  # a frame every `every`, not the end
    original_stages = forces.FORCE_STAGES
    original_after_step = sim.accuracy.after_step
    seconds: dict[str, list[float]] = {v: [] for v in VARIANTS}
    st = sim.state
    rows = getattr(st, accuracy._PREVIOUS)
    rows_f64 = rows.astype(np.float64)
    with tempfile.TemporaryDirectory(prefix="granflow_accuracy_cost_") as tmp:
        start = Path(tmp) / "start.npz"
        save_checkpoint(sim, start)
        try:
            # round -1 untimed: each variant's kernels compiled (or loaded from the cache)
            for r in range(-1, repeats):
                for variant in VARIANTS if r % 2 == 0 else VARIANTS[::-1]:
                    load_checkpoint(sim, start)
                    set_variant(sim, variant, original_stages, original_after_step)
                    setattr(st, accuracy._PREVIOUS,
                            rows_f64 if variant == "fused_f64" else rows)
                    t0 = time.process_time()
                    for _ in range(steps if r >= 0 else 2):
                        sim.step()
                    if r >= 0:
                        seconds[variant].append((time.process_time() - t0) / steps)
        finally:
            set_variant(sim, "figures", original_stages, original_after_step)
            setattr(st, accuracy._PREVIOUS, rows)
    out = {v: statistics.median(s) for v, s in seconds.items()}
    samples = []
    for _ in range(5):
        t0 = time.process_time()
        sim.accuracy.evaluate(sim)
        samples.append(time.process_time() - t0)
    out["frame_sample"] = statistics.median(samples)
    return out, seconds


def time_parts(sim, repeats: int) -> dict[str, tuple[float, float]]:
    """CPU seconds of the fused ledger's parts alone on the state now (``--parts``): the
    law's plain and ledger pair kernels over the whole neighbour list on one thread, its
    plain and ledger wall kernels, the step's kick-drift pass without and with keeping
    the half kicks (single precision, and double as before), and the step's
    ledger bookkeeping after the kick; each call on the same outputs, its history
    restored before the clock starts, alternating, the median of ``repeats`` rounds."""
    import numpy as np

    from granflow.engine import accuracy
    from granflow.engine.forces import pair_parameters
    from granflow.engine.integrate_kernels import kick_drift_reset

    st, nl, wc, law = sim.state, sim.neighbours, sim.wall_contacts, type(sim.contact_law)
    n, m = st.position.shape[0], nl.n_pairs
    params = pair_parameters(sim)
    ledger_params = sim.accuracy._ledger_params
    balance_params = sim.accuracy._balance_params
    prev = getattr(st, accuracy._PREVIOUS)
    prev_f64 = prev.astype(np.float64)
    # every particle's row at the same address: the ledger's arithmetic without the
    # partners' rows' cache misses
    prev_one_row = np.lib.stride_tricks.as_strided(prev[:1].copy(), shape=prev.shape,
                                                   strides=(0, prev.itemsize))
    pair, _, wall = law.ledger_kernels
    history, wall_history = nl.history["contact"], sim.wall_history.hist
    hist, wall_hist = history.copy(), wall_history.copy()
    pair_fn, pair_kn, wall_fn, wall_kn = np.zeros(m), np.zeros(m), sim.wc_fn.copy(), \
        sim.wc_kn.copy()
    force, torque, wall_force = np.zeros((n, 3)), np.zeros((n, 3)), \
        np.zeros_like(sim.wall_force)

    def restore():
        hist[:] = history
        wall_hist[:] = wall_history

    def pair_call(kernel, velocities, p, stats):
        kernel(nl.row_start, nl.col, st.position, *velocities, st.radius, st.contact_mass,
               st.material, p, sim.dt, hist, pair_fn, pair_kn, force, torque,
               np.zeros(stats))

    def wall_call(kernel, velocities, p, stats):
        kernel(wc.count, wc.particle, wc.material, wc.wall, wc.normal, wc.overlap, wc.point,
               wc.wall_vel, st.position, *velocities, st.radius, st.contact_mass,
               st.material, p, sim.dt, wall_hist, wall_fn, wall_kn, force, torque,
               wall_force, np.zeros(stats))

    plain_v = (st.velocity, st.angular_velocity)
    # the step's kick-drift pass, without and with keeping the half kicks, on
    # copies of the particle arrays (a tiny dt: they barely move from call to call)
    n_live = st.n
    moving = [a.copy() for a in (st.position, st.velocity, st.angular_velocity, st.force,
                                 st.torque)]
    kept, kept_f64 = prev.copy(), prev_f64.copy()

    def kick_drift(keep):
        kick_drift_reset(n_live, 1e-12, *moving, st.inv_mass, st.inv_inertia, st.flags,
                         st.mass, sim.gravity, st.position_at_build, keep)

    calls = {
        "kick-drift pass, plain": lambda: kick_drift(None),
        "kick-drift pass, keeping v": lambda: kick_drift(kept),
        "kick-drift, keeping v f64": lambda: kick_drift(kept_f64),
        "pair kernel, plain": lambda: pair_call(law.pair_kernel, plain_v, params, 4),
        "pair kernel, ledger": lambda: pair_call(pair, (*plain_v, prev), ledger_params, 11),
        "pair kernel, ledger f64": lambda: pair_call(pair, (*plain_v, prev_f64),
                                                     ledger_params, 11),
        "pair kernel, ledger one row": lambda: pair_call(pair, (*plain_v, prev_one_row),
                                                         ledger_params, 11),
        "pair kernel, balance": lambda: pair_call(law.balance_kernels[0], plain_v,
                                                  balance_params, 6),
        "wall kernel, plain": lambda: wall_call(law.wall_kernel, plain_v, params, 4),
        "wall kernel, balance": lambda: wall_call(law.balance_kernels[2], plain_v,
                                                  balance_params, 6),
        "wall kernel, ledger": lambda: wall_call(wall, (*plain_v, prev), ledger_params, 11),
        "bookkeeping after the kick": lambda: sim.accuracy.after_kick(sim),
    }
    seconds: dict[str, list[float]] = {name: [] for name in calls}
    for call in calls.values():
        restore()
        call()  # compiled before timing
    order = list(calls.items())
    for r in range(repeats):
        # every other round backwards: no part always runs right after the same one (a
        # part after the kick-drift's copies finds the caches cold)
        for name, call in order if r % 2 == 0 else order[::-1]:
            restore()
            t0 = time.process_time()
            call()
            seconds[name].append(time.process_time() - t0)
    # the median, and the least: on a shared machine the call least slowed by others
    return {name: (statistics.median(s), min(s)) for name, s in seconds.items()}


def report_parts(name: str, sim, parts: dict[str, tuple[float, float]]) -> None:
    print(f"{name}: {sim.contact_count} touching pairs, {sim.wall_contacts.count} wall "
          "contacts; the parts alone, CPU us, median and least:")
    for part, (median, least) in parts.items():
        print(f"  {part:28s} {1e6 * median:8.1f} {1e6 * least:8.1f}")
    for with_ledger, plain in (("pair kernel, balance", "pair kernel, plain"),
                               ("wall kernel, balance", "wall kernel, plain"),
                               ("pair kernel, ledger", "pair kernel, plain"),
                               ("pair kernel, ledger f64", "pair kernel, plain"),
                               ("pair kernel, ledger one row", "pair kernel, plain"),
                               ("wall kernel, ledger", "wall kernel, plain"),
                               ("kick-drift pass, keeping v", "kick-drift pass, plain"),
                               ("kick-drift, keeping v f64", "kick-drift pass, plain")):
        extra = [1e6 * (a - b) for a, b in zip(parts[with_ledger], parts[plain],
                                               strict=True)]
        print(f"  {with_ledger} - plain".ljust(30) + f"{extra[0]:8.1f} {extra[1]:8.1f}")


def report(name: str, sim, timed: tuple[dict[str, float], dict[str, list[float]]]) -> None:
    per_step, rounds = timed
    n = sim.state.n
    print(f"{name}: {n} particles, {sim.contact_count / n:.2f} contacts and "
          f"{sim.neighbours.n_pairs / n:.2f} listed pairs per particle; the cost against "
          "`without`: median of the rounds' ratios [least, most]")
    for v in VARIANTS:
        t = per_step[v]
        ratios = [100 * (a / b - 1) for a, b in zip(rounds[v], rounds["without"],
                                                      strict=True)]
        print(f"  {v:9s} {1e3 * t:7.3f} CPU ms/step  {n / t / 1e6:6.2f} M particle-steps/s  "
              f"{statistics.median(ratios):+6.1f} % [{min(ratios):+.1f}, {max(ratios):+.1f}]")
    print(f"  one frame's sample (overlaps, Coulomb share, elastic energy): "
          f"{1e3 * per_step['frame_sample']:.3f} ms")


def _with_balance(sim):
    """``sim`` (set up with the fused ledger) able to run the balance variant too."""
    from granflow.engine import contact_energy_kernels as cek

    _, form = sim.accuracy.form_of(sim)
    params = sim.contact_law.pair_parameters()
    sim.accuracy._balance_params = cek.balance_parameters(form, params)
    sim.accuracy._balance_checked = True
    return sim


def p1_state(settle: int):
    from granflow.engine.simulation import Simulation
    from granflow.io.study import load_study

    # set up with the fused ledger, which the variants then turn off and on
    sim = Simulation.from_study(load_study(ROOT / "studies" / "p1_box_settle" /
                                           "box_settle.yaml", ["run.energy_ledger=true"]))
    for _ in range(settle):
        sim.step()
    return _with_balance(sim)


def dense_state(tmp: Path):
    import scaling

    from granflow.engine.simulation import Simulation
    from granflow.io.study import load_study

    bed = scaling.make_bed("mono", 19_360, 1.0, 0.3, 1)
    sim = Simulation.from_study(load_study(scaling.write_study(bed, tmp, 10_000),
                                           ["run.energy_ledger=true"]))
    scaling.compress(sim, scaling.OVERLAP)
    for _ in range(50):  # the first neighbour build and the squeeze's transient
        sim.step()
    return _with_balance(sim)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--every", type=int, default=1000,
                        help="output frame interval in steps (P1 writes every 1,000)")
    parser.add_argument("--settle", type=int, default=1000,
                        help="P1 steps before timing (from its start)")
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--parts", action="store_true",
                        help="time the fused ledger's parts alone (its kernels against the "
                        "plain ones, the bookkeeping after the kick) instead of whole steps")
    args = parser.parse_args(argv)
    if args.threads:
        import numba

        numba.set_num_threads(min(args.threads, numba.config.NUMBA_NUM_THREADS))
    def measure(name: str, sim) -> None:
        if args.parts:
            report_parts(name, sim, time_parts(sim, max(args.repeats, 20)))
        else:
            report(name, sim, time_variants(sim, args.steps, args.repeats, args.every))

    measure(f"P1 after {args.settle} steps", p1_state(args.settle))
    with tempfile.TemporaryDirectory(prefix="granflow_accuracy_cost_") as tmp:
        measure("dense mono bed (P1 size)", dense_state(Path(tmp)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
