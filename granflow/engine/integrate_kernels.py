"""Numba kernels of the velocity-Verlet integrator for spheres.

Velocity Verlet (kick-drift-kick) is second order, time reversible and symplectic for
conservative forces, which is why energy stays bounded in an e = 1 collision; it needs
one force evaluation per step, the cost that matters in DEM.
"""

from __future__ import annotations

import numba
import numpy as np

#: particle count from which the per-particle passes run on all threads. Each pass
#: touches a few arrays once (a few ns a particle on one core), while opening a parallel
#: region costs tens of microseconds (threads wake from passive waiting): on P1's 19,360
#: spheres with 2 threads the parallel passes measured 2-3x slower than serial ones.
PARALLEL_PARTICLES = 100_000


@numba.njit(inline="always")
def _half_kick(i, h, vel, omega, force, torque, inv_mass, inv_inertia):
    """v += h F/m and w += h T/I of particle i."""
    a = h * inv_mass[i]
    b = h * inv_inertia[i]
    for c in range(3):
        vel[i, c] += a * force[i, c]
        omega[i, c] += b * torque[i, c]


@numba.njit(inline="always")
def _kick_drift_one(i, dt, pos, vel, omega, force, torque, inv_mass, inv_inertia):
    """Half kick and drift of particle i: x += dt v(t+dt/2)."""
    _half_kick(i, 0.5 * dt, vel, omega, force, torque, inv_mass, inv_inertia)
    for c in range(3):
        pos[i, c] += dt * vel[i, c]


@numba.njit(inline="always")
def weight_mass(i, mass, flags):
    """The mass whose weight the force pass starts particle i with (none when frozen)."""
    return 0.0 if flags[i] & 1 else mass[i]


@numba.njit(inline="always")
def power_less_weight(force, torque, i, m, gx, gy, gz, vel, omega, j):
    """(force[i] - m g) . vel[j] + torque[i] . omega[j]: the power of what row i was
    given besides its weight, at the velocities of row j."""
    return ((force[i, 0] - m * gx) * vel[j, 0] + (force[i, 1] - m * gy) * vel[j, 1]
            + (force[i, 2] - m * gz) * vel[j, 2] + torque[i, 0] * omega[j, 0]
            + torque[i, 1] * omega[j, 1] + torque[i, 2] * omega[j, 2])


@numba.njit(inline="always")
def _reset_one(i, force, torque, mass, gx, gy, gz, flags):
    """Force of particle i back to its weight (none when frozen), torque to zero.
    Gravity comes as three numbers: read from its array inside the loop, it is loaded
    again for every particle (the stores to force might alias it)."""
    m = weight_mass(i, mass, flags)
    force[i, 0] = m * gx
    force[i, 1] = m * gy
    force[i, 2] = m * gz
    for c in range(3):
        torque[i, c] = 0.0


@numba.njit(inline="always")
def displacement_sq(i, pos, reference):
    """|pos[i] - reference[i]|^2."""
    dx = pos[i, 0] - reference[i, 0]
    dy = pos[i, 1] - reference[i, 1]
    dz = pos[i, 2] - reference[i, 2]
    return dx * dx + dy * dy + dz * dz


@numba.njit(inline="always")
def _keep_one(i, vel, omega, keep):
    """keep[i] = (v, w) of particle i: the full-step velocities the energy ledger's
    contact kernels extrapolate from (granflow.engine.contact_energy_kernels)."""
    for c in range(3):
        keep[i, c] = vel[i, c]
        keep[i, 3 + c] = omega[i, c]


@numba.njit(inline="always")
def _kick_drift(n, dt, pos, vel, omega, force, torque, inv_mass, inv_inertia, flags, keep):
    """v(t+dt/2) = v + dt/2 F/m, w likewise; x(t+dt) = x + dt v(t+dt/2); ``keep``
    (rows, 6), unless None, receives v(t) and w(t) first."""
    for i in numba.prange(n):
        if keep is not None:  # a compile-time branch: None is its own type
            _keep_one(i, vel, omega, keep)
        if not (flags[i] & 3):  # fixed or moved by a rigid body
            _kick_drift_one(i, dt, pos, vel, omega, force, torque, inv_mass, inv_inertia)


@numba.njit(inline="always")
def _reset_forces(n, force, torque, mass, gravity, flags):
    """Start the force of every particle at its weight, torques at zero."""
    gx, gy, gz = gravity[0], gravity[1], gravity[2]
    for i in numba.prange(n):
        _reset_one(i, force, torque, mass, gx, gy, gz, flags)


