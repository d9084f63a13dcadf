"""Cost of one record of each analysis on a dense bed, beside the cost of a step.

**Bed.** The mono bed of ``scaling.py`` (d = 4 mm on a squeezed hcp lattice with 19 %
of the sites empty, in a box with a lid: solid fraction about 0.6, about 2.4 touching
contacts per particle), ``--particles`` spheres (default 20,000, about P1's count), ten
steps after the squeeze so that the contact forces are the law's.

**Timed.** ``compute`` of each analysis on the bed's state (``--repeats`` times, the
median reported; the first call, which may compile, untimed), and for comparison the
median of ``--steps`` time steps. The analyses: axial solid fraction profiles of a box
and of a cylinder (slabs of one diameter), the radial profile of a cylinder (annuli of a
quarter diameter), the radial occupancy, a voxel phase map (voxels of one diameter),
contact statistics (with the live contact list it needs) and kinetic energy by material.

    python benchmarks/analyses_cost.py                  # 20,000 spheres
    python benchmarks/analyses_cost.py --particles 5000 --repeats 3
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _common import table

import granflow  # noqa: F401, I001  (before numba: its threading-layer priority)

sys.path.insert(0, str(Path(__file__).resolve().parent))
import scaling  # noqa: E402


def analyses(side: np.ndarray, top: float) -> dict[str, dict]:
    d = scaling.D
    box = {"shape": "box", "lower": [0.0, 0.0, 0.0], "upper": [float(side[0]),
                                                               float(side[1]), top]}
    r = 0.5 * float(min(side))
    cyl = {"shape": "cylinder", "center": [float(side[0]) / 2, float(side[1]) / 2],
           "radius": r, "z_min": 0.0, "z_max": top}
    divisions = [max(1, int(s / d)) for s in (side[0], side[1], top)]
    return {
        "solid_fraction_profile, box, axial": {
            "type": "solid_fraction_profile", "region": box, "bin_width": d,
            "per_material": True},
        "solid_fraction_profile, cylinder, axial": {
            "type": "solid_fraction_profile", "region": cyl, "bin_width": d},
        "solid_fraction_profile, cylinder, radial": {
            "type": "solid_fraction_profile", "region": cyl, "direction": "radial",
            "bin_width": d / 4},
        "radial_occupancy": {"type": "radial_occupancy", "region": cyl,
                             "bin_width": d / 4},
        f"voxel_phase_map {'x'.join(map(str, divisions))}": {
            "type": "voxel_phase_map", "region": box, "divisions": divisions},
        "contact_statistics (with its contact list)": {"type": "contact_statistics"},
        "kinetic_energy": {"type": "kinetic_energy"},
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--particles", type=int, default=20_000)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--steps", type=int, default=20)
    args = p.parse_args(argv)

    from granflow.contact.contact_list import live_contacts
    from granflow.engine.simulation import Simulation
    from granflow.io.recorder import particle_view
    from granflow.io.study import load_study
    from granflow.plugin.registry import load_registry

    bed = scaling.make_bed("mono", args.particles, 1.0, 0.3, 1)
    with tempfile.TemporaryDirectory(prefix="granflow_analyses_") as tmp:
        sim = Simulation.from_study(load_study(scaling.write_study(bed, Path(tmp), 1000)))
    scaling.compress(sim, scaling.OVERLAP)
    for _ in range(10):
        sim.step()
    step_times = []
    for _ in range(args.steps):
        t = time.perf_counter()
        sim.step()
        step_times.append(time.perf_counter() - t)
    step = float(np.median(step_times))
    n = sim.state.n
    top = float((sim.state.live("position")[:, 2] + sim.state.live("radius")).max())
    registry = load_registry()
    rows = []
    for label, cfg in analyses(bed["side"], top).items():
        cls = registry.get("analysis", cfg["type"])
        analysis = cls(cls.Config.model_validate(cfg))
        analysis.attach(sim)

        def record(analysis=analysis):
            view = particle_view(sim)
            if "contacts" in analysis.needs:
                view.contacts = live_contacts(sim)
            return analysis.compute(view)

        view = particle_view(sim)
        view.contacts = live_contacts(sim)
        analysis.declare(view)
        record()  # compiles, if it must
        times = []
        for _ in range(args.repeats):
            t = time.perf_counter()
            record()
            times.append(time.perf_counter() - t)
        cost = float(np.median(times))
        rows.append([label, f"{cost * 1e3:.2f}", f"{cost / n * 1e9:.0f}",
                     f"{cost / step:.2f}"])
    print(f"{n} spheres, {sim.contact_count / n:.2f} contacts per particle; a step "
          f"takes {step * 1e3:.2f} ms (median of {args.steps})")
    print(table([["analysis", "ms per record", "ns per particle", "steps' worth"], *rows]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
