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

from typing import Literal, NoReturn

import numba
import numpy as np
from pydantic import model_validator

from granflow.interfaces import Insertion, InsertionContext, ParticleBatch, PluginConfig

from .common import Positive, PositiveInt, Vec3, inside_walls, material_index
from .distributions import SizeDistribution
from .regions import Region

#: candidate positions tried per round (all remaining particles share them)
CANDIDATES_PER_ROUND = 1 << 17
#: grid cells at most (int64 heads: 16 MB); cells grow beyond the contact reach if needed
MAX_CELLS = 2_000_000
#: particles a fill may ask for at most
MAX_PARTICLES = 10_000_000
#: asked-for solid fractions above this fail at once: random sequential addition jams far
#: below it (near 0.38 for equal spheres), so trying would only waste time
HOPELESS_FRACTION = 0.6


@numba.njit(cache=True)
def _cell(p: np.ndarray, origin: np.ndarray, inv_cell: float,
          dims: np.ndarray) -> tuple[int, int, int]:
    # particles outside the grid (existing ones near it) go to the edge cells
    ix = min(max(int(np.floor((p[0] - origin[0]) * inv_cell)), 0), dims[0] - 1)
    iy = min(max(int(np.floor((p[1] - origin[1]) * inv_cell)), 0), dims[1] - 1)
    iz = min(max(int(np.floor((p[2] - origin[2]) * inv_cell)), 0), dims[2] - 1)
    return ix, iy, iz


@numba.njit(cache=True)
def _insert(k: int, pos: np.ndarray, origin: np.ndarray, inv_cell: float, dims: np.ndarray,
            head: np.ndarray, nxt: np.ndarray) -> None:
    ix, iy, iz = _cell(pos[k], origin, inv_cell, dims)
    flat = (ix * dims[1] + iy) * dims[2] + iz
    nxt[k] = head[flat]
    head[flat] = k


@numba.njit(cache=True)
def _free(p: np.ndarray, r: float, pos: np.ndarray, rad: np.ndarray, origin: np.ndarray,
          inv_cell: float, dims: np.ndarray, head: np.ndarray, nxt: np.ndarray) -> bool:
    """Whether a sphere (p, r) overlaps none of the particles in the grid (touching is
    allowed)."""
    cx, cy, cz = _cell(p, origin, inv_cell, dims)
    for ix in range(max(cx - 1, 0), min(cx + 2, dims[0])):
        for iy in range(max(cy - 1, 0), min(cy + 2, dims[1])):
            for iz in range(max(cz - 1, 0), min(cz + 2, dims[2])):
                q = head[(ix * dims[1] + iy) * dims[2] + iz]
                while q >= 0:
                    dx, dy, dz = p[0] - pos[q, 0], p[1] - pos[q, 1], p[2] - pos[q, 2]
                    reach = r + rad[q]
                    if dx * dx + dy * dy + dz * dz < reach * reach:
                        return False
                    q = nxt[q]
    return True


@numba.njit(cache=True)
def _place(order: np.ndarray, candidates: np.ndarray, ok: np.ndarray, radius: np.ndarray,
           pos: np.ndarray, rad: np.ndarray, n: int, slot: np.ndarray, origin: np.ndarray,
           inv_cell: float, dims: np.ndarray, head: np.ndarray, nxt: np.ndarray) -> int:
    """Try candidates[a, :] for particle order[a] in turn; place it at the first free one.

    Placed particles are appended to ``pos``/``rad`` at row ``n`` (returned updated) and
    ``slot[i]`` records the row of new particle i."""
    for a in range(order.shape[0]):
        i = order[a]
        for k in range(candidates.shape[1]):
            if ok[a, k] and _free(candidates[a, k], radius[i], pos, rad, origin, inv_cell,
                                  dims, head, nxt):
                pos[n] = candidates[a, k]
                rad[n] = radius[i]
                _insert(n, pos, origin, inv_cell, dims, head, nxt)
                slot[i] = n
                n += 1
                break
    return n


