"""Particles on a regular lattice filling a region::

    - type: lattice
      material: glass
      region: {shape: box, lower: [0, 0, 0], upper: [0.1, 0.1, 0.2]}
      size: {kind: constant, diameter: 0.004}
      packing: simple_cubic      # or hcp (hexagonal close packed)
      spacing: 0.00432           # nearest-neighbour distance; default below
      jitter: 0.00015            # each coordinate moved by uniform(-jitter, jitter)
      count: 5000                # optional: the lowest `count` sites, layer by layer
      velocity: [0, 0, 0]

Sites fill the region from its bottom (z_min + largest radius) upwards and are centered
horizontally. A site is kept only where a sphere of the largest radius, moved by any
jitter, stays inside the region and the walls and clear of particles inserted before.
``spacing`` defaults to the smallest one at which jittered spheres of the largest radius
keep a gap of 1 % of their diameter (2 x max radius x 1.01 without jitter).
"""

from __future__ import annotations

from functools import cache
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from granflow.geometry.overlap_kernels import near_pairs
from granflow.geometry.placement import clear_of, inside_walls, material_index
from granflow.geometry.regions import FillRegion
from granflow.interfaces import Insertion, InsertionContext, ParticleBatch, PluginConfig
from granflow.plugin.distributions import SizeDistribution
from granflow.plugin.fields import NonNegative, Positive, PositiveInt, Vec3

Packing = Literal["simple_cubic", "hcp"]

#: more sites than this are refused (memory); give `count` or a coarser lattice
MAX_SITES = 20_000_000


def _layer(packing: Packing, k: int, nx: int, ny: int) -> np.ndarray:
    """In-plane (x, y) of layer k in units of the spacing, for nx by ny indices."""
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="xy")
    if packing == "simple_cubic":
        x, y = i.astype(np.float64), j.astype(np.float64)
    else:
        # triangular layers stacked ABAB; B layers shifted into the A layer's hollows
        x = i + 0.5 * ((j + k) % 2)
        y = np.sqrt(3.0) / 2.0 * (j + (k % 2) / 3.0)
    return np.column_stack([x.ravel(), y.ravel()])


def _layer_height(packing: Packing) -> float:
    return 1.0 if packing == "simple_cubic" else float(np.sqrt(2.0 / 3.0))


@cache   # once per packing, when first asked for (not at import)
def _neighbour_vectors(packing: Packing) -> np.ndarray:
    """Site-to-site vectors up to twice the spacing (spacing 1), from A and B sites."""
    layers = [np.column_stack([_layer(packing, k, 7, 7), np.full(49, k * _layer_height(packing))])
              for k in range(6)]
    sites = np.vstack(layers)
    # the pairs closer than 2 + 1e-9: spheres of radius 1 + 5e-10 that overlap
    reach = np.full(len(sites), 1.0 + 5e-10)
    pairs = near_pairs(sites, reach, sites, reach, True)
    return sites[pairs[:, 1]] - sites[pairs[:, 0]]


def closest_jittered(packing: Packing, spacing: float, jitter: float) -> float:
    """A lower bound on the distance of two sites once each moved by up to ``jitter``
    per axis: for a site-to-site vector d with unit n, |d + e| >= |d| - 2 jitter |n|_1."""
    d = _neighbour_vectors(packing)
    length = np.linalg.norm(d, axis=1)
    l1 = np.abs(d).sum(axis=1) / length
    return float(np.min(spacing * length - 2.0 * jitter * l1))


def default_spacing(packing: Packing, max_radius: float, jitter: float) -> float:
    """Smallest spacing keeping jittered spheres of ``max_radius`` 1.01 diameters apart."""
    d = _neighbour_vectors(packing)
    length = np.linalg.norm(d, axis=1)
    l1 = np.abs(d).sum(axis=1) / length
    return float(np.max((2.0 * max_radius * 1.01 + 2.0 * jitter * l1) / length))


