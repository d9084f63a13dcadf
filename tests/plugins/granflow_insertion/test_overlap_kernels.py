"""The insertions' near-pair search (plugins/granflow_insertion/overlap_kernels.py)
against a plain-Python oracle that tries every pair: the same pairs exactly (a pair's
test is the same comparison of the same float64 numbers in both), on beds with overlaps,
touching pairs, mixed sizes, a far-spread set and one against another set; and the
overlap check built on it picks the pair the oracle picks."""

from __future__ import annotations

import numpy as np
import pytest

from granflow.interfaces import ParticleBatch
from granflow_insertion.common import TOUCH_TOLERANCE, first_overlap
from granflow_insertion.overlap_kernels import near_pairs


def oracle_pairs(pa, ra, pb, rb, same):
    found = set()
    for i in range(len(ra)):
        for j in range(len(rb)):
            if same and j <= i:
                continue
            d = pa[i] - pb[j]
            rsum = ra[i] + rb[j]
            if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < rsum * rsum:
                found.add((i, j))
    return found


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


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_near_pairs_are_the_oracles_within_one_set(seed):
    pos, rad = bed(300, seed)
    got = near_pairs(pos, rad, pos, rad, True)
    assert len(got) > 100   # a dense set: many pairs to get right
    assert len({tuple(p) for p in got}) == len(got)   # none twice
    assert {tuple(p) for p in got} == oracle_pairs(pos, rad, pos, rad, True)
    assert np.all(np.diff(got[:, 0]) >= 0)   # ordered by i


def test_near_pairs_against_another_set_and_far_apart():
    pa, ra = bed(200, 3)
    pb, rb = bed(150, 4, sizes=(0.0005, 0.004))
    got = near_pairs(pa, ra, pb, rb, False)
    assert {tuple(p) for p in got} == oracle_pairs(pa, ra, pb, rb, False)
    # two clusters 10 km apart (more than MAX_CELLS_PER_AXIS cells: the count is capped)
    # and a lone sphere
    far = np.vstack([pa, pa + 10_000.0, [[-500.0, 3.0, 7.0]]])
    rf = np.concatenate([ra, ra, [0.002]])
    got = near_pairs(far, rf, far, rf, True)
    assert {tuple(p) for p in got} == oracle_pairs(far, rf, far, rf, True)
    empty = near_pairs(pa[:0], ra[:0], pb, rb, False)
    assert empty.shape == (0, 2)


def test_touching_pairs_are_near_but_not_overlapping():
    r = 0.001
    pos = np.array([[0.0, 0.0, 0.0], [2 * r, 0.0, 0.0], [4 * r, 0.0, 0.0],
                    [4 * r, 2 * r - 1e-6, 0.0]])
    rad = np.full(4, r)
    assert {tuple(p) for p in near_pairs(pos, rad, pos, rad, True)} == \
        oracle_pairs(pos, rad, pos, rad, True)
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
