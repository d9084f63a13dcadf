"""How long `granflow plot`, `export vtk` and `view` take on a P1-sized trajectory.

A trajectory of N spheres (default 19,360, P1's count) on a lattice in a box, F frames
(default 10), is written with the kernel's writer; then each command's function runs on it
once and its wall time and the size of what it wrote are printed. Run:

    python benchmarks/viz_outputs.py [--particles N] [--frames F]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from granflow.io.output import TrajectoryWriter
from granflow.viz.plot import PlotRequest, make_plots
from granflow.viz.viewer import write_viewer
from granflow.viz.vtk_export import export_trajectory

STUDY = {"name": "viz-bench", "seed": 1,
         "materials": {"glass": {"density": 2500.0, "youngs_modulus": 6e10,
                                 "poissons_ratio": 0.23}},
         "walls": [{"type": "box", "name": "box", "material": "glass",
                    "lower": [0.0, 0.0, 0.0], "upper": [0.2, 0.2, 0.6], "open_top": True}]}


def write(path: Path, n: int, frames: int) -> None:
    side = int(np.ceil(n ** (1 / 3)))
    spacing = 0.2 / side
    grid = np.stack(np.meshgrid(*[np.arange(side)] * 3, indexing="ij"), -1).reshape(-1, 3)
    position = (grid[:n] + 0.5) * spacing
    rng = np.random.default_rng(1)
    with TrajectoryWriter(path, study_text=yaml.safe_dump(STUDY), study_name="viz-bench",
                          seed=1, plugins="", material_names=["glass"], wall_names=["box"],
                          expected_particles=n) as out:
        out.add_particles(np.arange(n), 0.4 * spacing, 1.0, 0, 0.0)
        for k in range(frames):
            out.write_frame(time=0.01 * k, step=k, ids=np.arange(n), position=position,
                            velocity=rng.normal(size=(n, 3)), angular_velocity=np.zeros((n, 3)),
                            ke_translational=1.0, ke_rotational=0.0, contact_count=0,
                            wall_contact_count=0, wall_force=np.zeros((1, 3)))


def size_mb(paths: list[Path]) -> float:
    return sum(p.stat().st_size for p in paths) / 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--particles", type=int, default=19_360)
    parser.add_argument("--frames", type=int, default=10)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        traj = Path(tmp) / "bench.nc"
        write(traj, args.particles, args.frames)
        print(f"{args.particles} particles x {args.frames} frames")
        t0 = time.perf_counter()
        result = export_trajectory(traj, Path(tmp) / "vtk")
        files = [result.pvd, *result.particle_files] + ([result.wall_file]
                                                        if result.wall_file else [])
        print(f"  export vtk       {time.perf_counter() - t0:6.2f} s  {size_mb(files):7.1f} MB")
        t0 = time.perf_counter()
        page, _ = write_viewer(traj, Path(tmp) / "bench.html")
        print(f"  view             {time.perf_counter() - t0:6.2f} s  {size_mb([page]):7.1f} MB")
        t0 = time.perf_counter()
        written, _ = make_plots(traj, PlotRequest(sections=["speed"]), Path(tmp) / "png")
        print(f"  plot --section   {time.perf_counter() - t0:6.2f} s  {size_mb(written):7.1f} MB")


if __name__ == "__main__":
    main()
