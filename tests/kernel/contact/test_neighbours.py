"""Neighbour list against a brute-force oracle.

Exact set equality is required: a missed pair is a missed contact, a duplicate doubles a
force. Cases cover monodisperse, size ratio 1:25 (fines in a packing), clustered
particles far apart (hash collisions), rigid-body and frozen-particle exclusions.
"""

import numba
import numpy as np
import pytest

from granflow.contact.neighbours import NeighbourList
from granflow.engine.state import FIXED, ParticleState
from granflow.interfaces import ContactLaw, HistorySlot, ParticleBatch, vector_slots


def brute_force_pairs(pos, radius, skin, body=None, flags=None):
    n = len(radius)
    out = set()
    for i in range(n):
        for j in range(i + 1, n):
            if body is not None and body[i] >= 0 and body[i] == body[j]:
                continue
            if flags is not None and flags[i] & 1 and flags[j] & 1:
                continue
            if np.linalg.norm(pos[i] - pos[j]) < radius[i] + radius[j] + skin:
                out.add((i, j))
    return out


def listed_pairs(nl):
    out = []
    for i in range(len(nl.row_start) - 1):
        for j in nl.col[nl.row_start[i]:nl.row_start[i + 1]]:
            out.append((min(i, int(j)), max(i, int(j))))
    assert len(out) == len(set(out)), "a pair is listed twice"
    return set(out)


def make_state(pos, radius):
    st = ParticleState(8)
    st.add(ParticleBatch(pos, radius, np.zeros(len(radius), np.int32)), np.array([2500.0]), 0.0)
    return st


def random_bed(n, radius, rng, fraction=0.3):
    volume = (4.0 / 3.0) * np.pi * np.sum(radius**3) / fraction
    return rng.random((n, 3)) * volume ** (1.0 / 3.0)


def random_packing(seed, n, radius, fraction):
    """(rng, positions, radii, state) of n random spheres: ``radius`` one value or a
    (low, high) range drawn uniformly, at solid fraction ``fraction`` of their cube."""
    rng = np.random.default_rng(seed)
    radius = (np.full(n, radius) if np.isscalar(radius)
              else rng.uniform(radius[0], radius[1], n))
    pos = random_bed(n, radius, rng, fraction)
    return rng, pos, radius, make_state(pos, radius)


