"""Numba kernel of the force stage ``drag`` (orchestration in :mod:`granflow.engine.drag`).

Every DEM step adds the held gas force to the particles and books its work; in numpy that
is three passes and two temporaries, a sizeable part of a step of a few hundred particles
(``benchmarks/gas_coupling.py``), here one pass.
"""

from __future__ import annotations

import math

import numba

_jit = numba.njit(cache=True, nogil=True)


@_jit
def add_held_force(n, fluid_force, force, velocity):
    """``force[i] += fluid_force[i]`` for the first ``n`` particles; returns the power
    ``sum(fluid_force . velocity)`` [W] (the work over a step is it times dt)."""
    power = 0.0
    for i in range(n):
        for a in range(3):
            f = fluid_force[i, a]
            force[i, a] += f
            power += f * velocity[i, a]
    return power


@_jit
def slip_speeds(n, gas_velocity, velocity, out):
    """``out[i] = |u_i - v_i|`` for the first ``n`` particles (the numpy form's order:
    the squares of the x, y, z differences summed left to right)."""
    for i in range(n):
        dx = gas_velocity[i, 0] - velocity[i, 0]
        dy = gas_velocity[i, 1] - velocity[i, 1]
        dz = gas_velocity[i, 2] - velocity[i, 2]
        out[i] = math.sqrt(dx * dx + dy * dy + dz * dz)


@_jit
def model_forces(n, k, gas_velocity, velocity, weight, vector, per_particle_vector,
                 drag, force):
    """The drag ``K (u - v)`` into ``drag`` and ``drag - weight * vector`` into ``force``
    for the first ``n`` particles: Model A's ``F_d - V_p grad p`` (``weight`` the
    volume, ``vector`` the pressure gradient per particle, ``per_particle_vector``
    true) or Model B's ``F_d / eps - rho_g V_p g`` (``weight`` ``rho_g V_p``,
    ``vector[0]`` gravity)."""
    for i in range(n):
        row = i if per_particle_vector else 0
        for a in range(3):
            d = k[i] * (gas_velocity[i, a] - velocity[i, a])
            drag[i, a] = d
            force[i, a] = d - weight[i] * vector[row, a]
