"""Pieces the insertion plugins share: the missing-file error and the overlap check.

Field types come from :mod:`granflow.plugin.fields`, regions from
:mod:`granflow.geometry.regions`, sizes from :mod:`granflow.plugin.distributions`, and the
material lookup and wall and neighbour checks from :mod:`granflow.geometry.placement`.
Errors raised while generating start with ``ctx.location`` because they are no longer
tied to one field.
"""

from __future__ import annotations

import numpy as np

from granflow.geometry.overlap_kernels import near_pairs
from granflow.interfaces import InsertionContext, ParticleBatch

#: overlaps up to this fraction of r_i + r_j count as touching (rounding in written files)
TOUCH_TOLERANCE = 1e-9


class InsertionFileError(FileNotFoundError, ValueError):
    """An insertion's input file is missing: catchable as either exception."""


def first_overlap(position: np.ndarray, radius: np.ndarray,
                  existing: ParticleBatch | None = None) -> tuple[int, int, float] | None:
    """The first overlapping pair ``(i, j, overlap)`` of the new particles, else None.

    Pairs within the new particles come first, ordered by (i, j) with i < j; then new
    particle i against existing particle j, reported as ``(i, -1 - j, overlap)``. The
    near pairs come from a hashed cell grid
    (:func:`granflow.geometry.overlap_kernels.near_pairs`), so 10^5 particles take well
    under a second.
    """
    n = len(radius)
    if n == 0:
        return None
    position = np.ascontiguousarray(position, dtype=np.float64)
    radius = np.ascontiguousarray(radius, dtype=np.float64)
    pairs = near_pairs(position, radius, position, radius, True)
    hit = _deepest_first(position, radius, position, radius, pairs)
    if hit is not None:
        return hit
    if existing is not None and len(existing) > 0:
        other_position = np.ascontiguousarray(existing.position, dtype=np.float64)
        other_radius = np.ascontiguousarray(existing.radius, dtype=np.float64)
        pairs = near_pairs(position, radius, other_position, other_radius, False)
        hit = _deepest_first(position, radius, other_position, other_radius, pairs)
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
