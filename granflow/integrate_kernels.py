"""Numba kernels of the velocity-Verlet integrator for spheres.

Velocity Verlet (kick-drift-kick) is second order, time reversible and symplectic for
conservative forces, which is why energy stays bounded in an e = 1 collision; it needs
one force evaluation per step, the cost that matters in DEM.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, parallel=True)
def kick_drift(n, dt, pos, vel, omega, force, torque, inv_mass, inv_inertia, flags):
    """v(t+dt/2) = v + dt/2 F/m, w likewise; x(t+dt) = x + dt v(t+dt/2)."""
    h = 0.5 * dt
    for i in numba.prange(n):
        if flags[i] & 3:  # fixed or moved by a rigid body
            continue
        a = h * inv_mass[i]
        b = h * inv_inertia[i]
        for c in range(3):
            vel[i, c] += a * force[i, c]
            omega[i, c] += b * torque[i, c]
            pos[i, c] += dt * vel[i, c]


@numba.njit(cache=True, parallel=True)
def reset_forces(n, force, torque, mass, gravity, flags):
    """Start the force of every particle at its weight, torques at zero."""
    for i in numba.prange(n):
        for c in range(3):
            force[i, c] = 0.0 if flags[i] & 1 else mass[i] * gravity[c]  # frozen: no weight
            torque[i, c] = 0.0


@numba.njit(cache=True, parallel=True)
def kick(n, dt, pos, vel, omega, force, torque, mass, inertia, inv_mass, inv_inertia,
         flags, gravity, out):
    """Second half kick, then step diagnostics in the same pass.

    ``out`` receives [translational KE, rotational KE, gravitational PE, max speed,
    -1, number of particles with a non-finite position or velocity]; which particle is
    fastest or non-finite is looked up only when the guard needs it.
    """
    h = 0.5 * dt
    ke_t = 0.0
    ke_r = 0.0
    pe = 0.0
    vmax2 = 0.0
    bad = 0
    for i in numba.prange(n):
        if not (flags[i] & 3):
            a = h * inv_mass[i]
            b = h * inv_inertia[i]
            for c in range(3):
                vel[i, c] += a * force[i, c]
                omega[i, c] += b * torque[i, c]
        v2 = vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2
        w2 = omega[i, 0] ** 2 + omega[i, 1] ** 2 + omega[i, 2] ** 2
        ke_t += 0.5 * mass[i] * v2
        ke_r += 0.5 * inertia[i] * w2
        pe -= mass[i] * (gravity[0] * pos[i, 0] + gravity[1] * pos[i, 1]
                         + gravity[2] * pos[i, 2])
        vmax2 = max(vmax2, v2)
        if not (np.isfinite(v2) and np.isfinite(w2) and np.isfinite(pos[i, 0])
                and np.isfinite(pos[i, 1]) and np.isfinite(pos[i, 2])):
            bad += 1
    out[0] = ke_t
    out[1] = ke_r
    out[2] = pe
    out[3] = np.sqrt(vmax2)
    out[4] = -1
    out[5] = bad
