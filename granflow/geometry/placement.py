"""Placing new particles clear of others and of the walls: the toolkit of insertions.

Random sequential addition (the ``random_fill`` insertion, body insertion, charging
operations) draws candidate centres and keeps the first one whose sphere overlaps
nothing. :class:`PlacementGrid` holds the particles a new one could touch in a uniform
cell grid; the numba functions search it:

* :func:`is_free` -- whether a sphere overlaps none of the grid's particles (touching is
  allowed);
* :func:`grid_insert` -- add a placed particle to the grid;
* :func:`place_first_free` -- for each new particle in turn, place it at the first free
  one of its candidates;

and :func:`random_fill` does the whole random sequential addition of given radii into a
region (the ``random_fill`` insertion and the charging operations).

They take the grid's arrays (``grid.pos, grid.rad, grid.lo, 1 / grid.cell, grid.dims,
grid.head, grid.nxt``) so that other numba code can call them. Walls and particles
inserted before are checked with :func:`inside_walls` and :func:`clear_of`;
:func:`material_index` looks up an insertion's material with a clear error.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

from granflow.geometry.overlap_kernels import near_pairs
from granflow.plugin.contracts import InsertionContext, ParticleBatch, Wall

__all__ = ["CANDIDATES_PER_ROUND", "HOPELESS_FRACTION", "MAX_CELLS", "PlacementGrid",
           "clear_of", "grid_insert", "inside_walls", "is_free", "material_index",
           "place_first_free", "random_fill", "wall_distances"]

#: grid cells at most (int64 heads: 16 MB); cells grow beyond the contact reach if needed
MAX_CELLS = 2_000_000
#: candidate positions tried per round of :func:`random_fill` (all remaining particles
#: share them)
CANDIDATES_PER_ROUND = 1 << 17
#: asked-for solid fractions above this fail at once: random sequential addition jams far
#: below it (near 0.38 for equal spheres), so trying would only waste time
HOPELESS_FRACTION = 0.6


@numba.njit(cache=True)
def grid_cell(p: np.ndarray, origin: np.ndarray, inv_cell: float,
              dims: np.ndarray) -> tuple[int, int, int]:
    """Cell indices of point ``p``; points outside the grid (particles near it) go to the
    edge cells."""
    ix = min(max(int(np.floor((p[0] - origin[0]) * inv_cell)), 0), dims[0] - 1)
    iy = min(max(int(np.floor((p[1] - origin[1]) * inv_cell)), 0), dims[1] - 1)
    iz = min(max(int(np.floor((p[2] - origin[2]) * inv_cell)), 0), dims[2] - 1)
    return ix, iy, iz


@numba.njit(cache=True)
def grid_insert(k: int, pos: np.ndarray, origin: np.ndarray, inv_cell: float,
                dims: np.ndarray, head: np.ndarray, nxt: np.ndarray) -> None:
    """Add particle ``k`` (its centre at ``pos[k]``) to the grid's cell lists."""
    ix, iy, iz = grid_cell(pos[k], origin, inv_cell, dims)
    flat = (ix * dims[1] + iy) * dims[2] + iz
    nxt[k] = head[flat]
    head[flat] = k


@numba.njit(cache=True)
def is_free(p: np.ndarray, r: float, pos: np.ndarray, rad: np.ndarray, origin: np.ndarray,
            inv_cell: float, dims: np.ndarray, head: np.ndarray, nxt: np.ndarray) -> bool:
    """Whether a sphere (p, r) overlaps none of the particles in the grid (touching is
    allowed)."""
    cx, cy, cz = grid_cell(p, origin, inv_cell, dims)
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
def place_first_free(order: np.ndarray, candidates: np.ndarray, ok: np.ndarray,
                     radius: np.ndarray, pos: np.ndarray, rad: np.ndarray, n: int,
                     slot: np.ndarray, origin: np.ndarray, inv_cell: float, dims: np.ndarray,
                     head: np.ndarray, nxt: np.ndarray) -> int:
    """Try ``candidates[a, :]`` for particle ``order[a]`` in turn; place it at the first
    free one whose ``ok`` flag is set.

    Placed particles are appended to ``pos``/``rad`` at row ``n`` (returned updated) and
    ``slot[i]`` records the row of new particle i."""
    for a in range(order.shape[0]):
        i = order[a]
        for k in range(candidates.shape[1]):
            if ok[a, k] and is_free(candidates[a, k], radius[i], pos, rad, origin, inv_cell,
                                    dims, head, nxt):
                pos[n] = candidates[a, k]
                rad[n] = radius[i]
                grid_insert(n, pos, origin, inv_cell, dims, head, nxt)
                slot[i] = n
                n += 1
                break
    return n


class PlacementGrid:
    """A cell grid over the box ``lo``..``hi`` [m] holding the ``existing`` particles that
    could touch a new one of radius up to ``r_new``, with room for ``capacity`` more.

    Cells are at least one contact reach wide (``r_new`` + the largest radius), so a new
    particle's neighbours are in the 27 cells around it. Attributes: ``lo`` (the grid's
    origin), ``cell`` (cell width), ``dims`` (cells per axis), ``head``/``nxt`` (cell
    lists), ``pos``/``rad`` (centres and radii, existing particles first) and ``n``
    (particles in the grid so far)."""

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
            grid_insert(k, self.pos, lo, 1.0 / cell, dims, self.head, self.nxt)
        #: particles in the grid so far
        self.n = len(ex_rad)