class PlacementGrid:
    """A cell grid over a region holding the particles already there that could touch a
    new one, with room for ``capacity`` more (random sequential addition, shared with the
    bodies insertion). Cells are at least one contact reach wide (``r_new`` + the largest
    radius), so a new particle's neighbours are in the 27 cells around it."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray, r_new: float,
                 existing: ParticleBatch | None, capacity: int) -> None:
        ex = existing
        if ex is not None and len(ex) > 0:
            near = np.all((ex.position >= lo - (r_new + ex.radius[:, None]))
                          & (ex.position <= hi + (r_new + ex.radius[:, None])), axis=1)
            ex_pos, ex_rad = ex.position[near], ex.radius[near]
        else:
            ex_pos, ex_rad = np.zeros((0, 3)), np.zeros(0)
        r_other = max(r_new, float(ex_rad.max()) if len(ex_rad) else 0.0)
        extent = hi - lo
        cell = max(r_new + r_other, float(np.prod(extent) / MAX_CELLS) ** (1.0 / 3.0))
        dims = np.maximum(np.ceil(extent / cell), 1).astype(np.int64)
        while dims.prod() > MAX_CELLS:
            cell *= 1.1
            dims = np.maximum(np.ceil(extent / cell), 1).astype(np.int64)
        self.lo, self.cell, self.dims = lo, cell, dims
        self.head = np.full(int(dims.prod()), -1, np.int64)
        total = len(ex_rad) + capacity
        self.pos, self.rad = np.zeros((total, 3)), np.zeros(total)
        self.nxt = np.full(total, -1, np.int64)
        self.pos[: len(ex_rad)], self.rad[: len(ex_rad)] = ex_pos, ex_rad
        for k in range(len(ex_rad)):
            _insert(k, self.pos, lo, 1.0 / cell, dims, self.head, self.nxt)
        #: particles in the grid so far
        self.n = len(ex_rad)


class RandomFillInsertion(Insertion):
    summary = "random non-overlapping fill of a box or cylinder to a count or solid fraction"

    class Config(PluginConfig):
        type: Literal["random_fill"] = "random_fill"
        material: str
        region: Region
        size: SizeDistribution
        count: PositiveInt | None = None
        solid_fraction: Positive | None = None
        velocity: Vec3 | None = None
        max_attempts: PositiveInt = 10_000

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
        region = c.region
        asked = float(np.sum(4.0 / 3.0 * np.pi * radius**3)) / region.volume()
        if asked > HOPELESS_FRACTION:
            raise ValueError(
                f"{ctx.location}: {len(radius)} particles fill {asked:.3f} of the region's "
                f"volume; random sequential addition jams near solid fraction 0.38, so use a "
                f"taller region, a lower count or solid_fraction, or a lattice fill")
        if not region.fits(float(radius[0])):
            raise ValueError(f"{ctx.location}.region is too small for a particle of radius "
                             f"{radius[0]:g}")
        lo, hi = region.bounds()
        grid = PlacementGrid(lo, hi, float(radius[0]), ctx.existing, len(radius))
        pos, rad, nxt, head, dims, cell, n = (grid.pos, grid.rad, grid.nxt, grid.head,
                                              grid.dims, grid.cell, grid.n)

        slot = np.full(len(radius), -1, np.int64)
        remaining = np.arange(len(radius))
        attempts, inside = 0, False
        while len(remaining):
            if attempts >= c.max_attempts:
                self._jammed(ctx, radius, slot)
            # all remaining particles share the round's candidates; fewer left, more each
            per = int(min(max(CANDIDATES_PER_ROUND // len(remaining), 1),
                          c.max_attempts - attempts))
            r_try = np.repeat(radius[remaining], per)
            candidates = region.sample(ctx.rng, r_try)
            ok = inside_walls(ctx.walls, candidates, r_try)
            inside = inside or bool(ok.any())
            if not inside and attempts + per >= c.max_attempts:
                raise ValueError(
                    f"{ctx.location}: none of {c.max_attempts} random positions in the region "
                    f"keeps a particle of radius {radius[remaining[0]]:g} inside the walls; "
                    f"does the region lie inside the container?")
            n = _place(remaining, candidates.reshape(len(remaining), per, 3),
                       ok.reshape(len(remaining), per), radius, pos, rad, n, slot, lo,
                       1.0 / cell, dims, head, nxt)
            remaining = remaining[slot[remaining] < 0]
            attempts += per

        k = len(radius)
        velocity = None if c.velocity is None else np.tile(c.velocity, (k, 1))
        return ParticleBatch(pos[slot], radius, np.full(k, material), velocity)

    def _jammed(self, ctx: InsertionContext, radius: np.ndarray,
                slot: np.ndarray) -> NoReturn:
        c = self.config
        placed = slot >= 0
        fraction = float(np.sum(4.0 / 3.0 * np.pi * radius[placed] ** 3)) / c.region.volume()
        target = (f"count {c.count}" if c.count is not None
                  else f"solid_fraction {c.solid_fraction}")
        raise ValueError(
            f"{ctx.location}: random fill placed only {int(placed.sum())} of {len(radius)} "
            f"particles (solid fraction {fraction:.3f} of the region) after {c.max_attempts} "
            f"attempts per particle, short of {target}. Random sequential addition jams near "
            f"solid fraction 0.38, less in small regions; use a taller region, a lower "
            f"count or solid_fraction, or a lattice fill")
