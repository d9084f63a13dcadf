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

from granflow.geometry.placement import material_index
from granflow.interfaces import Insertion, InsertionContext, ParticleBatch, PluginConfig
from granflow.plugin.fields import Positive, Vec3

from .common import check_no_overlap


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
        material: str = Field(description="material name (a key of `materials`)")
        radius: Positive | None = Field(
            None, description="radius of every particle [m], > 0 (or give radii)")
        radii: list[Positive] | None = Field(
            None, description="radius of each particle [m], each > 0, one per position")
        positions: list[Vec3] = Field(min_length=1, description="particle centres [m]")
        velocities: PerParticleVec | None = Field(
            None, description="initial velocity [m/s]: one triple for all or one per "
            "position")
        angular_velocities: PerParticleVec | None = Field(
            None, description="initial angular velocity [rad/s]: one triple for all or one "
            "per position")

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
