"""Two contact laws and an operation living outside granflow (the operation:
:mod:`.operations`).

``example_linear_elastic``: a frictionless linear spring. It shows everything a
third-party law needs: a Config with a ``type`` tag, numba kernels with the argument
lists of :class:`granflow.interfaces.ContactLaw` (here made by granflow's kernel skeleton,
:func:`granflow.contact.batch.contact_law_kernels`, around one force function), and
registration through the ``granflow`` entry-point group. No damping: restitution is 1 by
design.

``example_hysteretic_spring``: a law with a history that is not all vectors, and kernels
written out by hand (four history floats are more than the skeleton's batch holds). Normal
force after Walton and Braun (1986): loading along ``k1 d``, unloading and reloading
along ``k2 (d - d0)`` with ``d0 = d_max (1 - k1/k2)``, so ``Fn = max(0, min(k1 d,
k2 (d - d0)))`` and a binary collision rebounds with ``e = sqrt(k1/k2)``; tangential: a
linear spring ``Ft = -kt xi`` on the shear displacement, limited to ``mu Fn``. Its
history is the largest overlap reached, ``d_max`` (a quantity of the pair: ``keep`` when
the pair is seen from the other particle), and ``xi`` (a vector of i relative to j:
``negate``), declared as ``history_slots``.
"""

from __future__ import annotations

import math
from typing import Literal

import numba
import numpy as np
from pydantic import Field, model_validator

from granflow.contact.batch import (
    add_pair_contact,
    add_wall_contact,
    clear_wall_contact,
    contact_law_kernels,
    deeper,
    pair_contact,
    wall_geometry,
    write_stats,
)
from granflow.hooks import hookimpl
from granflow.interfaces import ContactLaw, HistorySlot, PluginConfig, vector_slots

from .operations import ConstantPush


@numba.njit(inline="always", error_model="numpy")
def _linear_elastic_force(nx, ny, nz, delta, vx, vy, vz, R, m, stiffness, dt):
    """Normal force, its stiffness and the tangential force (none) of a touching contact:
    all a law on granflow's kernel skeleton writes."""
    return stiffness * delta, stiffness, 0.0, 0.0, 0.0


# the pair, threaded and wall kernels, made by granflow's skeleton around the force: no
# history, one parameter (the stiffness, pair_parameters()[a, b, 0])
_pair_kernel, _threaded_kernel, _wall_kernel = contact_law_kernels(
    force=_linear_elastic_force, history=0, parameters=1, prefix="example_linear_elastic")


class LinearElastic(ContactLaw):
    """F = k overlap along the normal; no friction, no damping."""

    summary = "frictionless linear spring (example third-party law)"
    history_slots = ()  # no per-contact history

    class Config(PluginConfig):
        type: Literal["example_linear_elastic"] = "example_linear_elastic"
        stiffness: float = Field(description="normal stiffness [N/m]", gt=0)

    # staticmethod: a bare numba dispatcher would bind as a method on instance access
    pair_kernel = staticmethod(_pair_kernel)
    threaded_pair_kernel = staticmethod(_threaded_kernel)
    wall_kernel = staticmethod(_wall_kernel)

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


@numba.njit(inline="always")
def _hysteretic_force(hist, k, delta, nx, ny, nz, vx, vy, vz, k1, k2, kt, mu, dt):
    """Normal force magnitude, tangent normal stiffness and tangential force on i of a
    touching contact; updates its history ``hist[k] = (d_max, xi_x, xi_y, xi_z)``."""
    d_max = max(hist[k, 0], delta)
    d0 = d_max * (1.0 - k1 / k2)
    loading = k1 * delta
    unloading = k2 * (delta - d0)
    fn = max(0.0, min(loading, unloading))
    kn = k1 if loading <= unloading else k2
    # shear displacement: kept in the tangent plane, incremented by the sliding velocity
    vn = vx * nx + vy * ny + vz * nz
    hn = hist[k, 1] * nx + hist[k, 2] * ny + hist[k, 3] * nz
    hx = hist[k, 1] - hn * nx + (vx - vn * nx) * dt
    hy = hist[k, 2] - hn * ny + (vy - vn * ny) * dt
    hz = hist[k, 3] - hn * nz + (vz - vn * nz) * dt
    ftx = -kt * hx
    fty = -kt * hy
    ftz = -kt * hz
    ft = math.sqrt(ftx * ftx + fty * fty + ftz * ftz)
    limit = mu * fn
    if ft > limit:  # sliding: the force at the Coulomb limit, the spring truncated to it
        s = limit / ft
        ftx *= s
        fty *= s
        ftz *= s
        hx = -ftx / kt
        hy = -fty / kt
        hz = -ftz / kt
    hist[k, 0] = d_max
    hist[k, 1] = hx
    hist[k, 2] = hy
    hist[k, 3] = hz
    return fn, kn, ftx, fty, ftz


