"""Batched pair loops for contact-law kernels: find the touching pairs, then evaluate the
law on short batches that the compiler turns into SIMD code.

A neighbour list holds about twice as many pairs as touch (the skin), and whether a pair
touches is close to a coin toss, so a loop that tests and computes in one pass pays a
branch misprediction on most pairs and cannot use vector instructions. Splitting it
measured 1.5x faster on the dense P1 bed (19,360 spheres, 82,000 listed pairs, 47,000
touching; one core): 2.8 ms -> 1.9 ms per call of the Hertz-Mindlin kernel, and unsigned
indices (below) took it to 1.6 ms, of which finding the touching pairs takes 0.31,
gathering 0.37, the vector loop 0.46 and adding the forces to the particles 0.39.

1. :func:`touching_pairs` walks the neighbour rows once, writes the indices of touching
   pairs into a compact list without branching, sets ``fn_out``/``kn_out`` to zero and
   zeroes the history of every pair that does not touch (multiplying by 0 or 1, again
   without a branch).
2. For each batch of up to :data:`BATCH` touching pairs, :func:`gather` copies what the
   law needs into a structure-of-arrays scratch ``a`` (``a[FIELD * BATCH + b]``), the
   law's batch function computes the forces of the batch from ``a`` into ``o`` in a loop
   with no calls and no stores but to ``o`` (so it vectorises: branches must be written
   as conditional expressions and the kernel compiled with ``error_model="numpy"``), and
   :func:`scatter` adds them to the particles and stores history, ``fn_out``, ``kn_out``
   and the deepest contact.

A law's pair kernel is then (``law_batch(n, a, o, dt)`` being its batch function,
compiled ``inline="always"``; a batch function passed as an argument instead would keep
the kernel out of numba's cache)::

    touch_k, touch_i, a, o = scratch(row_start)
    n_touch = touching_pairs(row_start, col, pos, radius, hist, fn_out, kn_out,
                             touch_k, touch_i)
    deepest = (0.0, -1, -1)
    for first in range(0, n_touch, BATCH):
        n_batch = min(BATCH, n_touch - first)
        gather(first, n_batch, touch_k, touch_i, col, pos, vel, omega, radius, mass,
               material, params, hist, a)
        law_batch(n_batch, a, o, dt)
        deepest = scatter(first, n_batch, touch_k, touch_i, col, o, hist, fn_out,
                          kn_out, force, torque, deepest)
    write_stats(stats, n_touch, deepest)

Forces equal those of a one-pass loop to rounding (the same operations; each particle's
contributions are summed in the same order).
"""

from __future__ import annotations

import math

import numba
import numpy as np

#: touching pairs per batch: long enough for the vector loop to amortise its set-up,
#: short enough that the scratch (about 40 x 64 doubles) stays in the L1 cache
BATCH = 64

# ---- inputs gathered for each touching pair (rows of the scratch ``a``)
#: centre distance vector x_i - x_j
DX, DY, DZ = 0, 1, 2
#: translational velocity difference v_i - v_j
VX, VY, VZ = 3, 4, 5
#: angular velocities of i and of j
WIX, WIY, WIZ, WJX, WJY, WJZ = 6, 7, 8, 9, 10, 11
#: radii and contact masses of i and j
RI, RJ, MI, MJ = 12, 13, 14, 15
#: first history slot (HISTORY_SLOTS values follow)
H0 = 16
HISTORY_SLOTS = 3
#: first material-pair parameter (PARAMETER_SLOTS values follow)
P0 = H0 + HISTORY_SLOTS
PARAMETER_SLOTS = 8
N_INPUTS = P0 + PARAMETER_SLOTS

# ---- results of each touching pair (rows of the scratch ``o``)
#: force on i (j receives minus this)
FX, FY, FZ = 0, 1, 2
#: torques on i and on j
TIX, TIY, TIZ, TJX, TJY, TJZ = 3, 4, 5, 6, 7, 8
#: normal force magnitude, normal tangent stiffness, overlap / smaller radius
FN, KN, DEPTH = 9, 10, 11
#: first updated history slot
OH0 = 12
N_OUTPUTS = OH0 + HISTORY_SLOTS


