"""Kernel-level numba functions of the kernel package against plain-Python oracles.

Tolerances: the integrator and reductions do the same floating-point operations as the
oracles except for summation order (parallel reductions), so 1e-12 relative; index and
key kernels must match exactly.
"""

from __future__ import annotations

import numpy as np
import pytest

from granflow.contact import batch as cb
from granflow.contact import neighbours_kernels as nk
from granflow.contact import parallel
from granflow.contact import periodic_kernels as pk
from granflow.contact import wall_history as wh
from granflow.engine import integrate_kernels as ik
from granflow.interfaces import WallContacts

RNG = np.random.default_rng(2024)


def state(n=64):
    pos = RNG.normal(size=(n, 3))
    vel = RNG.normal(size=(n, 3))
    omega = RNG.normal(size=(n, 3))
    force = RNG.normal(size=(n, 3))
    torque = RNG.normal(size=(n, 3))
    mass = RNG.uniform(0.5, 2.0, n)
    inertia = RNG.uniform(0.1, 0.3, n)
    flags = np.where(RNG.random(n) < 0.2, RNG.integers(1, 4, n), 0).astype(np.uint8)
    return pos, vel, omega, force, torque, mass, inertia, flags


@pytest.fixture(params=["serial", "threaded"])
def passes(request, monkeypatch):
    """Run the per-particle passes in both their compiled versions."""
    if request.param == "threaded":
        monkeypatch.setattr(ik, "PARALLEL_PARTICLES", 0)
    return request.param


def test_kick_drift_and_kick_match_oracle(passes):
    pos, vel, omega, force, torque, mass, inertia, flags = state()
    dt, g = 1e-3, np.array([0.0, 0.0, -9.81])
    ref = [a.copy() for a in (pos, vel, omega)]
    for i in range(len(mass)):
        if flags[i] & 3:
            continue
        ref[1][i] += 0.5 * dt * force[i] / mass[i]
        ref[2][i] += 0.5 * dt * torque[i] / inertia[i]
        ref[0][i] += dt * ref[1][i]
    ik.kick_drift(len(mass), dt, pos, vel, omega, force, torque, 1 / mass, 1 / inertia, flags)
    for a, b in zip((pos, vel, omega), ref, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-14, atol=0)
    out = np.zeros(6)
    ik.kick(len(mass), dt, pos, vel, omega, force, torque, mass, inertia, 1 / mass,
            1 / inertia, flags, g, out)
    for i in range(len(mass)):
        if not flags[i] & 3:
            ref[1][i] += 0.5 * dt * force[i] / mass[i]
            ref[2][i] += 0.5 * dt * torque[i] / inertia[i]
    np.testing.assert_allclose(vel, ref[1], rtol=1e-14)
    # rigid-body members (flag 2) are the bodies' kick's to count
    free = (flags & 2) == 0
    assert 0 < free.sum() < len(mass)
    ke_t = 0.5 * np.sum((mass * (ref[1] ** 2).sum(axis=1))[free])
    ke_r = 0.5 * np.sum((inertia * (ref[2] ** 2).sum(axis=1))[free])
    pe = -np.sum((mass * (ref[0] @ g))[free])
    vmax = np.sqrt((ref[1][free] ** 2).sum(1).max())
    np.testing.assert_allclose(out[:4], [ke_t, ke_r, pe, vmax], rtol=1e-12)
    assert out[5] == 0
    vel[np.flatnonzero(free)[0], 1] = np.nan
    ik.kick(len(mass), 0.0, pos, vel, omega, force, torque, mass, inertia, 1 / mass,
            1 / inertia, flags, g, out)
    assert out[5] == 1