@pytest.mark.parametrize("case", ["mono", "ratio25", "clusters"])
def test_pairs_match_brute_force(case):
    rng = np.random.default_rng(7)
    n = 400
    if case == "mono":
        radius = np.full(n, 0.002)
        pos = random_bed(n, radius, rng)
    elif case == "ratio25":
        radius = np.where(rng.random(n) < 0.15, 0.0025, 0.0001)
        pos = random_bed(n, radius, rng)
    else:
        radius = rng.uniform(0.001, 0.003, n)
        centres = np.array([[0, 0, 0], [5.0, 0, 0], [0, -3.0, 7.0], [100.0, 50.0, -20.0]])
        pos = centres[rng.integers(0, 4, n)] + rng.random((n, 3)) * 0.02
    skin = 0.0004
    st = make_state(pos, radius)
    nl = NeighbourList(skin)
    nl.build(st)
    assert listed_pairs(nl) == brute_force_pairs(pos, radius, skin)


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("case", ["dense", "sparse", "two_levels"])
def test_dense_and_hashed_grids_match_brute_force(case, threads):
    """One size level in a compact bed takes the dense grid (rows in cell order, put
    into the CSR after); two clusters far apart, or radii a factor 2 apart, take the
    hashed grids. Either, on one thread (one search) or two (count, then write), lists
    exactly the brute-force pairs, with bodies and frozen particles left out."""
    rng = np.random.default_rng(17)
    n = 500
    radius = np.full(n, 0.002)
    if case == "two_levels":
        radius[: n // 3] = 0.0041
    pos = random_bed(n, radius, rng, 0.4)
    if case == "sparse":
        pos[n // 2:] += 10.0
    st = make_state(pos, radius)
    st.body[:n] = np.where(rng.random(n) < 0.4, rng.integers(0, 25, n), -1)
    st.set_fixed(rng.random(n) < 0.2)
    skin = 0.0007
    nl = NeighbourList(skin)
    numba.set_num_threads(threads)
    try:
        nl.build(st)
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    assert nl.grid == ("dense" if case == "dense" else "hashed")
    want = brute_force_pairs(pos, radius, skin, st.body[:n], st.flags[:n])
    assert len(want) > 300
    assert listed_pairs(nl) == want
    if case == "dense":  # each pair in the row of the same particle as the hashed grid's
        rows, col = nl._hashed_build(st, n, n, np.zeros(0, np.int64), pos.min(axis=0))
        np.testing.assert_array_equal(rows, nl.row_start)
        for i in range(n):
            assert (sorted(col[rows[i]:rows[i + 1]])
                    == sorted(nl.col[rows[i]:rows[i + 1]]))


def test_dense_one_pass_matches_two_pass():
    """The dense grid's one search into a growing buffer gives the two-pass list
    exactly (same rows, same order), from a buffer far too small to one far too large."""
    from granflow.contact import neighbours_kernels as nk

    n = 600
    rng, pos, radius, st = random_packing(9, n, 0.002, 0.45)
    st.body[:n] = np.where(rng.random(n) < 0.5, rng.integers(0, 30, n), -1)
    skin = 0.0006
    h = 2 * 0.002 + skin
    lo = pos.min(axis=0)
    nx, ny, nz = (np.floor((pos.max(axis=0) - lo) / h).astype(np.int64) + 1).tolist()
    binned = nk.bin_dense(n, pos, radius, st.body, st.flags, lo, h, nx, ny, nz)
    args = (n, nx, ny, nz, *binned, skin, n, np.zeros(0, np.int64))
    rows2, col2 = nk.dense_pairs(*args)
    assert len(col2) > 300
    for capacity in (0, 5, 100_000):
        rows1, col1 = nk.dense_pairs_one_pass(*args, capacity)
        np.testing.assert_array_equal(rows1, rows2)
        np.testing.assert_array_equal(col1, col2)


def test_bodies_and_frozen_particles_are_excluded():
    n = 300
    rng, pos, radius, st = random_packing(3, n, 0.002, 0.4)
    st.body[:n] = np.where(rng.random(n) < 0.5, rng.integers(0, 20, n), -1)
    st.set_fixed(rng.random(n) < 0.3)
    nl = NeighbourList(0.0005)
    nl.build(st)
    assert listed_pairs(nl) == brute_force_pairs(pos, radius, 0.0005, st.body[:n],
                                                 st.flags[:n])
    assert FIXED == 1


@pytest.mark.parametrize("capacity", [0, 7, 100_000])
def test_one_pass_build_matches_two_pass_and_brute_force(capacity):
    """On one thread the list is built in one search into a growing buffer: it must be
    the two-pass list exactly (same rows, same order), from a buffer far too small (it
    grows, rows searched again) to one far too large."""
    from granflow.contact import neighbours_kernels as nk

    n = 500
    rng, pos, radius, st = random_packing(5, n, (0.001, 0.003), 0.45)
    st.body[:n] = np.where(rng.random(n) < 0.5, rng.integers(0, 30, n), -1)
    st.set_fixed(rng.random(n) < 0.2)
    skin = 0.0006
    nl = NeighbourList(skin)
    numba.set_num_threads(1)
    try:
        nl.build(st)  # prepares the grid; the one-thread path
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    assert listed_pairs(nl) == brute_force_pairs(pos, radius, skin, st.body[:n],
                                                 st.flags[:n])
    level = np.zeros(n, np.int64)
    cell_size = np.array([2.0 * radius.max() + skin])
    table_size = np.array([1024], np.int64)
    table_offset = np.array([0, 1024], np.int64)
    lo = pos.min(axis=0)
    binned = nk.bin_particles(n, pos, radius, st.body, st.flags, level, 1, lo, cell_size,
                              table_size, table_offset)
    args = (n, pos, radius, st.body, st.flags, level, 1, lo, cell_size, table_size,
            table_offset, *binned, skin, n, np.zeros(0, np.int64))
    rows2, col2 = nk.build_pairs(*args)
    rows1, col1 = nk.build_pairs_one_pass(*args, capacity)
    assert len(col2) > 100  # a bed with contacts, not an empty test
    np.testing.assert_array_equal(rows1, rows2)
    np.testing.assert_array_equal(col1, col2)


def test_history_is_carried_over_a_rebuild_with_sign():
    n = 300
    rng, pos, radius, st = random_packing(11, n, (0.001, 0.004), 0.35)
    nl = NeighbourList(0.001)
    nl.register_history("h", 3)
    nl.build(st)
    # history value of pair (a, b) seen from a: (a, b, 1); from b it is the negative
    def value(a, b):
        return np.array([a, b, 1.0]) if a < b else -np.array([b, a, 1.0])
    for i in range(n):
        for k in range(nl.row_start[i], nl.row_start[i + 1]):
            nl.history["h"][k] = value(i, int(nl.col[k]))
    before = listed_pairs(nl)
    st.position[:n] += rng.normal(0, 2e-4, (n, 3))
    # radii change too, so some pairs are now found from the other particle
    st.radius[:n] *= rng.uniform(0.95, 1.05, n)
    nl.build(st)
    kept = 0
    for i in range(n):
        for k in range(nl.row_start[i], nl.row_start[i + 1]):
            j = int(nl.col[k])
            pair = (min(i, j), max(i, j))
            expected = value(i, j) if pair in before else np.zeros(3)
            kept += pair in before
            np.testing.assert_array_equal(nl.history["h"][k], expected)
    assert kept > 100


class _SlotLaw(ContactLaw):
    """Only its history layout matters here: a vector, a kept scalar, a reset scalar."""

    history_slots = (*vector_slots("spring"), HistorySlot("peak", "keep"),
                     HistorySlot("age", "reset"))


def test_history_slots_transform_pairs_that_swap_sides():
    """A rebuild that finds pairs again from the other particle carries each history
    column by its slot's transform: negate, keep, reset (to +0.0); pairs found in the same
    order keep every column, new pairs start from zero. Registered by slots, by a law,
    and by a width alone (all negated, the behaviour for laws that declare no slots).
    Exact equality: the carry-over is copies and sign changes."""
    n = 300
    rng, pos, radius, st = random_packing(12, n, (0.001, 0.004), 0.35)
    nl = NeighbourList(0.001)
    layouts = {"slots": (HistorySlot("a", "keep"), HistorySlot("b", "negate"),
                         HistorySlot("c", "reset"), HistorySlot("d", "keep")),
               "law": _SlotLaw, "width": 2}
    for name, layout in layouts.items():
        nl.register_history(name, layout)
    swap = {"slots": [1.0, -1.0, 0.0, 1.0], "law": [-1.0, -1.0, -1.0, 1.0, 0.0],
            "width": [-1.0, -1.0]}
    nl.build(st)
    owner = {}  # pair -> (row, partner) it was listed as
    for name in layouts:
        nl.history[name][:] = rng.uniform(0.5, 1.5, nl.history[name].shape)
    old = {}
    for i in range(n):
        for k in range(nl.row_start[i], nl.row_start[i + 1]):
            j = int(nl.col[k])
            pair = (min(i, j), max(i, j))
            owner[pair] = (i, j)
            old[pair] = {name: nl.history[name][k].copy() for name in layouts}
    st.position[:n] += rng.normal(0, 2e-4, (n, 3))
    st.radius[:n] *= rng.uniform(0.95, 1.05, n)  # size levels change: some pairs swap
    nl.build(st)
    swapped = same = 0
    for i in range(n):
        for k in range(nl.row_start[i], nl.row_start[i + 1]):
            j = int(nl.col[k])
            pair = (min(i, j), max(i, j))
            for name in layouts:
                got = nl.history[name][k]
                if pair not in old:
                    expected = np.zeros(len(swap[name]))
                elif owner[pair] == (i, j):
                    expected = old[pair][name]
                else:
                    expected = old[pair][name] * np.array(swap[name])
                np.testing.assert_array_equal(got, expected, err_msg=f"{name} {pair}")
                if pair in old and owner[pair] != (i, j):
                    # a reset column is +0.0, not -0.0
                    assert not np.signbit(got[np.array(swap[name]) == 0.0]).any()
            if pair in old:
                swapped += owner[pair] != (i, j)
                same += owner[pair] == (i, j)
    assert swapped > 20 and same > 100, (swapped, same)


def test_register_history_refuses_what_is_not_a_layout():
    nl = NeighbourList(0.001)
    with pytest.raises(ValueError, match="width must be >= 0, got -1"):
        nl.register_history("h", -1)
    with pytest.raises(ValueError, match="expected a width, a law or HistorySlot"):
        nl.register_history("h", ("keep",))


def test_removal_reindexes_pairs_and_history():
    n = 200
    rng, pos, radius, st = random_packing(5, n, 0.002, 0.4)
    nl = NeighbourList(0.0005)
    nl.register_history("h", 1)
    nl.build(st)
    ids = st.ids[:n].copy()
    for i in range(n):
        for k in range(nl.row_start[i], nl.row_start[i + 1]):
            nl.history["h"][k, 0] = ids[i] * 1000 + ids[nl.col[k]]
    mask = rng.random(n) < 0.3
    new_index = st.remove(mask)
    nl.particles_removed(new_index, st.n)
    new_ids = st.ids[: st.n]
    for i in range(st.n):
        for k in range(nl.row_start[i], nl.row_start[i + 1]):
            assert nl.history["h"][k, 0] == new_ids[i] * 1000 + new_ids[nl.col[k]]
    nl.build(st)
    assert listed_pairs(nl) == brute_force_pairs(st.position[: st.n], st.radius[: st.n], 0.0005)


def test_rebuild_trigger_is_half_the_skin():
    radius = np.full(2, 0.001)
    st = make_state(np.array([[0.0, 0, 0], [0.01, 0, 0]]), radius)
    nl = NeighbourList(0.001)
    nl.build(st)
    st.position[0, 0] += 0.00049
    assert not nl.moved_too_far(st)
    st.position[0, 0] += 0.00002
    assert nl.moved_too_far(st)
