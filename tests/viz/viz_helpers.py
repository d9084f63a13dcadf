"""Trajectories with known content for the viz tests, written with the kernel's own
writer (no simulation: every position, velocity and insertion is set here)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from granflow.io.output import RemovalReason, TrajectoryWriter

MATERIALS = {"glass": {"density": 2500.0, "youngs_modulus": 6.0e10, "poissons_ratio": 0.23},
             "steel": {"density": 7800.0, "youngs_modulus": 2.1e11, "poissons_ratio": 0.3}}
BOX = {"type": "box", "name": "box", "material": "steel", "lower": [0.0, 0.0, 0.0],
       "upper": [0.1, 0.1, 0.2], "open_top": True}
FLOOR = {"type": "plane", "name": "floor", "material": "steel", "point": [0.0, 0.0, 0.0],
         "normal": [0.0, 0.0, 1.0]}
KE = [1.0, 0.5, 0.25]
# id: material index, radius [m], position per frame (None: absent), velocity [m/s]
SMALL = {
    0: (0, 0.01, [(0.03, 0.05, 0.01), (0.03, 0.05, 0.011), None], (0.0, 0.0, -1.0)),
    1: (0, 0.01, [(0.07, 0.055, 0.01)] * 3, (0.0, 0.0, 0.0)),
    2: (1, 0.02, [(0.05, 0.05, 0.05)] * 3, (3.0, 4.0, 0.0)),
    3: (1, 0.01, [(0.05, 0.08, 0.10)] * 3, (0.0, 0.0, 2.0)),
    4: (0, 0.005, [None, (0.05, 0.05, 0.15), (0.05, 0.05, 0.14)], (0.0, -1.0, 0.0)),
}
TIMES = [0.0, 0.1, 0.2]


def study_text(walls: list[dict]) -> str:
    return yaml.safe_dump({"name": "synthetic", "seed": 1, "materials": MATERIALS,
                           "walls": walls, "gravity": [0.0, 0.0, -9.81]}, sort_keys=False)


def write_trajectory(path: Path, particles: dict, times: list[float],
                     walls: list[dict] | None = None) -> Path:
    """A trajectory holding ``particles`` (as :data:`SMALL`) at ``times``; a particle
    first present at frame k is inserted at times[k], one absent after being present
    is marked removed."""
    walls = [BOX, FLOOR] if walls is None else walls
    with TrajectoryWriter(path, study_text=study_text(walls), study_name="synthetic",
                          seed=1, plugins="", material_names=list(MATERIALS),
                          wall_names=[w["name"] for w in walls]) as out:
        added: set[int] = set()
        for k, t in enumerate(times):
            present = sorted(i for i, p in particles.items() if p[2][k] is not None)
            new = [i for i in present if i not in added]
            if new:
                out.add_particles(new, [particles[i][1] for i in new],
                                  [1.0] * len(new), [particles[i][0] for i in new], t)
                added.update(new)
            gone = [i for i in added if particles[i][2][k] is None and k > 0
                    and particles[i][2][k - 1] is not None]
            if gone:
                out.mark_removed(gone, t, RemovalReason.OUTLET)
            n = len(present)
            out.write_frame(
                time=t, step=100 * k, ids=present,
                position=np.array([particles[i][2][k] for i in present]).reshape(n, 3),
                velocity=np.array([particles[i][3] for i in present]).reshape(n, 3),
                angular_velocity=np.zeros((n, 3)), ke_translational=KE[k % len(KE)],
                ke_rotational=0.0, contact_count=k, wall_contact_count=0,
                wall_force=np.arange(3 * len(walls), dtype=float).reshape(-1, 3) * (k + 1))
    return path


def lattice_bed(per_side: int = 8, radius: float = 0.004) -> dict:
    """Two layers of spheres on a cubic lattice in the box: glass below, steel above."""
    spacing = 0.1 / per_side
    out = {}
    for n, (i, j, k) in enumerate(np.ndindex(per_side, per_side, per_side)):
        pos = ((i + 0.5) * spacing, (j + 0.5) * spacing, (k + 0.5) * spacing)
        out[n] = (0 if k < per_side // 2 else 1, radius, [pos, pos], (0.0, 0.0, 0.1 * k))
    return out
