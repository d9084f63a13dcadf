"""Linear spring-dashpot contact law (Cundall and Strack 1979).

Normal: ``Fn = kn d - 2 zeta sqrt(kn m*) vn`` clamped at zero, ``vn`` the normal relative
velocity (negative while approaching); ``zeta`` is calibrated so that the clamped
collision rebounds with the requested restitution (:mod:`.restitution`).

Tangential: ``Ft = -kt xi - 2 zeta sqrt(kt m*) vt`` (the same damping ratio as the normal
dashpot) with ``xi`` the incremental shear displacement kept in the contact history,
rotated onto the current tangent plane each step (length kept) and then incremented by
``vt dt``. Above the Coulomb limit the force is scaled back to ``mu Fn`` and the spring
truncated to ``xi = -Ft / kt``.

The default ``kt = 2/7 kn`` makes the tangential oscillation of a sphere (effective mass
2/7 m with its rotation) as fast as the normal one, so one time step suits both.

``stats`` is overwritten by each kernel call: [touching contacts, deepest overlap /
smaller radius, i, j] (0, 0, -1, -1 when nothing touches).

History sign: ``hist[k]`` holds ``xi`` of pair (i, j) as the shear displacement of i
relative to j; the same pair listed as (j, i) sees ``-xi`` (three ``negate`` slots).

Parameters per material pair (``pair_parameters()[a, b]``)::

    0 kn      normal stiffness [N/m]
    1 kt      tangential stiffness [N/m]
    2 mu      sliding friction coefficient [-]
    3 zeta_n  calibrated normal damping ratio [-] (0 when e = 1)
    4 zeta_t  tangential damping ratio [-] (= zeta_n)
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import numba
import numpy as np
from pydantic import Field

from granflow.contact.batch import contact_law_kernels
from granflow.interfaces import ContactLaw, HistorySlot, PluginConfig, vector_slots

from .restitution import linear_collision, linear_damping_ratio, pair_damping
from .tangential import tangential_spring


@numba.njit(inline="always", error_model="numpy")
def _lsd_force(hx, hy, hz, nx, ny, nz, delta, vx, vy, vz, R, m, kn, kt, mu, zn, zt, dt):
    """Normal force magnitude, stiffness, tangential force on i, updated spring (scalars
    in and out, no branches: the force function of
    :func:`granflow.contact.batch.contact_law_kernels`; ``R`` unused, ``m`` the effective
    mass, a wall contact's the particle's)."""
    vn = vx * nx + vy * ny + vz * nz
    vtx = vx - vn * nx
    vty = vy - vn * ny
    vtz = vz - vn * nz
    # a dry contact never pulls
    fn = max(kn * delta - 2.0 * zn * math.sqrt(kn * m) * vn, 0.0)
    hx, hy, hz, ftx, fty, ftz = tangential_spring(
        hx, hy, hz, nx, ny, nz, vtx, vty, vtz, kt, 2.0 * zt * math.sqrt(kt * m), mu * fn, dt)
    return fn, kn, ftx, fty, ftz, hx, hy, hz


#: the three kernels, from the skeleton of granflow.contact.batch around _lsd_force, the
#: same passes that also sum each contact's dissipated power (the run's energy ledger,
#: granflow.engine.accuracy) and those that sum the work into the normal springs (every
#: run's energy balance)
(linear_pair_kernel, linear_threaded_kernel, linear_wall_kernel, linear_ledger_kernels,
 linear_balance_kernels) = contact_law_kernels(
    force=_lsd_force, history=3, parameters=5, prefix="linear", with_ledger=True,
    with_balance=True)


class LinearSpringDashpot(ContactLaw):
    """Linear normal and tangential springs with dashpots, Coulomb limit (Cundall-Strack)."""

    class Config(PluginConfig):
        type: Literal["linear_spring_dashpot"] = "linear_spring_dashpot"
        normal_stiffness: float = Field(gt=0, description="normal spring stiffness kn [N/m]")
        tangential_stiffness: float | None = Field(
            None, gt=0, description="tangential spring stiffness kt [N/m]; default 2/7 kn")

    summary: ClassVar[str] = ("linear spring-dashpot (Cundall-Strack) with tangential "
                              "history and damping calibrated to the restitution")
    #: the shear displacement xi of i relative to j: a vector, negated when the pair is
    #: seen from j
    history_slots: ClassVar[tuple[HistorySlot, ...]] = vector_slots("shear_displacement")
    #: names of the entries of pair_parameters()[a, b]
    parameter_names: ClassVar[tuple[str, ...]] = ("kn", "kt", "friction", "zeta_n", "zeta_t")

    # staticmethod: a bare numba dispatcher would bind as a method on instance access
    pair_kernel = staticmethod(linear_pair_kernel)
    threaded_pair_kernel = staticmethod(linear_threaded_kernel)
    wall_kernel = staticmethod(linear_wall_kernel)
    #: (pair, threaded, wall) kernels of the fused energy ledger
    ledger_kernels = linear_ledger_kernels
    #: (pair, threaded, wall) kernels of every run's energy balance
    balance_kernels = linear_balance_kernels

    @property
    def normal_stiffness(self) -> float:
        return float(self.config.normal_stiffness)

    @property
    def tangential_stiffness(self) -> float:
        kt = self.config.tangential_stiffness
        return 2.0 / 7.0 * self.normal_stiffness if kt is None else float(kt)

    def pair_parameters(self) -> np.ndarray:
        mats = self.materials
        n = mats.count
        p = np.empty((n, n, len(self.parameter_names)))
        p[:, :, 0] = self.normal_stiffness
        p[:, :, 1] = self.tangential_stiffness
        p[:, :, 2] = mats.friction
        p[:, :, 3] = pair_damping(mats, linear_damping_ratio)
        p[:, :, 4] = p[:, :, 3]
        return p

    def spring_dashpot_form(self) -> np.ndarray:
        """The law in the form of :mod:`granflow.engine.contact_energy_kernels`, per
        material pair: Kn = kn, q = 1, kt constant, damping 2 zeta sqrt(k m*)."""
        p = self.pair_parameters()
        form = np.empty(p.shape[:2] + (8,))
        form[:, :, 0] = p[:, :, 0]
        form[:, :, 1] = 0.0
        form[:, :, 2] = 1.0
        form[:, :, 3] = p[:, :, 1]
        form[:, :, 4] = 0.0
        form[:, :, 5] = 2.0 * p[:, :, 3]
        form[:, :, 6] = 2.0 * p[:, :, 4]
        form[:, :, 7] = p[:, :, 2]
        return form

    def contact_time(self, mat_i: int, mat_j: int, radius_eff: float, mass_eff: float,
                     speed: float) -> float:
        """Duration with a nonzero normal force: ``pi sqrt(m*/kn)`` undamped, else from
        the nondimensional clamped collision of :mod:`.restitution`."""
        T = math.sqrt(mass_eff / self.normal_stiffness)
        e = float(self.materials.restitution[mat_i, mat_j])
        if e == 1.0:
            return math.pi * T
        return linear_collision(e).contact_time * T

    def max_overlap(self, mat_i: int, mat_j: int, radius_eff: float, mass_eff: float,
                    speed: float) -> float:
        """``v sqrt(m*/kn)`` undamped, else from the nondimensional clamped collision."""
        L = speed * math.sqrt(mass_eff / self.normal_stiffness)
        e = float(self.materials.restitution[mat_i, mat_j])
        if e == 1.0:
            return L
        return linear_collision(e).max_overlap * L

    def critical_time_step(self, mat_i: int, mat_j: int, radius_eff: float, mass_eff: float,
                           overlap: float) -> float:
        """``2 / omega`` of the stiffer mode: normal ``kn / m*`` or tangential with the
        spheres free to spin, ``3.5 kt / m*`` (a solid sphere's contact point has
        mobility 1/m + R^2/I = 3.5/m)."""
        k = max(self.normal_stiffness, 3.5 * self.tangential_stiffness)
        return 2.0 / math.sqrt(k / mass_eff)