def test_kick_sums_the_contacts_power_as_the_oracle(passes):
    """The closing kick's sum for the energy balance: (F - weight) . v + T . w at the
    full-step velocities over the particles it kicks or holds (frozen ones have no
    weight; rigid-body members are the bodies' kick's), and the same sum of the
    standalone kernels (forces as they are; forces kept, with a periodic ghost moving as
    its original). 1e-12: one sum of some hundred terms of either sign in two orders."""
    from granflow.engine import contact_energy_kernels as cek

    pos, vel, omega, force, torque, mass, inertia, flags = state()
    n, dt, g = len(mass), 1e-3, np.array([0.0, 0.0, -9.81])
    power = np.zeros(1)
    ik.kick(n, dt, pos, vel, omega, force, torque, mass, inertia, 1 / mass, 1 / inertia,
            flags, g, np.zeros(6), power)
    weight = np.where(flags & 1, 0.0, mass)[:, None] * g
    each = ((force - weight) * vel).sum(axis=1) + (torque * omega).sum(axis=1)
    free = (flags & 2) == 0
    scale = np.abs(each).sum()
    assert abs(power[0] - each[free].sum()) < 1e-12 * scale
    whole = cek.contact_force_power(n, force, torque, mass, g, flags, vel, omega)
    assert abs(whole - each.sum()) < 1e-12 * scale
    # kept forces: the rows less their weight, one more row a ghost of particle 3
    kept_force, kept_torque = np.zeros((n + 1, 3)), np.zeros((n + 1, 3))
    rows_force = np.vstack([force, [[1.0, 2.0, 3.0]]])
    rows_torque = np.vstack([torque, [[0.5, -0.5, 0.25]]])
    cek.keep_contact_forces(n, n + 1, rows_force, rows_torque, mass, g, flags, kept_force,
                            kept_torque)
    np.testing.assert_array_equal(kept_force[:n], force - weight)
    np.testing.assert_array_equal(kept_force[n], [1.0, 2.0, 3.0])  # a ghost: no weight
    ghost = np.dot([1.0, 2.0, 3.0], vel[3]) + np.dot([0.5, -0.5, 0.25], omega[3])
    got = cek.kept_force_power(n, n + 1, kept_force, kept_torque, mass, flags, vel, omega,
                               np.array([3]))
    assert abs(got - (each.sum() + ghost)) < 1e-12 * scale


def test_reset_forces_gives_weight_except_to_frozen(passes):
    pos, vel, omega, force, torque, mass, inertia, flags = state()
    g = np.array([0.0, -1.0, -9.81])
    ik.reset_forces(len(mass), force, torque, mass, g, flags)
    expected = np.where((flags & 1)[:, None] == 1, 0.0, mass[:, None] * g)
    np.testing.assert_array_equal(force, expected)
    assert not torque.any()


def test_fused_kick_drift_reset_equals_the_three_passes(passes):
    """kick_drift_reset == kick_drift, reset_forces and the displacement check, bit for bit
    (the same operations on each particle)."""
    pos, vel, omega, force, torque, mass, inertia, flags = state()
    dt, g = 1e-3, np.array([0.0, -1.0, -9.81])
    at_build = pos + RNG.normal(scale=1e-3, size=pos.shape)
    ref = [a.copy() for a in (pos, vel, omega, force, torque)]
    n = len(mass)
    ik.kick_drift(n, dt, *ref, 1 / mass, 1 / inertia, flags)
    ik.reset_forces(n, ref[3], ref[4], mass, g, flags)
    ref_d2 = float(((ref[0] - at_build) ** 2).sum(axis=1).max())
    d2 = ik.kick_drift_reset(n, dt, pos, vel, omega, force, torque, 1 / mass, 1 / inertia,
                             flags, mass, g, at_build)
    for a, b in zip((pos, vel, omega, force, torque), ref, strict=True):
        np.testing.assert_array_equal(a, b)
    assert d2 == ref_d2