@numba.njit(cache=True, nogil=True)
def _hysteretic_pair_kernel(row_start, col, pos, vel, omega, radius, mass, material, params,
                            dt, hist, fn_out, kn_out, force, torque, stats):
    # granflow.contact.batch's scalar pair helpers: the contact frame, and adding the force
    # and torques to both particles
    touching = 0
    deepest = (0.0, -1, -1)
    for i in range(row_start.shape[0] - 1):
        for k in range(row_start[i], row_start[i + 1]):
            j = col[k]
            delta, nx, ny, nz, ai, aj, vx, vy, vz = pair_contact(i, j, pos, vel, omega,
                                                                 radius)
            if delta <= 0.0:
                clear_wall_contact(k, hist, fn_out, kn_out)  # apart: the history ends
                continue
            touching += 1
            deepest = deeper(deepest, delta / min(radius[i], radius[j]), i, j)
            p = params[material[i], material[j]]
            fn, kn, ftx, fty, ftz = _hysteretic_force(hist, k, delta, nx, ny, nz, vx, vy,
                                                      vz, p[0], p[1], p[2], p[3], dt)
            fn_out[k] = fn
            kn_out[k] = kn
            add_pair_contact(i, j, nx, ny, nz, ai, aj, fn, ftx, fty, ftz, force, torque)
    write_stats(stats, touching, deepest)


@numba.njit(cache=True, nogil=True)
def _hysteretic_wall_kernel(n_wc, wc_particle, wc_material, wc_wall, wc_normal, wc_overlap,
                            wc_point, wc_wall_vel, pos, vel, omega, radius, mass, material,
                            params, dt, wc_hist, wc_fn, wc_kn, force, torque, wall_force,
                            stats):
    # granflow.contact.batch's wall-contact helpers: the contact frame, and adding the
    # force to the particle and the wall
    touching = 0
    deepest = (0.0, -1, -1)
    for k in range(n_wc):
        if wc_overlap[k] <= 0.0:
            clear_wall_contact(k, wc_hist, wc_fn, wc_kn)
            continue
        i, delta, nx, ny, nz, ai, vx, vy, vz = wall_geometry(
            k, wc_particle, wc_normal, wc_overlap, wc_wall_vel, vel, omega, radius)
        p = params[material[i], wc_material[k]]
        fn, kn, ftx, fty, ftz = _hysteretic_force(wc_hist, k, delta, nx, ny, nz, vx, vy, vz,
                                                  p[0], p[1], p[2], p[3], dt)
        deepest = add_wall_contact(k, i, wc_wall[k], delta, nx, ny, nz, ai, fn, kn, ftx, fty,
                                   ftz, radius, wc_fn, wc_kn, force, torque, wall_force,
                                   deepest)
        touching += 1
    write_stats(stats, touching, deepest)


class HystereticSpring(ContactLaw):
    """Walton-Braun hysteretic normal spring (``e = sqrt(k1/k2)``) and a linear tangential
    spring with a Coulomb limit; the history keeps the largest overlap."""

    summary = "hysteretic (Walton-Braun) spring with friction (example third-party law)"
    #: d_max belongs to the pair (kept when it is seen from the other particle); the shear
    #: displacement of i relative to j is a vector (negated). history_width follows: 4
    history_slots = (HistorySlot("max_overlap", "keep"), *vector_slots("shear_displacement"))

    class Config(PluginConfig):
        type: Literal["example_hysteretic_spring"] = "example_hysteretic_spring"
        loading_stiffness: float = Field(description="k1, normal loading stiffness [N/m]",
                                         gt=0)
        unloading_stiffness: float = Field(
            description="k2 >= k1, normal unloading stiffness [N/m]; e = sqrt(k1/k2)", gt=0)
        tangential_stiffness: float = Field(description="kt [N/m]", gt=0)

        @model_validator(mode="after")
        def _unloading_not_softer(self):
            if self.unloading_stiffness < self.loading_stiffness:
                raise ValueError(
                    f"unloading_stiffness {self.unloading_stiffness} N/m is below "
                    f"loading_stiffness {self.loading_stiffness} N/m; it must be >= it "
                    "(e = sqrt(k1/k2) <= 1)")
            return self

    pair_kernel = staticmethod(_hysteretic_pair_kernel)
    wall_kernel = staticmethod(_hysteretic_wall_kernel)

    def pair_parameters(self) -> np.ndarray:
        c = self.config
        n = self.materials.count
        p = np.empty((n, n, 4))
        p[:, :, 0] = c.loading_stiffness
        p[:, :, 1] = c.unloading_stiffness
        p[:, :, 2] = c.tangential_stiffness
        p[:, :, 3] = self.materials.friction
        return p

    def _omega(self, stiffness: float, mass_eff: float) -> float:
        return math.sqrt(stiffness / mass_eff)

    def contact_time(self, mat_i, mat_j, radius_eff, mass_eff, speed):
        """Half a period on k1 (loading) plus half on k2 (unloading), until Fn = 0."""
        c = self.config
        return 0.5 * math.pi * (1.0 / self._omega(c.loading_stiffness, mass_eff)
                                + 1.0 / self._omega(c.unloading_stiffness, mass_eff))

    def max_overlap(self, mat_i, mat_j, radius_eff, mass_eff, speed):
        return speed / self._omega(self.config.loading_stiffness, mass_eff)

    def critical_time_step(self, mat_i, mat_j, radius_eff, mass_eff, overlap):
        """``2/omega`` of the stiffer mode: the unloading spring, or the tangential one
        with the spheres free to spin (mobility 3.5/m)."""
        c = self.config
        k = max(c.unloading_stiffness, 3.5 * c.tangential_stiffness)
        return 2.0 / self._omega(k, mass_eff)


@hookimpl
def granflow_register(registry):
    registry.add("contact", LinearElastic)
    registry.add("contact", HystereticSpring)
    registry.add("operation", ConstantPush)
