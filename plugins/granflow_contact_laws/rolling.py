"""Rolling resistance laws, run after the contact law on the same contacts.

Both act through a torque ``Mr`` added to particle i and subtracted from j (pairs), so
they exert no force and conserve angular momentum. The relative rotation rate is
``w = omega_i - omega_j`` for a pair and ``omega_i - omega_wall`` for a wall contact;
``R* = r_i r_j / (r_i + r_j)`` (wall: ``r_i``); ``Fn`` is the normal force the contact law
wrote (a contact with ``Fn == 0`` is apart). ``mu_r`` is the material pair's
``rolling_friction``. Only rolling is resisted: ``w`` is projected onto the contact's
tangent plane (``w - (w.n) n``), so a grain spinning about the contact normal (a twist,
e.g. a sphere spinning on the spot on a floor) feels no rolling torque; the EPSD spring
torque is kept in the tangent plane too (its normal part dropped each step).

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
holds the spring torque on i; the pair listed as (j, i) sees ``-Mk`` (three ``negate``
history slots).

Parameters per material pair: ``constant_torque`` ``[mu_r]``; ``epsd`` ``[mu_r, eta_r]``.
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import numba
import numpy as np
from pydantic import Field

from granflow.interfaces import HistorySlot, PluginConfig, RollingLaw, vector_slots

#: below this relative rotation rate [rad/s] the direction of w is meaningless
_OMEGA_TINY = 1e-12


@numba.njit(inline="always", cache=True)
def _unit(x, y, z):
    d = math.sqrt(x * x + y * y + z * z)
    return x / d, y / d, z / d


@numba.njit(inline="always", cache=True)
def _tangential(x, y, z, nx, ny, nz):
    """The part of (x, y, z) in the plane normal to the unit vector n."""
    p = x * nx + y * ny + z * nz
    return x - p * nx, y - p * ny, z - p * nz


@numba.njit(cache=True, fastmath=False, nogil=True)
def constant_torque_pair_kernel(row_start, col, pos, omega, radius, mass, inertia, material,
                                params, dt, fn, kn, hist, torque):
    n_rows = row_start.shape[0] - 1
    for i in range(n_rows):
        for k in range(row_start[i], row_start[i + 1]):
            if fn[k] <= 0.0:
                continue
            j = col[k]
            nx, ny, nz = _unit(pos[i, 0] - pos[j, 0], pos[i, 1] - pos[j, 1],
                               pos[i, 2] - pos[j, 2])
            wx, wy, wz = _tangential(omega[i, 0] - omega[j, 0], omega[i, 1] - omega[j, 1],
                                     omega[i, 2] - omega[j, 2], nx, ny, nz)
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
        wx, wy, wz = _tangential(omega[i, 0] - wc_wall_omega[k, 0],
                                 omega[i, 1] - wc_wall_omega[k, 1],
                                 omega[i, 2] - wc_wall_omega[k, 2], wc_normal[k, 0],
                                 wc_normal[k, 1], wc_normal[k, 2])
        w = math.sqrt(wx * wx + wy * wy + wz * wz)
        if w <= _OMEGA_TINY:
            continue
        s = params[material[i], wc_material[k], 0] * radius[i] * wc_fn[k] / w
        torque[i, 0] -= s * wx
        torque[i, 1] -= s * wy
        torque[i, 2] -= s * wz


@numba.njit(inline="always", cache=True)
def _epsd_torque(hist, k, wx, wy, wz, nx, ny, nz, R, Ir, f, kn, mu_r, eta, dt):
    """Total rolling torque on i; updates the spring torque in hist[k, 0:3].

    ``(wx, wy, wz)`` is already tangential; the stored spring loses its normal part."""
    kr = 2.25 * kn * mu_r * mu_r * R * R
    hx, hy, hz = _tangential(hist[k, 0], hist[k, 1], hist[k, 2], nx, ny, nz)
    mx = hx - kr * wx * dt
    my = hy - kr * wy * dt
    mz = hz - kr * wz * dt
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
            nx, ny, nz = _unit(pos[i, 0] - pos[j, 0], pos[i, 1] - pos[j, 1],
                               pos[i, 2] - pos[j, 2])
            wx, wy, wz = _tangential(omega[i, 0] - omega[j, 0], omega[i, 1] - omega[j, 1],
                                     omega[i, 2] - omega[j, 2], nx, ny, nz)
            mx, my, mz = _epsd_torque(
                hist, k, wx, wy, wz, nx, ny, nz, R, Ii * Ij / (Ii + Ij), fn[k], kn[k],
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
        nx = wc_normal[k, 0]
        ny = wc_normal[k, 1]
        nz = wc_normal[k, 2]
        wx, wy, wz = _tangential(omega[i, 0] - wc_wall_omega[k, 0],
                                 omega[i, 1] - wc_wall_omega[k, 1],
                                 omega[i, 2] - wc_wall_omega[k, 2], nx, ny, nz)
        mx, my, mz = _epsd_torque(
            wc_hist, k, wx, wy, wz, nx, ny, nz, radius[i],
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
    history_slots: ClassVar[tuple[HistorySlot, ...]] = ()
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
    #: the spring torque Mk on i: an axial vector, negated when the pair is seen from j
    #: (which receives -Mk, and whose relative rotation rate is -w)
    history_slots: ClassVar[tuple[HistorySlot, ...]] = vector_slots("spring_torque")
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