def test_kick_drift_keeps_the_velocities_before_its_half_kick(passes):
    """With ``keep`` (the fused energy ledger's rows), the fused kick-drift-reset pass
    writes every particle's half kick h F/m, h T/I (zeros for a particle it does not
    kick: frozen, or a rigid body's member), the plain kick-drift pass (with rigid bodies,
    whose drift comes after it) every particle's v and w before the half kick; both
    otherwise change nothing: bit for bit the results without it."""
    pos, vel, omega, force, torque, mass, inertia, flags = state()
    dt, g = 1e-3, np.array([0.0, -1.0, -9.81])
    n = len(mass)
    h = 0.5 * dt
    kicked = (flags & 3) == 0
    assert 0 < kicked.sum() < n
    half_kicks = np.where(kicked[:, None], np.hstack([(h * (1 / mass))[:, None] * force,
                                                      (h * (1 / inertia))[:, None] * torque]),
                          0.0)
    for fused_reset in (False, True):
        expected_keep = half_kicks if fused_reset else np.hstack([vel, omega])
        plain = [a.copy() for a in (pos, vel, omega, force, torque)]
        kept = [a.copy() for a in (pos, vel, omega, force, torque)]
        keep = np.full((n + 3, 6), -1.0)  # rows beyond n (ghosts) left alone
        if fused_reset:
            d2 = ik.kick_drift_reset(n, dt, *plain, 1 / mass, 1 / inertia, flags, mass, g,
                                     pos)
            assert ik.kick_drift_reset(n, dt, *kept, 1 / mass, 1 / inertia, flags, mass, g,
                                       pos, keep) == d2
        else:
            ik.kick_drift(n, dt, *plain, 1 / mass, 1 / inertia, flags)
            ik.kick_drift(n, dt, *kept, 1 / mass, 1 / inertia, flags, keep)
        for a, b in zip(kept, plain, strict=True):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(keep[:n], expected_keep)
        assert (keep[n:] == -1.0).all()


def test_kick_flags_an_infinite_position_with_zero_gravity(passes):
    """The non-finite check reads the energy sums: an infinite coordinate along which
    gravity is zero must still show (0 x inf is NaN)."""
    pos, vel, omega, force, torque, mass, inertia, flags = state()
    out = np.zeros(6)
    # a particle the sums include (a rigid body's member, flag 2, is the bodies' kick's
    # to check; which particles are members depends on the generator's state so far)
    k = int(np.flatnonzero((flags & 2) == 0)[0])
    pos[k, 0] = np.inf
    ik.kick(len(mass), 0.0, pos, vel, omega, force, torque, mass, inertia, 1 / mass,
            1 / inertia, flags, np.array([0.0, 0.0, -9.81]), out)
    assert out[5] == 1
    pos[k, 0] = 0.0
    ik.kick(len(mass), 0.0, pos, vel, omega, force, torque, mass, inertia, 1 / mass,
            1 / inertia, flags, np.zeros(3), out)
    assert out[5] == 0


@pytest.mark.parametrize("ordered", [False, True], ids=["shuffled", "sorted"])
def test_wall_history_carry_matches_dict_oracle(ordered):
    """Both paths of carry: merge walk (keys in order, the usual case) and binary search."""
    contacts = WallContacts(32)
    contacts.count = 20

    def unique_contacts():  # a step never lists one particle-primitive pair twice
        keys = RNG.choice(50, 20, replace=False)
        if ordered:
            keys = np.sort(keys)
        contacts.particle[:20] = keys // 5
        contacts.primitive[:20] = keys % 5

    unique_contacts()
    ids = np.arange(100, 110)
    h = wh.WallHistory(3)
    old = {}
    hist = h.begin(contacts, ids, 5)
    assert not hist[:20].any()
    hist[:20] = RNG.normal(size=(20, 3))
    fn = np.where(RNG.random(32) < 0.7, 1.0, 0.0)
    for k in range(20):
        if fn[k] > 0:
            old[(ids[contacts.particle[k]], contacts.primitive[k])] = hist[k].copy()
    h.end(20, fn)
    unique_contacts()  # a new set of contacts, some of them kept
    hist = h.begin(contacts, ids, 5)
    for k in range(20):
        key = (ids[contacts.particle[k]], contacts.primitive[k])
        np.testing.assert_array_equal(hist[k], old.get(key, np.zeros(3)))


