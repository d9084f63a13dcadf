"""Cost of the unresolved gas coupling per DEM step, on a reduced slot.

A reduced version of Adema's slot (seed 001): 800 coke spheres (28.8 mm, 1000 kg/m^3,
Adema's Table 1 materials, dt 5e-5 s) in a box 0.6 m wide, 1.2 m high and 0.06 m deep
(periodic front to back), gas on a 20 x 1 x 40 grid of 30 mm cells (about one diameter:
the smoothed mapping, as Adema's cells of 1.7-3 diameters need), blown in through a
tuyere patch low on each side wall at 20 m/s, out through the top; a CFD step every 50
DEM steps (Adema's coupling). The same bed runs the same steps without gas and with it
(each after a warm-up that compiles the kernels); the coupling's cost per DEM step is the
time spent in the force stage ``drag`` (the held force every step and the CFD step every
50), set against the rest of the gas run's step (the gas stirs the bed, so its DEM part
costs more than the gas-free run's); the goal is under a fifth.

Printed (``--json`` writes it): seconds per DEM step without and with gas and the
coupling's share, each measured over ``--repeats`` blocks of ``--steps`` DEM steps one
after the other in the same run (median and min-max over the blocks; wall and CPU time),
a CFD step's time and its mapping's (medians of 7 calls after the run), and how often the
pressure equation's preconditioner was built.

    python benchmarks/gas_coupling.py                 # 5 blocks of 1,000 steps each
    python benchmarks/gas_coupling.py --steps 200 --repeats 1    # a smoke test
    python benchmarks/gas_coupling.py --mapping divided
    python benchmarks/gas_coupling.py --repeats 1 --breakdown 3000

``--breakdown N`` runs N more DEM steps of the gas run with each piece of the CFD step
timed where it is called (the mapping's update, void fraction, deposits and gathers, the
drag law, the gas step and its pressure solve, the rest of the coupling step) and prints
each piece's wall seconds per CFD step (median and mean over the CFD steps: the mean
holds the preconditioner's rebuilds) and the held force's per DEM step between them.

The machine may be shared: compare numbers measured in one invocation, or in two run back
to back, not across days. On a loaded machine the DEM step stretches more than the
coupling does (its wall time with 2-6 ms a step), so the wall-clock share reads low
there; the CPU share is the steadier one.

Measured on the shared 2-core machine at load average 20-25 (``OPENBLAS_NUM_THREADS=1``;
the code before the staggered step's kernels, commit a5a587b, and after, back to back):
see README.md's gas section for the table.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml
from _common import at_least_one, at_least_zero, table

from granflow.engine import forces
from granflow.engine.simulation import Simulation
from granflow.io.study import load_study


def slot_study(with_gas: bool, mapping: str, steps: int) -> dict:
    study = {
        "name": "gas-coupling-benchmark",
        "seed": 1,
        "materials": {"coke": {"density": 1000.0, "youngs_modulus": 2.5e7,
                               "poissons_ratio": 0.25}},
        "interaction_defaults": {"restitution": 0.2, "friction": 0.5},
        "contact": {"type": "hertz_mindlin"},
        "periodic": {"y": [0.0, 0.06]},
        "particles": [{"type": "random_fill", "material": "coke", "count": 800,
                       "size": {"kind": "constant", "diameter": 0.0288},
                       "region": {"shape": "box", "lower": [0.0, 0.0, 0.0],
                                  "upper": [0.6, 0.06, 1.2]}}],
        "walls": [{"type": "plane", "name": f"side_{i}", "material": "coke",
                   "point": p, "normal": n} for i, (p, n) in enumerate([
                       ([0, 0, 0], [0, 0, 1]), ([0, 0, 0], [1, 0, 0]),
                       ([0.6, 0, 0], [-1, 0, 0])])],
        "run": {"dt": 5e-5, "steps": steps, "skin": 0.001},  # as adema_slot.yaml
    }
    if with_gas:
        grid = {"lower": [0.0, 0.0, 0.0], "upper": [0.6, 0.06, 1.2], "cells": [20, 1, 40],
                "mapping": mapping}
        if mapping == "smoothed":
            grid["smoothing_length"] = 0.03
        tuyere = {"kind": "inlet", "superficial_velocity": 20.0,
                  "patch": {"lower": [0.0, 0.15], "upper": [0.06, 0.21]}}
        study["drag"] = {"type": "di_felice"}
        study["gas"] = {"type": "unresolved", "density": 1.2, "viscosity": 1.8e-5,
                        "model": "B", "coupling_interval": 50, "grid": grid,
                        "boundaries": {"x_min": tuyere, "x_max": tuyere,
                                       "z_max": {"kind": "outlet", "pressure": 0.0}}}
    return study


class StageTimer:
    """Wall and CPU time spent in the force stage ``drag`` (the coupling: every DEM
    step's held force, and the CFD step every coupling_interval steps)."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self.cpu_seconds = 0.0
        stages = list(forces.FORCE_STAGES)
        i = next(k for k, st in enumerate(stages) if st.name == "drag")
        inner = stages[i].run

        def timed(sim, reset_done):
            t0, c0 = time.perf_counter(), time.process_time()
            inner(sim, reset_done)
            self.seconds += time.perf_counter() - t0
            self.cpu_seconds += time.process_time() - c0

        stages[i] = forces.ForceStage("drag", timed, stages[i].summary)
        forces.FORCE_STAGES = tuple(stages)


def seconds_per_step(sim: Simulation, steps: int) -> tuple[float, float]:
    """Wall and CPU seconds per step of ``steps`` steps."""
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(steps):
        sim.step()
    return (time.perf_counter() - t0) / steps, (time.process_time() - c0) / steps


def map_particles(sim: Simulation) -> None:
    """The mapping part of a CFD step: the particles' cells and the void fraction."""
    mapping, st = sim.fluid_solver.mapping, sim.state
    mapping.update(st.n, st.position, st.radius)
    mapping.void_fraction(st.n, st.radius)


def median_seconds(call, sim: Simulation, repeats: int = 7) -> float:
    """The median wall time of ``repeats`` calls (one call is at the mercy of the load)."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        call(sim)
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


PRESSURE_SOLVE = "  of it the pressure solve"
#: the rows of the breakdown, in order (the mapping's deposits: K and K v, and the forces)
BREAKDOWN_ROWS = ("mapping update", "mapping void_fraction", "mapping deposit",
                  "mapping gather", "drag law", "gas step", PRESSURE_SOLVE,
                  "the rest (glue, cell fields, forces)", "whole coupling step")


class Breakdown:
    """Wall time of the pieces of each CFD step, taken by wrapping the methods the
    coupling step calls on its objects (the code itself is not changed)."""

    def __init__(self, sim: Simulation) -> None:
        solver = sim.fluid_solver
        self._rebuilds = solver.gas.pressure_solver.rebuilds
        self.steps: list[dict[str, float]] = []
        self.held: list[float] = []
        mapping, gas = solver.mapping, solver.gas
        self._mapping_calls = 0  # mapping calls under way: a nested one is its caller's
        for name in ("update", "void_fraction", "deposit", "gather"):
            self._wrap(mapping, name, f"mapping {name}", nested_in_mapping=True)
        self._wrap(sim.drag_law, "coefficient", "drag law")
        self._wrap(gas, "step", "gas step")
        self._wrap(gas.pressure_solver, "solve", PRESSURE_SOLVE)
        self.pressure = gas.pressure_solver
        self.solves: list[tuple[float, int, bool]] = []   # (seconds, CG iterations, rebuilt)
        stages = list(forces.FORCE_STAGES)
        i = next(k for k, st in enumerate(stages) if st.name == "drag")
        inner = stages[i].run

        def timed(sim_, reset_done):
            coupling = sim_.force_step % solver.coupling_interval == 0
            if coupling:
                self.steps.append({})
            t0 = time.perf_counter()
            inner(sim_, reset_done)
            elapsed = time.perf_counter() - t0
            if coupling:
                self.steps[-1]["whole coupling step"] = elapsed
            else:
                self.held.append(elapsed)

        stages[i] = forces.ForceStage("drag", timed, stages[i].summary)
        forces.FORCE_STAGES = tuple(stages)

    def _wrap(self, owner, name: str, key: str, nested_in_mapping: bool = False) -> None:
        """Time ``owner.name`` into row ``key``; a mapping method called by another (a
        void fraction by way of ``deposit``) counts in its caller's row only."""
        method = getattr(owner, name)

        def timed(*args, **kwargs):
            if nested_in_mapping and self._mapping_calls:
                return method(*args, **kwargs)
            depth = 1 if nested_in_mapping else 0
            self._mapping_calls += depth
            t0 = time.perf_counter()
            try:
                out = method(*args, **kwargs)
            finally:
                self._mapping_calls -= depth
            elapsed = time.perf_counter() - t0
            if self.steps:
                step = self.steps[-1]
                step[key] = step.get(key, 0.0) + elapsed
            if key == PRESSURE_SOLVE:
                self.solves.append((elapsed, self.pressure.iterations,
                                    self.pressure.rebuilds > self._rebuilds))
                self._rebuilds = self.pressure.rebuilds
            return out

        setattr(owner, name, timed)

    def rows(self) -> list[list[str]]:
        steps = self.steps[1:]       # the first may have begun before the wrapping
        for st in steps:
            st["the rest (glue, cell fields, forces)"] = st["whole coupling step"] - sum(
                v for k, v in st.items() if k not in (PRESSURE_SOLVE, "whole coupling step"))
        out = [["per CFD step (wall)", "median", "mean"]]
        for key in BREAKDOWN_ROWS:
            values = [st.get(key, 0.0) for st in steps]
            out.append([key, f"{np.median(values) * 1e3:.3f} ms",
                        f"{np.mean(values) * 1e3:.3f} ms"])
        kept = [(t, it) for t, it, rebuilt in self.solves if not rebuilt]
        fresh = [t for t, _, rebuilt in self.solves if rebuilt]
        out.append(["pressure CG iterations, kept preconditioner",
                    f"{np.median([it for _, it in kept]):.3g}",
                    f"{np.mean([it for _, it in kept]):.3g}"])
        out.append([f"pressure solves with a rebuild: {len(fresh)} of {len(self.solves)}",
                    f"{np.median(fresh) * 1e3:.3f} ms" if fresh else "-",
                    f"{np.mean(fresh) * 1e3:.3f} ms" if fresh else "-"])
        out.append(["held force, per DEM step in between",
                    f"{np.median(self.held) * 1e6:.2f} us",
                    f"{np.mean(self.held) * 1e6:.2f} us"])
        return out


def spread(values: list[float]) -> str:
    """``median (min-max)`` of repeated measurements."""
    return f"{np.median(values):.3g} ({min(values):.3g}-{max(values):.3g})"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=at_least_one, default=1000,
                    help="measured DEM steps per block (a multiple of 50: whole CFD steps)")
    ap.add_argument("--repeats", type=at_least_one, default=5,
                    help="blocks of --steps measured one after the other in each run")
    ap.add_argument("--warmup", type=at_least_zero, default=100, help="DEM steps before measuring")
    ap.add_argument("--mapping", default="smoothed", choices=("divided", "smoothed"))
    ap.add_argument("--json", type=Path, help="write the results to this file")
    ap.add_argument("--breakdown", type=at_least_zero, default=0,
                    help="then this many more DEM steps with the CFD step's pieces timed")
    args = ap.parse_args(argv)
    results: dict = {}
    work = Path(tempfile.mkdtemp())
    timer = StageTimer()
    for with_gas in (False, True):
        path = work / f"slot_{with_gas}.yaml"
        extra = args.breakdown if with_gas else 0
        path.write_text(yaml.safe_dump(slot_study(
            with_gas, args.mapping, args.warmup + args.repeats * args.steps + extra)))
        sim = Simulation.from_study(load_study(path))
        seconds_per_step(sim, args.warmup)
        blocks = []
        for _ in range(args.repeats):
            timer.seconds = timer.cpu_seconds = 0.0
            wall, cpu = seconds_per_step(sim, args.steps)
            blocks.append({"wall": wall, "cpu": cpu,
                           "coupling_wall": timer.seconds / args.steps,
                           "coupling_cpu": timer.cpu_seconds / args.steps})
        results["gas" if with_gas else "dem"] = blocks
        if with_gas:
            solver = sim.fluid_solver
            results["pressure_rebuilds"] = solver.gas.pressure_solver.rebuilds
            results["cfd_mapping_s"] = median_seconds(map_particles, sim)
            results["cfd_step_s"] = median_seconds(solver.gas_at_particles, sim)
            if args.breakdown:
                breakdown = Breakdown(sim)
                for _ in range(args.breakdown):
                    sim.step()
                results["breakdown"] = breakdown.rows()
    gas = results["gas"]
    # the coupling against the rest of the gas run's step, per block
    share_wall = [b["coupling_wall"] / (b["wall"] - b["coupling_wall"]) for b in gas]
    share_cpu = [b["coupling_cpu"] / (b["cpu"] - b["coupling_cpu"]) for b in gas]
    results["coupling_share_wall"] = share_wall
    results["coupling_share_cpu"] = share_cpu
    results["coupling_share"] = float(np.median(share_wall))
    print(f"{args.repeats} blocks of {args.steps} DEM steps; median (min-max) over blocks")
    print(table([
        ["", "wall", "CPU"],
        ["s per DEM step, DEM only (no gas)", spread([b["wall"] for b in results["dem"]]),
         spread([b["cpu"] for b in results["dem"]])],
        ["s per DEM step, DEM + gas (CFD every 50)", spread([b["wall"] for b in gas]),
         spread([b["cpu"] for b in gas])],
        ["  of it the coupling (stage drag)", spread([b["coupling_wall"] for b in gas]),
         spread([b["coupling_cpu"] for b in gas])],
        ["coupling / the rest of the step (goal < 0.2)", spread(share_wall),
         spread(share_cpu)],
        ["one CFD step (map, drag, solve)", f"{results['cfd_step_s']:.3g}", ""],
        ["  of it the mapping", f"{results['cfd_mapping_s']:.3g}", ""],
        ["pressure preconditioner builds", f"{results['pressure_rebuilds']}", ""],
    ]))
    if "breakdown" in results:
        print(table(results["breakdown"]))
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
