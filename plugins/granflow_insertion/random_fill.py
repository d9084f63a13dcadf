"""Random non-overlapping particles filling a region::

    - type: random_fill
      material: glass
      region: {shape: cylinder, center: [0, 0], radius: 0.05, z_min: 0.0, z_max: 0.3}
      size: {kind: normal, of: diameter, mean: 0.004, std: 0.0002, cap: 0.25}
      count: 10000               # or solid_fraction: 0.3 (of the region's volume)
      velocity: [0, 0, -0.5]
      max_attempts: 10000        # candidate positions per particle before giving up

Random sequential addition: the radii are drawn first and placed largest first, each at
uniformly random positions inside the region until one overlaps nothing (other new
particles, particles inserted before, walls: ``signed_distance(center) >= radius``).
A uniform grid finds the neighbours, so 10^5 particles at a solid fraction of 0.1-0.3
take well under a second.

Random sequential addition of equal spheres jams near solid fraction 0.38 in an unbounded
space and lower in a bounded one: in a cube 25 diameters wide it reaches about 0.30 within
1000 attempts per particle, 0.33 within 10^4 and 0.34 within 10^5 (``solid_fraction``
counts particle volume over the region's whole volume). When the target cannot be
reached the fill fails with how many particles it placed; ask for less, use a taller
region, or fill with a lattice and let it settle. A failing fill costs about
(particles left) x ``max_attempts`` candidate checks, so a huge ``max_attempts`` only
makes failing slow.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from granflow.geometry.placement import material_index, random_fill
from granflow.geometry.regions import FillRegion
from granflow.interfaces import Insertion, InsertionContext, ParticleBatch, PluginConfig
from granflow.plugin.distributions import SizeDistribution
from granflow.plugin.fields import Positive, PositiveInt, Vec3

#: particles a fill may ask for at most
MAX_PARTICLES = 10_000_000


class RandomFillInsertion(Insertion):
    summary = ("random non-overlapping fill of a box, cylinder or sphere to a count or "
               "solid fraction")

    class Config(PluginConfig):
        type: Literal["random_fill"] = "random_fill"
        material: str = Field(description="material name (a key of `materials`)")
        region: FillRegion = Field(description="where the particles go (whole spheres "
                                   "inside): box, cylinder or sphere")
        size: SizeDistribution = Field(description="particle size distribution [m]")
        count: PositiveInt | None = Field(
            None, description="number of particles, > 0 (or give solid_fraction)")
        solid_fraction: Positive | None = Field(
            None, description="particle volume over the region's volume [-], in (0, 1) "
            "(or give count); random sequential addition jams near 0.3-0.38")
        velocity: Vec3 | None = Field(None, description="initial velocity [m/s]")
        max_attempts: PositiveInt = Field(
            10_000, description="candidate positions tried per particle before giving "
            "up, > 0")

        @model_validator(mode="after")
        def _one_target(self) -> RandomFillInsertion.Config:
            if (self.count is None) == (self.solid_fraction is None):
                raise ValueError("give exactly one of count or solid_fraction")
            if self.solid_fraction is not None and not self.solid_fraction < 1.0:
                raise ValueError(f"solid_fraction {self.solid_fraction} is not < 1")
            return self

    def radii(self, ctx: InsertionContext) -> np.ndarray:
        """The radii to place, largest first."""
        c = self.config
        if c.count is not None:
            radius = c.size.sample(ctx.rng, c.count)
        else:
            radius = self._radii_for_fraction(ctx)
        return np.sort(radius)[::-1].copy()

    def _radii_for_fraction(self, ctx: InsertionContext) -> np.ndarray:
        c = self.config
        target = c.solid_fraction * c.region.volume()
        chunks: list[np.ndarray] = []
        volume, n = 0.0, 0
        while volume < target:
            # draw about what the remaining volume needs, judged from the draws so far
            mean = volume / n if n else 4.0 / 3.0 * np.pi * c.size.max_radius() ** 3
            more = int(min((target - volume) / mean * 1.05, MAX_PARTICLES)) + 16
            if n + more > MAX_PARTICLES:
                raise ValueError(
                    f"{ctx.location}.solid_fraction: {c.solid_fraction} of the region needs "
                    f"more than {MAX_PARTICLES} particles; use a smaller region or fraction")
            chunk = c.size.sample(ctx.rng, more)
            chunks.append(chunk)
            volume += float(np.sum(4.0 / 3.0 * np.pi * chunk**3))
            n += more
        radius = np.concatenate(chunks)
        cum = np.cumsum(4.0 / 3.0 * np.pi * radius**3)
        # the count whose total volume is closest to the target
        k = int(np.searchsorted(cum, target))
        if k > 0 and target - cum[k - 1] < cum[k] - target:
            k -= 1
        return radius[: k + 1]

    def generate(self, ctx: InsertionContext) -> ParticleBatch:
        c = self.config
        material = material_index(ctx, c.material)
        if c.count is not None and c.count > MAX_PARTICLES:
            raise ValueError(f"{ctx.location}.count: {c.count} is more than {MAX_PARTICLES}")
        radius = self.radii(ctx)
        target = (f"count {c.count}" if c.count is not None
                  else f"solid_fraction {c.solid_fraction}")
        position = random_fill(c.region, radius, ctx.rng, ctx.walls, ctx.existing,
                               c.max_attempts, ctx.location, target)
        k = len(radius)
        velocity = None if c.velocity is None else np.tile(c.velocity, (k, 1))
        return ParticleBatch(position, radius, np.full(k, material), velocity)