def test_chunked_pairs_match_one_thread():
    """Splitting rows over threads with private buffers sums to the same forces."""
    n = 300
    row_start = np.zeros(n + 1, np.int64)
    row_start[1:] = np.cumsum(RNG.integers(0, 9, n))
    col = RNG.integers(0, n, row_start[-1])
    weights = RNG.normal(size=len(col))

    def kernel(row_start, col, w, force, torque, stats):
        for i in range(len(row_start) - 1):
            for k in range(row_start[i], row_start[i + 1]):
                force[i, 0] += w[k]
                force[col[k], 1] -= w[k]
                torque[col[k], 2] += 2 * w[k]
        stats[0] = row_start[-1] - row_start[0]

    ref_f, ref_t, ref_s = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(4)
    kernel(row_start, col, weights, ref_f, ref_t, ref_s)
    chunks = parallel.ChunkedPairs(3)
    for share in (1 / 3, 0.1, 0.0):
        starts = parallel.chunk_row_starts(row_start, 3, share)
        assert sum(s[-1] - s[0] for s in starts) == len(col)  # every pair in one chunk
        assert abs((starts[0][-1] - starts[0][0]) - share * len(col)) <= 8  # one row
    extra = RNG.normal(size=n)

    def caller_work():  # e.g. wall contacts, run beside the other chunks
        f[:, 2] += extra

    old = parallel.SERIAL_BELOW_PAIRS
    parallel.SERIAL_BELOW_PAIRS = 0
    try:
        for cost in (0.0, 0.5 * len(col), 2.0 * len(col)):
            f, t, s = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(4)
            chunks.run_pairs(kernel, 1, n, row_start, col, (weights,), (s,), f, t, s,
                             caller_work=caller_work, caller_cost=cost)
            np.testing.assert_allclose(f[:, :2], ref_f[:, :2], rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(f[:, 2], ref_f[:, 2] + extra, rtol=1e-12,
                                       atol=1e-12)
            np.testing.assert_allclose(t, ref_t, rtol=1e-12, atol=1e-12)
            assert s[0] == len(col)
    finally:
        parallel.SERIAL_BELOW_PAIRS = old


def test_periodic_wrap_and_ghosts_match_oracle():
    n = 200
    pos = RNG.uniform(-0.05, 0.15, (n, 3))
    image = np.zeros((n, 3), np.int32)
    axes = np.array([0, 2])
    lower = np.array([0.0, 0.0])
    length = np.array([0.1, 0.1])
    ref = pos.copy()
    ref_image = np.zeros((n, 3), np.int32)
    for a, ax in enumerate(axes):
        k = np.floor((ref[:, ax] - lower[a]) / length[a]).astype(int)
        ref[:, ax] -= k * length[a]
        ref_image[:, ax] += k
    pk.wrap(n, pos, image, axes, lower, length)
    np.testing.assert_allclose(pos, ref, atol=1e-15)
    np.testing.assert_array_equal(image, ref_image)
    reach = 0.01
    g = pk.count_ghosts(n, pos, axes, lower, length, reach)
    origin = np.zeros(g, np.int64)
    shift = np.zeros((g, 3), np.int64)
    assert pk.make_ghosts(n, pos, axes, lower, length, reach, origin, shift) == g
    expected = set()
    for i in range(n):
        options = []
        for a, ax in enumerate(axes):
            x = pos[i, ax]
            options.append([0] + ([1] if x - lower[a] < reach else
                                  [-1] if lower[a] + length[a] - x < reach else []))
        for sx in options[0]:
            for sz in options[1]:
                if sx or sz:
                    expected.add((i, sx, 0, sz))
    assert {(int(o), *map(int, s)) for o, s in zip(origin, shift, strict=True)} == expected


@pytest.mark.parametrize("width", [0, 2, 3, 5])
def test_touching_pairs_matches_oracle(width):
    """The touching-pair pass (unsigned indices, branch-free compaction) against plain
    Python, for the unrolled history width 3 and the general loop: the touching pairs in
    row order, history kept on them and cleared elsewhere, fn/kn cleared everywhere, and
    coincident centres counted as apart."""
    rng = np.random.default_rng(width)
    n = 40
    pos = rng.uniform(0.0, 0.04, (n, 3))
    pos[7] = pos[3]  # coincident centres: no normal, not touching
    radius = rng.uniform(0.004, 0.008, n)
    rows = [sorted(rng.choice(n, rng.integers(0, 8), replace=False)) for _ in range(n)]
    rows[3].append(7)
    row_start = np.zeros(n + 1, np.int64)
    row_start[1:] = np.cumsum([len(r) for r in rows])
    col = np.array([j for r in rows for j in r], np.int64)
    m = len(col)
    hist = rng.normal(size=(m, width))
    fn, kn = rng.normal(size=m), rng.normal(size=m)
    expected_hist = hist.copy()
    expected = []
    for i in range(n):
        for k in range(row_start[i], row_start[i + 1]):
            d2 = float(((pos[i] - pos[col[k]]) ** 2).sum())
            if 0.0 < d2 < (radius[i] + radius[col[k]]) ** 2:
                expected.append((k, i))
            else:
                expected_hist[k] = 0.0
    touch_k, touch_i, _, _ = cb.scratch(row_start)
    count = cb.touching_pairs(row_start, col, pos, radius, hist, fn, kn, touch_k, touch_i)
    assert 5 < count < m - 5, "both kinds of pair exercised"
    assert list(zip(touch_k[:count], touch_i[:count], strict=True)) == expected
    np.testing.assert_array_equal(hist, expected_hist)
    assert not fn.any() and not kn.any()


@pytest.mark.parametrize("width", [0, 2, 3])
@pytest.mark.parametrize("first_row", [0, 37])
def test_walk_batch_matches_oracle(width, first_row):
    """The batched walk of the skeleton's pair kernel against plain Python: batch after
    batch of at most BATCH touching pairs in row order (a batch may end inside a row),
    each pair's centre distance vector, radii and history in the scratch, every passed
    pair's history, fn and kn cleared; also from a chunk's row_start (the rows before
    ``first_row`` empty, the first pair not 0). Bit-for-bit: the same values copied."""
    rng = np.random.default_rng(100 + width + first_row)
    n = 160
    pos = rng.uniform(0.0, 0.02, (n, 3))  # about half the listed pairs touch
    pos[7] = pos[3]  # coincident centres: no normal, not touching
    radius = rng.uniform(0.004, 0.008, n)
    rows = [sorted(rng.choice(n, rng.integers(0, 8), replace=False)) for _ in range(n)]
    rows[3].append(7)
    full = np.zeros(n + 1, np.int64)
    full[1:] = np.cumsum([len(r) for r in rows])
    row_start = np.maximum(full, full[first_row])  # a chunk: rows before first_row empty
    col = np.array([j for r in rows for j in r], np.int64)
    m = len(col)
    hist = rng.normal(size=(m, width))
    old_hist = hist.copy()
    fn, kn = rng.normal(size=m), rng.normal(size=m)
    expected = []
    for i in range(n):
        for k in range(row_start[i], row_start[i + 1]):
            d = pos[i] - pos[col[k]]
            d2 = float((d**2).sum())
            if 0.0 < d2 < (radius[i] + radius[col[k]]) ** 2:
                expected.append((k, i, *d, radius[i], radius[col[k]], *old_hist[k]))
    touch_k, touch_i, a, _ = cb.batch_scratch()
    s = cb.BATCH
    got, sizes = [], []
    row, pair = 0, row_start[0]
    while True:
        row, pair, count = cb.walk_batch(row, pair, row_start, col, pos, radius, hist, fn,
                                         kn, touch_k, touch_i, a)
        sizes.append(count)
        for b in range(count):
            got.append((int(touch_k[b]), int(touch_i[b]),
                        *(a[(cb.DX + c) * s + b] for c in range(3)), a[cb.RI * s + b],
                        a[cb.RJ * s + b], *(a[(cb.H0 + c) * s + b] for c in range(width))))
        if count < s:
            break
    assert 2 * s < len(expected) < m - s, "several batches, both kinds of pair"
    assert sizes[:-1] == [s] * (len(sizes) - 1) and sizes[-1] < s
    assert got == expected
    passed = slice(row_start[0], row_start[n])
    assert not hist[passed].any() and not fn[passed].any() and not kn[passed].any()
    np.testing.assert_array_equal(hist[: row_start[0]], old_hist[: row_start[0]])


@pytest.mark.parametrize("width", [0, 1, 3, 5])
def test_carry_history_matches_oracle(width):
    """The rebuild's carry-over against plain Python: a pair continued in the same order
    copies its history, one found from the other particle multiplies column c by
    swap[c] (-1 negate, +1 keep, 0 reset to exactly +0.0, even from inf or NaN), a new
    pair starts from zero. Bit-for-bit: a negated column is -1.0 * old, what the single
    sign of the all-negate carry-over gave."""
    rng = np.random.default_rng(40 + width)
    m_old, m = 50, 70
    old = rng.normal(size=(m_old, width))
    if width:
        old[3, 0] = np.inf
        old[4, -1] = np.nan
        old[5, 0] = 0.0
    src = rng.integers(-1, m_old, m)
    src[:6] = [3, 4, 5, 3, 4, 5]
    sign = np.where(rng.random(m) < 0.5, -1.0, 1.0)
    sign[:6] = [-1.0, -1.0, -1.0, 1.0, 1.0, 1.0]
    swap = rng.choice([-1.0, 1.0, 0.0], width)
    if width >= 3:
        swap[:3] = [-1.0, 1.0, 0.0]  # every transform present
    new = np.full((m, width), 7.0)
    nk.carry_history(src, sign, swap, old, new)
    for k in range(m):
        for c in range(width):
            if src[k] < 0:
                want = 0.0
            elif sign[k] > 0:
                want = old[src[k], c]
            elif swap[c] == 0.0:
                want = 0.0
            else:
                want = swap[c] * old[src[k], c]
            got = new[k, c]
            assert (got == want or (np.isnan(got) and np.isnan(want))), (k, c, got, want)
            assert np.signbit(got) == np.signbit(want), (k, c, got, want)
    # all negate: exactly the former single-sign carry-over
    negate = np.full(width, -1.0)
    nk.carry_history(src, sign, negate, old, new)
    former = np.where((src >= 0)[:, None], sign[:, None] * old[np.maximum(src, 0)], 0.0)
    assert np.array_equal(new, former, equal_nan=True)
    assert np.array_equal(np.signbit(new), np.signbit(former))


def test_wall_candidates_are_the_distinct_particles_in_any_order():
    """A wall's candidates: its contacts' distinct particle indices ascending, as
    np.unique gives them, whether the wall wrote its contacts in particle order (the
    built-in walls: repeats dropped) or not (sorted)."""
    from granflow.engine.forces import _distinct

    ordered = np.sort(RNG.integers(0, 300, 400)).astype(np.int64)
    shuffled = RNG.permutation(ordered)
    for particles in (ordered, shuffled, ordered[:1], ordered[:0]):
        np.testing.assert_array_equal(_distinct(particles), np.unique(particles))


def test_wall_candidate_gather_and_index_map_match_numpy():
    """The wall stage's candidate gather equals numpy's row indexing, and the map back
    to particle indices equals cand[...] (exact: copies and integer indexing)."""
    from granflow.engine import wall_kernels as wk

    pos = RNG.normal(size=(50, 3))
    radius = RNG.uniform(0.1, 0.2, 50)
    cand = np.sort(RNG.choice(50, 17, replace=False)).astype(np.int64)
    out_pos, out_radius = np.empty((17, 3)), np.empty(17)
    wk.gather_candidates(cand, pos, radius, out_pos, out_radius)
    np.testing.assert_array_equal(out_pos, pos[cand])
    np.testing.assert_array_equal(out_radius, radius[cand])
    particle = np.array([7, 3, 0, 16, 5, 9], dtype=np.int64)  # 2 earlier contacts first
    expected = particle.copy()
    expected[2:5] = cand[particle[2:5]]
    wk.to_particle_index(particle, 2, 5, cand)
    np.testing.assert_array_equal(particle, expected)
