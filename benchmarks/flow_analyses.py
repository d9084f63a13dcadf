"""Cost of one record of each flow analysis (``granflow_analyses.flow``, ``.sizes``,
``.velocity``, ``.layers``) on random beds of 10^4 ... 10^6 particles.

A record is timed on the second of two consecutive states (the particles moved a little,
a few removed), so the analyses that compare with their previous record do that work.
Prints milliseconds per record and nanoseconds per particle; compare numbers from one
invocation only (the machine may be shared)::

    python benchmarks/flow_analyses.py            # 10^4, 10^5, 10^6 particles
    python benchmarks/flow_analyses.py --quick    # 10^4, 10^5
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from granflow.interfaces import ParticleView
from granflow_analyses import (
    BandVelocity,
    LayerHeights,
    PercolationVelocity,
    PlaneCrossing,
    RegionCount,
    ResidenceTime,
    SizeFraction,
    TracerTimeline,
)

NAMES = ("fine", "coarse")
DENSITY = np.array([2500.0, 3000.0])
CYL = {"shape": "cylinder", "center": [0, 0], "radius": 0.5, "z_min": 0.0, "z_max": 0.5}


def analyses() -> dict[str, object]:
    return {
        "region_count (3 regions)": RegionCount(RegionCount.Config(
            type="region_count", regions={
                "all": CYL, "centre": {**CYL, "radius": 0.25},
                "wall": {**CYL, "inner_radius": 0.25}})),
        "plane_crossing": PlaneCrossing(PlaneCrossing.Config(
            type="plane_crossing", point=[0, 0, 0.5], normal=[0, 0, -1])),
        "residence_time (removal)": ResidenceTime(ResidenceTime.Config(
            type="residence_time")),
        "size_fraction (2 regions)": SizeFraction(SizeFraction.Config(
            type="size_fraction", classes=[0.002, 0.006, 0.01],
            regions={"all": CYL, "bottom": {**CYL, "z_max": 0.1}})),
        "band_velocity (10 x 10)": BandVelocity(BandVelocity.Config(
            type="band_velocity", radius=1.0, annuli=10,
            heights=list(np.linspace(0.0, 1.0, 11)))),
        "percolation_velocity": PercolationVelocity(PercolationVelocity.Config(
            type="percolation_velocity", materials=["fine"], region=CYL)),
        "layer_heights": LayerHeights(LayerHeights.Config(
            type="layer_heights", materials=["coarse"])),
        "region_count, bodies": RegionCount(RegionCount.Config(
            type="region_count", bodies="members", regions={"all": CYL})),
        "region_count, field_range": RegionCount(RegionCount.Config(
            type="region_count", field_range={"name": "layer", "min": 1, "max": 3},
            regions={"all": CYL})),
        "region_count (1 region)": RegionCount(RegionCount.Config(
            type="region_count", regions={"all": CYL})),
        "tracer_timeline, tag (5 x 20)": TracerTimeline(TracerTimeline.Config(
            type="tracer_timeline", tag={"field": "layer", "values": [0, 1, 2, 3, 4]},
            section={"shape": "slab", "point": [0, 0, 0], "normal": [0, 1, 0],
                     "thickness": 0.1}, bins=list(np.linspace(-1.0, 1.0, 21)))),
        "tracer_timeline (5 x 20)": TracerTimeline(TracerTimeline.Config(
            type="tracer_timeline", layers=list(np.linspace(0.0, 1.0, 6)),
            section={"shape": "slab", "point": [0, 0, 0], "normal": [0, 1, 0],
                     "thickness": 0.1}, bins=list(np.linspace(-1.0, 1.0, 21)))),
    }


def state(rng: np.random.Generator, n: int, time_: float, ids: np.ndarray,
          pos: np.ndarray) -> ParticleView:
    material = (ids % 2).astype(np.int32)
    radius = np.where(material == 0, 0.002, 0.004)
    vel = np.zeros((len(ids), 3))
    vel[:, 2] = -0.1 * (1.0 - np.hypot(pos[:, 0], pos[:, 1]) ** 2)
    return ParticleView(
        time=time_, step=0, ids=ids, position=pos, velocity=vel,
        angular_velocity=np.zeros((len(ids), 3)), radius=radius,
        mass=DENSITY[material] * 4.0 / 3.0 * np.pi * radius**3, material=material,
        material_names=NAMES, density=DENSITY, inserted_at=np.zeros(len(ids)),
        # half the spheres members of four-sphere bodies; a tag of five layers
        body=np.where(ids % 2 == 0, ids // 4, -1), fields={"layer": ids % 5})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="10^4 and 10^5 particles")
    args = parser.parse_args()
    sizes = [10_000, 100_000] if args.quick else [10_000, 100_000, 1_000_000]
    rng = np.random.default_rng(0)
    rows: dict[str, list[float]] = {}
    for n in sizes:
        ids = np.arange(n)
        rho = np.sqrt(rng.random(n))
        phi = 2 * np.pi * rng.random(n)
        pos = np.column_stack([rho * np.cos(phi), rho * np.sin(phi), rng.random(n)])
        first = state(rng, n, 0.0, ids, pos)
        keep = rng.random(n) > 0.01            # 1 % removed between the records
        moved = pos[keep] + np.array([0.0, 0.0, -0.01])
        second = state(rng, n, 0.1, ids[keep], moved)
        for name, a in analyses().items():
            a.declare(first)
            a.compute(first)
            t0 = time.perf_counter()
            a.compute(second)
            rows.setdefault(name, []).append(time.perf_counter() - t0)
    head = "".join(f"{n:>26,d}" for n in sizes)
    print(f"{'analysis':28s}{head}")
    print(f"{'':28s}" + "".join(f"{'ms/record  ns/particle':>26s}" for _ in sizes))
    for name, secs in rows.items():
        cells = "".join(f"{1e3 * s:>14.2f} {1e9 * s / n:>11.0f}"
                        for s, n in zip(secs, sizes, strict=True))
        print(f"{name:28s}{cells}")


if __name__ == "__main__":
    main()