@numba.njit(inline="always")
def _kick_drift_keep_one(i, dt, pos, vel, omega, force, torque, inv_mass, inv_inertia,
                         keep):
    """:func:`_kick_drift_one`, the half kick (h F/m, h T/I) also into keep[i]: what the
    energy ledger's contact kernels extrapolate with
    (granflow.engine.contact_energy_kernels). Each kick is computed once and added as
    _half_kick adds it (the same velocities, bit for bit)."""
    h = 0.5 * dt
    a = h * inv_mass[i]
    b = h * inv_inertia[i]
    for c in range(3):
        dv = a * force[i, c]
        dw = b * torque[i, c]
        keep[i, c] = dv
        keep[i, 3 + c] = dw
        vel[i, c] += dv
        omega[i, c] += dw
    for c in range(3):
        pos[i, c] += dt * vel[i, c]


@numba.njit(inline="always")
def _kick_drift_reset(n, dt, pos, vel, omega, force, torque, inv_mass, inv_inertia, flags,
                      mass, gravity, pos_at_build, keep):
    """Kick-drift, the force reset of the coming force pass and the largest squared
    displacement since the last neighbour build, in one pass over the particles (each
    pass streams the particle arrays from memory: one instead of three measured 0.16 ->
    0.11 ms on P1's 19,360 spheres). Only for a step with no extension that moves
    particles after the drift (see Simulation.step). ``keep`` (rows, 6), unless None,
    receives each particle's half kick h F/m, h T/I (zeros where it is fixed), the
    difference v(t+dt/2) - v(t) (in this pass, which computes it anyway: the ledger
    kernels then read it instead of subtracting a kept v(t) from the velocities)."""
    gx, gy, gz = gravity[0], gravity[1], gravity[2]
    best = 0.0
    for i in numba.prange(n):
        if not (flags[i] & 3):
            if keep is None:  # a compile-time branch: None is its own type
                _kick_drift_one(i, dt, pos, vel, omega, force, torque, inv_mass,
                                inv_inertia)
            else:
                _kick_drift_keep_one(i, dt, pos, vel, omega, force, torque, inv_mass,
                                     inv_inertia, keep)
        elif keep is not None:
            for c in range(6):
                keep[i, c] = 0.0
        _reset_one(i, force, torque, mass, gx, gy, gz, flags)
        best = max(best, displacement_sq(i, pos, pos_at_build))
    return best


@numba.njit(inline="always")
def _kick(n, dt, pos, vel, omega, force, torque, mass, inertia, inv_mass, inv_inertia,
         flags, gravity, out, power):
    """Second half kick, then step diagnostics in the same pass.

    ``out`` receives [translational KE, rotational KE, gravitational PE, max speed,
    -1, 1 if a position or velocity is not finite else 0]; which particle is fastest or
    non-finite is looked up only when the guard needs it. Members of rigid bodies (flag
    2) are left out: the bodies' kick moves them and adds the bodies' own energies. A NaN
    or an infinity anywhere makes one of the three sums non-finite (masses and inertias
    are positive, and a zero gravity component times an infinite coordinate is NaN), so
    one test of the sums replaces five per particle.

    ``power`` (one entry), unless None, receives the sum of (F - weight) . v + T . w at
    the full-step velocities of the same particles: every run's energy balance takes it
    as the power of the contacts (granflow.engine.accuracy), in this pass because a pass
    of its own would read the four arrays again (42 us a step on P1's 19,360 spheres).
    """
    h = 0.5 * dt
    ke_t = 0.0
    ke_r = 0.0
    pe = 0.0
    vmax2 = 0.0
    work = 0.0
    gx = gravity[0]
    gy = gravity[1]
    gz = gravity[2]
    for i in numba.prange(n):
        f = flags[i]
        if f & 2:
            continue  # a rigid body's member
        if not (f & 1):
            _half_kick(i, h, vel, omega, force, torque, inv_mass, inv_inertia)
        if power is not None:  # a compile-time branch: None is its own type
            work += power_less_weight(force, torque, i, weight_mass(i, mass, flags), gx,
                                      gy, gz, vel, omega, i)
        v2 = vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2
        w2 = omega[i, 0] ** 2 + omega[i, 1] ** 2 + omega[i, 2] ** 2
        ke_t += 0.5 * mass[i] * v2
        ke_r += 0.5 * inertia[i] * w2
        pe -= mass[i] * (gx * pos[i, 0] + gy * pos[i, 1] + gz * pos[i, 2])
        vmax2 = max(vmax2, v2)
    out[0] = ke_t
    out[1] = ke_r
    out[2] = pe
    out[3] = np.sqrt(vmax2)
    out[4] = -1
    out[5] = 0.0 if np.isfinite(ke_t + ke_r + pe) else 1.0
    if power is not None:
        power[0] = work


# Each kernel compiled twice from its inline body: serially and on all threads. Two
# functions rather than one compiled with two option sets, because numba's on-disk cache
# keys entries by function and signature, not by the ``parallel`` option.

