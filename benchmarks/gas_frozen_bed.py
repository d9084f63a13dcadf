"""Steady gas flow through a frozen bed: cost of the porous-bed (Ergun) pressure solve and
of the pore-resolved (voxel) solve against cell count.

**Bed.** Spheres of one diameter, each at a random place in its cube of a simple cubic
lattice of spacing 1.2 diameters (no overlaps; solid fraction 0.30), in a box with square
cross-section, the flow along z.

**porous** (``--porous-cells N ...``): the ``porous_bed_flow`` model on ``N`` cells
(about N^(1/3) a side, the box twice as tall as wide, cells of 1.5 diameters); Ergun
with air at a particle Reynolds number of about 100 (the inertial regime: Anderson-accelerated
Picard steps on the cell speeds). Reported: the time of the void-fraction field, of the
first solve (AMG set-up included) and of a second solve of the same, slightly moved bed
on the same solver (the hierarchy reused), the Picard and CG iterations, the residual and
the largest mass imbalance of a cell over the inlet flow; per solve the CPU seconds of
the solver's phases (``coefficients``: Ergun's fields, the connected cells, the grid's
pattern on a first solve; ``assembly``: the matrix values, the velocities and the
Anderson step; ``setup``: the AMG hierarchy; ``solve``: CG) and the CG iterations of each
step. With ``--porous-random-field`` the
cells' void fractions are drawn uniform in [0.35, 0.45] instead (the solve alone, without
the spheres' field, which costs more than the solve at 1e6 cells).

**pore** (``--pore-voxels N ...``): the ``pore_flow`` solve (MAC Stokes; with
``--navier-stokes`` Picard Navier-Stokes at the given particle Reynolds number) on about
``N`` voxels (box n x n x 2n, 8 voxels a sphere diameter). Reported: unknowns, time
(assembly, AMG set-up and GMRES), GMRES iterations, the residual, the mass error, the peak
memory and the CPU seconds of the solve's phases (``assembly``: the matrices; ``setup``:
the AMG hierarchies and the pressure Laplacian; ``krylov``: GMRES with its preconditioner).
``--natsui``: Natsui's case instead (seed 000, section 2.5): a random dense bed (void
fraction about 0.46 on the voxels) of spheres 23 voxels of 1 mm across, box n x n x 4n,
inflow 0.1 m/s (particle Reynolds number about 150, cell Reynolds number 6.6); ``--pore-bed``,
``--diameter-voxels``, ``--aspect`` and ``--inflow`` set its parts one by one, and
``--picard-variants`` compares nonlinear solvers on the same bed.

**resolution** (``--resolution N ...``): the pore-resolved Stokes pressure gradient of one
dense random bed at ``N`` voxels a sphere diameter. The bed: ``--spheres`` (30) spheres of
diameter ``d`` in a periodic cube at solid fraction ``--solid-fraction`` (0.58), placed at
random and pushed apart pair by pair until no two overlap (its void fraction ``eps`` is
exact: ``1 - n pi d^3 / 6 / V``). The cube is voxelised with its periodic images, side
walls free-slip (symmetry planes: no wall friction, so no wall correction to Ergun), 4 gas
layers before and after; the gradient is taken between the mean pressures of the layers
at a quarter and three quarters of the bed (away from the inlet and outlet). Reported:
the Carman-Kozeny/Ergun viscous constant of the bed, ``K = (dp/L) d^2 eps^3 / (mu u (1 -
eps)^2)`` (Ergun 150, Carman 180), and ``K`` extrapolated to infinite resolution by a
least-squares fit of ``K(N) = K_inf - C N^-q``. With ``--navier-stokes --reynolds R ...``
(one resolution) the same bed at particle Reynolds numbers ``R = rho u d / mu``: the
friction factor ``f = (dp/L) d eps^3 / (rho u^2 (1 - eps))`` against Ergun's ``f = K / Re'
+ 1.75`` with ``Re' = R / (1 - eps)``, the inertial constant ``B = f - K_Stokes / Re'``
it implies (Ergun 1.75), and over all ``R`` the least-squares ``A`` and ``B`` of ``dp/L = A
mu U (1-e)^2/(e^3 d^2) + B rho U^2 (1-e)/(e^3 d)`` (Ergun 150 and 1.75; Macdonald et al.
1979, smooth particles: 180 and 1.8); ``--convection`` picks the scheme(s) (default
quick; upwind, central, van_leer); ``--periods 2`` stacks the bed twice along the flow
and takes the gradient one full period apart. ``--walled-lattice N ...``: a looser bed (4 x 4 x 6
spheres, each at random in its cube of a lattice of 1.125 diameters) with no-slip and
free-slip side walls.

    python benchmarks/gas_frozen_bed.py --porous-cells 1e5 1e6 --pore-voxels 1e5
    python benchmarks/gas_frozen_bed.py --pore-voxels 1e5 --navier-stokes --reynolds 8
    python benchmarks/gas_frozen_bed.py --resolution 8 12 16 24 32
    python benchmarks/gas_frozen_bed.py --resolution 8 --navier-stokes --reynolds 5 10 20 40 \
        --convection quick upwind
    python benchmarks/gas_frozen_bed.py --walled-lattice 8 12

Each size runs in this process one after the other; times are wall-clock seconds (and the
process's CPU seconds beside them: on a loaded machine the wall time stretches, the CPU
time much less).
"""