def random_fill(region: Any, radius: np.ndarray, rng: np.random.Generator,
                walls: list[Wall], existing: ParticleBatch | None, max_attempts: int,
                location: str, target: str | None = None) -> np.ndarray:
    """Centres (k, 3) [m] for spheres of ``radius`` (k,), largest first (the caller
    sorts), placed by random sequential addition in ``region``: each at uniformly random
    positions (``region.sample``) until one overlaps nothing -- other new particles,
    ``existing`` ones, walls (``signed_distance(centre) >= radius``).

    All remaining particles share each round's candidates, so the random numbers drawn
    depend only on the radii, the region and what is free. Raises a ValueError starting
    with ``location`` when the asked solid fraction is hopeless, the region is too small,
    no candidate lies inside the walls, or a particle finds no free place within
    ``max_attempts`` candidates (``target`` names what was asked, e.g. ``count 500``;
    default the number of radii)."""
    k = len(radius)
    asked = float(np.sum(4.0 / 3.0 * np.pi * radius**3)) / region.volume()
    if asked > HOPELESS_FRACTION:
        raise ValueError(
            f"{location}: {k} particles fill {asked:.3f} of the region's "
            f"volume; random sequential addition jams near solid fraction 0.38, so use a "
            f"taller region, a lower count or solid_fraction, or a lattice fill")
    if not region.fits(float(radius[0])):
        raise ValueError(f"{location}.region is too small for a particle of radius "
                         f"{radius[0]:g}")
    lo, hi = region.bounds()
    grid = PlacementGrid(lo, hi, float(radius[0]), existing, k)
    pos, rad, nxt, head, dims, cell, n = (grid.pos, grid.rad, grid.nxt, grid.head,
                                          grid.dims, grid.cell, grid.n)

    slot = np.full(k, -1, np.int64)
    remaining = np.arange(k)
    attempts, inside = 0, False
    while len(remaining):
        if attempts >= max_attempts:
            placed = slot >= 0
            fraction = float(np.sum(4.0 / 3.0 * np.pi * radius[placed] ** 3)) / region.volume()
            raise ValueError(
                f"{location}: random fill placed only {int(placed.sum())} of {k} "
                f"particles (solid fraction {fraction:.3f} of the region) after {max_attempts} "
                f"attempts per particle, short of {target or f'count {k}'}. Random "
                f"sequential addition jams near solid fraction 0.38, less in small regions; "
                f"use a taller region, a lower count or solid_fraction, or a lattice fill")
        # all remaining particles share the round's candidates; fewer left, more each
        per = int(min(max(CANDIDATES_PER_ROUND // len(remaining), 1), max_attempts - attempts))
        r_try = np.repeat(radius[remaining], per)
        candidates = region.sample(rng, r_try)
        ok = inside_walls(walls, candidates, r_try)
        inside = inside or bool(ok.any())
        if not inside and attempts + per >= max_attempts:
            raise ValueError(
                f"{location}: none of {max_attempts} random positions in the region "
                f"keeps a particle of radius {radius[remaining[0]]:g} inside the walls; "
                f"does the region lie inside the container?")
        n = place_first_free(remaining, candidates.reshape(len(remaining), per, 3),
                             ok.reshape(len(remaining), per), radius, pos, rad, n, slot,
                             lo, 1.0 / cell, dims, head, nxt)
        remaining = remaining[slot[remaining] < 0]
        attempts += per
    return pos[slot]


# ----------------------------------------------------------------------------- checks

def material_index(ctx: InsertionContext, name: str) -> int:
    """Index of material ``name`` or a ValueError naming the field, value and valid names."""
    names = tuple(ctx.materials.names)
    if name not in names:
        valid = ", ".join(names) or "none defined"
        raise ValueError(f"{ctx.location}.material: unknown material {name!r}; valid: {valid}")
    return ctx.materials.index(name)


def wall_distances(walls: list[Wall], points: np.ndarray) -> np.ndarray | None:
    """Smallest signed distance of ``points`` to any wall (positive inside), or None when
    no wall can tell. Walls without a ``signed_distance`` are skipped: they cannot be
    checked here."""
    best: np.ndarray | None = None
    for wall in walls:
        raw = wall.signed_distance(points)
        if raw is None:
            continue
        d = np.asarray(raw, dtype=np.float64).reshape(len(points))
        best = d if best is None else np.minimum(best, d)
    return best


def inside_walls(walls: list[Wall], points: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """Mask of spheres that keep ``signed_distance(center) >= radius`` for every wall."""
    d = wall_distances(walls, points)
    if d is None:
        return np.ones(len(points), dtype=bool)
    return d >= radius


def clear_of(existing: ParticleBatch | None, points: np.ndarray,
             radius: np.ndarray) -> np.ndarray:
    """Mask of spheres (points, radius) that overlap none of the ``existing`` particles."""
    clear = np.ones(len(points), dtype=bool)
    if existing is None or len(existing) == 0 or len(points) == 0:
        return clear
    # every pair closer than r_i + r_j overlaps: the near pairs are the overlaps
    pairs = near_pairs(np.ascontiguousarray(points, dtype=np.float64),
                       np.ascontiguousarray(radius, dtype=np.float64),
                       existing.position, existing.radius, False)
    clear[pairs[:, 0]] = False
    return clear
