"""Peer benchmark P1 "box-settle" (see ../shared/peers/README.md), in granflow and, on
request, in LIGGGHTS and Yade in the same invocation.

19,360 spheres (d = 4 mm) on the jittered lattice of the peers' ``make_box_settle.py``
fall into a 0.1 x 0.1 m box (Hertz-Mindlin with tangential history, dt = 2e-5 s, skin
0.8 mm): 15,000 "settle" steps, then 5,000 "dense" steps of the settled bed. granflow runs
``studies/p1_box_settle/box_settle.yaml`` (same state, laws, dt, skin).

Printed (and written with ``--json``):

* particle-steps per second (N x steps / wall seconds of the time loop) of each phase,
  for every code; the ratios granflow / LIGGGHTS per phase;
* granflow's peak RSS, its RSS before the study was built, and the bytes of granflow's
  own arrays (state, neighbour list with history, contact and wall buffers) per
  particle; LIGGGHTS' "Memory usage per processor" and the peak RSS of each peer process;
* JIT compile time: the start of a fresh process (import, building the study, the first
  600 steps, which include a neighbour rebuild) with an empty numba cache against the
  same with the cache filled (``--no-jit`` skips it);
* the final state, by the same definitions for every code (:mod:`granflow_analyses.bed`):
  translational and rotational kinetic energy (from the final velocities), bed height
  (mean over 2 d columns of the highest sphere top), solid fraction and coordination
  number of the central region (4 d from the walls, the floor and the surface), and the
  floor force as the elastic Hertz force of the floor overlaps over the bed weight (for
  granflow also the force its wall contacts report).

LIGGGHTS and Yade run on copies of the peer files in a temporary folder; a line is
appended to the copy of each input to write the final positions (``write_dump`` for
LIGGGHTS, a numpy dump for Yade). With ``--threads N`` (N > 1) granflow uses N numba
threads and LIGGGHTS also runs under ``mpirun -np N``; Yade runs with ``-j N``.

    python benchmarks/p1_box_settle.py                       # granflow only, full length
    python benchmarks/p1_box_settle.py --quick --peers liggghts
    python benchmarks/p1_box_settle.py --threads 2 --peers liggghts,yade --json p1.json

The machine may be shared: compare numbers measured in one invocation, not across runs.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from _common import (
    DEFAULT_PEERS,
    REPO,
    array_bytes,
    fmt,
    parse_liggghts,
    peak_rss_mb,
    read_lammps_dump,
    rss_mb,
    run_measured,
    table,
)

# granflow before numba: importing granflow sets numba's threading-layer priority
# (OpenMP first); a numba imported earlier keeps its own (TBB first, measured here to
# cost about 7 kB of memory per parallel kernel call with 2 threads, and slower)
import granflow  # noqa: F401, I001

STUDY = REPO / "studies" / "p1_box_settle" / "box_settle.yaml"
DENSITY, YOUNGS, POISSON = 2500.0, 5.0e6, 0.25
#: effective modulus of a particle-floor contact of the same material (Hertz E*)
YOUNGS_EFF_WALL = 1.0 / (2.0 * (1.0 - POISSON**2) / YOUNGS)
JIT_PROBE_STEPS = 600


# ----------------------------------------------------------------------------- final state

def final_state(position: np.ndarray, radius: np.ndarray, mass: np.ndarray,
                velocity: np.ndarray, omega: np.ndarray | None) -> dict[str, Any]:
    from granflow_analyses.bed import bed_metrics, hertz_floor_force

    m = bed_metrics(position, radius, floor=0.0)
    weight = float(mass.sum()) * 9.81
    out = {
        "kinetic_energy_translational": 0.5 * float((mass[:, None] * velocity**2).sum()),
        "kinetic_energy_rotational": (0.5 * float((0.4 * mass * radius**2
                                                   * (omega**2).sum(axis=1)).sum())
                                      if omega is not None else math.nan),
        "bed_height": m["bed_height"],
        "solid_fraction": m["solid_fraction"],
        "coordination": m["coordination"],
        "particles_in_region": m["particles_in_region"],
        "region_lo": m["region_lo"],
        "region_hi": m["region_hi"],
        "floor_force_hertz": hertz_floor_force(position, radius, YOUNGS_EFF_WALL),
        "weight": weight,
    }
    out["floor_force_over_weight"] = out["floor_force_hertz"] / weight
    return out


# ----------------------------------------------------------------------------- granflow

def build(study: Path, overrides: list[str]):
    from granflow.engine.simulation import Simulation
    from granflow.io.study import load_study

    return Simulation.from_study(load_study(study, overrides))


def run_granflow(study: Path, overrides: list[str], nsettle: int, ndense: int,
                 threads: int) -> dict[str, Any]:
    import numba

    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    from granflow_analyses.bed import floor_normal_force

    rss0 = rss_mb()
    t0 = time.perf_counter()
    sim = build(study, [*overrides, "output=null", f"run.steps={nsettle + ndense}"])
    setup = time.perf_counter() - t0
    rss_built = rss_mb()
    n = sim.state.n
    phases = {}
    for name, end in (("settle", nsettle), ("dense", nsettle + ndense)):
        builds0 = sim.neighbours.builds
        sim.total_steps = end
        cpu0 = time.process_time()
        s = sim.run()
        cpu = time.process_time() - cpu0
        phases[name] = {
            "steps": s["steps"], "seconds": s["wall_seconds"], "cpu_seconds": cpu,
            "cpu_utilisation": cpu / (s["wall_seconds"] * numba.get_num_threads()),
            "particle_steps_per_second": s["particle_steps_per_second"],
            "neighbour_builds": sim.neighbours.builds - builds0,
            "pairs_at_end": int(sim.neighbours.n_pairs), "contacts_at_end": s["contacts"],
            "wall_contacts_at_end": s["wall_contacts"]}
    peak = peak_rss_mb()  # before the analysis below allocates its own scratch
    st = sim.state
    own = array_bytes(sim)
    fs = final_state(st.live("position"), st.live("radius"), st.live("mass"),
                     st.live("velocity"), st.live("angular_velocity"))
    fs["floor_force_contacts"] = floor_normal_force(sim)
    fs["kinetic_energy_translational_sim"], fs["kinetic_energy_rotational_sim"] = \
        sim.kinetic_energy
    return {
        "code": "granflow", "threads": numba.get_num_threads(), "particles": n,
        "threading_layer": numba.threading_layer() if numba.get_num_threads() > 1 else "-",
        "dt": sim.dt, "phases": phases, "setup_seconds": setup,
        "memory": {"rss_before_build_mb": rss0, "rss_after_build_mb": rss_built,
                   "peak_rss_mb": peak, "own_arrays_mb": own / 2**20,
                   "own_bytes_per_particle": own / n},
        "final": fs, "messages": list(sim.messages),
    }


def jit_probe(study: Path, overrides: list[str], threads: int) -> dict[str, float]:
    """Run inside a fresh process: import, build, JIT_PROBE_STEPS steps (timed)."""
    t0 = time.perf_counter()
    import numba

    import granflow.engine.simulation  # noqa: F401

    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    t1 = time.perf_counter()
    sim = build(study, [*overrides, "output=null", f"run.steps={JIT_PROBE_STEPS}"])
    t2 = time.perf_counter()
    for _ in range(JIT_PROBE_STEPS):
        sim.step()
    t3 = time.perf_counter()
    return {"import_seconds": t1 - t0, "build_seconds": t2 - t1, "steps_seconds": t3 - t2,
            "total_seconds": t3 - t0, "cpu_seconds": time.process_time(),
            "neighbour_builds": sim.neighbours.builds,
            "peak_rss_mb": peak_rss_mb()}


def measure_jit(study: Path, overrides: list[str], threads: int, tmp: Path) -> dict[str, Any]:
    cache = tmp / "numba_cache"
    cache.mkdir()
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    out = {}
    for label in ("cold", "cached"):
        cmd = [sys.executable, str(Path(__file__).resolve()), "--_jit-probe",
               "--study", str(study), "--threads", str(threads)]
        for o in overrides:
            cmd += ["--set", o]
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            return {"error": proc.stderr[-2000:]}
        out[label] = json.loads(proc.stdout.strip().splitlines()[-1])
    out["compile_seconds"] = out["cold"]["total_seconds"] - out["cached"]["total_seconds"]
    out["probe_steps"] = JIT_PROBE_STEPS
    return out


# ----------------------------------------------------------------------------- peers

def prepare_peers(peers: Path, tmp: Path, lattice: tuple[int, int]) -> Path:
    work = tmp / "peers"
    shutil.copytree(peers, work)
    for p in [work, *work.rglob("*")]:
        p.chmod(p.stat().st_mode | 0o200)
    subprocess.run([sys.executable, "make_box_settle.py", str(lattice[0]), str(lattice[1])],
                   cwd=work, check=True, capture_output=True)
    return work


def run_liggghts(work: Path, nsettle: int, ndense: int, procs: int) -> dict[str, Any]:
    exe = shutil.which("liggghts")
    if exe is None:
        return {"code": "LIGGGHTS", "error": "liggghts not found on PATH"}
    dump = f"final_np{procs}.dump"
    src = (work / "box_settle.liggghts").read_text()
    inp = work / f"bench_np{procs}.liggghts"
    inp.write_text(src.rstrip("\n") + "\n# appended by granflow benchmarks/p1_box_settle.py\n"
                   f"write_dump all custom {dump} id x y z radius mass vx vy vz "
                   "omegax omegay omegaz\n")
    cmd = [exe, "-in", inp.name, "-var", "nsettle", str(nsettle), "-var", "nsteps",
           str(ndense), "-log", "none"]
    if procs > 1:
        mpirun = shutil.which("mpirun")
        if mpirun is None:
            return {"code": "LIGGGHTS", "procs": procs, "error": "mpirun not found"}
        root = ["--allow-run-as-root"] if hasattr(os, "geteuid") and os.geteuid() == 0 else []
        cmd = [mpirun, *root, "-np", str(procs), *cmd]
    res = run_measured(cmd, work, work / f"liggghts_np{procs}.log")
    text = Path(res["log"]).read_text()
    parsed = parse_liggghts(text)
    out: dict[str, Any] = {"code": "LIGGGHTS", "threads": procs, "command": " ".join(cmd),
                           "process_wall_seconds": res["wall_seconds"],
                           "process_cpu_seconds": res["cpu_seconds"],
                           "peak_rss_mb_max_process": res["peak_rss_mb"]}
    if res["returncode"] != 0 or len(parsed["loops"]) < 2:
        out["error"] = f"exit {res['returncode']}: " + text[-1500:]
        return out
    loops = parsed["loops"]
    n = loops[0]["atoms"]
    out["particles"] = n
    # LIGGGHTS reports no CPU time per phase: the whole process's share of its processes'
    # time is used for both phases (mpirun's own process adds a little)
    util = res["cpu_seconds"] / (res["wall_seconds"] * procs)
    out["phases"] = {name: {"steps": lp["steps"], "seconds": lp["seconds"],
                            "particle_steps_per_second": n * lp["steps"] / lp["seconds"],
                            "cpu_utilisation": util}
                     for name, lp in zip(("settle", "dense"), loops[:2], strict=True)}
    mem = parsed["memory_mb_per_proc"]
    out["memory"] = {"reported_mb_per_proc": max(mem) if mem else math.nan,
                     "reported_bytes_per_particle": (max(mem) * 2**20 * procs / n
                                                     if mem else math.nan)}
    d = read_lammps_dump(work / dump)
    pos = np.column_stack([d["x"], d["y"], d["z"]])
    vel = np.column_stack([d["vx"], d["vy"], d["vz"]])
    omega = np.column_stack([d["omegax"], d["omegay"], d["omegaz"]])
    out["final"] = final_state(pos, d["radius"], d["mass"], vel, omega)
    return out


YADE_DUMP = '''
# appended by granflow benchmarks/p1_box_settle.py: final positions for the comparison
_rows = [(b.state.pos[0], b.state.pos[1], b.state.pos[2], b.shape.radius, b.state.mass,
          b.state.vel[0], b.state.vel[1], b.state.vel[2],
          b.state.angVel[0], b.state.angVel[1], b.state.angVel[2])
         for b in O.bodies if isinstance(b.shape, Sphere)]
np.savetxt("yade_final.csv", np.array(_rows), delimiter=",")
'''


def run_yade(work: Path, nsettle: int, ndense: int, threads: int) -> dict[str, Any]:
    exe = shutil.which("yade")
    if exe is None:
        return {"code": "Yade", "error": "yade not found on PATH"}
    script = work / "bench_yade.py"
    script.write_text((work / "box_settle_yade.py").read_text().rstrip("\n") + "\n" + YADE_DUMP)
    env = dict(os.environ, NSETTLE=str(nsettle), NSTEPS=str(ndense))
    cmd = [exe, "-n", "-x", f"-j{threads}", script.name]
    res = run_measured(cmd, work, work / "yade.log", env=env)
    text = Path(res["log"]).read_text()
    out: dict[str, Any] = {"code": "Yade", "threads": threads, "command": " ".join(cmd),
                           "process_wall_seconds": res["wall_seconds"],
                           "process_cpu_seconds": res["cpu_seconds"],
                           "peak_rss_mb_max_process": res["peak_rss_mb"]}
    m = re.search(r"YADE settle ([0-9.]+) s .*?; dense ([0-9.]+) s", text)
    if res["returncode"] != 0 or m is None:
        out["error"] = f"exit {res['returncode']}: " + text[-1500:]
        return out
    d = np.loadtxt(work / "yade_final.csv", delimiter=",", ndmin=2)
    n = len(d)
    out["particles"] = n
    util = res["cpu_seconds"] / (res["wall_seconds"] * threads)
    out["phases"] = {name: {"steps": steps, "seconds": float(sec),
                            "particle_steps_per_second": n * steps / float(sec),
                            "cpu_utilisation": util}
                     for name, steps, sec in (("settle", nsettle, m[1]),
                                              ("dense", ndense, m[2]))}
    out["final"] = final_state(d[:, 0:3], d[:, 3], d[:, 4], d[:, 5:8], d[:, 8:11])
    return out


# ----------------------------------------------------------------------------- report

def report(result: dict[str, Any]) -> str:
    g = result["granflow"]
    n = g["particles"]
    lines = [f"P1 box-settle: {n} spheres, dt {g['dt']:.3g} s, "
             f"{g['phases']['settle']['steps']} settle + {g['phases']['dense']['steps']} "
             f"dense steps; initial state {result['initial_state']}"]
    rows = [["code", "threads", "settle M p-steps/s", "dense M p-steps/s", "settle [s]",
             "dense [s]", "CPU use", "KE_t [J]", "KE_r [J]", "H [m]", "phi", "Z",
             "F_floor/W", "memory"]]
    for r in [g, *result["peers"]]:
        name = r["code"] + (f" {r['threads']} proc" if r["code"] == "LIGGGHTS" else "")
        if "error" in r:
            rows.append([name, str(r.get("threads", "")), "error"] + [""] * 11)
            continue
        ph, f = r["phases"], r["final"]
        mem = r.get("memory", {})
        if r["code"] == "granflow":
            memtxt = (f"peak RSS {mem['peak_rss_mb']:.0f} MB; own arrays "
                      f"{mem['own_bytes_per_particle']:.0f} B/particle")
        elif "reported_mb_per_proc" in mem:
            memtxt = (f"{mem['reported_mb_per_proc']:.1f} MB/proc reported "
                      f"({mem['reported_bytes_per_particle']:.0f} B/particle); peak RSS "
                      f"{r['peak_rss_mb_max_process']:.0f} MB")
        else:
            memtxt = f"peak RSS {r['peak_rss_mb_max_process']:.0f} MB"
        rows.append([name, str(r["threads"]),
                     fmt(ph["settle"]["particle_steps_per_second"] / 1e6),
                     fmt(ph["dense"]["particle_steps_per_second"] / 1e6),
                     fmt(ph["settle"]["seconds"], ".1f"), fmt(ph["dense"]["seconds"], ".1f"),
                     "/".join(fmt(ph[k].get("cpu_utilisation"), ".2f")
                              for k in ("settle", "dense")),
                     fmt(f["kinetic_energy_translational"], ".2e"),
                     fmt(f["kinetic_energy_rotational"], ".2e"), fmt(f["bed_height"], ".4f"),
                     fmt(f["solid_fraction"], ".4f"), fmt(f["coordination"], ".2f"),
                     fmt(f["floor_force_over_weight"], ".3f"), memtxt])
    lines.append(table(rows))
    for name, ratio in result.get("ratios", {}).items():
        cpu = (f"; per CPU share: settle x{ratio['settle_cpu']:.3g}, dense "
               f"x{ratio['dense_cpu']:.3g}" if ratio["settle_cpu"] == ratio["settle_cpu"]
               else "")
        lines.append(f"granflow / {name}: settle x{ratio['settle']:.3g}, dense "
                     f"x{ratio['dense']:.3g} (particle-steps per second; > 1: granflow "
                     f"faster){cpu}")
    lines.append("CPU use: CPU seconds / (wall seconds x threads or processes) of each phase "
                 "(peers: of the whole process). For a single-threaded code below about 0.9 "
                 "means the machine was busy: then the 'per CPU share' ratios (each rate "
                 "divided by its CPU use; given when granflow runs on one thread) are the "
                 "fairer ones. For granflow on several threads it is mostly its parallel "
                 "efficiency")
    for r in [g, *result["peers"]]:
        if "error" in r:
            lines.append(f"{r['code']}: {r['error'][:500]}")
    ph = g["phases"]
    lines.append(f"granflow: threading layer {g['threading_layer']}; setup "
                 f"{g['setup_seconds']:.2f} s; neighbour builds settle "
                 f"{ph['settle']['neighbour_builds']}, dense {ph['dense']['neighbour_builds']};"
                 f" at the end {ph['dense']['pairs_at_end']} listed pairs, "
                 f"{ph['dense']['contacts_at_end']} particle and "
                 f"{ph['dense']['wall_contacts_at_end']} wall contacts; floor force from its "
                 f"wall contacts {g['final']['floor_force_contacts']:.4g} N, Hertz from "
                 f"overlaps {g['final']['floor_force_hertz']:.4g} N, weight "
                 f"{g['final']['weight']:.4g} N")
    m = g["memory"]
    lines.append(f"granflow memory: RSS {m['rss_before_build_mb']:.0f} MB before building the "
                 f"study, {m['rss_after_build_mb']:.0f} MB after, peak {m['peak_rss_mb']:.0f} "
                 f"MB; granflow's own arrays {m['own_arrays_mb']:.1f} MB = "
                 f"{m['own_bytes_per_particle']:.0f} B/particle")
    jit = result.get("jit")
    if jit and "error" not in jit:
        c, w = jit["cold"], jit["cached"]
        lines.append(f"JIT: a fresh process to the end of {jit['probe_steps']} steps takes "
                     f"{c['total_seconds']:.1f} s with an empty numba cache (import "
                     f"{c['import_seconds']:.1f} + build {c['build_seconds']:.1f} + steps "
                     f"{c['steps_seconds']:.1f}) and {w['total_seconds']:.1f} s cached (import "
                     f"{w['import_seconds']:.1f} + build {w['build_seconds']:.1f} + steps "
                     f"{w['steps_seconds']:.1f}): compilation about "
                     f"{jit['compile_seconds']:.1f} s (CPU seconds of the two processes: "
                     f"{c['cpu_seconds']:.1f} and {w['cpu_seconds']:.1f})")
    elif jit:
        lines.append(f"JIT probe failed: {jit['error'][-500:]}")
    lines.append("definitions: H = mean over 2 d columns of the highest sphere top; phi, Z "
                 "in the central region 4 d from walls, floor and surface; F_floor = Hertz "
                 "force of the floor overlaps; KE from the final velocities")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--nsettle", type=int, default=15000, help="settle steps (15000)")
    ap.add_argument("--ndense", type=int, default=5000, help="dense steps (5000)")
    ap.add_argument("--quick", action="store_true",
                    help="1500 settle + 500 dense steps (the bed is still falling: a smoke "
                    "test, not the benchmark)")
    ap.add_argument("--threads", type=int, default=1,
                    help="granflow numba threads; LIGGGHTS also runs with mpirun -np N")
    ap.add_argument("--peers", default="",
                    help="comma-separated peers to run too: liggghts, yade")
    ap.add_argument("--peers-dir", type=Path, default=DEFAULT_PEERS,
                    help="the peer benchmark folder (default ../shared/peers from the repo)")
    ap.add_argument("--study", type=Path, default=STUDY, help="granflow's P1 study")
    ap.add_argument("--set", action="append", default=[], dest="overrides",
                    help="extra override of granflow's study (dotted.path=value)")
    ap.add_argument("--lattice", type=int, nargs=2, metavar=("NX", "NZ"), default=None,
                    help="a smaller lattice from make_box_settle.py NX NZ (22 40 is P1)")
    ap.add_argument("--no-jit", action="store_true", help="skip the JIT compile probe")
    ap.add_argument("--json", type=Path, default=None, help="write every number here "
                    "('-' for stdout)")
    ap.add_argument("--_jit-probe", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args._jit_probe:
        print(json.dumps(jit_probe(args.study, args.overrides, args.threads)))
        return 0
    if args.quick:
        args.nsettle, args.ndense = 1500, 500
    peers = [p.strip().lower() for p in args.peers.split(",") if p.strip()]
    unknown = set(peers) - {"liggghts", "yade"}
    if unknown:
        ap.error(f"--peers: unknown {', '.join(sorted(unknown))}; known: liggghts, yade")
    if (peers or args.lattice) and not (args.peers_dir / "make_box_settle.py").is_file():
        ap.error(f"--peers-dir: {args.peers_dir} has no make_box_settle.py")

    result: dict[str, Any] = {"benchmark": "P1 box-settle", "nsettle": args.nsettle,
                              "ndense": args.ndense, "threads": args.threads,
                              "cpu_count": os.cpu_count(), "peers": []}
    with tempfile.TemporaryDirectory(prefix="granflow_p1_") as tmpname:
        tmp = Path(tmpname)
        overrides = list(args.overrides)
        work = None
        if peers or args.lattice:
            lattice = tuple(args.lattice) if args.lattice else (22, 40)
            work = prepare_peers(args.peers_dir, tmp, lattice)
            generated = work / "box_settle.csv"
            shipped = args.study.parent / "box_settle.csv"
            if args.lattice or not shipped.is_file():
                overrides.append(f"particles.0.path={generated}")
                result["initial_state"] = f"make_box_settle.py {lattice[0]} {lattice[1]}"
            else:
                same = generated.read_bytes() == shipped.read_bytes()
                result["initial_state"] = ("study CSV identical to make_box_settle.py output"
                                           if same else "WARNING: study CSV differs from "
                                           "make_box_settle.py output")
        else:
            result["initial_state"] = "the study's CSV"
        if not args.no_jit:
            print("JIT probe (two fresh processes) ...", file=sys.stderr)
            result["jit"] = measure_jit(args.study, overrides, args.threads, tmp)
            if "error" not in result["jit"] and "numba" not in sys.modules:
                # time the runs below with the cache the probe filled, so that a cache
                # made stale by edits elsewhere cannot put compilation into the timed loop
                os.environ["NUMBA_CACHE_DIR"] = str(tmp / "numba_cache")
        print(f"granflow, {args.threads} thread(s) ...", file=sys.stderr)
        result["granflow"] = run_granflow(args.study, overrides, args.nsettle, args.ndense,
                                          args.threads)
        if "liggghts" in peers:
            for procs in sorted({1, args.threads}):
                print(f"LIGGGHTS, {procs} process(es) ...", file=sys.stderr)
                result["peers"].append(run_liggghts(work, args.nsettle, args.ndense, procs))
        if "yade" in peers:
            print(f"Yade, {args.threads} thread(s) ...", file=sys.stderr)
            result["peers"].append(run_yade(work, args.nsettle, args.ndense, args.threads))
    g = result["granflow"]["phases"]
    result["ratios"] = {}
    for r in result["peers"]:
        if "error" in r:
            continue
        name = (f"LIGGGHTS {r['threads']} proc" if r["code"] == "LIGGGHTS"
                else f"{r['code']} {r['threads']} thread")
        ratios = {}
        for ph in ("settle", "dense"):
            a, b = g[ph], r["phases"][ph]
            ratios[ph] = a["particle_steps_per_second"] / b["particle_steps_per_second"]
            # on one thread granflow's CPU use is the machine's share it got; on more it
            # is mostly its parallel efficiency, which must not be divided out
            ratios[ph + "_cpu"] = (ratios[ph] * b["cpu_utilisation"] / a["cpu_utilisation"]
                                   if result["granflow"]["threads"] == 1 else math.nan)
        result["ratios"][name] = ratios
    print(report(result))
    if args.json is not None:
        text = json.dumps(result, indent=2, default=float)
        if str(args.json) == "-":
            print(text)
        else:
            args.json.write_text(text + "\n")
            print(f"wrote {args.json}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