@numba.njit(inline="always", error_model="numpy")
def pair_geometry(a, b):
    """Contact frame and relative surface velocity of pair ``b`` of a batch.

    Returns the unit normal (from j to i), the overlap, the lever arms of i and j
    (centre to the middle of the overlap), the velocity of i's surface relative to j's
    at the contact point, the effective radius and the effective mass.
    """
    k = BATCH
    dx = a[DX * k + b]
    dy = a[DY * k + b]
    dz = a[DZ * k + b]
    ri = a[RI * k + b]
    rj = a[RJ * k + b]
    d = math.sqrt(dx * dx + dy * dy + dz * dz)
    rsum = ri + rj
    delta = rsum - d
    inv_d = 1.0 / d
    nx = dx * inv_d
    ny = dy * inv_d
    nz = dz * inv_d
    ai = ri - 0.5 * delta
    aj = rj - 0.5 * delta
    wx = ai * a[WIX * k + b] + aj * a[WJX * k + b]
    wy = ai * a[WIY * k + b] + aj * a[WJY * k + b]
    wz = ai * a[WIZ * k + b] + aj * a[WJZ * k + b]
    vx = a[VX * k + b] - (wy * nz - wz * ny)
    vy = a[VY * k + b] - (wz * nx - wx * nz)
    vz = a[VZ * k + b] - (wx * ny - wy * nx)
    mi = a[MI * k + b]
    mj = a[MJ * k + b]
    radius_eff = ri * rj / rsum
    mass_eff = mi * mj / (mi + mj)
    return nx, ny, nz, delta, ai, aj, vx, vy, vz, radius_eff, mass_eff


@numba.njit(inline="always", error_model="numpy")
def store_result(o, b, nx, ny, nz, delta, ai, aj, fn, kn, ftx, fty, ftz, depth):
    """Force and torques of a central normal force ``fn`` plus a tangential force ``ft``
    at the contact point (both torques are -a (n x Ft))."""
    k = BATCH
    o[FX * k + b] = fn * nx + ftx
    o[FY * k + b] = fn * ny + fty
    o[FZ * k + b] = fn * nz + ftz
    cx = ny * ftz - nz * fty
    cy = nz * ftx - nx * ftz
    cz = nx * fty - ny * ftx
    o[TIX * k + b] = -ai * cx
    o[TIY * k + b] = -ai * cy
    o[TIZ * k + b] = -ai * cz
    o[TJX * k + b] = -aj * cx
    o[TJY * k + b] = -aj * cy
    o[TJZ * k + b] = -aj * cz
    o[FN * k + b] = fn
    o[KN * k + b] = kn
    o[DEPTH * k + b] = depth


# Unsigned indices. numba lets a negative index count from the end of an array, so every
# access through a signed index it cannot prove non-negative (one loaded from memory, such
# as a partner j or a row start, or a running count) pays a test and a select. Indices
# that are np.uint64 skip it: measured 18 % off the Hertz-Mindlin pair kernel on the
# dense P1 bed, with bit-identical forces. numba types uint64 + int64 as float64, so
# every term of an unsigned index expression is unsigned: the row offsets below, ``_S``,
# and loop counters converted with ``_u``.
_u = np.uint64
_S = _u(BATCH)
_DX, _VX, _WIX, _WJX = _u(DX * BATCH), _u(VX * BATCH), _u(WIX * BATCH), _u(WJX * BATCH)
_RI, _RJ, _MI, _MJ = _u(RI * BATCH), _u(RJ * BATCH), _u(MI * BATCH), _u(MJ * BATCH)
_H0, _P0 = _u(H0 * BATCH), _u(P0 * BATCH)
_FX, _TIX, _TJX = _u(FX * BATCH), _u(TIX * BATCH), _u(TJX * BATCH)
_FN, _KN, _DEPTH, _OH0 = _u(FN * BATCH), _u(KN * BATCH), _u(DEPTH * BATCH), _u(OH0 * BATCH)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def touching_pairs(row_start, col, pos, radius, hist, fn_out, kn_out, touch_k, touch_i):
    """Indices (pair, row) of the touching pairs of ``row_start``'s rows; returns how many.

    Clears ``fn_out``/``kn_out`` and the history of every pair that does not touch.
    Coincident centres (d = 0) have no normal and count as not touching.
    """
    n_rows = row_start.shape[0] - 1
    width = hist.shape[1]
    count = _u(0)
    for row in range(n_rows):
        i = _u(row)
        xi = pos[i, 0]
        yi = pos[i, 1]
        zi = pos[i, 2]
        ri = radius[i]
        for pair in range(row_start[i], row_start[i + _u(1)]):
            k = _u(pair)
            j = _u(col[k])
            dx = xi - pos[j, 0]
            dy = yi - pos[j, 1]
            dz = zi - pos[j, 2]
            d2 = dx * dx + dy * dy + dz * dz
            rsum = ri + radius[j]
            touches = (d2 < rsum * rsum) & (d2 > 0.0)
            keep = 1.0 if touches else 0.0
            if width == 3:  # the common tangential spring, unrolled
                hist[k, 0] *= keep
                hist[k, 1] *= keep
                hist[k, 2] *= keep
            else:
                for c in range(width):
                    hist[k, _u(c)] *= keep
            fn_out[k] = 0.0
            kn_out[k] = 0.0
            # always written, kept only when the count advances: no branch
            touch_k[count] = pair
            touch_i[count] = row
            count += _u(touches)
    return np.int64(count)