from __future__ import annotations

import argparse
import resource
import time

import numpy as np
from scipy.optimize import curve_fit
from scipy.spatial import cKDTree

from granflow_gas.pore_analysis import voxelise
from granflow_gas.pore_stokes import ANDERSON_DEPTH, CONVECTION_SCHEMES, FORCING, MacSystem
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


def peak_memory_gib() -> float:
    """The process's peak resident memory so far [GiB] (Linux: ru_maxrss in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20


def dense_periodic_bed(count: int, solid_fraction: float, diameter: float,
                       seed: int = 1) -> tuple[np.ndarray, float]:
    """``count`` sphere centres in a periodic cube of side ``a`` (solid fraction
    ``solid_fraction``), packed by :func:`dense_box_bed`. Returns the centres and ``a``."""
    side = (count * np.pi / 6 * diameter**3 / solid_fraction) ** (1 / 3)
    return dense_box_bed(np.full(3, side), diameter, count, seed), side


def periodic_fluid(pos: np.ndarray, side: float, diameter: float, per_diameter: int,
                   buffer: int = 4, periods: int = 1) -> tuple[np.ndarray, float]:
    """Gas voxels of the periodic cube (its images voxelised too), ``periods`` copies of
    it along z, with ``buffer`` gas layers before and after; the voxel side."""
    n = round(side / diameter * per_diameter)
    h = side / n
    shifts = np.stack(np.meshgrid(*[[-1, 0, 1]] * 3, indexing="ij"), -1).reshape(-1, 3)
    images = (pos[None] + shifts[:, None] * side).reshape(-1, 3)
    solid = voxelise(images, np.full(len(images), diameter / 2), np.zeros(3), h, (n, n, n))
    gas = np.ones((n, n, buffer), bool)
    return np.concatenate([gas] + [~solid] * periods + [gas], axis=2), h


def bed_gradient(res, buffer: int, n: int, h: float, periods: int = 1) -> float:
    """Pressure gradient [Pa/m] between the layers a quarter and three quarters into
    the bed; with two periods or more, between the layers half a period into the first
    and into the last (one or more full periods apart: the same geometry at both)."""
    layer = res.layer_pressure()
    if periods > 1:
        k0, k1 = buffer + n // 2, buffer + (periods - 1) * n + n // 2
    else:
        k0, k1 = buffer + n // 4, buffer + (3 * n) // 4
    return float(layer[k0] - layer[k1]) / ((k1 - k0) * h)


def ergun_fit(reynolds: list[float], reduced: list[float], eps: float) -> tuple[float, float]:
    """A and B of ``dp/L = A mu U (1-e)^2/(e^3 d^2) + B rho U^2 (1-e)/(e^3 d)`` by least
    squares: the reduced gradient ``(dp/L) e^3 d^2 / (mu U (1-e)^2) = A + B Re'``,
    ``Re' = Re_p / (1 - e)``."""
    re_mod = np.asarray(reynolds) / (1 - eps)
    (b, a) = np.polyfit(re_mod, np.asarray(reduced), 1)
    return float(a), float(b)


