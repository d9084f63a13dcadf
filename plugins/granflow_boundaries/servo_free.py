"""A free plate: walls of a given mass moved along one line by their contact force and
gravity (the servo plate's open-loop sibling: no target, the plate's weight and whatever
rests on it press on the bed)::

    - type: free_wall
      walls: [plate_bottom, plate_top]  # moved together, as one rigid plate
      direction: [0, 0, -1]     # the line it moves along (+: the way it falls)
      mass: 0.05                # [kg] the plate's own mass
      area: 0.01                # [m^2] optional: the pressures of the record stream
      start: 0.35               # [s] before this the plate is held still
      approach_speed: 0.3       # [m/s] optional: from start advance at this speed until
                                # a particle first touches it, then move free
      name: plate               # its record stream (default: free_<walls>)
      log: true                 # also a CSV copy of its record stream, beside the output

Motion. Only along the unit ``direction`` e (no tilt, no sideways motion: the side walls
guide it). In ``before_step`` at time t_n the force along e is

    F_n = (sum over the walls of sim.wall_force) . e + mass g . e

(``sim.wall_force`` is the particles' force on each wall from the force pass of the
state at t_n) and the plate advances by leapfrog, the particles' velocity Verlet written
for one coordinate:

    v_{n+1/2} = v_{n-1/2} + dt F_n / mass      (at release: v_n + dt/2 F_n / mass)
    x_{n+1}   = x_n + dt v_{n+1/2}

with ``wall.motion`` set to exactly ``v_{n+1/2} e`` (constant within the step, so the
contacts see the plate's true velocity). With the particles' kick-drift-kick the
coupled system is one velocity-Verlet step: second order, time reversible. In vacuum a
plate released from rest at t_0 is at ``x = g.e (t - t_0)^2 / 2`` at every step to
round-off (the half-step start makes it exact), and on a spring bed it settles where
the bed's force equals its weight (``tests/plugins/granflow_boundaries/test_servo_free.py``).
The explicit coupling is stable while ``dt sqrt(K / mass) < 2`` for the bed's stiffness
K under the plate; a plate heavier than a particle is no tighter a bound than the
particles' own contacts.

Approach. A plate that starts clear of the bed would fall freely onto it and hit it at
``sqrt(2 g h)``. With ``approach_speed`` it moves at that speed (kinematic, like the
servo's approach) until some particle first pushes on it (the contact force along -e is
> 0), then moves free from that velocity; keep it below the study's ``run.impact_speed``.

Recorded: the record stream ``free_<walls>`` (or ``name``), one record at t = 0 and at
every output frame (the last state included): ``force`` [N], the particles' force on
the walls along e (> 0: pressing the plate along e, as a charge on it does; < 0: the
bed holding it up), per wall ``wall_force`` [N] along -e (the bed's push back on each
wall: the bed side's is the plate's load on the bed), ``velocity`` [m/s] along e and
``displacement`` [m] from where it started; with ``area`` also ``pressure`` [Pa] = per
wall ``wall_force / area``. Attributes: ``mass``, ``weight_pressure`` (mass g.e / area)
where ``area`` is given.

Checkpoints: the velocity, the displacement, whether it is released and in contact, and
the walls' geometry (:class:`._common.WallPoses`) are saved, so a resumed run continues
bit for bit.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import Field

from granflow.interfaces import Operation, OutputDimension, OutputVariable, PluginConfig
from granflow.plugin.fields import Direction, Finite, Positive
from granflow.plugin.operation_support import (
    LogSwitch,
    StreamName,
    log_field,
    open_stream,
    plain_name,
    stream_name_field,
)

from ._common import WallPoses, claim_walls, find_walls, translate_walls


class FreeWall(Operation):
    summary = "free plate: walls of a mass moved along a line by their contact force and gravity"

    class Config(PluginConfig):
        type: Literal["free_wall"] = "free_wall"
        walls: list[str] = Field(min_length=1, description="walls moved together (one plate)")
        direction: Direction = Field(description="the line the plate moves along; "
                                     "positive the way it falls")
        mass: Positive = Field(description="the plate's mass [kg]")
        area: Positive | None = Field(None, description="area for the recorded pressures "
                                      "[m^2]")
        start: Finite = Field(0.0, description="time the plate is released [s]; held "
                              "still before")
        approach_speed: Positive | None = Field(
            None, description="[m/s] from start advance at this speed until a particle "
                              "first pushes on the plate, then move free")
        name: StreamName | None = stream_name_field("free_<walls>")
        log: LogSwitch = log_field()

    def attach(self, sim: Any) -> None:
        self.walls = find_walls(sim, self, list(self.config.walls))
        claim_walls(sim, self, self.walls)
        self._poses = WallPoses(self.walls)
        self.e = np.array(self.config.direction, dtype=np.float64)
        self.gravity_along = float(np.asarray(sim.gravity, dtype=np.float64) @ self.e)
        self.velocity = 0.0  # along e, during the last step (v_{n-1/2})
        self.displacement = 0.0
        self.force = 0.0  # the particles' force along e at the last before_step
        self.released = False  # the free motion has begun
        self.in_contact = self.config.approach_speed is None
        self._moving = False
        self._stream = open_stream(sim, self, self.output_group(), *self._declaration())
        sim.output.record(sim, self._stream, lambda: self.record_values(sim))

    def state_dict(self) -> dict[str, Any]:
        return {"velocity": self.velocity, "displacement": self.displacement,
                "force": self.force, "released": self.released,
                "in_contact": self.in_contact, "moving": self._moving,
                "walls": self._poses.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if not state:
            return
        for k in ("velocity", "displacement", "force"):
            setattr(self, k, float(state[k]))
        self.released = bool(state["released"])
        self.in_contact = bool(state["in_contact"])
        self._moving = bool(state["moving"])
        self._poses.load_state_dict(state["walls"])

    def wall_forces(self, sim: Any) -> np.ndarray:
        """The particles' force on each wall along e [N] (> 0 presses the plate along e)."""
        return np.array([float(sim.wall_force[w.index] @ self.e) for w in self.walls])

    def before_step(self, sim: Any) -> None:
        c = self.config
        t, dt = float(sim.time), float(sim.dt)
        self.force = float(self.wall_forces(sim).sum())
        if not self.in_contact and self.force < 0.0:
            self.in_contact = True  # a particle pushes back: the approach is over
        if t < c.start - 1e-6 * dt:
            v = 0.0
        elif not self.in_contact:
            v = float(c.approach_speed)
        else:
            accel = self.force / c.mass + self.gravity_along
            if not self.released:  # the half kick that starts leapfrog from v_n
                self.released = True
                v = self.velocity + 0.5 * dt * accel
            else:
                v = self.velocity + dt * accel
        self.velocity = v
        self._moving = translate_walls(sim, self.walls, v * dt * self.e, v * self.e,
                                       self._moving)
        self.displacement += v * dt

    def after_step(self, sim: Any) -> None:
        if sim.is_frame_step():
            sim.output.record(sim, self._stream, self.record_values(sim))

    def output_group(self) -> str:
        return "free_" + plain_name("_".join(w.name for w in self.walls))

    def _declaration(self) -> tuple[list[OutputVariable], list[OutputDimension],
                                    dict[str, Any], dict[str, list[str]]]:
        t, tw = ("time",), ("time", "plate_wall")
        variables = [
            OutputVariable("force", t, "N", "particles' force on the plate along direction"),
            OutputVariable("wall_force", tw, "N",
                           "the particles' push back on each wall (against direction)"),
            OutputVariable("velocity", t, "m s-1", "plate velocity along direction"),
            OutputVariable("displacement", t, "m",
                           "plate position along direction, from where it started"),
        ]
        attrs: dict[str, Any] = {"walls": [w.name for w in self.walls],
                                 "direction": self.e.tolist(),
                                 "mass": float(self.config.mass)}
        if self.config.area is not None:
            variables.append(OutputVariable("pressure", tw, "Pa",
                                            "each wall's push back over area"))
            attrs["area"] = float(self.config.area)
            attrs["weight_pressure"] = (float(self.config.mass) * self.gravity_along
                                        / float(self.config.area))
        names = [w.name for w in self.walls]
        return (variables, [OutputDimension("plate_wall", len(names))], attrs,
                {"plate_wall": names})

    def record_values(self, sim: Any) -> dict[str, Any]:
        push_back = -self.wall_forces(sim)
        out = {"force": float(-push_back.sum()), "wall_force": push_back,
               "velocity": self.velocity, "displacement": self.displacement}
        if self.config.area is not None:
            out["pressure"] = push_back / self.config.area
        return out
