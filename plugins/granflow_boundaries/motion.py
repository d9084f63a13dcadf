"""Prescribed wall motion: ``move_walls`` (translation and rotation from schedule values)
and ``vibrate_walls`` (a sine displacement)::

    - type: move_walls
      walls: [bottom]
      velocity: [0, 0, {kind: table, times: [0, 1.0, 1.2], values: [0, 0, -0.06]}]
      angular_velocity: 0.0          # [rad/s] about `axis` through `origin`
      axis: [0, 0, 1]
      origin: [0, 0, 0]              # moves with the translation

    - type: vibrate_walls
      walls: [sieve]
      amplitude: 0.004               # [m]
      frequency: 20.0                # [Hz]
      direction: [0, 0, 1]
      phase: 0.0                     # [rad]
      start: 0.0                     # [s]; stop: null (forever)

Integration (both operations, in ``before_step`` at time t for the step to t + dt):
the wall's displacement from its configured place is a closed-form function of time,
``X(t) = integral_0^t v`` (exact, :meth:`granflow.plugin.schedule.Value.integral`) for
``move_walls`` and ``X(t) = A (sin(w (t - t0) + phi) - sin(phi)) e`` for
``vibrate_walls``. Each step moves the wall by ``X(t + dt) - X_applied`` where
``X_applied`` is the displacement applied so far, so the wall sits at ``X(t + dt)`` to
round-off when the step's forces are computed, with no accumulated drift (the error
is one rounding of the wall's stored coordinates per step). Rotation likewise:
``theta(t) = integral_0^t omega``, rotated about the origin's current place.

``wall.motion`` (what contacts see) is set to the step's mean velocity
``(X(t + dt) - X(t)) / dt`` for ``move_walls``, which is the exact velocity when the
velocity is constant within the step (constant, ``previous`` tables, a ramp/table
between knots: to O(dt^2) otherwise), and to the exact derivative at mid-step,
``dX/dt(t + dt/2)``, for ``vibrate_walls``; both are consistent with the half-step
particle velocity the contact forces see.

Checkpoints: the displacement and angle applied so far, the work, whether the walls
moved in the last step and the walls' stored geometry (:class:`._common.WallPoses`: a
wall put back at ``X(t)`` in one move would round differently from the per-step moves),
so a resumed run continues bit for bit.

Work: each operation sums the work its walls do on the particles by the trapezoidal
rule over the step, ``W += 1/2 (F(t) + F(t + dt)) . dX`` with ``F = -sim.wall_force``
(translation only; the kernel does not report wall torques). For a conservative bed the
energy the particles gain equals ``W`` to O(dt^2).
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from granflow.interfaces import Operation, PluginConfig
from granflow.plugin.fields import Direction, Finite, NonNegative, Positive, Vec3
from granflow.plugin.schedule import ValueSpec

from ._common import WallPoses, claim_walls, find_walls, set_motion, translate_walls


def rotation_matrix(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation by ``angle`` [rad] about the unit ``axis`` (Rodrigues)."""
    x, y, z = axis
    c, s = math.cos(angle), math.sin(angle)
    C = 1.0 - c
    return np.array([[c + x * x * C, x * y * C - z * s, x * z * C + y * s],
                     [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
                     [z * x * C - y * s, z * y * C + x * s, c + z * z * C]])


class _WallMover(Operation):
    """Shared: the walls, the displacement applied so far, the work done."""

    def attach(self, sim: Any) -> None:
        self.walls = find_walls(sim, self, list(self.config.walls))
        claim_walls(sim, self, self.walls)
        self._poses = WallPoses(self.walls)
        self.applied = np.zeros(3)
        #: work done on the particles by the walls [J] (trapezoidal rule, translation)
        self.work = 0.0
        self._step_disp = np.zeros(3)
        self._force_before = np.zeros(3)
        self._moving = False

    def state_dict(self) -> dict[str, Any]:
        # _step_disp / _force_before live within one step (before_step to after_step)
        return {"applied": self.applied.tolist(), "work": self.work,
                "moving": self._moving, "walls": self._poses.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if not state:  # a checkpoint without operation state: start from the configured place
            return
        self.applied = np.array(state["applied"], dtype=np.float64)
        self.work = float(state["work"])
        self._moving = bool(state["moving"])
        self._poses.load_state_dict(state["walls"])

    def _wall_force_on_particles(self, sim: Any) -> np.ndarray:
        f = np.zeros(3)
        for w in self.walls:
            f -= sim.wall_force[w.index]
        return f

    def _begin_work(self, sim: Any, disp: np.ndarray) -> None:
        self._step_disp = disp
        self._force_before = self._wall_force_on_particles(sim)

    def after_step(self, sim: Any) -> None:
        if self._step_disp.any():
            f_after = self._wall_force_on_particles(sim)
            self.work += 0.5 * float((self._force_before + f_after) @ self._step_disp)
        self._step_disp = np.zeros(3)


class MoveWalls(_WallMover):
    summary = "prescribed wall translation and rotation from schedule values (exact)"

    class Config(PluginConfig):
        type: Literal["move_walls"] = "move_walls"
        walls: list[str] = Field(min_length=1, description="names of the walls to move")
        velocity: tuple[ValueSpec, ValueSpec, ValueSpec] = Field(
            (0.0, 0.0, 0.0), validate_default=True,
            description="velocity components [m/s] (numbers or values)")
        angular_velocity: ValueSpec = Field(0.0, validate_default=True,
                                            description="angular velocity about axis "
                                            "[rad/s] (a number or a schedule value)")
        axis: Direction = Field((0.0, 0.0, 1.0), description="rotation axis direction "
                                "(normalised on input)")
        origin: Vec3 = Field((0.0, 0.0, 0.0), description="a point of the rotation axis at "
                             "t = 0 [m]; it moves with the translation")

    def attach(self, sim: Any) -> None:
        super().attach(sim)
        c = self.config
        self.axis = np.array(c.axis, dtype=np.float64)
        self.origin0 = np.array(c.origin, dtype=np.float64)
        self.angle_applied = 0.0
        self._rotates = not (c.angular_velocity.kind == "constant"
                             and c.angular_velocity.value == 0.0)

    def state_dict(self) -> dict[str, Any]:
        return {**super().state_dict(), "angle_applied": self.angle_applied}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        if state:
            self.angle_applied = float(state["angle_applied"])

    def displacement(self, t: float) -> np.ndarray:
        """X(t): displacement from the configured place at time ``t`` [m]."""
        return np.array([v.integral(0.0, t) for v in self.config.velocity])

    def angle(self, t: float) -> float:
        """theta(t) [rad]."""
        return self.config.angular_velocity.integral(0.0, t)

    def before_step(self, sim: Any) -> None:
        t0, dt = float(sim.time), float(sim.dt)
        target = self.displacement(t0 + dt)
        d = target - self.applied
        origin_now = self.origin0 + self.applied
        rot = None
        dtheta = 0.0
        if self._rotates:
            theta = self.angle(t0 + dt)
            dtheta = theta - self.angle_applied
            self.angle_applied = theta
            rot = rotation_matrix(self.axis, dtheta)
        v = (target - self.displacement(t0)) / dt
        omega = ((self.angle(t0 + dt) - self.angle(t0)) / dt if self._rotates else 0.0)
        for w in self.walls:
            if d.any() or (rot is not None and dtheta != 0.0):
                w.move(d, rot, origin_now)
        self._moving = set_motion(sim, self.walls, v, omega * self.axis, origin_now + d,
                                  self._moving)
        self.applied = target
        self._begin_work(sim, d)


class VibrateWalls(_WallMover):
    summary = "sinusoidal wall vibration: amplitude, frequency, direction, phase"

    class Config(PluginConfig):
        type: Literal["vibrate_walls"] = "vibrate_walls"
        walls: list[str] = Field(min_length=1, description="names of the walls to vibrate")
        amplitude: NonNegative = Field(description="displacement amplitude [m], >= 0")
        frequency: Positive = Field(description="frequency [Hz], > 0")
        direction: Direction = Field((0.0, 0.0, 1.0), description="direction of the "
                                     "displacement (normalised on input)")
        phase: Finite = Field(0.0, description="phase of the sine [rad]")
        start: Finite = Field(0.0, description="time the vibration starts [s]")
        stop: float | None = Field(None, description="time it stops [s]; the wall then "
                                   "stays where the sine left it")

        @field_validator("stop")
        @classmethod
        def _stop(cls, v: float | None) -> float | None:
            if v is not None and not math.isfinite(v):
                raise ValueError(f"{v!r} is not a finite number")
            return v

        @model_validator(mode="after")
        def _order(self) -> VibrateWalls.Config:
            if self.stop is not None and not self.stop > self.start:
                raise ValueError(f"stop {self.stop} is not after start {self.start}")
            return self

    def attach(self, sim: Any) -> None:
        super().attach(sim)
        self.e = np.array(self.config.direction, dtype=np.float64)
        self.omega = 2.0 * math.pi * self.config.frequency

    def _clamp(self, t: float) -> float:
        c = self.config
        t = max(t, c.start)
        return t if c.stop is None else min(t, c.stop)

    def offset(self, t: float) -> float:
        """Displacement along ``direction`` at time ``t`` [m]."""
        c = self.config
        s = self._clamp(t) - c.start
        return c.amplitude * (math.sin(self.omega * s + c.phase) - math.sin(c.phase))

    def speed(self, t: float) -> float:
        """d offset / dt at ``t`` [m/s] (0 outside [start, stop))."""
        c = self.config
        if t < c.start or (c.stop is not None and t >= c.stop):
            return 0.0
        return c.amplitude * self.omega * math.cos(self.omega * (t - c.start) + c.phase)

    def displacement(self, t: float) -> np.ndarray:
        return self.offset(t) * self.e

    def before_step(self, sim: Any) -> None:
        t0, dt = float(sim.time), float(sim.dt)
        target = self.displacement(t0 + dt)
        d = target - self.applied
        v = self.speed(t0 + 0.5 * dt) * self.e
        self._moving = translate_walls(sim, self.walls, d, v, self._moving)
        self.applied = target
        self._begin_work(sim, d)