def resolution_case(per_diameters: list[int], spheres: int, solid_fraction: float,
                    navier_stokes: bool, reynolds: list[float], seed: int = 1,
                    schemes: tuple[str, ...] = ("quick",), periods: int = 1) -> None:
    d, mu, rho, buffer = 1e-3, AIR_VISCOSITY, AIR_DENSITY, 4
    pos, side = dense_periodic_bed(spheres, solid_fraction, d, seed)
    eps = 1 - spheres * np.pi / 6 * d**3 / side**3
    print(f"bed: {spheres} spheres, periodic cube {side / d:.3f} d, void fraction "
          f"{eps:.4f}", flush=True)
    ks = []
    for per_d in per_diameters:
        fluid, h = periodic_fluid(pos, side, d, per_d, buffer, periods)
        n = fluid.shape[0]
        eps_vox = float(fluid[:, :, buffer:-buffer].mean())
        u = 1e-3
        t0, c0 = time.perf_counter(), time.process_time()
        system = MacSystem(fluid, h, mu, inlet_velocity=u, side_walls=(False, False))
        res = system.solve()
        t1, c1 = time.perf_counter(), time.process_time()
        k = bed_gradient(res, buffer, n, h, periods) * d**2 * eps**3 / (mu * u * (1 - eps) ** 2)
        ks.append(k)
        print(f"Stokes  {per_d:>3d} voxels/d  voxels {fluid.size:>9,d}  unknowns "
              f"{res.unknowns:>9,d}  eps(voxels) {eps_vox:.4f}  time {t1 - t0:7.1f} s "
              f"(cpu {c1 - c0:7.1f} s)  GMRES {res.iterations}  residual {res.residual:.1e}"
              f"  mass {res.mass_error:.1e}  K {k:7.2f}  K/150 {k / 150:.3f}  "
              f"K/180 {k / 180:.3f}", flush=True)
        for scheme in schemes if navier_stokes else []:
            reduced = []
            for re in reynolds:
                u_re = re * mu / (rho * d)
                t0, c0 = time.perf_counter(), time.process_time()
                ns = MacSystem(fluid, h, mu, inlet_velocity=u_re,
                               side_walls=(False, False)).solve(
                    density=rho, convection=scheme, max_picard=100)
                t1, c1 = time.perf_counter(), time.process_time()
                grad = bed_gradient(ns, buffer, n, h, periods)
                f = grad * d * eps**3 / (rho * u_re**2 * (1 - eps))
                reduced.append(grad * d**2 * eps**3 / (mu * u_re * (1 - eps) ** 2))
                re_mod = re / (1 - eps)
                print(f"NS {scheme:8s} Re {re:6.2f}  Re' {re_mod:7.2f}  f {f:9.3f}  Ergun f "
                      f"{150 / re_mod + 1.75:9.3f}  with K {k / re_mod + 1.75:9.3f}  B "
                      f"{f - k / re_mod:6.3f}  time {t1 - t0:7.1f} s (cpu {c1 - c0:7.1f} "
                      f"s)  picard {ns.picard_iterations}  converged {ns.converged}  GMRES "
                      f"{ns.iterations}  residual {ns.residual:.1e}  mass "
                      f"{ns.mass_error:.1e}", flush=True)
            if len(reynolds) >= 2:
                a_fit, b_fit = ergun_fit(reynolds, reduced, eps)
                print(f"fit {scheme}: A {a_fit:7.2f} (Stokes K {k:7.2f}; Ergun 150, "
                      f"Macdonald 180)  B {b_fit:6.3f} (Ergun 1.75, Macdonald 1.8) over Re_p "
                      f"{', '.join(f'{r:g}' for r in reynolds)}", flush=True)
    if len(ks) >= 3:
        n_arr, k_arr = np.asarray(per_diameters, float), np.asarray(ks)
        (k_inf, c, q), _ = curve_fit(lambda x, a, b, e: a - b * x**-e, n_arr, k_arr,
                                     p0=(k_arr[-1], 1.0, 1.0), maxfev=20000)
        print(f"fit K(N) = K_inf - C N^-q: K_inf {k_inf:.2f} (K_inf/150 {k_inf / 150:.3f},"
              f" /180 {k_inf / 180:.3f}), C {c:.4g}, q {q:.2f}; the finest over K_inf: "
              f"{k_arr[-1] / k_inf:.4f}", flush=True)


