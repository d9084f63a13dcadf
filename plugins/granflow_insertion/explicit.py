"""Particles listed one by one in the study file::

    - type: explicit
      material: glass
      radius: 0.002                # or radii: [0.002, 0.0025]
      positions: [[0, 0, 0.01], [0, 0, 0.02]]
      velocities: [0, 0, -1]       # one triple for all, or a list of one per particle
      angular_velocities: [[0, 0, 0], [0, 10, 0]]
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BeforeValidator, Field, model_validator

from granflow.interfaces import Insertion, InsertionContext, ParticleBatch, PluginConfig

from .common import Positive, Vec3, check_no_overlap, material_index


def _as_list(value: Any) -> Any:
    """A lone triple [a, b, c] becomes [[a, b, c]], so errors point at list items."""
    if isinstance(value, list | tuple) and len(value) == 3 and not any(
            isinstance(v, list | tuple) for v in value):
        return [value]
    return value


#: one triple for all particles, or one triple per particle
PerParticleVec = Annotated[list[Vec3], BeforeValidator(_as_list)]


class ExplicitInsertion(Insertion):
    summary = "particles listed by position (and radius, velocity) in the study file"

    class Config(PluginConfig):
        type: Literal["explicit"] = "explicit"
        material: str
        radius: Positive | None = None
        radii: list[Positive] | None = None
        positions: list[Vec3] = Field(min_length=1)
        velocities: PerParticleVec | None = None
        angular_velocities: PerParticleVec | None = None

        @model_validator(mode="after")
        def _lengths(self) -> ExplicitInsertion.Config:
            n = len(self.positions)
            if (self.radius is None) == (self.radii is None):
                raise ValueError("give exactly one of radius (one for all) or radii (one "
                                 "per position)")
            if self.radii is not None and len(self.radii) != n:
                raise ValueError(f"radii has {len(self.radii)} entries but positions has {n}")
            for name in ("velocities", "angular_velocities"):
                value = getattr(self, name)
                if value is not None and len(value) not in (1, n):
                    raise ValueError(f"{name} has {len(value)} entries but positions has {n}; "
                                     f"give one triple per position or a single triple")
            return self

    def generate(self, ctx: InsertionContext) -> ParticleBatch:
        c = self.config
        material = material_index(ctx, c.material)
        n = len(c.positions)
        position = np.array(c.positions, dtype=np.float64)
        radius = (np.full(n, c.radius) if c.radius is not None
                  else np.array(c.radii, dtype=np.float64))
        check_no_overlap(ctx, position, radius, label="positions[{}]")
        return ParticleBatch(position, radius, np.full(n, material),
                             _per_particle(c.velocities, n),
                             _per_particle(c.angular_velocities, n))


def _per_particle(value: PerParticleVec | None, n: int) -> np.ndarray | None:
    if value is None:
        return None
    return np.broadcast_to(np.array(value, dtype=np.float64), (n, 3)).copy()
