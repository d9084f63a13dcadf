"""Pieces the insertion plugins share: field types, material lookup, overlap and wall checks.

Field validators raise ``ValueError("<value> is not > 0")``-style messages; pydantic adds the
field location, which the kernel formats (``particles[1].size.mean``). Errors raised while
generating start with ``ctx.location`` because they are no longer tied to one field.
"""

from __future__ import annotations

import math
from typing import Annotated

import numpy as np
from pydantic import AfterValidator
from scipy.spatial import cKDTree

from granflow.interfaces import InsertionContext, ParticleBatch, Wall

#: overlaps up to this fraction of r_i + r_j count as touching (rounding in written files)
TOUCH_TOLERANCE = 1e-9


def _finite(value: float) -> float:
    if not math.isfinite(value):
        raise ValueError(f"{value} is not a finite number")
    return value


def _positive(value: float) -> float:
    if not value > 0:  # also catches NaN
        raise ValueError(f"{value} is not > 0")
    return _finite(value)


def _non_negative(value: float) -> float:
    if not value >= 0:
        raise ValueError(f"{value} is not >= 0")
    return _finite(value)


Finite = Annotated[float, AfterValidator(_finite)]
Positive = Annotated[float, AfterValidator(_positive)]
NonNegative = Annotated[float, AfterValidator(_non_negative)]
Vec3 = tuple[Finite, Finite, Finite]


class InsertionFileError(FileNotFoundError, ValueError):
    """An insertion's input file is missing: catchable as either exception."""


def material_index(ctx: InsertionContext, name: str) -> int:
    """Index of material ``name`` or a ValueError naming the field, value and valid names."""
    names = tuple(ctx.materials.names)
    if name not in names:
        valid = ", ".join(names) or "none defined"
        raise ValueError(f"{ctx.location}.material: unknown material {name!r}; valid: {valid}")
    return ctx.materials.index(name)


def first_overlap(position: np.ndarray, radius: np.ndarray,
                  existing: ParticleBatch | None = None) -> tuple[int, int, float] | None:
    """The first overlapping pair ``(i, j, overlap)`` of the new particles, else None.

    Pairs within the new particles come first, ordered by (i, j) with i < j; then new
    particle i against existing particle j, reported as ``(i, -1 - j, overlap)``. The
    searches use k-d trees, so 10^5 particles take well under a second.
    """
    n = len(radius)
    if n == 0:
        return None
    tree = cKDTree(position)
    r_max = float(radius.max())
    pairs = tree.query_pairs(2.0 * r_max, output_type="ndarray")
    hit = _deepest_first(position, radius, position, radius, pairs)
    if hit is not None:
        return hit
    if existing is not None and len(existing) > 0:
        other = cKDTree(existing.position)
        reach = r_max + float(existing.radius.max())
        near = tree.sparse_distance_matrix(other, reach, output_type="ndarray")
        pairs = np.stack([near["i"], near["j"]], axis=1).astype(np.int64)
        hit = _deepest_first(position, radius, existing.position, existing.radius, pairs)
        if hit is not None:
            return hit[0], -1 - hit[1], hit[2]
    return None


def _deepest_first(pa: np.ndarray, ra: np.ndarray, pb: np.ndarray, rb: np.ndarray,
                   pairs: np.ndarray) -> tuple[int, int, float] | None:
    """The lexicographically first pair (i, j) of ``pairs`` that overlaps, with its overlap."""
    if len(pairs) == 0:
        return None
    i, j = pairs[:, 0], pairs[:, 1]
    rsum = ra[i] + rb[j]
    overlap = rsum - np.linalg.norm(pa[i] - pb[j], axis=1)
    bad = overlap > TOUCH_TOLERANCE * rsum
    if not bad.any():
        return None
    i, j, overlap = i[bad], j[bad], overlap[bad]
    k = np.lexsort((j, i))[0]
    return int(i[k]), int(j[k]), float(overlap[k])


def check_no_overlap(ctx: InsertionContext, position: np.ndarray, radius: np.ndarray,
                     label: str = "particle {}", first: int = 0) -> None:
    """Raise a ValueError naming the first overlapping pair (within the batch or with
    particles inserted before). ``label.format(first + i)`` names new particle i."""
    hit = first_overlap(position, radius, ctx.existing)
    if hit is None:
        return
    i, j, overlap = hit
    if j >= 0:
        other = label.format(first + j)
        rj, pj = radius[j], position[j]
    else:
        other = f"already inserted particle {-1 - j}"
        rj, pj = ctx.existing.radius[-1 - j], ctx.existing.position[-1 - j]
    raise ValueError(
        f"{ctx.location}: {label.format(first + i)} at {_fmt(position[i])} (radius "
        f"{radius[i]:g}) overlaps {other} at {_fmt(pj)} (radius {rj:g}) by {overlap:.3g} m; "
        f"particles must not overlap when inserted")


def _fmt(p: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:g}" for v in p) + "]"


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
    reach = float(radius.max()) + float(existing.radius.max())
    near = cKDTree(points).sparse_distance_matrix(cKDTree(existing.position), reach,
                                                  output_type="ndarray")
    touching = near["v"] < radius[near["i"]] + existing.radius[near["j"]]
    clear[near["i"][touching]] = False
    return clear


def _positive_int(value: int) -> int:
    if not value > 0:
        raise ValueError(f"{value} is not > 0")
    return value


PositiveInt = Annotated[int, AfterValidator(_positive_int)]