def walled_lattice_case(per_diameters: list[int]) -> None:
    """The bed of the earlier 1.69 x Ergun: 4 x 4 x 6 spheres, each at random in its cube
    of a lattice of 1.125 diameters (void fraction 0.632), in a box with no-slip and with
    free-slip side walls; K as in the resolution study."""
    d, mu, u, buffer = 1e-3, AIR_VISCOSITY, 1e-3, 4
    upper = np.array([4, 4, 6]) * 1.125 * d
    pos = random_spheres(d / 2, upper, spacing_factor=1.125)
    eps = 1 - len(pos) * np.pi / 6 * d**3 / np.prod(upper)
    for per_d in per_diameters:
        h = d / per_d
        shape = tuple(int(round(x / h)) for x in upper)
        solid = voxelise(pos, np.full(len(pos), d / 2), np.zeros(3), h, shape)
        gas = np.ones(shape[:2] + (buffer,), bool)
        fluid = np.concatenate([gas, ~solid, gas], axis=2)
        for walls in ((True, True), (False, False)):
            res = MacSystem(fluid, h, mu, inlet_velocity=u, side_walls=walls).solve()
            k = bed_gradient(res, buffer, shape[2], h) * d**2 * eps**3 / (mu * u * (1 - eps)**2)
            print(f"lattice bed  eps {eps:.3f}  {per_d:>3d} voxels/d  "
                  f"{'no-slip' if walls[0] else 'free-slip'} side walls  K {k:7.1f}  "
                  f"K/150 {k / 150:.3f}", flush=True)


def porous_case(cells: int, random_field: bool = False) -> None:
    d = 0.004
    side_cells = max(2, round((cells / 2) ** (1 / 3)))
    shape = (side_cells, side_cells, 2 * side_cells)
    h = 1.5 * d
    t0, c0 = time.perf_counter(), time.process_time()
    if random_field:
        # the solve alone: each cell's void fraction uniform in [0.35, 0.45], one diameter
        n = 0
        void = 0.35 + 0.1 * np.random.default_rng(1).random(shape)
        diam = np.full(shape, d)
    else:
        upper = np.array(shape) * h
        pos = random_spheres(d / 2, upper)
        n = len(pos)
        void, diam = cell_fields(pos, np.full(n, d / 2), np.zeros(3), np.full(3, h), shape)
    t1, c1 = time.perf_counter(), time.process_time()
    u = 100 * AIR_VISCOSITY / (AIR_DENSITY * d)       # particle Reynolds number 100
    solver = PorousSolver((h, h, h))
    res = solver.solve(void, diam, u, AIR_DENSITY, AIR_VISCOSITY)
    t2 = time.perf_counter()
    moved = np.clip(void + 1e-4 * np.sin(np.arange(void.size)).reshape(shape), 0, 1)
    c2 = time.process_time()
    again = solver.solve(moved, diam, u, AIR_DENSITY, AIR_VISCOSITY)
    t3, c3 = time.perf_counter(), time.process_time()
    print(f"porous  cells {void.size:>9,d}  spheres {n:>8,d}  field {t1 - t0:6.2f} s  "
          f"solve {t2 - t1:6.2f} s (cpu {c2 - c1:6.2f} s)  again {t3 - t2:6.2f} s (cpu "
          f"{c3 - c2:6.2f} s)  field cpu {c1 - c0:6.2f} s  picard {res.picard_iterations}"
          f"/{again.picard_iterations}  cg {sum(res.linear_iterations)}/"
          f"{sum(again.linear_iterations)}  AMG set-ups {solver.hierarchy_builds}  "
          f"dp {res.pressure_drop:.4g} Pa  residual {res.residual:.1e}  "
          f"mass {res.mass_error:.1e}", flush=True)
    for name, r in (("first", res), ("again", again)):
        # the solver's own phases (CPU seconds; absent in a solver without them)
        phases = getattr(r, "phase_cpu_seconds", {})
        if phases:
            print(f"        {name}: cpu per phase " + "  ".join(
                f"{k} {v:.2f} s" for k, v in phases.items())
                + f"  CG per step {r.linear_iterations}", flush=True)