@numba.njit(inline="always", error_model="numpy")
def _slot_indices(first, slot, touch_k, touch_i, col):
    """Batch slot b, pair k, row i and partner j of touching pair ``first + slot``, all
    unsigned."""
    k = _u(touch_k[first + slot])
    return _u(slot), k, _u(touch_i[first + slot]), _u(col[k])


@numba.njit(inline="always", error_model="numpy")
def gather(first, n_batch, touch_k, touch_i, col, pos, vel, omega, radius, mass, material,
           params, hist, a):
    n_par = params.shape[2]
    width = hist.shape[1]
    single = params.shape[0] == 1
    for slot in range(n_batch):
        b, k, i, j = _slot_indices(first, slot, touch_k, touch_i, col)
        for c in range(3):
            uc = _u(c)
            row = uc * _S + b
            a[_DX + row] = pos[i, uc] - pos[j, uc]
            a[_VX + row] = vel[i, uc] - vel[j, uc]
            a[_WIX + row] = omega[i, uc]
            a[_WJX + row] = omega[j, uc]
        a[_RI + b] = radius[i]
        a[_RJ + b] = radius[j]
        a[_MI + b] = mass[i]
        a[_MJ + b] = mass[j]
        for c in range(width):
            a[_H0 + _u(c) * _S + b] = hist[k, _u(c)]
        if not single:
            ma = _u(material[i])
            mb = _u(material[j])
            for c in range(n_par):
                a[_P0 + _u(c) * _S + b] = params[ma, mb, _u(c)]
    if single:  # one material: the same parameters for the whole batch
        for c in range(n_par):
            value = params[0, 0, c]
            row = _P0 + _u(c) * _S
            for slot in range(n_batch):
                a[row + _u(slot)] = value


@numba.njit(inline="always", error_model="numpy")
def scatter(first, n_batch, touch_k, touch_i, col, o, hist, fn_out, kn_out, force, torque,
            deepest):
    """Add the batch's forces and torques; returns the deepest contact so far."""
    width = hist.shape[1]
    depth, di, dj = deepest
    for slot in range(n_batch):
        b, k, i, j = _slot_indices(first, slot, touch_k, touch_i, col)
        for c in range(3):
            uc = _u(c)
            row = uc * _S + b
            f = o[_FX + row]
            force[i, uc] += f
            force[j, uc] -= f
            torque[i, uc] += o[_TIX + row]
            torque[j, uc] += o[_TJX + row]
        for c in range(width):
            hist[k, _u(c)] = o[_OH0 + _u(c) * _S + b]
        fn_out[k] = o[_FN + b]
        kn_out[k] = o[_KN + b]
        r = o[_DEPTH + b]
        if r > depth:
            depth = r
            di = np.int64(i)
            dj = np.int64(j)
    return depth, di, dj


# ---- particle-wall contacts: a law's wall kernel is, per contact k (``law_force`` its
# per-contact force function)::
#
#     for k in range(n_wc):
#         if wc_overlap[k] <= 0.0:
#             clear_wall_contact(k, wc_hist, wc_fn, wc_kn)
#             continue
#         i, delta, nx, ny, nz, ai, vx, vy, vz = wall_geometry(k, wc_particle, wc_normal,
#                                                    wc_overlap, wc_wall_vel, vel, omega, radius)
#         fn, kn, ftx, fty, ftz, hx, hy, hz = law_force(...)
#         deepest = add_wall_contact(k, i, wc_wall[k], delta, nx, ny, nz, ai, fn, kn, ftx,
#                                    fty, ftz, hx, hy, hz, radius, wc_hist, wc_fn, wc_kn,
#                                    force, torque, wall_force, deepest)
#         touching += 1
#     write_stats(stats, touching, deepest)
#
# Wall contacts are few (a few percent of the pairs), so these are plain scalar loops.


