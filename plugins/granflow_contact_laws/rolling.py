"""Rolling resistance laws, run after the contact law on the same contacts.

Both act through a torque ``Mr`` added to particle i and subtracted from j (pairs), so
they exert no force and conserve angular momentum. The relative rotation rate is
``w = omega_i - omega_j`` for a pair and ``omega_i - omega_wall`` for a wall contact;
``R* = r_i r_j / (r_i + r_j)`` (wall: ``r_i``); ``Fn`` is the normal force the contact law
wrote (a contact with ``Fn == 0`` is apart). ``mu_r`` is the material pair's
``rolling_friction``. ``w`` is the full relative rotation rate, so a twist about the
contact normal is resisted too; restricting the models to rolling would mean projecting
``w`` onto the tangent plane (the pair kernels would recompute the normal from ``pos``).

``constant_torque`` (directional constant torque)::

    Mr = -mu_r R* Fn w / |w|        (zero when |w| <= 1e-12 rad/s)

It keeps no history; like any constant-torque model it flips sign every step once a
grain has stopped rolling, so a resting grain keeps a tiny spin jitter.

``epsd`` (elastic-plastic spring-dashpot, Ai, Chen, Rotter and Ooi 2011, Powder
Technol. 206, model C)::

    kr   = 2.25 kn mu_r^2 R*^2                  (kn: tangent normal stiffness)
    Mk  <- Mk - kr w dt,  |Mk| <= mu_r R* Fn    (spring, kept in the history)
    Md   = -eta_r 2 sqrt(Ir kr) w               (only while |Mk| is below the limit)
    Mr   = Mk + Md

with ``Ir = 1 / (1/(I_i + m_i r_i^2) + 1/(I_j + m_j r_j^2))`` (wall: ``I_i + m_i r_i^2``),
the inertia of the relative rolling mode about the contact point. ``inertia`` is the
scalar moment of inertia of each particle about its centre. History sign: ``hist[k]``
holds the spring torque on i; the pair listed as (j, i) sees ``-Mk``.

Parameters per material pair: ``constant_torque`` ``[mu_r]``; ``epsd`` ``[mu_r, eta_r]``.
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import numba
import numpy as np
from pydantic import Field

from granflow.interfaces import PluginConfig, RollingLaw

#: below this relative rotation rate [rad/s] the direction of w is meaningless
_OMEGA_TINY = 1e-12


@numba.njit(cache=True, fastmath=False, nogil=True)
def constant_torque_pair_kernel(row_start, col, pos, omega, radius, mass, inertia, material,
                                params, dt, fn, kn, hist, torque):
    n_rows = row_start.shape[0] - 1
    for i in range(n_rows):
        for k in range(row_start[i], row_start[i + 1]):
            if fn[k] <= 0.0:
                continue
            j = col[k]
            wx = omega[i, 0] - omega[j, 0]
            wy = omega[i, 1] - omega[j, 1]
            wz = omega[i, 2] - omega[j, 2]
            w = math.sqrt(wx * wx + wy * wy + wz * wz)
            if w <= _OMEGA_TINY:
                continue
            R = radius[i] * radius[j] / (radius[i] + radius[j])
            s = params[material[i], material[j], 0] * R * fn[k] / w
            torque[i, 0] -= s * wx
            torque[i, 1] -= s * wy
            torque[i, 2] -= s * wz
            torque[j, 0] += s * wx
            torque[j, 1] += s * wy
            torque[j, 2] += s * wz


@numba.njit(cache=True, fastmath=False, nogil=True)
def constant_torque_wall_kernel(n_wc, wc_particle, wc_material, wc_normal, wc_overlap,
                                wc_wall_omega, pos, omega, radius, mass, inertia, material,
                                params, dt, wc_fn, wc_kn, wc_hist, torque):
    for k in range(n_wc):
        if wc_fn[k] <= 0.0:
            continue
        i = wc_particle[k]
        wx = omega[i, 0] - wc_wall_omega[k, 0]
        wy = omega[i, 1] - wc_wall_omega[k, 1]
        wz = omega[i, 2] - wc_wall_omega[k, 2]
        w = math.sqrt(wx * wx + wy * wy + wz * wz)
        if w <= _OMEGA_TINY:
            continue
        s = params[material[i], wc_material[k], 0] * radius[i] * wc_fn[k] / w
        torque[i, 0] -= s * wx
        torque[i, 1] -= s * wy
        torque[i, 2] -= s * wz


@numba.njit(inline="always", cache=True)
def _epsd_torque(hist, k, wx, wy, wz, R, Ir, f, kn, mu_r, eta, dt):
    """Total rolling torque on i; updates the spring torque in hist[k, 0:3]."""
    kr = 2.25 * kn * mu_r * mu_r * R * R
    mx = hist[k, 0] - kr * wx * dt
    my = hist[k, 1] - kr * wy * dt
    mz = hist[k, 2] - kr * wz * dt
    m2 = mx * mx + my * my + mz * mz
    mlim = mu_r * R * f
    if m2 > mlim * mlim:
        # fully mobilised: the spring torque stays at the limit, no damping
        s = mlim / math.sqrt(m2)
        mx *= s
        my *= s
        mz *= s
        cr = 0.0
    else:
        cr = eta * 2.0 * math.sqrt(Ir * kr)
    hist[k, 0] = mx
    hist[k, 1] = my
    hist[k, 2] = mz
    return mx - cr * wx, my - cr * wy, mz - cr * wz


@numba.njit(cache=True, fastmath=False, nogil=True)
def epsd_pair_kernel(row_start, col, pos, omega, radius, mass, inertia, material, params, dt,
                     fn, kn, hist, torque):
    n_rows = row_start.shape[0] - 1
    for i in range(n_rows):
        for k in range(row_start[i], row_start[i + 1]):
            if fn[k] <= 0.0:
                for c in range(hist.shape[1]):
                    hist[k, c] = 0.0
                continue
            j = col[k]
            a = material[i]
            b = material[j]
            R = radius[i] * radius[j] / (radius[i] + radius[j])
            Ii = inertia[i] + mass[i] * radius[i] * radius[i]
            Ij = inertia[j] + mass[j] * radius[j] * radius[j]
            mx, my, mz = _epsd_torque(
                hist, k, omega[i, 0] - omega[j, 0], omega[i, 1] - omega[j, 1],
                omega[i, 2] - omega[j, 2], R, Ii * Ij / (Ii + Ij), fn[k], kn[k],
                params[a, b, 0], params[a, b, 1], dt)
            torque[i, 0] += mx
            torque[i, 1] += my
            torque[i, 2] += mz
            torque[j, 0] -= mx
            torque[j, 1] -= my
            torque[j, 2] -= mz


@numba.njit(cache=True, fastmath=False, nogil=True)
def epsd_wall_kernel(n_wc, wc_particle, wc_material, wc_normal, wc_overlap, wc_wall_omega,
                     pos, omega, radius, mass, inertia, material, params, dt, wc_fn, wc_kn,
                     wc_hist, torque):
    for k in range(n_wc):
        if wc_fn[k] <= 0.0:
            for c in range(wc_hist.shape[1]):
                wc_hist[k, c] = 0.0
            continue
        i = wc_particle[k]
        a = material[i]
        b = wc_material[k]
        mx, my, mz = _epsd_torque(
            wc_hist, k, omega[i, 0] - wc_wall_omega[k, 0], omega[i, 1] - wc_wall_omega[k, 1],
            omega[i, 2] - wc_wall_omega[k, 2], radius[i],
            inertia[i] + mass[i] * radius[i] * radius[i], wc_fn[k], wc_kn[k],
            params[a, b, 0], params[a, b, 1], dt)
        torque[i, 0] += mx
        torque[i, 1] += my
        torque[i, 2] += mz


class ConstantTorque(RollingLaw):
    """Directional constant rolling torque ``-mu_r R* Fn w/|w|``."""

    class Config(PluginConfig):
        type: Literal["constant_torque"] = "constant_torque"

    summary: ClassVar[str] = "constant directional rolling-resistance torque mu_r R* Fn"
    history_width: ClassVar[int] = 0
    parameter_names: ClassVar[tuple[str, ...]] = ("rolling_friction",)

    # staticmethod: a bare numba dispatcher would bind as a method on instance access
    pair_kernel = staticmethod(constant_torque_pair_kernel)
    wall_kernel = staticmethod(constant_torque_wall_kernel)

    def pair_parameters(self) -> np.ndarray:
        return np.ascontiguousarray(self.materials.rolling_friction, dtype=np.float64)[
            :, :, None].copy()


class EPSD(RollingLaw):
    """Elastic-plastic spring-dashpot rolling resistance (Ai et al. 2011)."""

    class Config(PluginConfig):
        type: Literal["epsd"] = "epsd"
        damping_ratio: float = Field(
            0.3, ge=0, description="rolling viscous damping ratio eta_r [-]")

    summary: ClassVar[str] = ("elastic-plastic spring-dashpot rolling resistance "
                              "(Ai et al. 2011)")
    history_width: ClassVar[int] = 3
    parameter_names: ClassVar[tuple[str, ...]] = ("rolling_friction", "damping_ratio")

    # staticmethod: a bare numba dispatcher would bind as a method on instance access
    pair_kernel = staticmethod(epsd_pair_kernel)
    wall_kernel = staticmethod(epsd_wall_kernel)

    def pair_parameters(self) -> np.ndarray:
        n = self.materials.count
        p = np.empty((n, n, 2))
        p[:, :, 0] = self.materials.rolling_friction
        p[:, :, 1] = self.config.damping_ratio
        return p