#: Natsui et al.'s gas-flow case (seed 000, section 2.5): 1 mm voxels, inflow 0.1 m/s,
#: 100:100:400 cells, lumps of ~23 mm volume-equivalent diameter (ores 22.6-23.4 mm, cokes
#: 21.1-26.8 mm, Table 1)
NATSUI_VOXEL, NATSUI_INFLOW, NATSUI_DIAMETER_VOXELS, NATSUI_ASPECT = 1e-3, 0.1, 23, 4
#: the Natsui-like bed's solid fraction: a random dense packing of spheres (void fraction
#: 0.45 on the voxels). The paper gives its beds' void fraction only in a figure (Fig. 10);
#: lumps of coke and ore in a box 4.3 diameters wide pack at about 0.45-0.5, so this is
#: the dense end (narrower pores, faster pore flow: not an easier case). 0.58 does not
#: pack in the narrow boxes of the small grids (1e5 voxels: 29 mm wide).
NATSUI_SOLID_FRACTION = 0.55


def dense_box_bed(box: np.ndarray, diameter: float, count: int,
                  seed: int = 1) -> np.ndarray:
    """``count`` sphere centres filling the periodic box ``box`` [m]: drawn at random,
    then every overlapping pair pushed apart along its line of centres (each by half the
    overlap and 1 % more) until none overlaps by more than 1e-9 d."""
    rng = np.random.default_rng(seed)
    pos = rng.random((count, 3)) * box
    for _ in range(100_000):
        pairs = cKDTree(pos, boxsize=box).query_pairs(diameter * (1 - 1e-9),
                                                     output_type="ndarray")
        if len(pairs) == 0:
            return pos
        gap = pos[pairs[:, 1]] - pos[pairs[:, 0]]
        gap -= box * np.round(gap / box)
        dist = np.linalg.norm(gap, axis=1)
        push = (0.505 * (diameter - dist) / np.maximum(dist, 1e-12 * diameter))[:, None] * gap
        np.add.at(pos, pairs[:, 1], push)
        np.add.at(pos, pairs[:, 0], -push)
        pos %= box
    solid = count * np.pi / 6 * diameter**3 / float(np.prod(box))
    raise RuntimeError(f"no overlap-free bed of {count} spheres at solid fraction {solid:.3f}")


def pore_bed(voxels: int, bed: str, diameter_voxels: int, aspect: int,
             solid_fraction: float) -> tuple[np.ndarray, float, float]:
    """Gas voxels of 1 mm with 2 gas layers before and after the bed, spheres of
    ``diameter_voxels`` voxels; the sphere diameter [m] and the bed's void fraction on
    the voxels.

    ``lattice`` (the case as it was first measured): a bed of n x n x aspect n voxels,
    ``voxels`` about n^3 aspect, each sphere at random in its cube of a simple cubic
    lattice of 1.2 diameters (solid fraction 0.30). ``dense``: n x n x aspect n voxels
    in all, the gas layers included (Natsui's 100:100:400 at 4e6), a random dense
    packing at ``solid_fraction`` in the bed's box made periodic (the spheres that cross
    a side wall are cut by it, as the box's walls cut Natsui's lumps)."""
    n = max(4, round((voxels / aspect) ** (1 / 3)))
    shape = (n, n, aspect * n - (4 if bed == "dense" else 0))
    h = NATSUI_VOXEL
    d = diameter_voxels * h
    upper = np.array(shape) * h
    if bed == "lattice":
        pos = random_spheres(d / 2, upper)
        solid = voxelise(pos, np.full(len(pos), d / 2), np.zeros(3), h, shape)
    else:
        count = max(1, round(solid_fraction * np.prod(upper) / (np.pi / 6 * d**3)))
        pos = dense_box_bed(upper, d, count)
        shifts = np.stack(np.meshgrid(*[[-1, 0, 1]] * 3, indexing="ij"), -1).reshape(-1, 3)
        images = (pos[None] + shifts[:, None] * upper).reshape(-1, 3)
        solid = voxelise(images, np.full(len(images), d / 2), np.zeros(3), h, shape)
    void = float(1.0 - solid.mean())
    gas = np.ones((n, n, 2), bool)
    return np.concatenate([gas, ~solid, gas], axis=2), d, void


