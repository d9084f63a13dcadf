"""ADEM joint springs of softening bodies (Natsui et al. 2019, Sec. 2.2, Eqs. 17-21)::

    bonds:
      - type: joint_springs
        connection_length: 1.5          # x the pair's mean diameter (r_i + r_j)
        materials:
          ore:
            stiffness: 0.1              # k_a,n [N/m]; or a schedule:
            # schedule: [[0.0, 1.0], [0.3, 1.0], [0.6, 0.01]]   # [time s, k N/m], linear
            shear_ratio: 1.0            # k_a,s / k_a,n
            damping_ratio: 0.3          # dashpots as a fraction of critical, 2 sqrt(k m*)
            spin_damping_ratio: 0.0     # dashpot on relative spin (not Natsui's; see below)
            break_strain: null          # tensile strain that breaks a bond (off)

Which spheres are joined: when the simulation starts, every pair of sub-spheres of one
softening body (a ``bodies`` insertion with ``rigid: false``) whose centres are within
``connection_length (r_i + r_j)`` (1.5 d for equal spheres, Natsui) gets one joint
spring, whatever the material of other bodies. Sub-spheres of different bodies are
never joined.

The sub-spheres of a softening body are free spheres (``body = -1``, integrated one by
one, contact mass their own), each with the mass of the volume it stands for (a lattice
fill's cube, rho d_p^3, Natsui Eq. 16, so that the body weighs rho N d_p^3 = rho V). They
*do* touch each other through the study's contact law, with the un-softened Young's
modulus, as Natsui evaluates every contact with the modulus before softening and lets
only the joint springs carry the deformation: on the lattice of spacing d_p = sub-sphere
diameter the neighbours just touch when the body is made, so the contacts exert nothing
on the undeformed body, and once softened they are what keeps the sub-spheres from
passing through each other (at k_a = 0.001 N/m one 4 mm ore sub-sphere weighs ~40 times
k_a d_p, so springs alone would let the body collapse into a puddle of interpenetrating
spheres).

Forces (on sphere i; r' = x_i - x_j now, r = r' at creation, n' = r'/|r'|, n0 = r/|r|):

* normal, Natsui Eqs. (17), (20): ``F_n = -k_n d_n - eta_n v_n`` with
  ``d_n = (1 - |r|/|r'|) r' = (|r'| - |r|) n'``, from the potential
  ``U_n = k_n (|r'| - |r|)^2 / 2``;
* shear, Natsui Eqs. (18), (19), (21): ``d_s = d_a - d_n = |r| n' - r``. ``-k_s d_s`` as
  written is not the gradient of any potential (its part along n' is second order in the
  rotation of the bond), so an undamped body would not conserve energy exactly. We use
  the force of ``U_s = k_s |d_s|^2 / 2 = k_s |r|^2 (1 - n'.n0)``,
  ``F_s = k_s |r|^2/|r'| (n0 - (n'.n0) n')``, which equals the tangential part of
  ``-k_s d_s`` to first order in the strain (they differ by the factor |r|/|r'| and by
  Eq. 21's second-order radial part). Like Eq. 21, it resists rotation of a bond relative
  to its direction at creation (the reference r is fixed in the world frame), so a
  softening body resists rotating as a whole and its joint springs exert a net torque:
  a limitation of Natsui's formulation, kept;
* dashpots: ``-eta_n (v.n') n' - eta_s (v - (v.n') n')`` with v = v_i - v_j and
  ``eta = 2 zeta sqrt(k m*)``, m* the pair's reduced mass, zeta ``damping_ratio``
  (Natsui gives no value).

Forces act at the sphere centres, as in Eqs. (17)-(21), so the springs exert no torque.
Then a sub-sphere's spin is coupled to nothing but its contacts, and inside a body at
rest the sub-spheres touch at zero overlap, without friction: a spin picked up in an
impact never decays (measured in the layered bed: all of the 4.3e-4 J kinetic energy
left at rest was sub-sphere spin, up to 389 rad/s). Such spins move nothing, but they
spoil kinetic-energy rest criteria. ``spin_damping_ratio`` (default 0: Natsui as
written) adds, beyond Natsui, a dashpot on the relative spin of joined spheres, torque
``-eta_r (w_i - w_j)`` on i and the opposite on j, ``eta_r = 2 zeta_r sqrt(k_s |r|^2
I*)`` (I* the pair's reduced moment of inertia, k_s |r|^2 the rotational stiffness of
the shear spring's lever). It conserves angular momentum, only dissipates and leaves a
body turning as a whole alone, but it also resists sub-spheres rolling over each other:
at 0.5 the ore lump of ``tests/plugins/granflow_bodies/test_bodies.py`` ends 0.71 instead
of 0.81 flattened at k_a = 0.001 N/m (and the same, 0.34 / 0.35, at 0.1).

Softening number (Natsui Appendix A): ``Sf = rho g d^2 / k`` with the mode change at
``Sf = 12/pi`` (gravity dominates above). It is reported per material, at the first and
last scheduled stiffness, twice: as Natsui applies it, with d the body's
volume-equivalent diameter d_v and k = k_a (his estimate k = 5.4 N/m for d = 23 mm,
rho = 3950 kg/m^3), and with k the body's spring constant in the gravity direction for
a lattice of spacing d_p, K = k_a d_v / d_p (d_v/d_p springs in series, (d_v/d_p)^2
columns side by side), i.e. ``Sf_body = rho g d_v d_p / k_a``.
``tests/plugins/granflow_bodies/test_bodies.py`` measures which one marks the flattening
of a body on a plate.

Energy: the springs' elastic energy (``U_n + U_s`` above) is potential energy to the
stability guard (:meth:`JointSprings.potential_energy`), so an undamped body that trades
motion for stretch balances. A stiffness schedule changes U without any motion (U is
linear in k_a,n at a fixed shape, as k_a,s = ratio k_a,n): that change, and the energy
of a bond that breaks, go into ``sim.energy_injected`` (put in / taken out). Bonds that
vanish with their removed spheres take their energy along uncounted (the guard's budget
only grows by it).

Output (the output hook): a group ``joint_springs`` with, per frame, the springs in
place and broken, the mean, largest and smallest normal strain ``(|r'| - |r|)/|r|``,
the mean and largest shear strain ``|n' - n0|`` (the shear spring's ``|d_s|/|r|``), the
elastic energy and each material's normal stiffness.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numba
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from granflow.interfaces import (
    Bond,
    OutputDeclaration,
    OutputDimension,
    OutputVariable,
    PluginConfig,
)
from granflow.io.study import StudyError
from granflow.plugin.fields import NonNegative, Positive

from .insertion import layouts

#: Sf at which gravity and elasticity balance (Natsui Eq. A5)
SF_BALANCE = 12.0 / math.pi
#: largest dt * omega_max of the stiffest bonded sphere accepted (velocity Verlet is
#: stable below 2; a tenth of that keeps the bonds' oscillation resolved)
MAX_DT_OMEGA = 0.2


@numba.njit(inline="always")
def _bond_strain(pos, i, j, r0):
    """Separation x_i - x_j, its length, the rest length |r0| and the normal strain."""
    dx = pos[i, 0] - pos[j, 0]
    dy = pos[i, 1] - pos[j, 1]
    dz = pos[i, 2] - pos[j, 2]
    length = math.sqrt(dx * dx + dy * dy + dz * dz)
    l0 = math.sqrt(r0[0] ** 2 + r0[1] ** 2 + r0[2] ** 2)
    return dx, dy, dz, length, l0, (length - l0) / l0


@numba.njit(cache=True)
def joint_spring_forces(n_bonds, bi, bj, r0, material, mred, ired, active, kn, ks, zeta,
                        zeta_r, brk, pos, vel, omega, force, torque, out):
    """Add the joint-spring forces (and spin-dashpot torques) of the active bonds.

    Per material m: ``kn[m]``, ``ks[m]`` [N/m], ``zeta[m]`` damping ratio of the
    dashpots, ``zeta_r[m]`` of the spin dashpot, ``brk[m]`` tensile strain that breaks a
    bond (inf: never). Per bond: ``mred`` and ``ired`` the
    reduced mass and moment of inertia of the pair. ``out`` receives [potential energy,
    bonds broken in this call, largest tensile strain, the dashpots' power (what they
    take from the motion, >= 0, at the velocities given) [W]]."""
    energy = 0.0
    damped = 0.0
    broken = 0
    smax = -np.inf
    for k in range(n_bonds):
        if not active[k]:
            continue
        i = bi[k]
        j = bj[k]
        m = material[k]
        dx, dy, dz, length, l0, strain = _bond_strain(pos, i, j, r0[k])
        if strain > smax:
            smax = strain
        if strain > brk[m]:
            active[k] = False
            broken += 1
            continue
        nx = dx / length
        ny = dy / length
        nz = dz / length
        n0x = r0[k, 0] / l0
        n0y = r0[k, 1] / l0
        n0z = r0[k, 2] / l0
        c = nx * n0x + ny * n0y + nz * n0z
        k_n = kn[m]
        k_s = ks[m]
        fnormal = -k_n * (length - l0)
        a = k_s * l0 * l0 / length
        fx = fnormal * nx + a * (n0x - c * nx)
        fy = fnormal * ny + a * (n0y - c * ny)
        fz = fnormal * nz + a * (n0z - c * nz)
        vx = vel[i, 0] - vel[j, 0]
        vy = vel[i, 1] - vel[j, 1]
        vz = vel[i, 2] - vel[j, 2]
        vn = vx * nx + vy * ny + vz * nz
        eta_n = 2.0 * zeta[m] * math.sqrt(k_n * mred[k])
        eta_s = 2.0 * zeta[m] * math.sqrt(k_s * mred[k])
        fx -= eta_n * vn * nx + eta_s * (vx - vn * nx)
        fy -= eta_n * vn * ny + eta_s * (vy - vn * ny)
        fz -= eta_n * vn * nz + eta_s * (vz - vn * nz)
        damped += eta_n * vn * vn + eta_s * (vx * vx + vy * vy + vz * vz - vn * vn)
        force[i, 0] += fx
        force[i, 1] += fy
        force[i, 2] += fz
        force[j, 0] -= fx
        force[j, 1] -= fy
        force[j, 2] -= fz
        # dashpot on the relative spin: torques equal and opposite
        eta_r = 2.0 * zeta_r[m] * math.sqrt(k_s * l0 * l0 * ired[k])
        for a in range(3):
            t = -eta_r * (omega[i, a] - omega[j, a])
            damped -= t * (omega[i, a] - omega[j, a])
            torque[i, a] += t
            torque[j, a] -= t
        energy += 0.5 * k_n * (length - l0) ** 2 + k_s * l0 * l0 * (1.0 - c)
    out[0] = energy
    out[1] = broken
    out[2] = smax
    out[3] = damped


@numba.njit(cache=True)
def joint_spring_unit_energy(n_bonds, bi, bj, r0, material, active, shear_ratio, pos, out):
    """Elastic energy per unit normal stiffness of the active bonds, per material:
    ``out[m] = sum (|r'| - |r|)^2 / 2 + ratio_m |r|^2 (1 - n'.n0)`` [m^2], so that the
    energy at stiffness k is ``sum_m k_m out[m]`` (what a stiffness change puts in)."""
    out[:] = 0.0
    for k in range(n_bonds):
        if not active[k]:
            continue
        i = bi[k]
        j = bj[k]
        dx = pos[i, 0] - pos[j, 0]
        dy = pos[i, 1] - pos[j, 1]
        dz = pos[i, 2] - pos[j, 2]
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        l0 = math.sqrt(r0[k, 0] ** 2 + r0[k, 1] ** 2 + r0[k, 2] ** 2)
        c = (dx * r0[k, 0] + dy * r0[k, 1] + dz * r0[k, 2]) / (length * l0)
        m = material[k]
        out[m] += 0.5 * (length - l0) ** 2 + shear_ratio[m] * l0 * l0 * (1.0 - c)


@numba.njit(cache=True)
def joint_spring_strains(n_bonds, bi, bj, r0, active, pos, out):
    """Strain statistics of the active bonds, one pass: ``out`` receives [count, mean,
    mean absolute, largest and smallest normal strain (|r'| - |r|)/|r|, mean and largest
    shear strain |n' - n0|] (NaN statistics when no bond is active)."""
    count = 0
    s_sum = 0.0
    s_abs = 0.0
    s_max = -np.inf
    s_min = np.inf
    g_sum = 0.0
    g_max = -np.inf
    for k in range(n_bonds):
        if not active[k]:
            continue
        dx, dy, dz, length, l0, strain = _bond_strain(pos, bi[k], bj[k], r0[k])
        ex = dx / length - r0[k, 0] / l0
        ey = dy / length - r0[k, 1] / l0
        ez = dz / length - r0[k, 2] / l0
        shear = math.sqrt(ex * ex + ey * ey + ez * ez)
        count += 1
        s_sum += strain
        s_abs += abs(strain)
        s_max = max(s_max, strain)
        s_min = min(s_min, strain)
        g_sum += shear
        g_max = max(g_max, shear)
    out[0] = count
    if count == 0:
        out[1:] = np.nan
        return
    out[1] = s_sum / count
    out[2] = s_abs / count
    out[3] = s_max
    out[4] = s_min
    out[5] = g_sum / count
    out[6] = g_max


def _set_mass(sim, rows: np.ndarray, mass: np.ndarray) -> None:
    """Give free sub-spheres the mass they stand for (a lattice cube's, Natsui Eq. 16),
    keeping the energy reference of the stability guard right."""
    st = sim.state
    g = np.asarray(sim.gravity, dtype=np.float64)
    before = _energy(st, rows, g)
    st.mass[rows] = mass
    st.contact_mass[rows] = mass
    st.inv_mass[rows] = 1.0 / mass
    st.inertia[rows] = 0.4 * mass * st.radius[rows] ** 2
    st.inv_inertia[rows] = 1.0 / st.inertia[rows]
    sim.energy_reference += _energy(st, rows, g) - before


def _energy(st, rows, g) -> float:
    m = st.mass[rows]
    return (0.5 * float((m[:, None] * st.velocity[rows] ** 2).sum()
                        + (st.inertia[rows, None] * st.angular_velocity[rows] ** 2).sum())
            - float((m[:, None] * st.position[rows] * g).sum()))


class JointMaterial(BaseModel):
    """Joint springs of one material."""

    model_config = ConfigDict(extra="forbid")

    stiffness: Positive | None = Field(None, description="k_a,n [N/m]")
    schedule: list[tuple[NonNegative, Positive]] | None = Field(
        None, description="[[time s, k_a,n N/m], ...]: linear in time, constant outside")
    shear_ratio: NonNegative = Field(1.0, description="k_a,s / k_a,n")
    damping_ratio: NonNegative = Field(0.3, description="dashpots / critical")
    spin_damping_ratio: NonNegative = Field(
        0.0, description="dashpot on the relative spin of joined spheres / critical "
        "(not in Natsui's model; 0: off)")
    break_strain: Positive | None = Field(None, description="tensile strain that breaks "
                                          "a bond; none: bonds never break (Natsui)")

    @model_validator(mode="after")
    def _one(self) -> JointMaterial:
        if (self.stiffness is None) == (self.schedule is None):
            raise ValueError("give exactly one of stiffness or schedule")
        if self.schedule is not None:
            if len(self.schedule) == 0:
                raise ValueError("schedule is empty")
            times = [t for t, _ in self.schedule]
            if any(b <= a for a, b in zip(times, times[1:], strict=False)):
                raise ValueError(f"schedule times {times} do not increase")
        return self

    def at(self, time: float) -> float:
        if self.stiffness is not None:
            return self.stiffness
        t = np.array([p[0] for p in self.schedule])
        k = np.array([p[1] for p in self.schedule])
        return float(np.interp(time, t, k))

    def extremes(self) -> tuple[float, float, float]:
        """(first, last, largest) stiffness."""
        if self.stiffness is not None:
            return self.stiffness, self.stiffness, self.stiffness
        k = [p[1] for p in self.schedule]
        return k[0], k[-1], max(k)


class JointSprings(Bond):
    summary = "ADEM joint springs joining the sub-spheres of softening bodies (Natsui)"

    class Config(PluginConfig):
        type: Literal["joint_springs"] = "joint_springs"
        materials: dict[str, JointMaterial] = Field(
            description="joint properties by material name (the softening bodies' "
            "material)")
        connection_length: Positive = Field(
            1.5, description="sub-spheres closer than this x (r_i + r_j) get a joint [-], "
            "> 0")
        body_field: str | None = Field(
            None, pattern=r"^[A-Za-z_][A-Za-z0-9_]*$", description="register an integer "
            "per-particle field of this name (written to every frame) holding the index of "
            "the softening body each sub-sphere belongs to (0, 1, ...; -1: none), for "
            "analyses that treat a body as one (pore_flow's bodies_closed); default: none")

    def __init__(self, config: Config, materials) -> None:
        super().__init__(config, materials)
        names = materials.names
        bad = [m for m in config.materials if m not in names]
        if bad:
            raise ValueError(f"materials: {bad[0]!r} is not a defined material; defined: "
                             f"{', '.join(names)}")
        self.n = 0
        self.bi = np.zeros(0, np.int64)
        self.bj = np.zeros(0, np.int64)
        self.id_i = np.zeros(0, np.int64)
        self.id_j = np.zeros(0, np.int64)
        self.r0 = np.zeros((0, 3))
        self.material = np.zeros(0, np.int64)
        self.mred = np.zeros(0)
        self.ired = np.zeros(0)
        self.active = np.zeros(0, np.bool_)
        nm = materials.count
        self._kn = np.zeros(nm)
        self._ks = np.zeros(nm)
        self._zeta = np.zeros(nm)
        self._zeta_r = np.zeros(nm)
        self._brk = np.full(nm, np.inf)
        self._shear = np.zeros(nm)
        for name, jm in config.materials.items():
            m = names.index(name)
            self._shear[m] = jm.shear_ratio
            self._zeta[m] = jm.damping_ratio
            self._zeta_r[m] = jm.spin_damping_ratio
            if jm.break_strain is not None:
                self._brk[m] = jm.break_strain
        self._out = np.zeros(4)
        self._unit = np.zeros(nm)
        #: the normal stiffness of the last force evaluation (NaN: none yet), to count
        #: what a schedule puts in
        self._kn_last = np.full(nm, np.nan)
        #: potential energy of the joint springs at the last force evaluation [J]
        self.energy = 0.0
        self.broken = 0
        self.max_strain = 0.0
        self._seen = (-1, -1)
        #: per material name: dict of softening numbers and sizes (see the module notes)
        self.softening_numbers: dict[str, dict[str, float]] = {}

    # -------------------------------------------------------------- setup
    def attach(self, sim) -> None:
        st = sim.state
        names = sim.materials.names
        soft = [lay for lay in layouts(sim) if not lay.rigid]
        rigid = [lay for lay in layouts(sim) if lay.rigid]
        if rigid and not any(i.type_name() == "rigid_bodies" for i in sim.integrators):
            raise StudyError(f"{rigid[0].location}: rigid bodies need the rigid_bodies "
                             f"integrator (integration: - type: rigid_bodies); without it "
                             f"their sub-spheres would be loose spheres")
        if not soft:
            raise StudyError("bonds: joint_springs is listed but no `bodies` insertion makes "
                             "softening bodies (rigid: false)")
        bi, bj, r0, mat = [], [], [], []
        sizes: dict[int, list[tuple[float, float]]] = {}
        if self.config.body_field is not None:
            try:
                sim.register_field(self.config.body_field, 0, np.int64, -1, True, "1",
                                   "index of the softening body the sub-sphere belongs to "
                                   "(-1: none)")
            except ValueError as exc:
                raise StudyError(f"bonds: joint_springs.body_field: {exc}") from None
        from scipy.spatial import cKDTree  # here: 0.3 s of every start otherwise

        soft_body = 0
        for lay in soft:
            name = names[lay.material]
            if name not in self.config.materials:
                raise StudyError(f"{lay.location}: softening bodies of material {name!r} "
                                 f"have no joint springs; add {name} to "
                                 f"bonds.joint_springs.materials")
            r_t = lay.template.radii
            reach = self.config.connection_length * 2.0 * float(r_t.max())
            tree = cKDTree(lay.template.centres)
            pairs = tree.query_pairs(reach, output_type="ndarray")
            if len(pairs):
                d = np.linalg.norm(lay.template.centres[pairs[:, 0]]
                                   - lay.template.centres[pairs[:, 1]], axis=1)
                keep = d <= self.config.connection_length * (r_t[pairs[:, 0]]
                                                             + r_t[pairs[:, 1]]) * (1 + 1e-9)
                pairs = pairs[keep]
            rho = float(sim.materials.density[lay.material])
            for b in range(lay.count):
                rows = lay.members(b)
                _set_mass(sim, rows, rho * lay.template.member_volume * lay.scale[b] ** 3)
                if self.config.body_field is not None:
                    getattr(st, self.config.body_field)[rows] = soft_body
                soft_body += 1
                i, j = rows[pairs[:, 0]], rows[pairs[:, 1]]
                bi.append(i)
                bj.append(j)
                r0.append(st.position[i] - st.position[j])
                mat.append(np.full(len(i), lay.material, np.int64))
                d_p = 2.0 * float(np.mean(st.radius[rows]))
                d_v = lay.template.volume_equivalent_diameter * float(lay.scale[b])
                sizes.setdefault(lay.material, []).append((d_v, d_p))
        self.bi = np.ascontiguousarray(np.concatenate(bi)) if bi else np.zeros(0, np.int64)
        self.bj = np.ascontiguousarray(np.concatenate(bj)) if bj else np.zeros(0, np.int64)
        self.r0 = (np.ascontiguousarray(np.concatenate(r0)) if r0 else np.zeros((0, 3)))
        self.material = np.concatenate(mat) if mat else np.zeros(0, np.int64)
        self.n = len(self.bi)
        self.id_i = st.ids[self.bi].copy()
        self.id_j = st.ids[self.bj].copy()
        mi, mj = st.mass[self.bi], st.mass[self.bj]
        self.mred = mi * mj / (mi + mj)
        ii, ij = st.inertia[self.bi], st.inertia[self.bj]
        self.ired = ii * ij / (ii + ij)
        self.active = np.ones(self.n, np.bool_)
        self._seen = (st.n, st.next_id)
        self._check_dt(sim)
        self._report(sim, sizes)

    def _check_dt(self, sim) -> None:
        """dt against the stiffest bonded sphere (Gershgorin bound of the bond stiffness):
        omega_i^2 <= sum over i's bonds of k_max (1/m_i + 1/m_j)."""
        if self.n == 0:
            return
        st = sim.state
        names = sim.materials.names
        kmax = np.zeros(sim.materials.count)
        for name, jm in self.config.materials.items():
            kmax[names.index(name)] = jm.extremes()[2] * max(1.0, jm.shear_ratio)
        k = kmax[self.material]
        inv = 1.0 / st.mass[self.bi] + 1.0 / st.mass[self.bj]
        w2 = np.zeros(st.n)
        np.add.at(w2, self.bi, k * inv)
        np.add.at(w2, self.bj, k * inv)
        omega = float(np.sqrt(w2.max()))
        if sim.dt * omega > MAX_DT_OMEGA:
            raise StudyError(
                f"run.dt: {sim.dt:.4g} s is too long for the joint springs: the stiffest "
                f"bonded sphere oscillates at up to {omega:.4g} rad/s and dt omega = "
                f"{sim.dt * omega:.3g} > {MAX_DT_OMEGA}; use dt <= "
                f"{MAX_DT_OMEGA / omega:.3g} s or softer springs")

    def _report(self, sim, sizes: dict[int, list[tuple[float, float]]]) -> None:
        g = float(np.linalg.norm(sim.gravity))
        names = sim.materials.names
        for m, pairs in sizes.items():
            name = names[m]
            jm = self.config.materials[name]
            rho = float(sim.materials.density[m])
            d_v = float(np.mean([p[0] for p in pairs]))
            d_p = float(np.mean([p[1] for p in pairs]))
            k0, k1, _ = jm.extremes()
            info = {"density": rho, "d_v": d_v, "d_p": d_p, "k_first": k0, "k_last": k1,
                    "bonds": int(np.count_nonzero(self.material == m))}
            for tag, k in (("first", k0), ("last", k1)):
                info[f"Sf_{tag}"] = rho * g * d_v**2 / k
                info[f"Sf_body_{tag}"] = rho * g * d_v * d_p / k
            self.softening_numbers[name] = info
            sim.messages.append(
                f"joint_springs: {name}: {len(pairs)} softening bodies, {info['bonds']} "
                f"bonds, d_v = {d_v:.4g} m, d_p = {d_p:.4g} m; softening number Sf = "
                f"rho g d_v^2/k_a = {info['Sf_first']:.4g} -> {info['Sf_last']:.4g}, "
                f"body-scale Sf = rho g d_v d_p/k_a = {info['Sf_body_first']:.4g} -> "
                f"{info['Sf_body_last']:.4g} (gravity dominates above 12/pi = "
                f"{SF_BALANCE:.4g})")

    # -------------------------------------------------------------- forces
    def _sync(self, sim) -> None:
        st = sim.state
        if self._seen == (st.n, st.next_id):
            return
        ids = st.ids[: st.n]
        i = np.searchsorted(ids, self.id_i)
        j = np.searchsorted(ids, self.id_j)
        ok = (i < st.n) & (j < st.n)
        ok[ok] &= (ids[i[ok]] == self.id_i[ok]) & (ids[j[ok]] == self.id_j[ok])
        keep = np.flatnonzero(ok)
        self.bi, self.bj = i[keep].astype(np.int64), j[keep].astype(np.int64)
        for f in ("id_i", "id_j", "r0", "material", "mred", "ired", "active"):
            setattr(self, f, np.ascontiguousarray(getattr(self, f)[keep]))
        self.n = len(keep)
        self._seen = (st.n, st.next_id)

    def stiffness_at(self, time: float) -> None:
        names = self.materials.names
        for name, jm in self.config.materials.items():
            m = names.index(name)
            self._kn[m] = jm.at(time)
            self._ks[m] = self._kn[m] * jm.shear_ratio

    def add_forces(self, sim) -> None:
        self._sync(sim)
        if self.n == 0:
            self.energy = 0.0
            return
        # forces are those at t + dt (the step's new positions)
        self.stiffness_at(sim.time + sim.dt)
        st = sim.state
        breakable = bool(np.isfinite(self._brk).any())
        was_active = self.active.copy() if breakable else None
        joint_spring_forces(self.n, self.bi, self.bj, self.r0, self.material, self.mred,
                            self.ired, self.active, self._kn, self._ks, self._zeta,
                            self._zeta_r, self._brk, st.position, st.velocity, st.angular_velocity,
                            st.force, st.torque, self._out)
        self.energy = float(self._out[0])
        self.broken += int(self._out[1])
        self.max_strain = float(self._out[2])
        # what the dashpots took over the step, at the velocities the force pass sees
        # (the half-step ones: first order in dt, where the contacts' books are exact)
        sim.book_dissipation(float(self._out[3]) * sim.dt, "joint_springs dashpots")
        before = self.active if was_active is None else was_active
        prev = self._kn_last
        if np.isfinite(prev).all() and not np.array_equal(prev, self._kn):
            # the schedule changed U at this shape by sum_m (k_now - k_before) e_m (for the
            # bonds that broke just now too: they held energy until they broke)
            joint_spring_unit_energy(self.n, self.bi, self.bj, self.r0, self.material,
                                     before, self._shear, st.position, self._unit)
            sim.energy_injected += float((self._kn - prev) @ self._unit)
        self._kn_last = self._kn.copy()
        if was_active is not None and self._out[1] > 0:
            # a bond that breaks takes its energy out of the bodies' mechanical energy
            sim.energy_injected -= self._energy_of(st.position, was_active & ~self.active)

    def potential_energy(self) -> float:
        return self.energy

    def _energy_of(self, pos: np.ndarray, which: np.ndarray) -> float:
        """Elastic energy [J] of the bonds ``which`` (mask) at the present stiffness."""
        active = np.ascontiguousarray(which)
        joint_spring_unit_energy(self.n, self.bi, self.bj, self.r0, self.material, active,
                                 self._shear, pos, self._unit)
        return float(self._kn @ self._unit)

    # -------------------------------------------------------------- output
    def output_variables(self, sim) -> OutputDeclaration | None:
        g = "joint_springs/"
        t = ("time",)

        def series(name: str, units: str, long_name: str, dtype: str = "f8",
                   dims: tuple[str, ...] = t) -> OutputVariable:
            return OutputVariable(g + name, dims, units, long_name, dtype)

        return OutputDeclaration(
            dimensions=[OutputDimension(g + "joint_material", len(self.config.materials))],
            variables=[
                series("material_name", "1", "material of the springs", "str",
                       ("joint_material",)),
                series("bond_count", "1", "joint springs in place", "i8"),
                series("broken_count", "1", "joint springs broken so far", "i8"),
                series("mean_normal_strain", "1", "mean normal strain (|r'| - |r|)/|r|"),
                series("mean_abs_normal_strain", "1", "mean absolute normal strain"),
                series("max_normal_strain", "1", "largest normal strain (stretch > 0)"),
                series("min_normal_strain", "1", "smallest normal strain (compression < 0)"),
                series("mean_shear_strain", "1", "mean shear strain |n' - n0|"),
                series("max_shear_strain", "1", "largest shear strain |n' - n0|"),
                series("elastic_energy", "J", "elastic energy of the joint springs"),
                series("normal_stiffness", "N m-1", "normal stiffness k_a,n",
                       dims=("time", "joint_material")),
            ],
            static={g + "material_name": list(self.config.materials)},
            group_attrs={"joint_springs": {
                "description": "ADEM joint springs of softening bodies (Natsui et al. 2019)",
                "connection_length": self.config.connection_length}},
        )

    def frame_output(self, sim) -> dict[str, Any]:
        self._sync(sim)  # particles may have gone since the force evaluation
        stats = np.zeros(7)
        joint_spring_strains(self.n, self.bi, self.bj, self.r0, self.active,
                             sim.state.position, stats)
        names = self.materials.names
        g = "joint_springs/"
        out: dict[str, Any] = {
            g + "bond_count": int(stats[0]),
            g + "broken_count": self.broken,
            g + "elastic_energy": self.energy,
            g + "normal_stiffness": [self._kn[names.index(m)] for m in self.config.materials],
        }
        keys = ("mean_normal_strain", "mean_abs_normal_strain", "max_normal_strain",
                "min_normal_strain", "mean_shear_strain", "max_shear_strain")
        out.update({g + k: float(v) for k, v in zip(keys, stats[1:], strict=True)})
        return out

    @property
    def active_count(self) -> int:
        return int(np.count_nonzero(self.active))

    # -------------------------------------------------------------- checkpoints
    def state_arrays(self) -> dict[str, np.ndarray]:
        return {"id_i": self.id_i.copy(), "id_j": self.id_j.copy(), "r0": self.r0.copy(),
                "material": self.material.copy(), "mred": self.mred.copy(),
                "ired": self.ired.copy(), "active": self.active.copy(),
                "broken": np.array([self.broken], np.int64), "kn_last": self._kn_last.copy()}

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        for f in ("id_i", "id_j", "r0", "material", "mred", "ired", "active"):
            setattr(self, f, np.ascontiguousarray(arrays[f]))
        self.broken = int(arrays["broken"][0])
        if "kn_last" in arrays:  # older checkpoints: the first step counts no schedule work
            self._kn_last = np.asarray(arrays["kn_last"], dtype=np.float64).copy()
        self.bi = np.zeros(len(self.id_i), np.int64)
        self.bj = np.zeros(len(self.id_j), np.int64)
        self.n = len(self.id_i)
        self._seen = (-1, -1)
