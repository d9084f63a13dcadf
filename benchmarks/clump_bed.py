"""Speed on a dense bed of rigid clumps: peer benchmark P2 "clump-settle" beside P1.

P2 (``studies/bodies/p2_clump_settle.yaml``): 2,800 seven-sphere clumps (19,600
sub-spheres) at random positions and orientations settle into a 0.1 x 0.1 m box under
gravity with P1's materials, laws, dt (2e-5 s) and skin (0.8 mm): 15,000 "settle" steps,
then 5,000 "dense" steps of the settled bed. The figure of merit is sub-sphere-steps per
second (sub-spheres x steps / wall seconds of the time loop), the clump counterpart of
P1's particle-steps per second; P1 (``studies/p1_box_settle/box_settle.yaml``, 19,360
free spheres, same phases) runs in the same invocation (``--no-p1`` skips it), so the
two figures come from the same machine state.

Printed (and written with ``--json``) per study and phase: steps, wall seconds,
M (sub-)sphere-steps/s, for P2 also M body-steps/s and the share of the time spent in
the rigid-body phases (the extension's ``drift`` and ``kick``: gathering member forces,
integrating the bodies, placing members), neighbour builds and contacts at the end.
The P2 study notes LIGGGHTS 3.8.0's figure (multisphere, 1 process, 2-core machine:
8.4 M settling, 7.9 M dense); that is quoted, not measured here.

    python benchmarks/clump_bed.py                     # 15,000 + 5,000 steps each, 1 thread
    python benchmarks/clump_bed.py --quick             # 1,500 + 500 steps: a smoke test
    python benchmarks/clump_bed.py --threads 2 --json p2.json
    python benchmarks/clump_bed.py --nsettle 200 --ndense 200 --no-p1

The machine may be shared: compare numbers measured in one invocation, not across runs.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from _common import REPO, fmt, table

# granflow before numba (see p1_box_settle.py: the threading layer's priority)
import granflow  # noqa: F401, I001

P2 = REPO / "studies" / "bodies" / "p2_clump_settle.yaml"
P1 = REPO / "studies" / "p1_box_settle" / "box_settle.yaml"
#: LIGGGHTS 3.8.0 on P2 as the study file quotes it [M sub-sphere-steps/s]
LIGGGHTS_P2 = {"settle": 8.4, "dense": 7.9}


class PhaseClock:
    """Wall time spent in the rigid-body extension's phases (wraps drift and kick)."""

    def __init__(self, sim: Any) -> None:
        self.seconds = 0.0
        for ext in sim.extensions:
            for name in ("drift", "kick"):
                setattr(ext, name, self._timed(getattr(ext, name)))

    def _timed(self, method):
        def run(sim: Any) -> None:
            t0 = time.perf_counter()
            method(sim)
            self.seconds += time.perf_counter() - t0
        return run


def run_study(study: Path, nsettle: int, ndense: int, threads: int) -> dict[str, Any]:
    import numba

    from granflow.engine.simulation import Simulation
    from granflow.io.study import load_study

    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    t0 = time.perf_counter()
    sim = Simulation.from_study(load_study(study, ["output=null",
                                                   f"run.steps={nsettle + ndense}"]))
    setup = time.perf_counter() - t0
    clock = PhaseClock(sim)
    bodies = sum(getattr(ext, "n", 0) for ext in sim.extensions)
    phases = {}
    for name, end in (("settle", nsettle), ("dense", nsettle + ndense)):
        if end <= sim.step_count:
            continue
        builds0, body0 = sim.neighbours.builds, clock.seconds
        sim.total_steps = end
        s = sim.run()
        phases[name] = {
            "steps": s["steps"], "seconds": s["wall_seconds"],
            "sphere_steps_per_second": s["particle_steps_per_second"],
            "body_steps_per_second": bodies * s["steps"] / s["wall_seconds"],
            "body_phase_share": (clock.seconds - body0) / s["wall_seconds"],
            "neighbour_builds": sim.neighbours.builds - builds0,
            "contacts_at_end": s["contacts"], "wall_contacts_at_end": s["wall_contacts"]}
    return {"study": str(study.relative_to(REPO)), "spheres": int(sim.state.n),
            "bodies": bodies, "threads": numba.get_num_threads(), "dt": sim.dt,
            "setup_seconds": setup, "phases": phases}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--nsettle", type=int, default=15000, help="settle steps (15000)")
    ap.add_argument("--ndense", type=int, default=5000, help="dense steps (5000)")
    ap.add_argument("--quick", action="store_true", help="1500 + 500 steps")
    ap.add_argument("--threads", type=int, default=1, help="numba threads (1)")
    ap.add_argument("--no-p1", action="store_true", help="run P2 only")
    ap.add_argument("--json", type=Path, default=None, help="write every number here")
    a = ap.parse_args(argv)
    if a.quick:
        a.nsettle, a.ndense = 1500, 500
    results = [run_study(P2, a.nsettle, a.ndense, a.threads)]
    if not a.no_p1:
        results.append(run_study(P1, a.nsettle, a.ndense, a.threads))
    rows = [["study", "phase", "steps", "s", "M sphere-steps/s", "M body-steps/s",
             "body phases", "builds", "contacts"]]
    for r in results:
        for name, p in r["phases"].items():
            clumps = r["bodies"] > 0
            rows.append([Path(r["study"]).stem, name, str(p["steps"]), fmt(p["seconds"], ".1f"),
                         fmt(p["sphere_steps_per_second"] / 1e6, ".2f"),
                         fmt(p["body_steps_per_second"] / 1e6, ".3f") if clumps else "-",
                         fmt(100 * p["body_phase_share"], ".0f") + " %" if clumps else "-",
                         str(p["neighbour_builds"]), str(p["contacts_at_end"])])
    print(f"granflow, {results[0]['threads']} thread(s); P2: {results[0]['bodies']} clumps, "
          f"{results[0]['spheres']} sub-spheres; 'sphere' = sub-sphere for P2")
    print(table(rows))
    print(f"LIGGGHTS 3.8.0 on P2 (quoted from the study, not measured here): "
          f"{LIGGGHTS_P2['settle']} M settle, {LIGGGHTS_P2['dense']} M dense")
    if a.nsettle < 15000 or a.ndense < 5000:
        print("note: shorter than P2's 15,000 + 5,000 steps; the 'dense' phase is dense "
              "only after the full settle")
    if a.json:
        a.json.write_text(json.dumps({"results": results, "liggghts_p2_quoted": LIGGGHTS_P2},
                                     indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
