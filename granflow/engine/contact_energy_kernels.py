"""Per-contact accuracy and energy terms, summed over the touching contacts (numba).

The orchestration (what is summed when, and what it means) is
:mod:`granflow.engine.accuracy`; these kernels only walk the contacts the force pass
left behind (positions, velocities, the normal force ``fn`` and the shear displacement
``xi`` the contact law stored) and add up, per contact list:

``TOUCHING``   contacts with overlap > 0
``OVERLAP_SUM``, ``OVERLAP_MAX``   overlap / smaller radius (a wall contact: / radius)
``LOADED``     contacts with fn > 0
``AT_LIMIT``   loaded contacts at the Coulomb limit: kt |xi| = mu fn to COULOMB_TOLERANCE
``ELASTIC_NORMAL``   U_n = Kn d^(q+1) / (q + 1)            [J]
``ELASTIC_TANGENTIAL``   U_t = kt |xi|^2 / 2               [J]
``POWER_NORMAL_DAMPING``   (fe - fn) vn                    [W]
``POWER_TANGENTIAL_DAMPING``   ct |vt|^2 (sticking contacts)   [W]
``POWER_TANGENTIAL``   -Ft . vt: the work into the tangential spring, dashpot and slider
               of every loaded contact   [W]
``POWER_WALL_INPUT``   F . v_wall: what a moving wall puts in (wall contacts)   [W]

for a contact law of the spring-dashpot form the built-in laws share (``form[a, b]``, one
row per material pair, see :data:`FORM_FIELDS`)::

    Kn = a_n R*^b_n,  fe = Kn d^q,  Sn = q Kn d^(q-1),  fn = max(fe - c_n sqrt(Sn m*) vn, 0)
    kt = a_t R*^b_t d^(q-1),  Ft = -kt xi - c_t sqrt(kt m*) vt  (sticking),  |Ft| <= mu fn

(Hertz-Mindlin: a_n = 4/3 E*, b_n = 1/2, q = 3/2, a_t = 8 G*, b_t = 1/2; linear
spring-dashpot: a_n = kn, b_n = 0, q = 1, a_t = kt, b_t = 0).

**Which velocities.** The kernels are called after the kick of a step, with the force
pass's results still in place. The law computed the forces F_n of step n with the half
step velocities v_(n-1/2) (``vel_half``, kept from the force pass); velocity Verlet then
does the work sum_n F_n . v_n dt with the full-step velocities v_n = (v_(n-1/2) +
v_(n+1/2)) / 2 (``vel``), exactly: the trapezoidal work 1/2 (F_n + F_(n+1)) . (x_(n+1) -
x_n) summed by parts, what the kinetic energy changes by up to a bounded term. So the power
terms are each force's part times the full-step velocity; that makes the energy balance
close to second order in dt (a power taken with the half-step velocity leaves a first-
order residual). A sliding contact's spring was truncated by the law to ``xi = -Ft / kt``,
so there ``Ft = -kt xi`` exactly; a sticking contact's force is ``-kt xi - ct vt`` with
the half-step ``vt`` the law saw, its damping part dissipated. Without a ledger
(sampling only) both velocity arguments are the same array and only the non-power terms
are used.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from granflow.contact import batch
from granflow.contact.batch import (
    pair_surface_velocity,
    wall_geometry,
    wall_surface_velocity,
)
from granflow.engine.integrate_kernels import power_less_weight, weight_mass

# ---- entries of the sums array ``out`` (one per contact list)
TOUCHING, OVERLAP_SUM, OVERLAP_MAX, LOADED, AT_LIMIT = 0, 1, 2, 3, 4
ELASTIC_NORMAL, ELASTIC_TANGENTIAL = 5, 6
POWER_NORMAL_DAMPING, POWER_TANGENTIAL_DAMPING, POWER_TANGENTIAL, POWER_WALL_INPUT = 7, 8, 9, 10
N_TERMS = 11

#: the spring-dashpot form of a material pair: ``form[a, b, :]``
FORM_FIELDS = ("a_n", "b_n", "q", "a_t", "b_t", "c_n", "c_t", "mu")
N_FORM = len(FORM_FIELDS)

#: a contact is at the Coulomb limit when kt |xi| = mu fn to this (relative): the law
#: truncates the spring to exactly mu fn / kt, and recomputing kt from the positions (the
#: overlap to ~1e-12 relative, kt ~ sqrt(d)) moves the ratio by far less than this. Equal,
#: not "at least": the law sticks while |-kt xi - ct vt| <= mu fn, so a sticking contact
#: whose dashpot opposes its spring can hold kt |xi| above mu fn (taking it as sliding
#: would drop its dashpot's work: a clump bed's residual of 1 % that did not shrink with dt)
COULOMB_TOLERANCE = 1e-6


@numba.njit(inline="always", error_model="numpy")
def at_coulomb_limit(spring, limit):
    """Whether a loaded contact's spring force ``kt |xi|`` equals its Coulomb limit
    ``mu fn`` (both >= 0; either both squared or neither)."""
    return abs(spring - limit) <= COULOMB_TOLERANCE * limit


@numba.njit(inline="always", error_model="numpy")
def _power(x, p):
    """x**p, without the library pow for the exponents the built-in laws use (pow costs
    ten times a square root: measured as most of a dense bed's pass)."""
    if p == 0.0:
        return 1.0
    if p == 0.5:
        return math.sqrt(x)
    if p == 1.0:
        return x
    return x ** p


@numba.njit(inline="always", error_model="numpy")
def _add_contact(out, has_form, form, a, b, delta, depth, nx, ny, nz, vx, vy, vz, hvx, hvy,
                 hvz, R, m, fn, hx, hy, hz):
    """Add one touching contact's terms to ``out`` (``v`` the full-step, ``hv`` the
    half-step relative velocity at the contact point); returns its tangential force on
    particle i, for a wall contact's input power."""
    out[TOUCHING] += 1.0
    out[OVERLAP_SUM] += depth
    if depth > out[OVERLAP_MAX]:
        out[OVERLAP_MAX] = depth
    if fn > 0.0:
        out[LOADED] += 1.0
    if not has_form:
        return 0.0, 0.0, 0.0
    a_n = form[a, b, 0]
    b_n = form[a, b, 1]
    q = form[a, b, 2]
    a_t = form[a, b, 3]
    b_t = form[a, b, 4]
    c_t = form[a, b, 6]
    mu = form[a, b, 7]
    kn = a_n * _power(R, b_n)
    d_q1 = _power(delta, q - 1.0)
    fe = kn * d_q1 * delta
    kt = a_t * _power(R, b_t) * d_q1
    out[ELASTIC_NORMAL] += fe * delta / (q + 1.0)
    h2 = hx * hx + hy * hy + hz * hz
    out[ELASTIC_TANGENTIAL] += 0.5 * kt * h2
    vn = vx * nx + vy * ny + vz * nz
    vtx = vx - vn * nx
    vty = vy - vn * ny
    vtz = vz - vn * nz
    # power into the contact -(fn vn) minus the elastic rate fe d'(t) = -fe vn
    out[POWER_NORMAL_DAMPING] += (fe - fn) * vn
    if fn <= 0.0:  # apart in the normal direction: the law applies no tangential force
        return 0.0, 0.0, 0.0
    if at_coulomb_limit(kt * math.sqrt(h2), mu * fn):
        out[AT_LIMIT] += 1.0
        # truncated spring: Ft = -kt xi
        ftx = -kt * hx
        fty = -kt * hy
        ftz = -kt * hz
        out[POWER_TANGENTIAL] -= ftx * vtx + fty * vty + ftz * vtz
        return ftx, fty, ftz
    hvn = hvx * nx + hvy * ny + hvz * nz
    htx = hvx - hvn * nx
    hty = hvy - hvn * ny
    htz = hvz - hvn * nz
    ct = c_t * math.sqrt(kt * m)
    ftx = -kt * hx - ct * htx
    fty = -kt * hy - ct * hty
    ftz = -kt * hz - ct * htz
    out[POWER_TANGENTIAL_DAMPING] += ct * (htx * vtx + hty * vty + htz * vtz)
    out[POWER_TANGENTIAL] -= ftx * vtx + fty * vty + ftz * vtz
    return ftx, fty, ftz


@numba.njit(cache=True, nogil=True, error_model="numpy")
def pair_contact_terms(row_start, col, pos, vel_half, omega_half, vel, omega, radius, mass,
                       material, has_form, form, hist, fn, out):
    """Sum the terms of every touching pair of the neighbour list (CSR rows ``row_start``,
    partners ``col``; ``hist`` (pairs, 3) the shear displacement of i relative to j,
    ``fn`` the normal force of each listed pair) into ``out`` (cleared first). Geometry
    and relative velocity as in :func:`granflow.contact.batch.pair_geometry`."""
    out[:] = 0.0
    for i in range(row_start.shape[0] - 1):
        for k in range(row_start[i], row_start[i + 1]):
            j = col[k]
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            dz = pos[i, 2] - pos[j, 2]
            d2 = dx * dx + dy * dy + dz * dz
            ri = radius[i]
            rj = radius[j]
            rsum = ri + rj
            if not (d2 < rsum * rsum and d2 > 0.0):
                continue
            d = math.sqrt(d2)
            delta = rsum - d
            nx = dx / d
            ny = dy / d
            nz = dz / d
            ai = ri - 0.5 * delta
            aj = rj - 0.5 * delta
            vx, vy, vz = pair_surface_velocity(i, j, nx, ny, nz, ai, aj, vel, omega)
            hvx, hvy, hvz = pair_surface_velocity(i, j, nx, ny, nz, ai, aj, vel_half,
                                                  omega_half)
            _add_contact(out, has_form, form, material[i], material[j], delta,
                         delta / min(ri, rj), nx, ny, nz, vx, vy, vz, hvx, hvy, hvz,
                         ri * rj / rsum,
                         mass[i] * mass[j] / (mass[i] + mass[j]), fn[k], hist[k, 0],
                         hist[k, 1], hist[k, 2])


@numba.njit(cache=True, nogil=True, error_model="numpy")
def wall_contact_terms(n_wc, wc_particle, wc_material, wc_normal, wc_overlap, wc_wall_vel,
                       vel_half, omega_half, vel, omega, radius, mass, material, has_form,
                       form, wc_hist, wc_fn, out):
    """Sum the terms of every touching wall contact (the first ``n_wc`` of the step's
    contact list) into ``out`` (cleared first); a wall has R* = r_i, m* = m_i. Geometry
    and relative velocity as in :func:`granflow.contact.batch.wall_geometry`."""
    out[:] = 0.0
    for k in range(n_wc):
        if wc_overlap[k] <= 0.0:
            continue
        i, delta, nx, ny, nz, ai, vx, vy, vz = wall_geometry(
            k, wc_particle, wc_normal, wc_overlap, wc_wall_vel, vel, omega, radius)
        hvx, hvy, hvz = wall_surface_velocity(k, i, nx, ny, nz, ai, vel_half, omega_half,
                                              wc_wall_vel)
        fn = wc_fn[k]
        hx = wc_hist[k, 0] if wc_hist.shape[1] >= 3 else 0.0
        hy = wc_hist[k, 1] if wc_hist.shape[1] >= 3 else 0.0
        hz = wc_hist[k, 2] if wc_hist.shape[1] >= 3 else 0.0
        ftx, fty, ftz = _add_contact(out, has_form, form, material[i], wc_material[k], delta,
                                     delta / radius[i], nx, ny, nz, vx, vy, vz, hvx, hvy,
                                     hvz, radius[i], mass[i], fn, hx, hy, hz)
        out[POWER_WALL_INPUT] += ((fn * nx + ftx) * wc_wall_vel[k, 0]
                                  + (fn * ny + fty) * wc_wall_vel[k, 1]
                                  + (fn * nz + ftz) * wc_wall_vel[k, 2])


@numba.njit(cache=True, nogil=True)
def torque_power(torque, omega):
    """Sum over the rows of ``torque`` of torque . omega [W] (the power of the torques
    a force stage added: rolling resistance)."""
    total = 0.0
    for i in range(torque.shape[0]):
        for c in range(3):
            total += torque[i, c] * omega[i, c]
    return total


def empty_terms() -> np.ndarray:
    return np.zeros(N_TERMS)


# ------------------------------------------------------------------------ fused ledger
# Dissipation accumulated inside the contact law's own pass (the ``*_ledger_*`` kernels
# that granflow.contact.batch.contact_law_kernels renders beside a law's plain kernels).
# The law computes each force with the half-step velocity v_(n-1/2); velocity Verlet
# does the work F_n . v_n with the full-step v_n = v_(n-1/2) + a_n dt / 2, which the pass
# cannot know yet (a_n needs every contact's force). It takes instead
#
#     v_n ~ v_(n-1/2) + (v_(n-1/2) - v_(n-1)) = v_(n-1/2) + a_(n-1) dt / 2
#
# per particle, the half kick of this step's kick-drift pass (``prev``: v_(n-1/2) -
# v_(n-1) and the angular one, one row of six per particle so that a contact reads one
# row of each particle, in single precision in a run (24 B a row:
# granflow.engine.accuracy._PREVIOUS_DTYPE; the kernels take double too), written by that
# pass as it kicks (granflow.engine.integrate_kernels), gathered beside the half-step
# velocities), off by (a_n - a_(n-1)) dt / 2 = O(dt^2): each step's power is off by
# O(dt^2) relative, so the balance stays second order in dt (the single-precision rows
# round each kick by at most 2^-24 of itself). Each contact's powers are added to its
# batch slot's sums in the output rows (the vector loop stores only there), which are
# added over the slots at the end of the kernel call, per thread chunk, into the chunk's
# ``stats[4:11]``: no two threads add to the same sums.

#: entries of a ledger kernel's ``stats`` after the four of every kernel (touching,
#: deepest, i, j): powers summed over the contacts [W], then the sums the accuracy
#: figures sample (overlap / radius, loaded contacts, contacts at the Coulomb limit)
STAT_NORMAL_DAMPING, STAT_TANGENTIAL, STAT_TANGENTIAL_DAMPING, STAT_WALL_INPUT = 4, 5, 6, 7
STAT_OVERLAP_SUM, STAT_LOADED, STAT_AT_LIMIT = 8, 9, 10
LEDGER_STATS = 11
#: ledger parameters appended to the law's ``pair_parameters()`` columns: 1/q (the
#: elastic normal force fe = kn d / q from the tangent stiffness kn the law returns),
#: kt / kn (the tangential stiffness, for the built-in laws' kt ~ kn) and mu (see
#: :func:`ledger_parameters`)
N_LEDGER_PARAMETERS = 3

# scratch rows after granflow.contact.batch's: the half kick's part of the velocities
# (inputs: batch.LEDGER_DV ..., gathered by batch.gather_rest_and_kicks), the powers and counts
# (outputs)
_LDV, _LDWI, _LDWJ = batch.LEDGER_DV, batch.LEDGER_DWI, batch.LEDGER_DWJ
N_LEDGER_INPUTS = batch.N_LEDGER_INPUTS
_LPN = batch.N_OUTPUTS
_LPT = _LPN + 1
_LPD = _LPN + 2
_LLOADED = _LPN + 3
_LLIMIT = _LPN + 4
_LDEPTH = _LPN + 5
N_LEDGER_OUTPUTS = _LPN + 6


def ledger_parameters(form: np.ndarray, params: np.ndarray) -> np.ndarray | None:
    """The law's ``pair_parameters()`` with the ledger's columns appended (1/q, kt/kn, mu),
    from its spring-dashpot ``form``; None when the form's kt is not a fixed multiple of
    the tangent normal stiffness (b_t != b_n) or the columns would not fit the batch
    scratch."""
    if (params.shape[2] + N_LEDGER_PARAMETERS > batch.PARAMETER_SLOTS
            or not np.array_equal(form[:, :, 1], form[:, :, 4])):
        return None
    q = form[:, :, 2]
    extra = np.stack([1.0 / q, form[:, :, 3] / (q * form[:, :, 0]), form[:, :, 7]], axis=2)
    return np.ascontiguousarray(np.concatenate([params, extra], axis=2))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def ledger_batch_scratch():
    """One batch's (pair, row) lists and the (wider) scratch of a ledger kernel's batched
    walk (:func:`granflow.contact.batch.walk_batch`), its sums' rows cleared."""
    o = np.empty(N_LEDGER_OUTPUTS * batch.BATCH)
    o[_LPN * batch.BATCH:] = 0.0
    return (np.empty(batch.BATCH, np.uint64), np.empty(batch.BATCH, np.uint64),
            np.empty(N_LEDGER_INPUTS * batch.BATCH), o)


@numba.njit(inline="always", error_model="numpy")
def _powers(nx, ny, nz, delta, ux, uy, uz, fn, kn, ftx, fty, ftz, hx, hy, hz, inv_q,
            kt_per_kn):
    """(normal damping, tangential, tangential damping) power of one contact [W], ``u``
    the (estimated) full-step relative surface velocity, ``h`` the updated spring. The
    damping part of Ft is Ft + kt xi: zero (to rounding) at the Coulomb limit, where the
    law truncated the spring to xi = -Ft / kt, and when the contact is apart. The same
    figures as :func:`_add_contact`, from the law's own results instead of the form."""
    un = ux * nx + uy * ny + uz * nz
    utx = ux - un * nx
    uty = uy - un * ny
    utz = uz - un * nz
    fe = kn * delta * inv_q
    kt = kt_per_kn * kn
    tangential = -(ftx * utx + fty * uty + ftz * utz)
    damping = -((ftx + kt * hx) * utx + (fty + kt * hy) * uty + (ftz + kt * hz) * utz)
    return (fe - fn) * un, tangential, damping


@numba.njit(inline="always", error_model="numpy")
def _loaded_and_at_limit(fn, kn, hx, hy, hz, kt_per_kn, mu):
    """(1 if loaded, 1 if at the Coulomb limit) as floats, the test of
    :func:`_add_contact` (:data:`COULOMB_TOLERANCE`)."""
    loaded = fn > 0.0
    # squared: no square root in the vector loop (a relative tolerance on squares is
    # twice that on the values, far below any sticking spring's distance from the limit)
    kt = kt_per_kn * kn
    limit = mu * fn
    at_limit = loaded and at_coulomb_limit(kt * kt * (hx * hx + hy * hy + hz * hz),
                                           limit * limit)
    return (1.0 if loaded else 0.0), (1.0 if at_limit else 0.0)


@numba.njit(inline="always", error_model="numpy")
def store_pair_powers(a, o, b, nx, ny, nz, ai, aj, vx, vy, vz, delta, depth, fn, kn, ftx,
                      fty, ftz, hx, hy, hz, inv_q, kt_per_kn, mu):
    """Pair b's powers into the ledger rows of ``o`` (``v`` the half-step relative surface
    velocity, to which the half kick's part, v_half - v_prev, is added as pair_geometry
    forms a surface velocity)."""
    s = batch.BATCH
    wx = ai * a[_LDWI * s + b] + aj * a[_LDWJ * s + b]
    wy = ai * a[(_LDWI + 1) * s + b] + aj * a[(_LDWJ + 1) * s + b]
    wz = ai * a[(_LDWI + 2) * s + b] + aj * a[(_LDWJ + 2) * s + b]
    ux = vx + a[_LDV * s + b] - (wy * nz - wz * ny)
    uy = vy + a[(_LDV + 1) * s + b] - (wz * nx - wx * nz)
    uz = vz + a[(_LDV + 2) * s + b] - (wx * ny - wy * nx)
    pn, pt, pd = _powers(nx, ny, nz, delta, ux, uy, uz, fn, kn, ftx, fty, ftz, hx, hy, hz,
                         inv_q, kt_per_kn)
    # summed per batch slot over the kernel's batches (elementwise, so the vector loop
    # stays a vector loop; a sum over the slots would not vectorise without reordering
    # additions) and over the slots once at the end (sum_powers)
    o[_LPN * s + b] += pn
    o[_LPT * s + b] += pt
    o[_LPD * s + b] += pd
    loaded, at_limit = _loaded_and_at_limit(fn, kn, hx, hy, hz, kt_per_kn, mu)
    o[_LLOADED * s + b] += loaded
    o[_LLIMIT * s + b] += at_limit
    o[_LDEPTH * s + b] += depth


@numba.njit(inline="always", error_model="numpy")
def sum_powers(o):
    """(normal damping, tangential, tangential damping power, overlap / radius, loaded,
    at the limit) of a ledger kernel's pairs: its per-slot sums added over the slots."""
    s = batch.BATCH
    pn = pt = pd = depth = loaded = at_limit = 0.0
    for b in range(s):
        pn += o[_LPN * s + b]
        pt += o[_LPT * s + b]
        pd += o[_LPD * s + b]
        depth += o[_LDEPTH * s + b]
        loaded += o[_LLOADED * s + b]
        at_limit += o[_LLIMIT * s + b]
    return pn, pt, pd, depth, loaded, at_limit


@numba.njit(inline="always", error_model="numpy")
def wall_powers(k, i, nx, ny, nz, ai, delta, vx, vy, vz, prev, radius, wc_wall_vel, fn,
                kn, ftx, fty, ftz, wc_hist, inv_q, kt_per_kn, mu, sums):
    """``sums`` (normal damping, tangential, tangential damping, wall input power [W],
    overlap / radius, loaded, at the limit) plus wall contact k's (``v`` the half-step
    surface velocity relative to the wall, ``prev[i]`` the particle's half kick)."""
    dwx = prev[i, 3]
    dwy = prev[i, 4]
    dwz = prev[i, 5]
    ux = vx + prev[i, 0] - ai * (dwy * nz - dwz * ny)
    uy = vy + prev[i, 1] - ai * (dwz * nx - dwx * nz)
    uz = vz + prev[i, 2] - ai * (dwx * ny - dwy * nx)
    pn, pt, pd = _powers(nx, ny, nz, delta, ux, uy, uz, fn, kn, ftx, fty, ftz,
                         wc_hist[k, 0], wc_hist[k, 1], wc_hist[k, 2], inv_q, kt_per_kn)
    wall_input = ((fn * nx + ftx) * wc_wall_vel[k, 0] + (fn * ny + fty) * wc_wall_vel[k, 1]
                  + (fn * nz + ftz) * wc_wall_vel[k, 2])
    loaded, at_limit = _loaded_and_at_limit(fn, kn, wc_hist[k, 0], wc_hist[k, 1],
                                            wc_hist[k, 2], kt_per_kn, mu)
    # overlap / radius as add_wall_contact divides it for the deepest contact: the same
    # expression, so the compiler divides once
    return (sums[0] + pn, sums[1] + pt, sums[2] + pd, sums[3] + wall_input,
            sums[4] + delta / radius[i], sums[5] + loaded, sums[6] + at_limit)


@numba.njit(inline="always", error_model="numpy")
def write_powers(stats, sums, wall_input):
    """``sums`` (normal damping, tangential, tangential damping power, overlap / radius,
    loaded, at the limit) and the walls' input power into the ledger entries."""
    stats[STAT_NORMAL_DAMPING] = sums[0]
    stats[STAT_TANGENTIAL] = sums[1]
    stats[STAT_TANGENTIAL_DAMPING] = sums[2]
    stats[STAT_WALL_INPUT] = wall_input
    stats[STAT_OVERLAP_SUM] = sums[3]
    stats[STAT_LOADED] = sums[4]
    stats[STAT_AT_LIMIT] = sums[5]


@numba.njit(cache=True, nogil=True)
def book_fused_step(pair_stats, wall_stats, dt, dissipated, books):
    """Add one step of the fused ledger: the powers the pair and wall ledger kernels
    summed (``*_stats``, :data:`STAT_NORMAL_DAMPING` ...) times ``dt`` to ``dissipated``
    (granflow.engine.accuracy.MECHANISMS) and to ``books`` (accuracy._BOOKS: pair and
    wall tangential work, wall input), and the sampled sums (overlap / radius, touching,
    loaded, at the limit, one more sample)."""
    p = pair_stats
    w = wall_stats
    dissipated[0] += p[STAT_NORMAL_DAMPING] * dt
    dissipated[1] += p[STAT_TANGENTIAL_DAMPING] * dt
    books[0] += p[STAT_TANGENTIAL] * dt
    dissipated[3] += w[STAT_NORMAL_DAMPING] * dt
    dissipated[4] += w[STAT_TANGENTIAL_DAMPING] * dt
    books[1] += w[STAT_TANGENTIAL] * dt
    books[2] += w[STAT_WALL_INPUT] * dt
    books[3] += p[STAT_OVERLAP_SUM] + w[STAT_OVERLAP_SUM]
    books[4] += p[0] + w[0]
    books[5] += p[STAT_LOADED] + w[STAT_LOADED]
    books[6] += p[STAT_AT_LIMIT] + w[STAT_AT_LIMIT]
    books[7] += 1.0


# ----------------------------------------------------------------------- every run's balance
# The energy balance of every run (granflow.engine.accuracy: "the balance") splits what
# the contacts took from the particles into what their springs hold and what they
# dissipated without a pass of its own and without the ledger's velocity estimate. What
# the contacts took over a step is exact from each particle's contact force and torque
# (kept after the force pass, :func:`keep_contact_forces`) and its full-step velocities
# after the kick (:func:`contact_force_power`): velocity Verlet's kinetic energy changes
# by exactly F_n . v_n dt. What went into the normal springs is summed in the contact
# law's own pass (the ``*_balance_*`` kernels granflow.contact.batch renders beside a
# law's plain ones) as the trapezoidal work of each contact's elastic force over the
# step's drift,
#
#     W_e = (fe(d_before) + fe(d)) / 2 * (d - d_before)
#
# with d_before the overlap before the step's drift: at a pair, from the centres' distance
# then, x_i - x_j less the drift (v_i - v_j) dt of the half-step velocities the law saw
# (exact for spheres; a rigid body's members turn, O(dt^2) off); at a wall, d + vn dt
# (exact at a plane; a curved wall's curvature takes O(dt^2 / R_wall) of a sliding
# contact's step, a first-order part of the residual ~ vt dt / R_wall of the friction's
# work). A contact that starts within the step starts from d = 0. Taking d + vn dt at
# pairs too would leave a first-order error ~ vt dt / d: the normal turns as the pair
# rolls or slides, which the one-sided step does not see (measured on
# studies/cylinder_pour.yaml as 1e-3 of the input). Summed over a
# contact's steps this is velocity Verlet's own work of the elastic force, sum fe_n
# (d_(n+1) - d_(n-1)) / 2, up to half a step at either end, so the energy it books
# differs from the spring's exact U_n(d) by what the integrator does wrong: the
# balance's residual, second order in dt. The tangential springs' energy is taken from
# the state when the balance is drawn up (what the tangential work put in minus it is
# dissipated: damping and sliding), rolling resistance is in the torques kept.

#: a balance kernel's ``stats`` after the four of every kernel: the elastic work into
#: the normal springs over the step [J], and (wall kernels) the moving walls' input
#: power F . v_wall [W]
STAT_ELASTIC_WORK, STAT_BALANCE_WALL_INPUT = 4, 5
BALANCE_STATS = 6
#: balance parameters appended to the law's ``pair_parameters()`` columns: 1/q (fe = kn d
#: / q from the tangent stiffness kn the law returns) and 2 (q - 1), 0 or 1 (see
#: :func:`balance_parameters`)
N_BALANCE_PARAMETERS = 2
#: the scratch row of a balance kernel's per-slot sums of the elastic work
_BWORK = batch.N_OUTPUTS
N_BALANCE_OUTPUTS = _BWORK + 1


def balance_parameters(form: np.ndarray, params: np.ndarray) -> np.ndarray | None:
    """The law's ``pair_parameters()`` with the balance's columns appended (1/q, 2 (q -
    1)) from its spring-dashpot ``form``; None when its normal exponent is not 1 or 3/2
    (the kernels take (d_before / d)^(q - 1) as 1 or a square root, so that their
    vector loop needs no power function) or the columns would not fit the batch
    scratch."""
    q = form[:, :, 2]
    if (params.shape[2] + N_BALANCE_PARAMETERS > batch.PARAMETER_SLOTS
            or not np.all((q == 1.0) | (q == 1.5))):
        return None
    extra = np.stack([1.0 / q, 2.0 * (q - 1.0)], axis=2)
    return np.ascontiguousarray(np.concatenate([params, extra], axis=2))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def balance_batch_scratch():
    """One batch's (pair, row) lists, the scratch of a balance kernel's batched walk and
    its per-slot sums of the elastic work (cleared)."""
    return (np.empty(batch.BATCH, np.uint64), np.empty(batch.BATCH, np.uint64),
            np.empty(batch.N_INPUTS * batch.BATCH),
            np.empty(N_BALANCE_OUTPUTS * batch.BATCH), np.zeros(batch.BATCH))


@numba.njit(inline="always", error_model="numpy")
def trapezoid_work(delta, before, kn, inv_q, root):
    """The trapezoidal work into a contact's elastic normal spring from the overlap
    ``before`` (>= 0) to ``delta`` (>= 0) [J] (``kn`` the tangent stiffness at ``delta``;
    ``root`` 1 when fe ~ d^(3/2), 0 when fe ~ d): branch-free, for the law's vector
    loop. A pair the walk takes as touching may have an overlap of exactly 0 (centres
    rsum apart to rounding: the sub-spheres of a lattice-filled body); its spring holds
    nothing, and what it gave back since the step before is not booked, as for a contact
    that has just opened."""
    ratio = before / delta if delta > 0.0 else 0.0
    fe = kn * delta * inv_q
    fe_before = fe * ratio * (1.0 + root * (math.sqrt(ratio) - 1.0))
    return 0.5 * (fe + fe_before) * (delta - before)


@numba.njit(inline="always", error_model="numpy")
def pair_elastic_work(a, b, delta, kn, inv_q, root, dt):
    """Pair b's elastic work over the step [J], from the overlap before the drift: the
    centres' distance less (v_i - v_j) dt."""
    s = batch.BATCH
    dx = a[batch.DX * s + b] - dt * a[batch.VX * s + b]
    dy = a[batch.DY * s + b] - dt * a[batch.VY * s + b]
    dz = a[batch.DZ * s + b] - dt * a[batch.VZ * s + b]
    rsum = a[batch.RI * s + b] + a[batch.RJ * s + b]
    before = max(rsum - math.sqrt(dx * dx + dy * dy + dz * dz), 0.0)
    return trapezoid_work(delta, before, kn, inv_q, root)


@numba.njit(inline="always", error_model="numpy")
def store_elastic_work(o, b, work):
    """Pair b's elastic work into its output row: a store, as the law's other results
    (a sum kept in ``o`` across batches is read back in the law's loop, which then no
    longer vectorises)."""
    o[_BWORK * batch.BATCH + b] = work


@numba.njit(inline="always", error_model="numpy")
def add_elastic_work(n_batch, o, sums):
    """A batch's elastic work added to the per-slot sums (in a loop of its own)."""
    for b in range(n_batch):
        sums[b] += o[_BWORK * batch.BATCH + b]


@numba.njit(inline="always", error_model="numpy")
def sum_elastic_work(sums):
    """The elastic work of a balance kernel's pairs: its per-slot sums added up [J]."""
    total = 0.0
    for b in range(batch.BATCH):
        total += sums[b]
    return total


@numba.njit(inline="always", error_model="numpy")
def wall_balance(k, nx, ny, nz, delta, vx, vy, vz, fn, kn, ftx, fty, ftz, wc_wall_vel,
                 inv_q, root, dt, sums):
    """``sums`` (elastic work [J], wall input power [W]) plus wall contact k's (``v``
    the surface velocity relative to the wall the law saw; the overlap before the drift
    d + vn dt)."""
    vn = vx * nx + vy * ny + vz * nz
    wall_input = ((fn * nx + ftx) * wc_wall_vel[k, 0] + (fn * ny + fty) * wc_wall_vel[k, 1]
                  + (fn * nz + ftz) * wc_wall_vel[k, 2])
    before = max(delta + vn * dt, 0.0)
    return (sums[0] + trapezoid_work(delta, before, kn, inv_q, root), sums[1] + wall_input)


@numba.njit(inline="always")
def _power_sum(n, force, torque, mass, flags, gx, gy, gz, vel, omega):
    """Sum over rows < n of (force - weight) . v + torque . omega, in four partial sums
    so that the additions do not wait on each other."""
    s0 = s1 = s2 = s3 = 0.0
    i = 0
    while i + 4 <= n:
        s0 += power_less_weight(force, torque, i, weight_mass(i, mass, flags), gx, gy, gz,
                                vel, omega, i)
        s1 += power_less_weight(force, torque, i + 1, weight_mass(i + 1, mass, flags), gx,
                                gy, gz, vel, omega, i + 1)
        s2 += power_less_weight(force, torque, i + 2, weight_mass(i + 2, mass, flags), gx,
                                gy, gz, vel, omega, i + 2)
        s3 += power_less_weight(force, torque, i + 3, weight_mass(i + 3, mass, flags), gx,
                                gy, gz, vel, omega, i + 3)
        i += 4
    while i < n:
        s0 += power_less_weight(force, torque, i, weight_mass(i, mass, flags), gx, gy, gz,
                                vel, omega, i)
        i += 1
    return (s0 + s1) + (s2 + s3)


@numba.njit(cache=True, nogil=True)
def contact_force_power(n, force, torque, mass, gravity, flags, vel, omega):
    """Sum over the particles of (force - weight) . v + torque . omega [W]: the power of
    what the contact stages gave them, when no later stage added to the forces (their
    periodic ghosts' already added to them)."""
    return _power_sum(n, force, torque, mass, flags, gravity[0], gravity[1], gravity[2],
                      vel, omega)


@numba.njit(cache=True, nogil=True)
def keep_contact_forces(n, rows, force, torque, mass, gravity, flags, kept_force,
                        kept_torque):
    """What the contacts (and rolling resistance) gave each row after the force pass's
    contact stages, for a run whose later stages add forces too: its force less the
    weight the pass started it with (particles; periodic ghosts, rows n.., start at
    zero) and its torque."""
    gx, gy, gz = gravity[0], gravity[1], gravity[2]
    for i in range(rows):
        m = 0.0 if i >= n else weight_mass(i, mass, flags)
        kept_force[i, 0] = force[i, 0] - m * gx
        kept_force[i, 1] = force[i, 1] - m * gy
        kept_force[i, 2] = force[i, 2] - m * gz
        for c in range(3):
            kept_torque[i, c] = torque[i, c]


@numba.njit(cache=True, nogil=True)
def kept_force_power(n, rows, kept_force, kept_torque, mass, flags, vel, omega, origin):
    """Sum over the rows of the kept contact forces and torques times the full-step
    velocities [W] (a periodic ghost, row n + g, moves as its original ``origin[g]``)."""
    total = _power_sum(n, kept_force, kept_torque, mass, flags, 0.0, 0.0, 0.0, vel, omega)
    for i in range(n, rows):
        total += power_less_weight(kept_force, kept_torque, i, 0.0, 0.0, 0.0, 0.0, vel,
                                   omega, origin[i - n])
    return total