@numba.njit(cache=True)
def _kick_drift_serial(n, dt, pos, vel, omega, force, torque, inv_mass, inv_inertia, flags,
                       keep):
    _kick_drift(n, dt, pos, vel, omega, force, torque, inv_mass, inv_inertia, flags, keep)


@numba.njit(cache=True, parallel=True)
def _kick_drift_parallel(n, dt, pos, vel, omega, force, torque, inv_mass, inv_inertia,
                         flags, keep):
    _kick_drift(n, dt, pos, vel, omega, force, torque, inv_mass, inv_inertia, flags, keep)


@numba.njit(cache=True)
def _reset_forces_serial(n, force, torque, mass, gravity, flags):
    _reset_forces(n, force, torque, mass, gravity, flags)


@numba.njit(cache=True, parallel=True)
def _reset_forces_parallel(n, force, torque, mass, gravity, flags):
    _reset_forces(n, force, torque, mass, gravity, flags)


@numba.njit(cache=True)
def _kick_drift_reset_serial(n, dt, pos, vel, omega, force, torque, inv_mass, inv_inertia,
                             flags, mass, gravity, pos_at_build, keep):
    return _kick_drift_reset(n, dt, pos, vel, omega, force, torque, inv_mass, inv_inertia,
                             flags, mass, gravity, pos_at_build, keep)


@numba.njit(cache=True, parallel=True)
def _kick_drift_reset_parallel(n, dt, pos, vel, omega, force, torque, inv_mass,
                               inv_inertia, flags, mass, gravity, pos_at_build, keep):
    return _kick_drift_reset(n, dt, pos, vel, omega, force, torque, inv_mass, inv_inertia,
                             flags, mass, gravity, pos_at_build, keep)


@numba.njit(cache=True)
def _kick_serial(n, dt, pos, vel, omega, force, torque, mass, inertia, inv_mass, inv_inertia,
                 flags, gravity, out, power):
    _kick(n, dt, pos, vel, omega, force, torque, mass, inertia, inv_mass, inv_inertia, flags,
          gravity, out, power)


@numba.njit(cache=True, parallel=True)
def _kick_parallel(n, dt, pos, vel, omega, force, torque, mass, inertia, inv_mass,
                   inv_inertia, flags, gravity, out, power):
    _kick(n, dt, pos, vel, omega, force, torque, mass, inertia, inv_mass, inv_inertia, flags,
          gravity, out, power)


def _threaded(n: int) -> bool:
    return n >= PARALLEL_PARTICLES and numba.get_num_threads() > 1


def kick_drift(n, dt, pos, vel, omega, force, torque, inv_mass, inv_inertia, flags,
               keep=None):
    """v(t+dt/2) = v + dt/2 F/m, w likewise; x(t+dt) = x + dt v(t+dt/2). ``keep``
    (rows, 6), if given, receives v(t) and w(t) of every particle first."""
    fn = _kick_drift_parallel if _threaded(n) else _kick_drift_serial
    fn(n, dt, pos, vel, omega, force, torque, inv_mass, inv_inertia, flags, keep)


def kick_drift_reset(n, dt, pos, vel, omega, force, torque, inv_mass, inv_inertia, flags,
                     mass, gravity, pos_at_build, keep=None) -> float:
    """:func:`kick_drift`, then :func:`reset_forces`; returns the largest squared
    displacement from ``pos_at_build`` (the neighbour list's check), all in one pass.
    ``keep`` (rows, 6), if given, receives each particle's half kick v(t+dt/2) - v(t),
    w likewise (unlike :func:`kick_drift`'s, which receives v(t) and w(t))."""
    fn = _kick_drift_reset_parallel if _threaded(n) else _kick_drift_reset_serial
    return fn(n, dt, pos, vel, omega, force, torque, inv_mass, inv_inertia, flags, mass,
              gravity, pos_at_build, keep)


def reset_forces(n, force, torque, mass, gravity, flags):
    """Start the force of every particle at its weight, torques at zero."""
    fn = _reset_forces_parallel if _threaded(n) else _reset_forces_serial
    fn(n, force, torque, mass, gravity, flags)


def kick(n, dt, pos, vel, omega, force, torque, mass, inertia, inv_mass, inv_inertia, flags,
         gravity, out, power=None):
    """Second half kick and the step's diagnostics (see :func:`_kick`); ``power`` (one
    entry), unless None, receives the power of the forces less the weights at the
    full-step velocities."""
    fn = _kick_parallel if _threaded(n) else _kick_serial
    fn(n, dt, pos, vel, omega, force, torque, mass, inertia, inv_mass, inv_inertia, flags,
       gravity, out, power)
