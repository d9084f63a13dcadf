"""Steady gas flow through a frozen bed: cost of the porous-bed (Ergun) pressure solve and
of the pore-resolved (voxel) solve against cell count.

**Bed.** Spheres of one diameter, each at a random place in its cube of a simple cubic
lattice of spacing 1.2 diameters (no overlaps; solid fraction 0.30), in a box with square
cross-section, the flow along z.

**porous** (``--porous-cells N ...``): the ``porous_bed_flow`` model on ``N`` cells
(about N^(1/3) a side, the box twice as tall as wide, cells of 1.5 diameters); Ergun
with air at a particle Reynolds number of about 100 (the inertial regime: Picard steps
with the lagged speed). Reported: the time of the void-fraction field, of the first solve
(AMG set-up included) and of a second solve of the same, slightly moved bed on the same
solver (the hierarchy reused), the Picard and CG iterations, the residual and the
largest mass imbalance of a cell over the inlet flow.

**pore** (``--pore-voxels N ...``): the ``pore_flow`` solve (MAC Stokes; with
``--navier-stokes`` Picard Navier-Stokes at the given particle Reynolds number) on about
``N`` voxels (box n x n x 2n, 8 voxels a sphere diameter). Reported: unknowns, time
(assembly, AMG set-up and GMRES), GMRES iterations, the residual and the mass error.

    python benchmarks/gas_frozen_bed.py --porous-cells 1e5 1e6 --pore-voxels 1e5
    python benchmarks/gas_frozen_bed.py --pore-voxels 1e5 --navier-stokes --reynolds 8

Each size runs in this process one after the other; times are wall-clock seconds.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from granflow_gas.pore_analysis import voxelise
from granflow_gas.pore_stokes import MacSystem
from granflow_gas.porous_grid import cell_fields
from granflow_gas.porous_solver import PorousSolver

AIR_DENSITY, AIR_VISCOSITY = 1.204, 1.81e-5


def random_spheres(radius: float, upper: np.ndarray, spacing_factor: float = 1.2,
                   seed: int = 1) -> np.ndarray:
    """Sphere centres on a simple cubic lattice of spacing 1.2 diameters, each moved at
    random within its lattice cube (so no two overlap): solid fraction pi/6 / 1.2^3 =
    0.30, positions random."""
    rng = np.random.default_rng(seed)
    d = 2 * radius
    s = spacing_factor * d
    counts = np.floor(upper / s + 1e-9).astype(int)
    grid = np.stack(np.meshgrid(*[np.arange(c) for c in counts], indexing="ij"),
                    axis=-1).reshape(-1, 3)
    return (grid + 0.5) * s + (rng.random(grid.shape) - 0.5) * (s - d)


def porous_case(cells: int) -> None:
    d = 0.004
    side_cells = max(2, round((cells / 2) ** (1 / 3)))
    shape = (side_cells, side_cells, 2 * side_cells)
    h = 1.5 * d
    upper = np.array(shape) * h
    pos = random_spheres(d / 2, upper)
    n = len(pos)
    t0 = time.perf_counter()
    void, diam = cell_fields(pos, np.full(n, d / 2), np.zeros(3), np.full(3, h), shape)
    t1 = time.perf_counter()
    u = 100 * AIR_VISCOSITY / (AIR_DENSITY * d)       # particle Reynolds number 100
    solver = PorousSolver((h, h, h))
    res = solver.solve(void, diam, u, AIR_DENSITY, AIR_VISCOSITY)
    t2 = time.perf_counter()
    moved = np.clip(void + 1e-4 * np.sin(np.arange(void.size)).reshape(shape), 0, 1)
    again = solver.solve(moved, diam, u, AIR_DENSITY, AIR_VISCOSITY)
    t3 = time.perf_counter()
    print(f"porous  cells {void.size:>9,d}  spheres {n:>8,d}  field {t1 - t0:6.2f} s  "
          f"solve {t2 - t1:6.2f} s  again {t3 - t2:6.2f} s  picard {res.picard_iterations}"
          f"/{again.picard_iterations}  cg {sum(res.linear_iterations)}/"
          f"{sum(again.linear_iterations)}  AMG set-ups {solver.hierarchy_builds}  "
          f"dp {res.pressure_drop:.4g} Pa  residual {res.residual:.1e}  "
          f"mass {res.mass_error:.1e}", flush=True)


def pore_case(voxels: int, navier_stokes: bool, reynolds: float) -> None:
    n = max(4, round((voxels / 2) ** (1 / 3)))
    shape = (n, n, 2 * n)
    h = 1e-3
    d = 8 * h
    upper = np.array(shape) * h
    pos = random_spheres(d / 2, upper)
    count = len(pos)
    t0 = time.perf_counter()
    fluid = ~voxelise(pos, np.full(count, d / 2), np.zeros(3), h, shape)
    fluid = np.concatenate([np.ones((n, n, 2), bool), fluid, np.ones((n, n, 2), bool)],
                           axis=2)
    u = reynolds * AIR_VISCOSITY / (AIR_DENSITY * d)
    system = MacSystem(fluid, h, AIR_VISCOSITY, inlet_velocity=u)
    res = system.solve(density=AIR_DENSITY if navier_stokes else None)
    t1 = time.perf_counter()
    kind = f"NS Re {reynolds:g}" if navier_stokes else "Stokes"
    print(f"pore    voxels {fluid.size:>9,d}  unknowns {res.unknowns:>9,d}  {kind}  "
          f"time {t1 - t0:7.2f} s  GMRES {res.iterations}  picard {res.picard_iterations}"
          f"  dp {res.pressure_drop:.4g} Pa  residual {res.residual:.1e}  "
          f"mass {res.mass_error:.1e}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--porous-cells", type=float, nargs="*", default=[])
    parser.add_argument("--pore-voxels", type=float, nargs="*", default=[])
    parser.add_argument("--navier-stokes", action="store_true")
    parser.add_argument("--reynolds", type=float, default=1.0,
                        help="particle Reynolds number of the pore solve")
    args = parser.parse_args()
    for cells in args.porous_cells:
        porous_case(int(cells))
    for voxels in args.pore_voxels:
        pore_case(int(voxels), args.navier_stokes, args.reynolds)


if __name__ == "__main__":
    main()
