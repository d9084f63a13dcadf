"""Per-contact accuracy and energy terms, summed over the touching contacts (numba).

The orchestration (what is summed when, and what it means) is
:mod:`granflow.engine.accuracy`; these kernels only walk the contacts the force pass
left behind (positions, velocities, the normal force ``fn`` and the shear displacement
``xi`` the contact law stored) and add up, per contact list:

``TOUCHING``   contacts with overlap > 0
``OVERLAP_SUM``, ``OVERLAP_MAX``   overlap / smaller radius (a wall contact: / radius)
``LOADED``     contacts with fn > 0
``AT_LIMIT``   loaded contacts at the Coulomb limit: kt |xi| >= (1 - COULOMB_TOLERANCE) mu fn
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

from granflow.contact.batch import (
    pair_surface_velocity,
    wall_geometry,
    wall_surface_velocity,
)

# ---- entries of the sums array ``out`` (one per contact list)
TOUCHING, OVERLAP_SUM, OVERLAP_MAX, LOADED, AT_LIMIT = 0, 1, 2, 3, 4
ELASTIC_NORMAL, ELASTIC_TANGENTIAL = 5, 6
POWER_NORMAL_DAMPING, POWER_TANGENTIAL_DAMPING, POWER_TANGENTIAL, POWER_WALL_INPUT = 7, 8, 9, 10
N_TERMS = 11

#: the spring-dashpot form of a material pair: ``form[a, b, :]``
FORM_FIELDS = ("a_n", "b_n", "q", "a_t", "b_t", "c_n", "c_t", "mu")
N_FORM = len(FORM_FIELDS)

#: a contact is at the Coulomb limit when kt |xi| >= (1 - this) mu fn: the law truncates
#: the spring to exactly mu fn / kt, and recomputing kt from the positions (the overlap to
#: ~1e-12 relative, kt ~ sqrt(d)) moves the ratio by far less than this
COULOMB_TOLERANCE = 1e-6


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
    if kt * math.sqrt(h2) >= (1.0 - COULOMB_TOLERANCE) * mu * fn:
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
