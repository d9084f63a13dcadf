"""Hertz-Mindlin contact law with a history-dependent tangential spring.

Normal: ``Fn = 4/3 E* sqrt(R*) d^{3/2} - 2 sqrt(5/6) beta sqrt(Sn m*) vn`` clamped at zero,
``Sn = 2 E* sqrt(R* d)`` (the tangent stiffness dFn/dd), ``vn`` the normal relative
velocity (negative while approaching). ``beta`` is calibrated so that the clamped
collision rebounds with the requested restitution (:mod:`.restitution`).

Tangential (Mindlin no-slip): ``Ft = -kt xi - 2 sqrt(5/6) beta sqrt(kt m*) vt``,
``kt = St = 8 G* sqrt(R* d)``. ``xi`` is the incremental shear displacement kept in the
contact history: each step it is first rotated onto the current tangent plane (keeping
its length, so a contact rolling round a grain keeps its stored spring) and then
incremented by ``vt dt``. If ``|Ft| > mu Fn`` the force is scaled back to ``mu Fn`` along
the same direction and the spring is truncated to ``xi = -Ft / kt``, so that ``kt |xi|``
is exactly the Coulomb limit (sliding, no damping beyond the limit).

``stats`` is overwritten by each kernel call: [touching contacts, deepest overlap /
smaller radius, i, j] (0, 0, -1, -1 when nothing touches).

History sign: ``hist[k]`` holds ``xi`` of pair (i, j) as the shear displacement of i
relative to j. The same pair listed as (j, i) sees ``-xi``: a neighbour rebuild that
swaps the order of a pair negates its history (three ``negate`` history slots).

Parameters per material pair (``pair_parameters()[a, b]``)::

    0 E*      effective Young's modulus [Pa]
    1 G*      effective shear modulus [Pa]
    2 mu      sliding friction coefficient [-]
    3 beta_n  calibrated normal damping coefficient [-] (0 when e = 1)
    4 beta_t  tangential damping coefficient [-] (beta_n, or 0 without tangential damping)
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import numba
import numpy as np
from pydantic import Field

from granflow.contact.batch import contact_law_kernels
from granflow.interfaces import ContactLaw, HistorySlot, PluginConfig, vector_slots

from .restitution import hertz_collision, hertz_damping_coefficient, pair_damping
from .tangential import tangential_spring

#: 2 sqrt(5/6), the prefactor of the EDEM/LIGGGHTS damping form
_DAMP = 2.0 * math.sqrt(5.0 / 6.0)


@numba.njit(inline="always", error_model="numpy")
def _hm_force(hx, hy, hz, nx, ny, nz, delta, vx, vy, vz, R, m, E, G, mu, bn, bt, dt):
    """Normal force magnitude, tangent stiffness, tangential force on i, updated spring.

    ``(vx, vy, vz)`` is the relative velocity of i's surface over j's at the contact
    point; ``(hx, hy, hz)`` is the stored shear displacement; ``R``, ``m`` the effective
    radius and mass (a wall contact: the particle's). Scalars in and out, and no
    branches, so that the batched pair loop vectorises: the force function of
    :func:`granflow.contact.batch.contact_law_kernels` (3 history slots, 5 parameters).
    """
    sqrt_rd = math.sqrt(R * delta)
    sn = 2.0 * E * sqrt_rd
    kt = 8.0 * G * sqrt_rd
    vn = vx * nx + vy * ny + vz * nz
    vtx = vx - vn * nx
    vty = vy - vn * ny
    vtz = vz - vn * nz
    # 4/3 E* sqrt(R*) d^{3/2} == 2/3 Sn d; a dry contact never pulls
    fn = max((2.0 / 3.0) * sn * delta - _DAMP * bn * math.sqrt(sn * m) * vn, 0.0)
    hx, hy, hz, ftx, fty, ftz = tangential_spring(
        hx, hy, hz, nx, ny, nz, vtx, vty, vtz, kt, _DAMP * bt * math.sqrt(kt * m), mu * fn,
        dt)
    return fn, sn, ftx, fty, ftz, hx, hy, hz


#: the three kernels, from the skeleton of granflow.contact.batch around _hm_force, the
#: same passes that also sum each contact's dissipated power (the run's energy ledger,
#: granflow.engine.accuracy) and those that sum the work into the normal springs (every
#: run's energy balance)
(hertz_mindlin_pair_kernel, hertz_mindlin_threaded_kernel, hertz_mindlin_wall_kernel,
 hertz_mindlin_ledger_kernels, hertz_mindlin_balance_kernels) = contact_law_kernels(
    force=_hm_force, history=3, parameters=5, with_ledger=True, with_balance=True)


class HertzMindlin(ContactLaw):
    """Hertz normal, Mindlin no-slip tangential spring with history, Coulomb limit."""

    class Config(PluginConfig):
        type: Literal["hertz_mindlin"] = "hertz_mindlin"
        tangential_damping: bool = Field(
            True, description="damp the tangential spring with the normal damping coefficient")

    summary: ClassVar[str] = ("Hertz-Mindlin with tangential history, Coulomb limit and "
                              "damping calibrated to the restitution")
    #: the shear displacement xi of i relative to j: a vector, negated when the pair is
    #: seen from j
    history_slots: ClassVar[tuple[HistorySlot, ...]] = vector_slots("shear_displacement")
    #: names of the entries of pair_parameters()[a, b]
    parameter_names: ClassVar[tuple[str, ...]] = ("E_eff", "G_eff", "friction", "beta_n",
                                                  "beta_t")

    # staticmethod: a bare numba dispatcher would bind as a method on instance access
    pair_kernel = staticmethod(hertz_mindlin_pair_kernel)
    threaded_pair_kernel = staticmethod(hertz_mindlin_threaded_kernel)
    wall_kernel = staticmethod(hertz_mindlin_wall_kernel)
    #: (pair, threaded, wall) kernels of the fused energy ledger
    ledger_kernels = hertz_mindlin_ledger_kernels
    #: (pair, threaded, wall) kernels of every run's energy balance
    balance_kernels = hertz_mindlin_balance_kernels

    def pair_parameters(self) -> np.ndarray:
        mats = self.materials
        n = mats.count
        p = np.empty((n, n, len(self.parameter_names)))
        for a in range(n):
            for b in range(n):
                p[a, b, 0] = mats.effective_youngs_modulus(a, b)
                p[a, b, 1] = mats.effective_shear_modulus(a, b)
        p[:, :, 2] = mats.friction
        p[:, :, 3] = pair_damping(mats, hertz_damping_coefficient)
        p[:, :, 4] = p[:, :, 3] if self.config.tangential_damping else 0.0
        return p

    def spring_dashpot_form(self) -> np.ndarray:
        """The law in the form of :mod:`granflow.engine.contact_energy_kernels`, per
        material pair: Kn = 4/3 E* R*^(1/2), q = 3/2, kt = 8 G* R*^(1/2) d^(1/2), damping
        2 sqrt(5/6) beta sqrt(S m*)."""
        p = self.pair_parameters()
        form = np.empty(p.shape[:2] + (8,))
        form[:, :, 0] = 4.0 / 3.0 * p[:, :, 0]
        form[:, :, 1] = 0.5
        form[:, :, 2] = 1.5
        form[:, :, 3] = 8.0 * p[:, :, 1]
        form[:, :, 4] = 0.5
        form[:, :, 5] = _DAMP * p[:, :, 3]
        form[:, :, 6] = _DAMP * p[:, :, 4]
        form[:, :, 7] = p[:, :, 2]
        return form

    def _normal_stiffness(self, mat_i: int, mat_j: int, radius_eff: float) -> float:
        """kn of Fn = kn d^{3/2}."""
        return 4.0 / 3.0 * self.materials.effective_youngs_modulus(mat_i, mat_j) * math.sqrt(
            radius_eff)

    def _time_and_length(self, mat_i: int, mat_j: int, radius_eff: float, mass_eff: float,
                         speed: float) -> tuple[float, float]:
        """Scales T, L of the nondimensional collision (see :mod:`.restitution`)."""
        kn = self._normal_stiffness(mat_i, mat_j, radius_eff)
        T = (mass_eff / (kn * math.sqrt(speed))) ** 0.4
        return T, speed * T

    def contact_time(self, mat_i: int, mat_j: int, radius_eff: float, mass_eff: float,
                     speed: float) -> float:
        """Duration with a nonzero normal force.

        Undamped (e = 1): the closed form ``2.868 (m*^2 / (R* E*^2 v))^{1/5}``. Damped:
        the nondimensional clamped collision of :mod:`.restitution` (the time until the
        force first vanishes, shorter than the elastic one).
        """
        e = float(self.materials.restitution[mat_i, mat_j])
        if e == 1.0:
            E = self.materials.effective_youngs_modulus(mat_i, mat_j)
            return 2.868 * (mass_eff ** 2 / (radius_eff * E ** 2 * speed)) ** 0.2
        T, _ = self._time_and_length(mat_i, mat_j, radius_eff, mass_eff, speed)
        return hertz_collision(e).contact_time * T

    def max_overlap(self, mat_i: int, mat_j: int, radius_eff: float, mass_eff: float,
                    speed: float) -> float:
        """Largest overlap: ``(15 m* v^2 / (16 E* sqrt(R*)))^{2/5}`` undamped, else from
        the nondimensional clamped collision."""
        e = float(self.materials.restitution[mat_i, mat_j])
        if e == 1.0:
            E = self.materials.effective_youngs_modulus(mat_i, mat_j)
            return (15.0 * mass_eff * speed ** 2 / (16.0 * E * math.sqrt(radius_eff))) ** 0.4
        _, L = self._time_and_length(mat_i, mat_j, radius_eff, mass_eff, speed)
        return hertz_collision(e).max_overlap * L

    def critical_time_step(self, mat_i: int, mat_j: int, radius_eff: float, mass_eff: float,
                           overlap: float) -> float:
        """``2 / omega`` of the stiffer of the contact's two modes.

        Normal: ``omega^2 = Sn / m*``, ``Sn = dFn/dd = 2 E* sqrt(R* d)``. Tangential with
        the spheres free to spin: a solid sphere's contact point moves 3.5 times as far
        under a tangential force as its centre would (1/m + R^2/I = 3.5/m), so
        ``omega_t^2 = 3.5 St / m*`` with ``St = 8 G* sqrt(R* d)``; for nu = 0.3 that mode
        is about 1.7 times faster than the normal one and sets the bound.
        """
        E = self.materials.effective_youngs_modulus(mat_i, mat_j)
        G = self.materials.effective_shear_modulus(mat_i, mat_j)
        root = math.sqrt(radius_eff * max(overlap, 0.0))
        k = max(2.0 * E * root, 3.5 * 8.0 * G * root)
        if k == 0.0:
            return math.inf
        return 2.0 / math.sqrt(k / mass_eff)
