"""The near-pair search for placing particles (granflow/geometry/overlap_kernels.py)
against a plain-Python oracle that tries every pair: the same pairs exactly (a pair's
test is the same comparison of the same float64 numbers in both), on beds with overlaps,
touching pairs, mixed sizes, a far-spread set and one against another set; and
``placement.clear_of`` built on it flags the spheres the oracle flags."""

from __future__ import annotations

import numpy as np
import pytest

from granflow.geometry.overlap_kernels import near_pairs
from granflow.geometry.placement import clear_of
from granflow.interfaces import ParticleBatch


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


def test_touching_pairs_are_near_only_when_closer_than_the_radii():
    r = 0.001
    pos = np.array([[0.0, 0.0, 0.0], [2 * r, 0.0, 0.0], [4 * r, 0.0, 0.0],
                    [4 * r, 2 * r - 1e-6, 0.0]])
    rad = np.full(4, r)
    got = {tuple(p) for p in near_pairs(pos, rad, pos, rad, True)}
    assert got == oracle_pairs(pos, rad, pos, rad, True)
    assert (2, 3) in got


@pytest.mark.parametrize("seed", [7, 8])
def test_clear_of_flags_the_spheres_that_overlap_an_existing_one(seed):
    points, radius = bed(150, seed, spread=0.05)
    other_pos, other_rad = bed(80, seed + 20, spread=0.05)
    existing = ParticleBatch(position=other_pos, radius=other_rad,
                             material=np.zeros(80, np.int64))
    overlapping = {i for i, _ in oracle_pairs(points, radius, other_pos, other_rad, False)}
    want = np.array([i not in overlapping for i in range(150)])
    assert 0 < want.sum() < 150   # both kinds present
    np.testing.assert_array_equal(clear_of(existing, points, radius), want)
    assert clear_of(None, points, radius).all()