def parse_variant(text: str) -> tuple[int, float | None, bool]:
    """``DEPTH:FORCING:STEPS``: the Anderson depth, the linear solves' forcing (``none``:
    each to GMRES_TOLERANCE) and ``newton`` (Newton steps on the upwind part near the
    solution) or ``picard`` (Picard steps only). ``0:none:picard`` is the plain relaxed
    Picard iteration as it was first measured."""
    depth, forcing, steps = (text.split(":") + ["", ""])[:3]
    if steps not in ("", "newton", "picard"):
        raise SystemExit(f"--picard-variants {text!r}: the steps are 'newton' or 'picard'")
    try:
        return (int(depth), None if forcing in ("", "none") else float(forcing),
                steps != "picard")
    except ValueError:
        raise SystemExit(f"--picard-variants {text!r}: DEPTH:FORCING:STEPS, e.g. "
                         "5:0.01:newton or 0:none:picard") from None


def pore_case(voxels: int, navier_stokes: bool, reynolds: float | None,
              scheme: str = "quick", bed: str = "lattice", diameter_voxels: int = 8,
              aspect: int = 2, inflow: float | None = None,
              solid_fraction: float = NATSUI_SOLID_FRACTION,
              variant: tuple[int, float | None, bool] = (ANDERSON_DEPTH, FORCING, True)
              ) -> None:
    t0, c0 = time.perf_counter(), time.process_time()
    fluid, d, void = pore_bed(voxels, bed, diameter_voxels, aspect, solid_fraction)
    h, nu = NATSUI_VOXEL, AIR_VISCOSITY / AIR_DENSITY
    u = inflow if inflow is not None else reynolds * nu / d
    system = MacSystem(fluid, h, AIR_VISCOSITY, inlet_velocity=u)
    depth, forcing, newton = variant

    def progress(solves: int, residual: float, gmres: int) -> None:
        # a solve on 1e5 voxels takes minutes: one line per nonlinear residual
        print(f"        solve {solves:>3d}  residual {residual:.2e}  GMRES {gmres:>6d}  "
              f"cpu {time.process_time() - c0:8.1f} s", flush=True)

    res = system.solve(density=AIR_DENSITY if navier_stokes else None, convection=scheme,
                       max_picard=100, anderson_depth=depth, forcing=forcing, newton=newton,
                       progress=progress)
    t1, c1 = time.perf_counter(), time.process_time()
    kind = (f"NS {scheme} Re_p {u * d / nu:.4g} (cell {u * h / nu:.3g}) anderson {depth} "
            f"forcing {forcing} newton {newton} ({res.newton_steps} steps)") \
        if navier_stokes else "Stokes"
    print(f"pore    {bed} {diameter_voxels} voxels/d  void {void:.3f}  voxels "
          f"{fluid.size:>9,d} {fluid.shape}  unknowns {res.unknowns:>9,d}  u0 {u:.4g} m/s  "
          f"{kind}  time {t1 - t0:7.2f} s (cpu {c1 - c0:7.2f} s)  GMRES {res.iterations}  "
          f"picard {res.picard_iterations}  converged {res.converged}  dp "
          f"{res.pressure_drop:.6g} Pa  residual {res.residual:.1e}  mass "
          f"{res.mass_error:.1e}  peak memory {peak_memory_gib():.1f} GiB", flush=True)
    print("        cpu per phase " + "  ".join(
        f"{k} {v:.1f} s" for k, v in getattr(res, "phase_cpu_seconds", {}).items())
        + f"  AMG set-ups {getattr(res, 'hierarchy_builds', '-')}", flush=True)
    if navier_stokes:
        print("        residuals " + " ".join(f"{r:.1e}" for r in res.picard_residuals),
              flush=True)
        print(f"        GMRES per step {res.step_iterations}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--porous-cells", type=float, nargs="*", default=[])
    parser.add_argument("--porous-random-field", action="store_true",
                        help="porous cases on a random void-fraction field (no spheres)")
    parser.add_argument("--pore-voxels", type=float, nargs="*", default=[])
    parser.add_argument("--navier-stokes", action="store_true")
    parser.add_argument("--reynolds", type=float, nargs="+", default=[1.0],
                        help="particle Reynolds number(s) of the pore solve")
    parser.add_argument("--pore-bed", choices=["lattice", "dense"], default="lattice",
                        help="pore solve's bed: the lattice bed (void 0.70) or a random "
                             "dense packing (void 0.45)")
    parser.add_argument("--diameter-voxels", type=int, default=8,
                        help="sphere diameter of the pore solve's bed in 1 mm voxels")
    parser.add_argument("--aspect", type=int, default=2,
                        help="pore solve's box n x n x (aspect n)")
    parser.add_argument("--inflow", type=float, default=None,
                        help="pore solve's inflow velocity [m/s] (instead of --reynolds)")
    parser.add_argument("--natsui", action="store_true",
                        help="Natsui's case: --pore-bed dense --diameter-voxels 23 "
                             "--aspect 4 --inflow 0.1")
    parser.add_argument("--picard-variants", nargs="+", default=None,
                        help="nonlinear solver(s) of the pore Navier-Stokes solve, "
                             "DEPTH:FORCING:STEPS each (Anderson depth; linear-solve "
                             "forcing, 'none': each to 1e-9; 'newton' or 'picard'). "
                             "0:none:picard: the plain relaxed Picard iteration")
    parser.add_argument("--rounds", type=int, default=1,
                        help="pore solves: repeat the variants this many times, alternating")
    parser.add_argument("--convection", nargs="+", default=["quick"],
                        choices=list(CONVECTION_SCHEMES),
                        help="convection scheme(s) of the Navier-Stokes solves")
    parser.add_argument("--resolution", type=int, nargs="*", default=[],
                        help="voxels per sphere diameter of the dense-bed study")
    parser.add_argument("--walled-lattice", type=int, nargs="*", default=[],
                        help="voxels a diameter of the walled lattice bed")
    parser.add_argument("--periods", type=int, default=1,
                        help="copies of the periodic bed along the flow (resolution study)")
    parser.add_argument("--spheres", type=int, default=30)
    parser.add_argument("--solid-fraction", type=float, default=0.58)
    parser.add_argument("--seed", type=int, default=1, help="of the dense bed")
    args = parser.parse_args()
    if args.resolution:
        resolution_case(args.resolution, args.spheres, args.solid_fraction,
                        args.navier_stokes, args.reynolds, args.seed,
                        tuple(args.convection), args.periods)
    if args.walled_lattice:
        walled_lattice_case(args.walled_lattice)
    for cells in args.porous_cells:
        porous_case(int(cells), args.porous_random_field)
    if args.natsui:
        args.pore_bed, args.diameter_voxels = "dense", NATSUI_DIAMETER_VOXELS
        args.aspect, args.inflow = NATSUI_ASPECT, NATSUI_INFLOW
    variants = [parse_variant(v) for v in args.picard_variants] if args.picard_variants \
        else [(ANDERSON_DEPTH, FORCING, True)]
    for voxels in args.pore_voxels:
        for reynolds in args.reynolds if args.inflow is None else [None]:
            for scheme in args.convection if args.navier_stokes else ["quick"]:
                for _ in range(args.rounds):
                    for variant in variants if args.navier_stokes else variants[:1]:
                        pore_case(int(voxels), args.navier_stokes, reynolds, scheme,
                                  args.pore_bed, args.diameter_voxels, args.aspect,
                                  args.inflow, variant=variant)


if __name__ == "__main__":
    main()
