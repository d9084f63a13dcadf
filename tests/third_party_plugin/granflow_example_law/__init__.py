"""A frictionless linear-spring contact law living outside granflow.

It shows everything a third-party law needs: a Config with a ``type`` tag, numba kernels
with the argument lists of :class:`granflow.interfaces.ContactLaw`, and registration
through the ``granflow`` entry-point group. No damping: restitution is 1 by design.
"""

from __future__ import annotations

import math
from typing import Literal

import numba
import numpy as np
from pydantic import Field

from granflow.hooks import hookimpl
from granflow.interfaces import ContactLaw, PluginConfig


@numba.njit(cache=True, nogil=True)
def _pair_kernel(row_start, col, pos, vel, omega, radius, mass, material, params, dt,
                 hist, fn_out, kn_out, force, torque, stats):
    touching = 0
    worst = 0.0
    wi = -1
    wj = -1
    k_n = params[0, 0, 0]
    for i in range(row_start.shape[0] - 1):
        for k in range(row_start[i], row_start[i + 1]):
            j = col[k]
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            dz = pos[i, 2] - pos[j, 2]
            d = math.sqrt(dx * dx + dy * dy + dz * dz)
            overlap = radius[i] + radius[j] - d
            if overlap <= 0.0:
                fn_out[k] = 0.0
                kn_out[k] = 0.0
                continue
            touching += 1
            ratio = overlap / min(radius[i], radius[j])
            if ratio > worst:
                worst = ratio
                wi = i
                wj = j
            f = k_n * overlap
            fn_out[k] = f
            kn_out[k] = k_n
            force[i, 0] += f * dx / d
            force[i, 1] += f * dy / d
            force[i, 2] += f * dz / d
            force[j, 0] -= f * dx / d
            force[j, 1] -= f * dy / d
            force[j, 2] -= f * dz / d
    stats[0] = touching
    stats[1] = worst
    stats[2] = wi
    stats[3] = wj


@numba.njit(cache=True, nogil=True)
def _wall_kernel(n_wc, wc_particle, wc_material, wc_wall, wc_normal, wc_overlap, wc_point,
                 wc_wall_vel, pos, vel, omega, radius, mass, material, params, dt, wc_hist,
                 wc_fn, wc_kn, force, torque, wall_force, stats):
    k_n = params[0, 0, 0]
    worst = 0.0
    wi = -1
    wj = -1
    for k in range(n_wc):
        i = wc_particle[k]
        f = k_n * wc_overlap[k]
        wc_fn[k] = f
        wc_kn[k] = k_n
        ratio = wc_overlap[k] / radius[i]
        if ratio > worst:
            worst = ratio
            wi = i
            wj = -1 - wc_wall[k]
        for c in range(3):
            force[i, c] += f * wc_normal[k, c]
            wall_force[wc_wall[k], c] -= f * wc_normal[k, c]
    stats[0] = n_wc
    stats[1] = worst
    stats[2] = wi
    stats[3] = wj


class LinearElastic(ContactLaw):
    """F = k overlap along the normal; no friction, no damping."""

    summary = "frictionless linear spring (example third-party law)"
    history_width = 0

    class Config(PluginConfig):
        type: Literal["example_linear_elastic"] = "example_linear_elastic"
        stiffness: float = Field(description="normal stiffness [N/m]", gt=0)

    pair_kernel = _pair_kernel
    wall_kernel = _wall_kernel

    def pair_parameters(self) -> np.ndarray:
        n = self.materials.count
        return np.full((n, n, 1), self.config.stiffness)

    def _omega(self, mass_eff: float) -> float:
        return math.sqrt(self.config.stiffness / mass_eff)

    def contact_time(self, mat_i, mat_j, radius_eff, mass_eff, speed):
        return math.pi / self._omega(mass_eff)

    def max_overlap(self, mat_i, mat_j, radius_eff, mass_eff, speed):
        return speed / self._omega(mass_eff)

    def critical_time_step(self, mat_i, mat_j, radius_eff, mass_eff, overlap):
        return 2.0 / self._omega(mass_eff)


@hookimpl
def granflow_register(registry):
    registry.add("contact", LinearElastic)
