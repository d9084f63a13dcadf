"""Force-controlled (servo) walls: a pressure plate that holds a force on a bed::

    - type: servo_wall
      walls: [lid]
      direction: [0, 0, -1]     # the way the plate advances into the bed
      pressure: 2000.0          # [Pa] (a value: may ramp), with
      area: 0.09                # [m^2]; or force: 180.0 [N]
      gain: 2.0e-4              # [m/s per N]
      max_speed: 0.05           # [m/s]
      integral_gain: 0.0        # [m/s^2 per N]
      start: 0.0                # [s] before this the wall stands still
      approach_speed: 0.1       # [m/s] optional: advance at this speed until the bed
                                # first pushes back, then the control law
      feed_forward: 0.0         # [m/s] (a value: may ramp) a known advance speed added
                                # to the law's, e.g. the speed a bed descends at
      log: true                 # also a CSV copy of its record stream, beside the output

Control law, evaluated in ``before_step`` at time t from the force of the last force
evaluation (``sim.wall_force``, the bed configuration at t)::

    F(t)  = -(sum of sim.wall_force over the walls) . direction     (>= 0: the bed pushes
                                                                     the plate back)
    e(t)  = F_target(t) - F(t)
    v(t)  = clamp(v_ff(t) + gain e(t) + integral_gain I(t), -max_speed, max_speed)
    I    += e(t) dt          (only while v is not clamped: no wind-up)

and the walls move by ``v dt`` along ``direction`` in this step, with ``wall.motion``
set to exactly that velocity (the velocity is constant within the step, so contacts see
the true plate velocity). The plate moves every step by a continuously varying amount,
so there is no stepping artefact (cf. the thesis' EDEM piston, whose pressure decayed).

Response. Near equilibrium the bed acts as a spring of stiffness K = dF/dx (N/m, the
bed's compliance under the plate), so ``dF/dt = K v = K gain e``: the force approaches
the target exponentially with time constant ``tau = 1 / (gain K)`` (first order, no
overshoot) until the speed limit, which caps the approach speed far from the target.
Approach. A plate that starts clear of the bed would creep towards it at ``gain x
target`` (a gain chosen for a good ``tau`` is far too small for travel). With
``approach_speed`` the plate advances at that speed, ignoring the control law, until the
bed first pushes back (``F > 0``); from that step on the control law alone moves it (it
does not switch back when the bed later lets go). The plate meets the bed at the approach
speed: keep it below the study's ``run.impact_speed``.

The discrete loop is stable for ``gain K dt < 2`` and monotone for ``gain K dt < 1``,
but the bed is not an instantaneous spring: stress travels through it in about
``H / c`` (height over the bed's wave speed) and the contacts are damped, so choose
``tau`` well above that (tens of bed transit times; ``gain = 1 / (K tau)``). With the
proportional law alone a bed that yields at a steady speed ``u`` (a descending bed)
leaves a steady error ``u / gain``; ``integral_gain`` removes it (then the loop is second
order: keep ``integral_gain <= gain / (4 tau)`` for a damping ratio >= 1), but only after
a wind-up of ``I = u / integral_gain``, which at a gain tuned for the bed takes seconds.
Where the bed's speed is known (it rests on a plate moved at a given speed), give it as
``feed_forward`` ``v_ff(t)``: the law then only corrects the compression, with no steady
error and no wind-up.

Measured (``tests/plugins/granflow_boundaries/test_boundaries.py``): 250 spheres of 5 mm
(E = 5 MPa) in a 0.04 m square box, target 2 kPa (3.2 N), gain 0.03 m/s/N, max_speed 0.1
m/s: the bed's stiffness under the plate while loading is ~1.9e3 N/m, so tau ~ 17 ms; the
force passes 10 % of the target 0.12 s in (approach at gain x target = 0.096 m/s), stays
within 2 % from 72 ms later on and within 0.3 % over the last 100 ms of the run.

Measured as attributes: ``force`` (the last F), ``target``, ``velocity``,
``displacement`` (along direction) and ``in_contact`` (the approach is over).

Recorded: the record stream ``servo_<walls>`` (or ``name``) of the output, one record at
t = 0 and at every output frame (the last state included): ``force`` (F after the step)
and ``target_force`` [N], ``velocity`` [m/s] and ``displacement`` [m] along direction,
and with ``area`` also ``pressure`` and ``target_pressure`` [Pa]; ``log: true`` writes
the same as CSV beside the output (``OUT_servo_<walls>.csv``).

Checkpoints: the integral, the last force, target and velocity, the displacement, whether
the approach is over and the
walls' stored geometry (:class:`._common.WallPoses`) are saved, so a run resumed from a
checkpoint continues with the plate where it was, bit for bit.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import Field, model_validator

from granflow.interfaces import Operation, OutputVariable, PluginConfig
from granflow.plugin.fields import Direction, Finite, NonNegative, Positive
from granflow.plugin.operation_support import (
    LogSwitch,
    StreamName,
    log_field,
    open_stream,
    plain_name,
    stream_name_field,
)
from granflow.plugin.schedule import ValueSpec

from ._common import WallPoses, claim_walls, find_walls, translate_walls


class ServoWall(Operation):
    summary = "force / pressure controlled wall (proportional-integral velocity law)"

    class Config(PluginConfig):
        type: Literal["servo_wall"] = "servo_wall"
        walls: list[str] = Field(min_length=1, description="walls moved together")
        direction: Direction = Field(description="the way the walls advance into the bed")
        force: ValueSpec | None = Field(None, description="target force [N]")
        pressure: ValueSpec | None = Field(None, description="target pressure [Pa]")
        area: Positive | None = Field(None, description="area the pressure acts on [m^2]")
        gain: Positive = Field(description="[m/s per N]")
        max_speed: Positive = Field(description="[m/s]")
        integral_gain: NonNegative = Field(0.0, description="[m/s^2 per N]")
        start: Finite = Field(0.0, description="time control starts [s]")
        feed_forward: ValueSpec = Field(
            0.0, validate_default=True,
            description="[m/s] known advance speed added to the control law's (may "
                        "ramp): the speed the bed yields at, e.g. a descending floor")
        approach_speed: Positive | None = Field(
            None, description="[m/s] advance at this speed until the bed first pushes "
                              "back (F > 0), then follow the control law")
        name: StreamName | None = stream_name_field("servo_<walls>")
        log: LogSwitch = log_field()

        @model_validator(mode="after")
        def _target(self) -> ServoWall.Config:
            if (self.force is None) == (self.pressure is None):
                raise ValueError("give exactly one of force or pressure")
            if self.pressure is not None and self.area is None:
                raise ValueError("pressure needs area (the force is pressure x area)")
            if self.force is not None and self.area is not None:
                raise ValueError("area is only used with pressure")
            return self

    def attach(self, sim: Any) -> None:
        self.walls = find_walls(sim, self, list(self.config.walls))
        claim_walls(sim, self, self.walls)
        self._poses = WallPoses(self.walls)
        self.e = np.array(self.config.direction, dtype=np.float64)
        self.force = 0.0
        self.target = self.target_at(0.0)
        self.velocity = 0.0
        self.displacement = 0.0
        self.integral = 0.0
        # whether the bed has pushed back yet (the approach, if asked, is over)
        self.in_contact = self.config.approach_speed is None
        self._moving = False
        self._stream = open_stream(sim, self, self.output_group(), *self._declaration())
        # the state at t = 0, once the force pass at t = 0 (after attach) has run
        sim.output.record(sim, self._stream, lambda: self.record_values(sim))

    def state_dict(self) -> dict[str, Any]:
        return {"force": self.force, "target": self.target, "velocity": self.velocity,
                "displacement": self.displacement, "integral": self.integral,
                "moving": self._moving, "in_contact": self.in_contact,
                "walls": self._poses.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if not state:  # a checkpoint without operation state
            return
        for k in ("force", "target", "velocity", "displacement", "integral"):
            setattr(self, k, float(state[k]))
        self._moving = bool(state["moving"])
        self.in_contact = bool(state.get("in_contact", True))
        self._poses.load_state_dict(state["walls"])

    def target_at(self, t: float) -> float:
        c = self.config
        if c.force is not None:
            return float(c.force.at(t))
        return float(c.pressure.at(t)) * c.area

    def measured(self, sim: Any) -> float:
        """Force the bed exerts against the advance direction [N]."""
        f = np.zeros(3)
        for w in self.walls:
            f += sim.wall_force[w.index]
        return -float(f @ self.e)

    def before_step(self, sim: Any) -> None:
        c = self.config
        t, dt = float(sim.time), float(sim.dt)
        self.force = self.measured(sim)
        self.target = self.target_at(t)
        if not self.in_contact and self.force > 0.0:
            self.in_contact = True
        if t < c.start - 1e-6 * dt:
            v = 0.0
        elif not self.in_contact:
            v = float(c.approach_speed)
        else:
            err = self.target - self.force
            raw = (float(c.feed_forward.at(t)) + c.gain * err
                   + c.integral_gain * self.integral)
            v = min(max(raw, -c.max_speed), c.max_speed)
            if v == raw:
                self.integral += err * dt
        self.velocity = v
        self._moving = translate_walls(sim, self.walls, v * dt * self.e, v * self.e,
                                       self._moving)
        self.displacement += v * dt

    def after_step(self, sim: Any) -> None:
        if sim.is_frame_step():
            sim.output.record(sim, self._stream, self.record_values(sim))

    def output_group(self) -> str:
        """The default name of this plate's record stream: ``servo_`` and its wall names
        (a wall has one mover, so the name is unique in a study)."""
        return "servo_" + plain_name("_".join(w.name for w in self.walls))

    def _declaration(self) -> tuple[list[OutputVariable], list, dict[str, Any]]:
        t = ("time",)
        variables = [
            OutputVariable("force", t, "N", "force of the bed against the advance"),
            OutputVariable("target_force", t, "N", "target force"),
            OutputVariable("velocity", t, "m s-1", "plate velocity along direction"),
            OutputVariable("displacement", t, "m",
                           "plate position along direction, from where it started"),
        ]
        if self.config.area is not None:
            variables += [
                OutputVariable("pressure", t, "Pa", "pressure of the bed on the plate"),
                OutputVariable("target_pressure", t, "Pa", "target pressure"),
            ]
        attrs: dict[str, Any] = {"walls": [w.name for w in self.walls],
                                 "direction": self.e.tolist()}
        if self.config.area is not None:
            attrs["area"] = float(self.config.area)
        return variables, [], attrs

    def record_values(self, sim: Any) -> dict[str, Any]:
        """One record: the force measured after the step, the target at its time."""
        force, target = self.measured(sim), self.target_at(float(sim.time))
        out = {"force": force, "target_force": target, "velocity": self.velocity,
               "displacement": self.displacement}
        if self.config.area is not None:
            out["pressure"] = force / self.config.area
            out["target_pressure"] = target / self.config.area
        return out
