"""What running members on Dask costs beside the members' own time loops.

A sweep of ``--members`` members of a small bed (``--particles`` spheres of 8 mm falling
into a 4 cm box, ``--steps`` steps, a frame and both analyses every 100 steps, a restart
file with every frame) on a local cluster of ``--workers`` worker processes, in a fresh
sweep folder, then the same members one after another in this process (one numba thread,
as a worker's). Reported:

* **start-up**: starting the local cluster, and the warm-up (one worker builds a member
  and runs it to its first frame, loading or compiling every kernel into numba's disk
  cache);
* **per member** (median over the members): on its worker, the study loaded and built
  (``setup``), the time loop (``run``), everything else (output opened and closed, result
  written: ``member - setup - run``); the result's way back to the driver (``result``);
* **overall**: the sweep's wall time against the sum of its members' time loops over the
  workers, and against the serial run of the same members.

Run from the repository root: ``python benchmarks/sweep_overhead.py`` (a first run after a
source change also compiles the kernels: run it twice and read the second).
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import numba
import yaml


def study(particles: int, steps: int, members: int) -> dict:
    return {
        "name": "overhead-bed", "seed": 1,
        "materials": {"glass": {"density": 2500.0, "youngs_modulus": 5.0e6,
                                "poissons_ratio": 0.25}},
        "interactions": [{"materials": ["glass", "glass"], "restitution": 0.5,
                          "friction": 0.5}],
        "contact": {"type": "hertz_mindlin"},
        "particles": [{"type": "random_fill", "material": "glass", "count": particles,
                       "size": {"kind": "constant", "diameter": 0.008},
                       "region": {"shape": "box", "lower": [0.0, 0.0, 0.0],
                                  "upper": [0.04, 0.04, 0.05 * max(1.0, particles / 40)]}}],
        "walls": [{"type": "box", "name": "box", "lower": [0.0, 0.0, 0.0],
                   "upper": [0.04, 0.04, 0.1 * max(1.0, particles / 40)],
                   "open_top": True, "material": "glass"}],
        "gravity": [0.0, 0.0, -9.81],
        "run": {"dt_rayleigh_fraction": 0.2, "steps": steps},
        "output": {"path": "bed.nc", "every_steps": 100, "checkpoint_interval": 0},
        "analyses": [{"type": "bed_height"},
                     {"type": "solid_fraction", "region": {
                         "shape": "box", "lower": [0.0, 0.0, 0.0],
                         "upper": [0.04, 0.04, 0.02]}}],
        "sweep": {"output": "out", "axes": [{
            "name": "friction", "path": "interactions[0].friction",
            "values": [round(0.1 + 0.8 * k / max(1, members - 1), 6)
                       for k in range(members)]}]},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--members", type=int, default=4)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--particles", type=int, default=40)
    parser.add_argument("--steps", type=int, default=2000)
    args = parser.parse_args()

    from granflow.engine.simulation import Simulation
    from granflow.io.study import load_study
    from granflow.sweep.members import expand
    from granflow.sweep.runner import run_sweep
    from granflow.sweep.spec import load_sweep

    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        path = work / "bed.yaml"
        path.write_text(yaml.safe_dump(study(args.particles, args.steps, args.members),
                                       sort_keys=False))
        os.chdir(work)
        sweep = load_sweep(path)
        t0 = time.perf_counter()
        run = run_sweep(sweep, workers=args.workers, quiet=True)
        sweep_wall = time.perf_counter() - t0
        results = [run.results[m.name] for m in run.members]
        assert all(r["status"] == "ok" for r in results), [r["message"] for r in results]

        numba.set_num_threads(1)
        t0 = time.perf_counter()
        serial_loops = []
        for m in expand(sweep):
            sim = Simulation.from_study(load_study(path, list(m.overrides)),
                                        output_path=work / "serial" / f"{m.name}.nc")
            serial_loops.append(sim.run()["wall_seconds"])
        serial_wall = time.perf_counter() - t0

    def med(key: str) -> float:
        return statistics.median(r[key] for r in results)

    rest = statistics.median(r["member_seconds"] - r["setup_seconds"] - r["run_seconds"]
                             for r in results)
    loops = sum(r["run_seconds"] for r in results)
    print(f"{args.members} members of {args.particles} spheres x {args.steps} steps on "
          f"{run.cluster.workers} local workers (numba {numba.__version__})")
    print(f"start-up: cluster {run.cluster.start_seconds:.2f} s, warm-up (kernels into the "
          f"cache) {run.warm_up_seconds:.2f} s")
    print(f"per member (median): setup {med('setup_seconds'):.3f} s, time loop "
          f"{med('run_seconds'):.3f} s, rest on the worker {rest:.3f} s, result to the "
          f"driver {med('result_seconds'):.3f} s")
    for r in sorted(results, key=lambda r: r["started"]):
        print(f"  {r['name']} on pid {r['pid']}: setup {r['setup_seconds']:.3f} s, time loop "
              f"{r['run_seconds']:.3f} s, member {r['member_seconds']:.3f} s, result "
              f"{r['result_seconds']:.3f} s")
    print(f"  serial time loops: {', '.join(f'{t:.3f}' for t in serial_loops)} s")
    print(f"sweep wall {sweep_wall:.2f} s (incl. start-up and combine) against "
          f"{loops / run.cluster.workers:.2f} s of time loops per worker; serial in one "
          f"process {serial_wall:.2f} s ({sum(serial_loops):.2f} s of time loops)")


if __name__ == "__main__":
    main()
