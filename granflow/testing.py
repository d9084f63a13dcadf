"""Contract checks for contact and rolling laws, callable from a plugin's own tests.

A law author checks a :class:`~granflow.interfaces.ContactLaw` (or
:class:`~granflow.interfaces.RollingLaw`) without the full simulation::

    from granflow import testing

    def test_my_law():
        testing.check_restitution(MyLaw, {"type": "my_law"})
        testing.check_energy_conservation(MyLaw, {"type": "my_law"})
        testing.check_newton_third_law(MyLaw, {"type": "my_law"})
        testing.check_history_sign(MyLaw, {"type": "my_law"})

Each check raises ``AssertionError`` with a message saying what failed and returns what
it measured. They run :class:`TwoBody`, a small velocity-Verlet driver of two spheres
(``geometry="pair"``) or one sphere above the plane wall ``z = 0`` (``"wall"``) that calls
the law's ``pair_kernel`` / ``wall_kernel`` directly with hand-built neighbour and
wall-contact arrays, one contact-law call per step, the rolling law right after it.

Integration: ``v += a dt/2; x += v dt; forces(x, v); v += a dt/2`` (the forces see the
half-step velocity, as in the simulation kernel).

History convention checked by :func:`check_history_sign`: the history of pair (i, j)
seen as pair (j, i) is transformed as the law's ``history_slots`` declare, column by
column (``negate``, ``keep``, ``reset``; a law that sets only ``history_width``: all
negated), exactly as the neighbour list carries it over a rebuild (override with
``swap_history``).

For operations and other stateful plugins, :func:`run_straight_and_resumed` runs a
study straight through and interrupted then resumed from its restart file, so a test can
compare the two ends (they must agree bit for bit).

This module imports neither pytest nor any built-in plugin.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from granflow.engine.materials import MaterialTable
from granflow.interfaces import ContactLaw, PluginConfig, RollingLaw

__all__ = [
    "Collision",
    "TwoBody",
    "check_energy_conservation",
    "check_history_sign",
    "check_newton_third_law",
    "check_restitution",
    "collide",
    "contact_duration",
    "effective_radius_mass",
    "make_law",
    "material_table",
    "swap_declared",
]

#: default test grain: 1 mm glass-like sphere with a soft (DEM-typical) modulus
RADIUS = 1e-3
DENSITY = 2500.0
YOUNGS_MODULUS = 1e7
POISSONS_RATIO = 0.25


def material_table(n: int = 1, *, names: Sequence[str] | None = None,
                   density: float | Sequence[float] = DENSITY,
                   youngs_modulus: float | Sequence[float] = YOUNGS_MODULUS,
                   poissons_ratio: float | Sequence[float] = POISSONS_RATIO,
                   restitution: float | np.ndarray = 0.5, friction: float | np.ndarray = 0.5,
                   rolling_friction: float | np.ndarray = 0.0) -> MaterialTable:
    """A :class:`MaterialTable` of ``n`` materials; scalars are broadcast (pair tables
    to (n, n))."""
    def per_material(x: Any) -> np.ndarray:
        return np.broadcast_to(np.asarray(x, dtype=np.float64), (n,)).copy()

    def per_pair(x: Any) -> np.ndarray:
        table = np.broadcast_to(np.asarray(x, dtype=np.float64), (n, n)).copy()
        if not np.array_equal(table, table.T, equal_nan=True):
            raise ValueError("pair tables must be symmetric")
        return table

    return MaterialTable(
        names=tuple(names) if names is not None else tuple(f"m{k}" for k in range(n)),
        density=per_material(density), youngs_modulus=per_material(youngs_modulus),
        poissons_ratio=per_material(poissons_ratio), restitution=per_pair(restitution),
        friction=per_pair(friction), rolling_friction=per_pair(rolling_friction))


def make_law(law_cls: type, config: PluginConfig | Mapping[str, Any] | None,
             materials: MaterialTable) -> Any:
    """Instantiate a law from a config object, a mapping (validated) or None (defaults)."""
    if config is None:
        config = law_cls.Config()
    elif isinstance(config, Mapping):
        config = law_cls.Config.model_validate(dict(config))
    return law_cls(config, materials)


@dataclass
class Collision:
    """What :func:`collide` measured."""

    dt: float
    steps: int
    #: first touch to separation (overlap back to zero), interpolated between steps
    #: (exact in the force-free flight before and after)
    contact_time: float
    #: steps with a nonzero normal force times dt (step resolution)
    force_time: float
    #: largest overlap (parabola through the three samples around the peak)
    max_overlap: float
    #: -(normal relative velocity after) / (before), along the initial normal
    restitution: float
    vel_before: np.ndarray
    vel_after: np.ndarray
    omega_before: np.ndarray
    omega_after: np.ndarray
    kinetic_before: float
    kinetic_after: float


class TwoBody:
    """Two spheres (``"pair"``) or a sphere above the plane wall z = 0 (``"wall"``).

    Body 0 is the upper sphere. In ``"pair"`` mode the pair is listed as (0, 1), or
    (1, 0) after :meth:`swap_order`. Arrays are the kernel's: ``pos, vel, omega, force,
    torque`` (bodies, 3), ``hist`` (1, width), ``fn``/``kn`` (1,). ``swap_history``
    transforms both histories on a swap; None: each law's declared slot transforms.
    """

    def __init__(self, law: ContactLaw, *, rolling: RollingLaw | None = None,
                 geometry: str = "pair", radius: Sequence[float] = (RADIUS, RADIUS),
                 material: Sequence[int] = (0, 0), wall_material: int = 0,
                 gravity: Sequence[float] = (0.0, 0.0, 0.0),
                 wall_velocity: Sequence[float] = (0.0, 0.0, 0.0),
                 swap_history: Callable[[np.ndarray], np.ndarray] | None = None) -> None:
        if geometry not in ("pair", "wall"):
            raise ValueError(f"geometry must be 'pair' or 'wall', got {geometry!r}")
        self.law = law
        self.rolling = rolling
        # through the class: a bare numba dispatcher class attribute would bind as a
        # method on instance access, a staticmethod works either way
        self._contact_pair = type(law).pair_kernel
        self._contact_wall = type(law).wall_kernel
        self._rolling_pair = None if rolling is None else type(rolling).pair_kernel
        self._rolling_wall = None if rolling is None else type(rolling).wall_kernel
        self.geometry = geometry
        nb = 2 if geometry == "pair" else 1
        mats = law.materials
        self.radius = np.array(radius[:nb], dtype=np.float64)
        self.material = np.array(material[:nb], dtype=np.int32)
        self.mass = mats.density[self.material] * 4.0 / 3.0 * math.pi * self.radius ** 3
        self.inertia = 0.4 * self.mass * self.radius ** 2
        self.pos = np.zeros((nb, 3))
        self.vel = np.zeros((nb, 3))
        self.omega = np.zeros((nb, 3))
        self.force = np.zeros((nb, 3))
        self.torque = np.zeros((nb, 3))
        self.gravity = np.asarray(gravity, dtype=np.float64)
        self.params = np.ascontiguousarray(law.pair_parameters(), dtype=np.float64)
        self.rolling_params = (None if rolling is None else np.ascontiguousarray(
            rolling.pair_parameters(), dtype=np.float64))
        self.hist = np.zeros((1, law.history_width))
        self.rolling_hist = np.zeros((1, 0 if rolling is None else rolling.history_width))
        self.fn = np.zeros(1)
        self.kn = np.zeros(1)
        self.stats = np.zeros(4)
        self.swap_history = swap_history
        self._swap = law.history_swap_multipliers()
        self._rolling_swap = (np.zeros(0) if rolling is None
                              else rolling.history_swap_multipliers())
        self.swapped = False
        self._set_order()
        # wall contact buffers (one plane, at most one contact)
        self.wall_force = np.zeros((1, 3))
        self.wc_particle = np.zeros(1, np.int64)
        self.wc_material = np.full(1, wall_material, np.int32)
        self.wc_wall = np.zeros(1, np.int64)
        self.wc_normal = np.array([[0.0, 0.0, 1.0]])
        self.wc_overlap = np.zeros(1)
        self.wc_point = np.zeros((1, 3))
        self.wc_wall_vel = np.array([wall_velocity], dtype=np.float64)
        self.wc_wall_omega = np.zeros((1, 3))
        self.n_wc = 0
        self.time = 0.0

    def _set_order(self) -> None:
        if self.swapped:
            self.row_start = np.array([0, 0, 1], np.int64)
            self.col = np.array([0], np.int64)
        else:
            self.row_start = np.array([0, 1, 1], np.int64)
            self.col = np.array([1], np.int64)

    def swap_order(self) -> None:
        """List the pair the other way round, transforming its histories."""
        self.swapped = not self.swapped
        self._set_order()
        if self.swap_history is not None:
            self.hist[:] = self.swap_history(self.hist)
            self.rolling_hist[:] = self.swap_history(self.rolling_hist)
        else:
            self.hist[:] = swap_declared(self.hist, self._swap)
            self.rolling_hist[:] = swap_declared(self.rolling_hist, self._rolling_swap)

    def overlap(self) -> float:
        if self.geometry == "pair":
            return float(self.radius.sum() - np.linalg.norm(self.pos[0] - self.pos[1]))
        return float(self.radius[0] - self.pos[0, 2])

    def kinetic_energy(self) -> float:
        return float(0.5 * np.sum(self.mass[:, None] * self.vel ** 2)
                     + 0.5 * np.sum(self.inertia[:, None] * self.omega ** 2))

    def compute_forces(self, dt: float) -> None:
        """Zero and recompute forces and torques at the current state."""
        self.force[:] = 0.0
        self.torque[:] = 0.0
        self.wall_force[:] = 0.0
        self.stats[:] = 0.0
        if self.geometry == "pair":
            self._contact_pair(self.row_start, self.col, self.pos, self.vel, self.omega,
                                 self.radius, self.mass, self.material, self.params, dt,
                                 self.hist, self.fn, self.kn, self.force, self.torque,
                                 self.stats)
            if self.rolling is not None:
                self._rolling_pair(self.row_start, self.col, self.pos, self.omega,
                                   self.radius, self.mass, self.inertia, self.material,
                                   self.rolling_params, dt, self.fn, self.kn,
                                   self.rolling_hist, self.torque)
        else:
            delta = self.overlap()
            # the wall geometry lists only touching contacts; a lost contact loses history
            self.n_wc = 1 if delta > 0.0 else 0
            if self.n_wc == 0:
                self.hist[:] = 0.0
                self.rolling_hist[:] = 0.0
                self.fn[:] = 0.0
                self.kn[:] = 0.0
            self.wc_overlap[0] = delta
            self.wc_point[0] = (self.pos[0, 0], self.pos[0, 1], 0.0)
            self._contact_wall(self.n_wc, self.wc_particle, self.wc_material, self.wc_wall,
                               self.wc_normal, self.wc_overlap, self.wc_point,
                               self.wc_wall_vel, self.pos, self.vel, self.omega,
                               self.radius, self.mass, self.material, self.params, dt,
                               self.hist, self.fn, self.kn, self.force, self.torque,
                               self.wall_force, self.stats)
            if self.rolling is not None:
                self._rolling_wall(self.n_wc, self.wc_particle, self.wc_material,
                                   self.wc_normal, self.wc_overlap, self.wc_wall_omega,
                                   self.pos, self.omega, self.radius, self.mass,
                                   self.inertia, self.material, self.rolling_params, dt,
                                   self.fn, self.kn, self.rolling_hist, self.torque)
        self.force += self.mass[:, None] * self.gravity

    def step(self, dt: float) -> None:
        """One velocity-Verlet step (forces must be current: call compute_forces once
        before the first step)."""
        self.vel += 0.5 * dt * self.force / self.mass[:, None]
        self.omega += 0.5 * dt * self.torque / self.inertia[:, None]
        self.pos += dt * self.vel
        self.compute_forces(dt)
        self.vel += 0.5 * dt * self.force / self.mass[:, None]
        self.omega += 0.5 * dt * self.torque / self.inertia[:, None]
        self.time += dt


def swap_declared(hist: np.ndarray, multipliers: np.ndarray) -> np.ndarray:
    """``hist`` (m, width) as seen from the other particle, column c multiplied by
    ``multipliers[c]`` (a law's ``history_swap_multipliers()``: -1 negate, +1 keep, 0
    reset to exactly zero): what the neighbour list does to a pair found the other way
    round."""
    with np.errstate(invalid="ignore"):  # 0 x inf in a reset column, replaced by 0
        return np.where(multipliers != 0.0, hist * multipliers, 0.0)


def _place(body: TwoBody, speed: float, angle: float, spin: Sequence[float],
           gap: float) -> None:
    """Bodies ``gap`` apart along z, closing at ``speed`` at ``angle`` from the normal."""
    s, c = math.sin(angle), math.cos(angle)
    r = body.radius
    if body.geometry == "pair":
        body.pos[1] = 0.0
        body.pos[0] = (0.0, 0.0, r[0] + r[1] + gap)
        body.vel[0] = (0.5 * speed * s, 0.0, -0.5 * speed * c)
        body.vel[1] = -body.vel[0]
        body.omega[0] = spin
        body.omega[1] = -np.asarray(spin)
    else:
        body.pos[0] = (0.0, 0.0, r[0] + gap)
        body.vel[0] = (speed * s, 0.0, -speed * c)
        body.omega[0] = spin


def collide(law: ContactLaw, *, geometry: str = "pair", speed: float = 1.0,
            angle: float = 0.0, spin: Sequence[float] = (0.0, 0.0, 0.0), dt: float,
            rolling: RollingLaw | None = None, radius: Sequence[float] = (RADIUS, RADIUS),
            onset_phase: float = 0.37, swap_every: int = 0,
            swap_history: Callable[[np.ndarray], np.ndarray] | None = None,
            max_steps: int = 200_000,
            on_step: Callable[[TwoBody], None] | None = None) -> Collision:
    """Run one free binary collision (no gravity) and measure it.

    ``angle`` is the impact angle from the normal (radians); ``spin`` the initial angular
    velocity of body 0 (body 1 gets the opposite). ``onset_phase`` in [0, 1) sets where in
    a step the first touch falls (the discrete result depends on it at O(dt)).
    ``swap_every > 0`` swaps the pair order every that many steps while in contact,
    transforming the history with ``swap_history`` (default: the laws' declared slot
    transforms).
    ``on_step(body)`` is called after each step.
    """
    body = TwoBody(law, rolling=rolling, geometry=geometry, radius=radius,
                   swap_history=swap_history)
    # start 3 + onset_phase steps of approach away
    _place(body, speed, angle, spin, gap=(3.0 + onset_phase) * speed * math.cos(angle) * dt)
    normal_speed = speed * math.cos(angle)
    vel0, omega0, ke0 = body.vel.copy(), body.omega.copy(), body.kinetic_energy()
    body.compute_forces(dt)
    t_touch = t_sep = math.nan
    overlaps = [body.overlap()]
    force_steps = 0
    contact_steps = 0
    for step in range(1, max_steps + 1):
        body.step(dt)
        delta = body.overlap()
        overlaps.append(delta)
        if on_step is not None:
            on_step(body)
        if body.fn[0] > 0.0:
            force_steps += 1
        prev = overlaps[-2]
        if math.isnan(t_touch):
            if delta > 0.0:
                t_touch = (step - 1 + prev / (prev - delta)) * dt
        else:
            contact_steps += 1
            if swap_every and contact_steps % swap_every == 0 and geometry == "pair":
                body.swap_order()
            if delta <= 0.0:
                t_sep = (step - 1 + prev / (prev - delta)) * dt
                break
    else:
        raise AssertionError(f"collision did not end within {max_steps} steps of {dt:g} s")
    # a last step apart so the velocities are the free-flight ones
    body.step(dt)
    ov = np.array(overlaps)
    k = int(np.argmax(ov))
    peak = ov[k]
    if 0 < k < len(ov) - 1:
        a, b, c = ov[k - 1], ov[k], ov[k + 1]
        denom = a - 2.0 * b + c
        if denom < 0.0:
            peak = b - 0.125 * (a - c) ** 2 / denom
    if geometry == "pair":
        vn_after = float(body.vel[0, 2] - body.vel[1, 2])
    else:
        vn_after = float(body.vel[0, 2])
    return Collision(dt=dt, steps=step, contact_time=t_sep - t_touch,
                     force_time=force_steps * dt, max_overlap=float(peak),
                     restitution=vn_after / normal_speed, vel_before=vel0,
                     vel_after=body.vel.copy(), omega_before=omega0,
                     omega_after=body.omega.copy(), kinetic_before=ke0,
                     kinetic_after=body.kinetic_energy())


def effective_radius_mass(law: ContactLaw, geometry: str,
                          radius: Sequence[float] = (RADIUS, RADIUS)) -> tuple[float, float]:
    """(R*, m*) of the test grains: the pair's, or the sphere's against a wall."""
    body = TwoBody(law, geometry=geometry, radius=radius)
    if geometry == "pair":
        r, m = body.radius, body.mass
        return float(r[0] * r[1] / (r[0] + r[1])), float(m[0] * m[1] / (m[0] + m[1]))
    return float(body.radius[0]), float(body.mass[0])


def contact_duration(law: ContactLaw, geometry: str = "pair", speed: float = 1.0) -> float:
    """The law's ``contact_time`` for the test grains, or, where the law does not
    implement it, a duration measured with a step refined until >= 100 steps."""
    R, m = effective_radius_mass(law, geometry)
    try:
        return float(law.contact_time(0, 0, R, m, speed))
    except NotImplementedError:
        pass
    dt = 1e-8
    for _ in range(40):
        try:
            res = collide(law, geometry=geometry, speed=speed, dt=dt, max_steps=20_000)
        except AssertionError:
            dt *= 10.0
            continue
        if res.contact_time >= 100 * dt:
            return res.contact_time
        dt = res.contact_time / 200.0 if res.contact_time > 0 else dt / 10.0
    raise AssertionError("could not measure the contact duration of the law")


def _laws(law_cls: type, config: Any, materials: MaterialTable,
          contact: tuple[type, Any] | None) -> tuple[ContactLaw, RollingLaw | None]:
    """(contact law, rolling law or None) for a check of ``law_cls``."""
    if issubclass(law_cls, RollingLaw):
        if contact is None:
            raise TypeError("checking a RollingLaw needs contact=(ContactLawClass, config)")
        return make_law(contact[0], contact[1], materials), make_law(law_cls, config,
                                                                      materials)
    return make_law(law_cls, config, materials), None


def check_restitution(law_cls: type[ContactLaw], config: Any = None,
                      e_values: Sequence[float] = (0.1, 0.3, 0.5, 0.7, 0.9),
                      tol: float = 0.01, *, geometries: Sequence[str] = ("pair", "wall"),
                      speeds: Sequence[float] = (0.5, 2.0), dt_fraction: float = 0.002,
                      onset_phases: Sequence[float] = (0.1, 0.5, 0.9),
                      materials: Mapping[str, Any] | None = None) -> dict:
    """Head-on collisions rebound with the requested restitution within ``tol``
    (relative) at every speed (the obtained e must not depend on speed) and wherever in a
    step the first touch falls, with the step ``dt_fraction`` of the contact time.

    The default step, 0.2 % of the contact time, is small on purpose: velocity Verlet
    with the half-step velocity in the dashpot, and a contact that starts inside a step,
    has an O(dt) error in e. For the built-in laws at 2 % of the contact time it reaches
    -3.8 % (Hertz) and -7.8 % (linear dashpot, whose force jumps at first touch) for
    e = 0.1; at 0.2 % it is below 0.8 %, so a miss at the default means a calibration
    error rather than a time-step one. ``materials``: extra
    :func:`material_table` arguments. Returns ``{(geometry, e, speed, phase): e}``."""
    obtained: dict = {}
    failures = []
    for e in e_values:
        mats = material_table(**{**(materials or {}), "restitution": e})
        law = make_law(law_cls, config, mats)
        for geometry in geometries:
            for v in speeds:
                dt = dt_fraction * contact_duration(law, geometry, v)
                for phase in onset_phases:
                    got = collide(law, geometry=geometry, speed=v, dt=dt,
                                  onset_phase=phase).restitution
                    obtained[(geometry, e, v, phase)] = got
                    if not abs(got - e) <= tol * e:
                        failures.append(f"{geometry} e={e:g} v={v:g} m/s phase={phase:g}: "
                                        f"obtained {got:.5f} ({(got - e) / e:+.2%})")
    if failures:
        raise AssertionError(f"{law_cls.__name__}: restitution off by more than {tol:.1%} "
                             f"at dt = {dt_fraction:g} contact time: " + "; ".join(failures))
    return obtained


def check_energy_conservation(law_cls: type[ContactLaw], config: Any = None,
                              tol: float = 1e-3, *,
                              geometries: Sequence[str] = ("pair", "wall"),
                              dt_fraction: float = 0.01,
                              materials: Mapping[str, Any] | None = None) -> dict:
    """With e = 1 and no friction an oblique impact of spinning grains keeps its kinetic
    energy: ``|KE_after / KE_before - 1| <= tol`` with the step ``dt_fraction`` of the
    contact time. The default 1e-3 at 1 % is 8 times the worst integration error measured
    for the built-in laws (1.2e-4: linear spring, oblique pair; velocity Verlet's error
    grows as dt^2 and is 6e-4 at 2 %), while a dissipation of 0.1 % fails. Returns the
    ratio per geometry."""
    mats = material_table(**{**(materials or {}), "restitution": 1.0, "friction": 0.0})
    law = make_law(law_cls, config, mats)
    ratios = {}
    for geometry in geometries:
        dt = dt_fraction * contact_duration(law, geometry)
        res = collide(law, geometry=geometry, angle=math.radians(30.0),
                      spin=(0.0, 300.0, 100.0), dt=dt)
        ratios[geometry] = res.kinetic_after / res.kinetic_before
    bad = {g: r for g, r in ratios.items() if not abs(r - 1.0) <= tol}
    if bad:
        raise AssertionError(f"{law_cls.__name__}: with e=1, mu=0 kinetic energy after/"
                             f"before is {bad}, not within {tol:g} of 1")
    return ratios


def check_newton_third_law(law_cls: type, config: Any = None, *,
                           contact: tuple[type, Any] | None = None,
                           rolling_friction: float = 0.1, rtol: float = 1e-10,
                           materials: Mapping[str, Any] | None = None) -> None:
    """During oblique impacts of spinning grains (friction, damping, rolling friction)
    the force on j is minus the force on i, the wall gets minus the force on the
    particle, and the contact torques conserve angular momentum:
    ``tau_i + tau_j + (x_i - x_j) x F_i = 0``, all to ``rtol`` of the force/torque scale.
    A RollingLaw is checked on top of ``contact=(ContactLawClass, config)``."""
    mats = material_table(**{"restitution": 0.5, "friction": 0.3,
                             "rolling_friction": rolling_friction, **(materials or {})})
    law, rolling = _laws(law_cls, config, mats, contact)
    name = law_cls.__name__
    worst = {"force": 0.0, "angular momentum": 0.0, "wall force": 0.0}

    def pair_step(b: TwoBody) -> None:
        f0, f1 = b.force[0], b.force[1]
        scale = max(np.linalg.norm(f0), np.linalg.norm(f1))
        if scale == 0.0:
            return
        worst["force"] = max(worst["force"], np.linalg.norm(f0 + f1) / scale)
        arm = b.pos[0] - b.pos[1]
        moment = b.torque[0] + b.torque[1] + np.cross(arm, f0)
        mscale = (np.linalg.norm(arm) * scale + np.linalg.norm(b.torque[0])
                  + np.linalg.norm(b.torque[1]))
        worst["angular momentum"] = max(worst["angular momentum"],
                                        np.linalg.norm(moment) / mscale)

    def wall_step(b: TwoBody) -> None:
        scale = np.linalg.norm(b.force[0])
        if scale > 0.0:
            worst["wall force"] = max(worst["wall force"],
                                      np.linalg.norm(b.force[0] + b.wall_force[0]) / scale)

    for spin in ((0.0, 400.0, 150.0), (200.0, -300.0, 0.0)):
        for angle in (20.0, 60.0):
            dt = 0.02 * contact_duration(law, "pair")
            collide(law, geometry="pair", angle=math.radians(angle), spin=spin, dt=dt,
                    rolling=rolling, radius=(RADIUS, 0.7 * RADIUS), on_step=pair_step)
            dt = 0.02 * contact_duration(law, "wall")
            collide(law, geometry="wall", angle=math.radians(angle), spin=spin, dt=dt,
                    rolling=rolling, on_step=wall_step)
    bad = {k: v for k, v in worst.items() if not v <= rtol}
    if bad:
        raise AssertionError(f"{name}: action and reaction differ (relative residuals "
                             f"{bad}, allowed {rtol:g}); the kernel must add -F to j, -F to "
                             "the wall and torques that conserve angular momentum")


def check_history_sign(law_cls: type, config: Any = None, *,
                       contact: tuple[type, Any] | None = None,
                       swap_history: Callable[[np.ndarray], np.ndarray] | None = None,
                       rolling_friction: float = 0.1, rtol: float = 1e-9,
                       materials: Mapping[str, Any] | None = None) -> float:
    """Listing a pair as (j, i) instead of (i, j) part-way through a contact, with the
    history transformed by ``swap_history`` (default: as the law's ``history_slots``
    declare, as a neighbour rebuild does), gives the same motion: velocities after
    oblique impacts (sticking and sliding) agree to ``rtol`` with a run that never swaps.
    A ``reset`` slot passes only if losing it does not change the motion. Returns the
    largest relative difference."""
    mats = material_table(**{"restitution": 0.5, "friction": 0.5,
                             "rolling_friction": rolling_friction, **(materials or {})})
    law, rolling = _laws(law_cls, config, mats, contact)
    dt = 0.02 * contact_duration(law, "pair")
    worst = 0.0
    for angle in (10.0, 45.0, 75.0):
        kw = dict(geometry="pair", angle=math.radians(angle), spin=(100.0, 400.0, 150.0),
                  dt=dt, rolling=rolling, radius=(RADIUS, 0.7 * RADIUS))
        straight = collide(law, **kw)
        swapped = collide(law, swap_every=3, swap_history=swap_history, **kw)
        for a, b in ((straight.vel_after, swapped.vel_after),
                     (straight.omega_after, swapped.omega_after)):
            scale = max(np.abs(a).max(), 1e-300)
            worst = max(worst, float(np.abs(a - b).max() / scale))
    if not worst <= rtol:
        checked = rolling if rolling is not None else law
        slots = checked.check_history()
        if swap_history is not None:
            how = "transformed by swap_history"
        elif all(s.transform == "negate" for s in slots):
            how = "negated"
        else:
            how = "transformed as history_slots declare: " + ", ".join(
                f"{s.name} {s.transform}" for s in slots)
        raise AssertionError(
            f"{law_cls.__name__}: swapping the pair order mid-contact (history {how}) "
            f"changes the motion by {worst:.3g} (relative, allowed {rtol:g}); the history "
            "of pair (i, j) seen from (j, i) must be what its history_slots declare: the "
            "negated vector for a vector of i relative to j, kept for a quantity of the "
            "pair itself")
    return worst



def run_straight_and_resumed(loaded: Any, workdir: Path, cut: int,
                             resumed_at: int) -> tuple[Any, Any]:
    """Run ``loaded`` (a :class:`granflow.io.study.LoadedStudy`) straight through in
    ``workdir/whole`` and, in ``workdir/cut``, interrupted after step ``cut`` (as Ctrl-C
    would) then resumed from its restart file, which must be the one of step
    ``resumed_at``, to the end. Both write ``out.nc`` (and their logs) in their own folder
    so the files can be compared too. Returns (straight, resumed) simulations."""
    from granflow.engine.checkpoint import resume
    from granflow.engine.simulation import Simulation

    here = Path.cwd()
    try:
        for name in ("whole", "cut"):
            (workdir / name).mkdir()
        os.chdir(workdir / "whole")
        whole = Simulation.from_study(loaded, output_path="out.nc")
        whole.run()
        os.chdir(workdir / "cut")
        first = Simulation.from_study(loaded, output_path="out.nc")

        def interrupt(sim: Any) -> None:
            if sim.step_count == cut:
                raise KeyboardInterrupt

        try:
            first.run(progress=interrupt, progress_every=0.0)
        except KeyboardInterrupt:
            pass
        else:
            raise AssertionError(f"the run ended before step {cut}: nothing was interrupted")
        first.close()  # what `granflow run` does on Ctrl-C
        again = Simulation.from_study(loaded, output_path="out.nc")
        if not resume(again):
            raise AssertionError("no restart file to resume from")
        if again.step_count != resumed_at:
            raise AssertionError(f"resumed at step {again.step_count}, expected {resumed_at}")
        again.run()
    finally:
        os.chdir(here)
    return whole, again