class LatticeInsertion(Insertion):
    summary = ("a simple-cubic or hcp lattice filling a box, cylinder or sphere, "
               "optionally jittered")

    class Config(PluginConfig):
        type: Literal["lattice"] = "lattice"
        material: str = Field(description="material name (a key of `materials`)")
        region: FillRegion = Field(description="where the sites go (whole spheres "
                                   "inside): box, cylinder or sphere")
        size: SizeDistribution = Field(description="particle size distribution [m]")
        packing: Packing = Field("simple_cubic", description="lattice: simple_cubic or hcp "
                                 "(hexagonal close packed)")
        spacing: Positive | None = Field(
            None, description="nearest-neighbour site distance [m], > 0; default: the "
            "largest diameter x 1.01 plus room for the jitter")
        jitter: NonNegative = Field(
            0.0, description="each coordinate moved by uniform(-jitter, jitter) [m], >= 0")
        count: PositiveInt | None = Field(
            None, description="keep only the lowest `count` sites, layer by layer, > 0 "
            "(default: every site)")
        velocity: Vec3 | None = Field(None, description="initial velocity [m/s]")

        @model_validator(mode="after")
        def _spacing_fits(self) -> LatticeInsertion.Config:
            if self.spacing is None:
                return self
            r_max = self.size.max_radius()
            gap = closest_jittered(self.packing, self.spacing, self.jitter)
            if gap < 2.0 * r_max * (1.0 - 1e-9):  # touching (within rounding) is allowed
                need = default_spacing(self.packing, r_max / 1.01, self.jitter)
                raise ValueError(
                    f"spacing {self.spacing:g} with jitter {self.jitter:g} lets two sites come "
                    f"{gap:.4g} apart, less than the largest diameter {2.0 * r_max:.4g}; use "
                    f"spacing >= {need:.4g} (or less jitter or smaller particles)")
            return self

    def spacing(self) -> float:
        c = self.config
        if c.spacing is not None:
            return c.spacing
        return default_spacing(c.packing, c.size.max_radius(), c.jitter)

    def sites(self, ctx: InsertionContext) -> np.ndarray:
        """Site positions, bottom layer first, each layer in (y, x) order."""
        c = self.config
        s, r_max = self.spacing(), c.size.max_radius()
        lo, hi = c.region.bounds()
        margin = r_max + c.jitter
        lo_in, extent = lo + margin, hi - lo - 2.0 * margin
        if np.any(extent < 0.0):
            raise ValueError(f"{ctx.location}.region is too small for particles of radius "
                             f"{r_max:g} with jitter {c.jitter:g}")
        eps = 1e-9 * s
        row_pitch = 1.0 if c.packing == "simple_cubic" else np.sqrt(3.0) / 2.0
        n_xy = (extent[:2] / (s * np.array([1.0, row_pitch]))).astype(np.int64) + 2
        dz = s * _layer_height(c.packing)
        n_z = int(extent[2] / dz + 1e-9) + 1
        if c.count is None and n_xy.prod() * n_z > MAX_SITES:
            raise ValueError(f"{ctx.location}: the lattice would have about "
                             f"{n_xy.prod() * n_z} sites, more than {MAX_SITES}; give count "
                             f"or a larger spacing")
        # the in-plane patterns of an even and an odd layer, kept where inside the extent
        patterns = []
        for k in (0, 1):
            xy = _layer(c.packing, k, *n_xy) * s
            patterns.append(xy[np.all(xy <= extent[:2] + eps, axis=1)])
        both = np.vstack(patterns)
        shift = (extent[:2] - (both.max(axis=0) - both.min(axis=0))) / 2.0 - both.min(axis=0)

        # a jitter of up to j per axis moves a site by up to sqrt(3) j in any direction
        reach = r_max + np.sqrt(3.0) * c.jitter
        kept, total = [], 0
        for k in range(n_z):
            xy = patterns[k % 2] + shift
            layer = np.column_stack([xy, np.full(len(xy), k * dz)]) + lo_in
            far = np.full(len(layer), reach)
            ok = (c.region.contains_sphere(layer, np.full(len(layer), r_max), c.jitter)
                  & inside_walls(ctx.walls, layer, far) & clear_of(ctx.existing, layer, far))
            layer = layer[ok]
            layer = layer[np.lexsort((layer[:, 0], layer[:, 1]))]
            kept.append(layer)
            total += len(layer)
            if c.count is not None and total >= c.count:
                break
        return np.vstack(kept)

    def generate(self, ctx: InsertionContext) -> ParticleBatch:
        c = self.config
        material = material_index(ctx, c.material)
        position = self.sites(ctx)
        if c.count is not None:
            if len(position) < c.count:
                raise ValueError(
                    f"{ctx.location}.count: {c.count} particles asked for but the region holds "
                    f"only {len(position)} {c.packing} sites of spacing {self.spacing():.4g}; "
                    f"lower count or enlarge the region")
            position = position[: c.count]
        if len(position) == 0:
            raise ValueError(f"{ctx.location}: no lattice site fits in the region (inside the "
                             f"walls, clear of particles inserted before)")
        n = len(position)
        radius = c.size.sample(ctx.rng, n)
        if c.jitter > 0.0:
            position = position + ctx.rng.uniform(-c.jitter, c.jitter, (n, 3))
        velocity = None if c.velocity is None else np.tile(c.velocity, (n, 1))
        return ParticleBatch(position, radius, np.full(n, material), velocity)
