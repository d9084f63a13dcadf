"""Cost of the unresolved gas's convection and viscous stress per CFD step, on the
reduced slot of ``gas_coupling.py`` (800 coke spheres, 20 x 1 x 40 cells of 30 mm,
smoothed mapping, tuyeres at 20 m/s, a CFD step every 50 DEM steps).

The slot runs ``--warmup`` DEM steps with the gas (terms off) so that the bed and the gas
are under way; the next CFD step's inputs (void fraction, drag coefficients and
sources) are then kept, and the gas step alone (``StaggeredGas.step``: the face terms,
the pressure solve, the face velocities, and with the options the momentum kernel) is
timed on them with the terms off, upwind + viscous stress, and van Leer + viscous
stress, in turns (``--calls`` rounds, each variant once a round from the same starting
gas), and set against a whole CFD step (mapping, drag law, gas step, gathers) of the
same run. Printed: the median of each variant and the ratios to the terms off, measured
in one process (compare ratios, not times, on a loaded machine).

    OPENBLAS_NUM_THREADS=1 python benchmarks/gas_momentum_cost.py
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml
from _common import table
from gas_coupling import median_seconds, slot_study

from granflow.engine.simulation import Simulation
from granflow.io.study import load_study
from granflow_gas.staggered import StaggeredGas

VARIANTS = {"off": {}, "upwind + viscous": {"convection": "upwind", "viscous_stress": True},
            "van Leer + viscous": {"convection": "van_leer", "viscous_stress": True}}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--warmup", type=int, default=500, help="DEM steps before measuring")
    ap.add_argument("--calls", type=int, default=300, help="timed rounds")
    args = ap.parse_args(argv)
    path = Path(tempfile.mkdtemp()) / "slot.yaml"
    path.write_text(yaml.safe_dump(slot_study(True, "smoothed", args.warmup + 100)))
    sim = Simulation.from_study(load_study(path))
    for _ in range(args.warmup):
        sim.step()
    solver = sim.fluid_solver
    base = solver.gas
    captured = {}
    original_step = base.step

    def capture(*step_args):
        captured["args"] = step_args
        original_step(*step_args)

    base.step = capture
    solver.gas_at_particles(sim)
    base.step = original_step
    cfd_step = median_seconds(solver.gas_at_particles, sim)
    start_u = [u.copy() for u in base.face_velocity]
    start_p = base.pressure.copy()
    gases = {name: StaggeredGas(base.grid, base.density, base.viscosity, base.model,
                                base.gravity, base.boundaries, **options)
             for name, options in VARIANTS.items()}
    times: dict[str, list[float]] = {name: [] for name in VARIANTS}
    for _ in range(args.calls + 5):  # the first rounds compile and build preconditioners
        for name, gas in gases.items():
            gas.face_velocity = [u.copy() for u in start_u]
            gas.pressure = start_p.copy()
            t0 = time.perf_counter()
            gas.step(*captured["args"])
            times[name].append(time.perf_counter() - t0)
    median = {name: float(np.median(t[5:])) for name, t in times.items()}
    rows = [["gas step", "median [ms]", "/ off", "/ whole CFD step (terms off)"]]
    for name in VARIANTS:
        rows.append([name, f"{1e3 * median[name]:.3g}", f"{median[name] / median['off']:.3g}",
                     f"{median[name] / cfd_step:.3g}"])
    rows.append(["whole CFD step, terms off", f"{1e3 * cfd_step:.3g}", "", "1"])
    print(f"{args.calls} rounds after {args.warmup} DEM steps; {base.grid.n_cells} cells")
    print(table(rows))
    extra = {name: median[name] - median["off"] for name in VARIANTS if name != "off"}
    print("added per CFD step: " + ", ".join(f"{name} {1e3 * s:.3g} ms ({s / cfd_step:.1%} "
                                             f"of a whole CFD step)" for name, s in extra.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
