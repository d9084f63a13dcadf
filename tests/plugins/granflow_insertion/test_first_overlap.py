"""The insertions' overlap check (granflow_insertion.common.first_overlap, on the
kernel's near pairs) picks the first overlapping pair a plain-Python loop over every
pair picks, within one set and against the particles already there."""

from __future__ import annotations

import numpy as np
import pytest

from granflow.interfaces import ParticleBatch
from granflow_insertion.common import TOUCH_TOLERANCE, first_overlap


def oracle_first_overlap(pa, ra, pb=None, rb=None):
    same = pb is None
    pb, rb = (pa, ra) if same else (pb, rb)
    for i in range(len(ra)):
        for j in range(len(rb)):
            if same and j <= i:
                continue
            rsum = ra[i] + rb[j]
            overlap = rsum - np.linalg.norm(pa[i] - pb[j])
            if overlap > TOUCH_TOLERANCE * rsum:
                return i, j, overlap
    return None


def bed(n, seed, spread=0.02, sizes=(0.001, 0.003)):
    rng = np.random.default_rng(seed)
    return rng.random((n, 3)) * spread, rng.uniform(*sizes, n)


def test_touching_is_not_an_overlap():
    r = 0.001
    pos = np.array([[0.0, 0.0, 0.0], [2 * r, 0.0, 0.0], [4 * r, 0.0, 0.0],
                    [4 * r, 2 * r - 1e-6, 0.0]])
    rad = np.full(4, r)
    i, j, overlap = first_overlap(pos, rad)
    assert (i, j) == (2, 3) and overlap == pytest.approx(1e-6)


@pytest.mark.parametrize("seed", [5, 6])
def test_first_overlap_picks_the_oracles_pair(seed):
    pos, rad = bed(120, seed, spread=0.05)
    assert first_overlap(pos, rad)[:2] == oracle_first_overlap(pos, rad)[:2]
    # clear of each other, then against an existing set
    apart = np.arange(40)[:, None] * np.array([0.01, 0.0, 0.0])
    small = np.full(40, 0.002)
    assert first_overlap(apart, small) is None
    other_pos, other_rad = bed(60, seed + 10, spread=0.4)
    existing = ParticleBatch(position=other_pos, radius=other_rad,
                             material=np.zeros(60, np.int64))
    got = first_overlap(apart, small, existing)
    want = oracle_first_overlap(apart, small, other_pos, other_rad)
    if want is None:
        assert got is None
    else:
        assert got[:2] == (want[0], -1 - want[1])
        assert got[2] == pytest.approx(want[2], rel=1e-12)
