"""Hand-made states for the flow analyses' tests: a :class:`ParticleView` of spheres of
two materials (``fine``, ``coarse``) with the given ids and positions, and optional
radii, materials, velocities, insertion times, body ids and per-particle fields."""

from __future__ import annotations

import math

import numpy as np

from granflow.interfaces import ParticleView

NAMES = ("fine", "coarse")
DENSITY = np.array([2500.0, 3000.0])


def view(time: float, ids, pos, radius=None, material=None, velocity=None,
         inserted_at=None, body=None, fields=None) -> ParticleView:
    """A state at ``time`` (step ``round(1000 time)``): radius 1 mm and material
    ``fine`` by default, at rest, masses from the materials' densities."""
    ids = np.asarray(ids, dtype=np.int64)
    n = len(ids)
    pos = np.asarray(pos, dtype=np.float64).reshape(n, 3)
    radius = np.full(n, 0.001) if radius is None else np.asarray(radius, np.float64)
    material = (np.zeros(n, np.int32) if material is None
                else np.asarray(material, np.int32))
    mass = DENSITY[material] * 4.0 / 3.0 * math.pi * radius**3
    return ParticleView(
        time=time, step=int(round(time * 1000)), ids=ids, position=pos,
        velocity=np.zeros((n, 3)) if velocity is None else np.asarray(velocity, np.float64),
        angular_velocity=np.zeros((n, 3)), radius=radius, mass=mass, material=material,
        material_names=NAMES, density=DENSITY, gravity=np.array([0.0, 0.0, -9.81]),
        inserted_at=None if inserted_at is None else np.asarray(inserted_at, np.float64),
        body=np.full(n, -1, np.int64) if body is None else np.asarray(body, np.int64),
        fields={k: np.asarray(v) for k, v in (fields or {}).items()})