@numba.njit(inline="always", error_model="numpy")
def clear_wall_contact(k, wc_hist, wc_fn, wc_kn):
    """A listed wall contact that does not touch: no force, no history."""
    for c in range(wc_hist.shape[1]):
        wc_hist[k, c] = 0.0
    wc_fn[k] = 0.0
    wc_kn[k] = 0.0


@numba.njit(inline="always", error_model="numpy")
def wall_geometry(k, wc_particle, wc_normal, wc_overlap, wc_wall_vel, vel, omega, radius):
    """Particle, overlap, unit normal (wall to particle), lever arm (centre to the middle
    of the overlap) and the velocity of the particle's surface relative to the wall at the
    contact point, of wall contact k."""
    i = wc_particle[k]
    delta = wc_overlap[k]
    nx = wc_normal[k, 0]
    ny = wc_normal[k, 1]
    nz = wc_normal[k, 2]
    ai = radius[i] - 0.5 * delta
    vx = vel[i, 0] - ai * (omega[i, 1] * nz - omega[i, 2] * ny) - wc_wall_vel[k, 0]
    vy = vel[i, 1] - ai * (omega[i, 2] * nx - omega[i, 0] * nz) - wc_wall_vel[k, 1]
    vz = vel[i, 2] - ai * (omega[i, 0] * ny - omega[i, 1] * nx) - wc_wall_vel[k, 2]
    return i, delta, nx, ny, nz, ai, vx, vy, vz


@numba.njit(inline="always", error_model="numpy")
def add_wall_contact(k, i, w, delta, nx, ny, nz, ai, fn, kn, ftx, fty, ftz, hx, hy, hz,
                     radius, wc_hist, wc_fn, wc_kn, force, torque, wall_force, deepest):
    """Store the updated spring (three history slots), fn and kn of wall contact k, add
    the force ``fn n + Ft`` and the torque ``-a (n x Ft)`` to particle i and minus the
    force to wall w; returns the deepest contact so far (overlap / radius, i, -1 - w)."""
    wc_hist[k, 0] = hx
    wc_hist[k, 1] = hy
    wc_hist[k, 2] = hz
    fx = fn * nx + ftx
    fy = fn * ny + fty
    fz = fn * nz + ftz
    force[i, 0] += fx
    force[i, 1] += fy
    force[i, 2] += fz
    wall_force[w, 0] -= fx
    wall_force[w, 1] -= fy
    wall_force[w, 2] -= fz
    torque[i, 0] -= ai * (ny * ftz - nz * fty)
    torque[i, 1] -= ai * (nz * ftx - nx * ftz)
    torque[i, 2] -= ai * (nx * fty - ny * ftx)
    wc_fn[k] = fn
    wc_kn[k] = kn
    ratio = delta / radius[i]
    if ratio > deepest[0]:
        return ratio, np.int64(i), np.int64(-1 - w)
    return deepest


@numba.njit(cache=True, nogil=True, error_model="numpy")
def scratch(row_start):
    """Touching-pair index lists for ``row_start``'s pairs and the batch scratch a, o."""
    n_rows = row_start.shape[0] - 1
    span = row_start[n_rows] - row_start[0]  # int32: a chunk holds < 2**31 pairs
    return (np.empty(span + 1, np.int32), np.empty(span + 1, np.int32),
            np.empty(N_INPUTS * BATCH), np.empty(N_OUTPUTS * BATCH))


@numba.njit(cache=True, nogil=True)
def clear_rows(n, buffer):
    """buffer[:n] = 0: a thread's private force buffer, cleared by that thread (from a
    law's threaded kernel, or from Python without holding the GIL)."""
    for i in range(n):
        for c in range(3):
            buffer[i, c] = 0.0


@numba.njit(inline="always", error_model="numpy")
def write_stats(stats, n_touch, deepest):
    stats[0] = n_touch
    stats[1] = deepest[0]
    stats[2] = deepest[1]
    stats[3] = deepest[2]
