"""Shrink lines: a particle of a chosen material that crosses a line takes a new radius,
and is removed at a last line (Adema et al.: pellets 2 -> 1.5 -> 1 cm at two cohesive
zone lines, removed at a third)::

    - type: shrink
      materials: [pellet]
      keep: density               # or mass (the density then rises); per line too
      lines:                      # top to bottom
        - {height: 1.2, radius: 0.0075}
        - {height: 1.0, radius: 0.005}
        - {height: 0.8, remove: true}
      # a line may be any plane, crossed towards -normal:
      #   {plane: {point: [0, 0, 1.2], normal: [0, 0, 1]}, scale: 0.75}

A line is crossed when the particle's centre lies below the height (or on the -normal
side of the plane). Each particle keeps the index of the last line it has crossed (by
its permanent id), so a line acts once per particle even if it bounces back up; a
particle that skips lines within one step gets every change on the way, in order.
``radius`` sets the new radius, ``scale`` multiplies the current one; a particle never
grows (``radius`` larger than the current one is ignored; ``scale`` must be <= 1).
With ``keep: density`` the mass falls with r^3 and the mass lost is recorded as consumed
in the boundary ledger (see :mod:`.balance`); ``keep: mass`` keeps the mass (and the
inertia follows ``0.4 m r^2``). The removal reason at a ``remove`` line is
``REMOVED_BY_PLUGIN``. Members of rigid bodies are left alone.

Checkpoints: the counters and the ledger in ``state_dict``, the per-particle stages in
``state_arrays``; a resumed run applies no line twice.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from granflow.interfaces import (
    Operation,
    OutputDeclaration,
    OutputVariable,
    PlannedParticles,
    PluginConfig,
    Rows,
)
from granflow.io.output import RemovalReason
from granflow.plugin.fields import Direction, Finite, Positive, Vec3

from ._common import ledger, material_indices, material_mask


class _Plane(BaseModel):
    model_config = ConfigDict(extra="forbid")
    point: Vec3 = Field(description="a point on the line's plane [m]")
    normal: Direction = Field(description="the line is crossed towards -normal "
                              "(normalised on input)")


class Line(BaseModel):
    model_config = ConfigDict(extra="forbid")
    height: Finite | None = Field(None, description="horizontal line: crossed below this "
                                  "height [m] (or give plane)")
    plane: _Plane | None = Field(None, description="any plane as the line (or give height)")
    radius: Positive | None = Field(None, description="new radius [m], > 0 (never grows)")
    scale: Positive | None = Field(None, description="factor on the current radius [-], in "
                                   "(0, 1]")
    remove: bool = Field(False, description="remove the particle at this line")
    keep: Literal["density", "mass"] | None = Field(
        None, description="what a radius change keeps, for this line (default: the "
        "operation's keep)")

    @model_validator(mode="after")
    def _check(self) -> Line:
        if (self.height is None) == (self.plane is None):
            raise ValueError("give exactly one of height or plane")
        actions = sum([self.radius is not None, self.scale is not None, self.remove])
        if actions != 1:
            raise ValueError("give exactly one of radius, scale or remove: true")
        if self.scale is not None and not self.scale <= 1.0:
            raise ValueError(f"scale {self.scale} is not <= 1 (particles never grow)")
        return self

    def crossed(self, points: np.ndarray) -> np.ndarray:
        if self.height is not None:
            return points[:, 2] < self.height
        p, nrm = np.asarray(self.plane.point), np.asarray(self.plane.normal)
        return (points - p) @ nrm < 0.0


class Shrink(Operation):
    summary = "particles crossing lines take new radii (keeping mass or density), or go"

    class Config(PluginConfig):
        type: Literal["shrink"] = "shrink"
        materials: list[str] | None = Field(
            None, description="materials shrunk (default: every material)")
        keep: Literal["density", "mass"] = Field(
            "density", description="what a radius change keeps: density (the mass falls, "
            "recorded as consumed) or mass (the density rises)")
        lines: list[Line] = Field(min_length=1, description="the lines, top to bottom")

    def planned_particles(self, materials: Any) -> list[PlannedParticles]:
        """The sizes lines with a ``radius`` make of the listed materials, so that the time
        step is checked for the shrunk particles too (``scale`` lines depend on sizes not
        known before the run, and ``materials: null`` on what will be present)."""
        radii = [line.radius for line in self.config.lines if line.radius is not None]
        if not radii or self.config.materials is None:
            return []
        r = min(radii)
        return [PlannedParticles(materials.index(name), r, r)
                for name in self.config.materials]

    def attach(self, sim: Any) -> None:
        self.materials = material_indices(sim, self, self.config.materials)
        self.ledger = ledger(sim)
        #: last line crossed, by permanent particle id (0: none yet)
        self.stage = np.zeros(max(int(sim.state.next_id), 16), dtype=np.int16)
        self.changed = [0] * len(self.config.lines)
        self.removed = 0

    def state_dict(self) -> dict[str, Any]:
        return {"changed": self.changed, "removed": self.removed,
                "ledger": self.ledger.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if not state:  # a checkpoint without operation state
            return
        self.changed = [int(x) for x in state["changed"]]
        self.removed = int(state["removed"])
        self.ledger.load_state_dict(state["ledger"])

    def state_arrays(self) -> dict[str, np.ndarray]:
        return {"stage": self.stage}  # one per particle id ever made: binary, not JSON

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        if "stage" in arrays:
            self.stage = arrays["stage"].astype(np.int16)

    def before_step(self, sim: Any) -> None:
        st = sim.state
        n = st.n
        if n == 0:
            return
        if st.next_id > len(self.stage):
            grown = np.zeros(max(2 * len(self.stage), int(st.next_id)), dtype=np.int16)
            grown[: len(self.stage)] = self.stage
            self.stage = grown
        ids = st.ids[:n]
        eligible = material_mask(st.material[:n], self.materials) & (st.body[:n] < 0)
        if not eligible.any():
            return
        pos = st.position[:n]
        reached = np.zeros(n, dtype=np.int16)
        for j, line in enumerate(self.config.lines):
            reached[line.crossed(pos)] = j + 1
        current = self.stage[ids]
        todo = np.flatnonzero(eligible & (reached > current))
        if len(todo) == 0:
            return
        remove = np.zeros(n, dtype=bool)
        # apply each line on the way, in order, to the particles that reached it now
        for j, line in enumerate(self.config.lines):
            sel = todo[(current[todo] <= j) & (reached[todo] >= j + 1)]
            sel = sel[~remove[sel]]
            if len(sel) == 0:
                continue
            self.changed[j] += len(sel)
            if line.remove:
                remove[sel] = True
                continue
            r_now = st.radius[sel]
            r_new = (np.minimum(r_now, line.radius) if line.radius is not None
                     else r_now * line.scale)
            grow_free = r_new < r_now
            sel, r_new = sel[grow_free], r_new[grow_free]
            if len(sel):
                self.ledger.set_radius(sim, sel, r_new, line.keep or self.config.keep)
        self.stage[ids[todo]] = reached[todo]
        if remove.any():
            self.removed += sim.remove(remove, RemovalReason.REMOVED_BY_PLUGIN)

    def output_variables(self, sim: Any) -> OutputDeclaration:
        """Radii (and masses) change during the run, so the file gets them per frame
        beside the static ``radius`` / ``mass`` (those at insertion). Every shrink
        operation declares the same two variables: the file holds them once."""
        return OutputDeclaration(variables=[
            OutputVariable("radius_per_frame", ("time", "particle"), "m",
                           "particle radius at the frame (NaN: absent)"),
            OutputVariable("mass_per_frame", ("time", "particle"), "kg",
                           "particle mass at the frame (NaN: absent)"),
        ])

    def frame_output(self, sim: Any) -> dict[str, Any]:
        st = sim.state
        ids = st.ids[: st.n]
        return {"radius_per_frame": Rows(ids, st.radius[: st.n]),
                "mass_per_frame": Rows(ids, st.mass[: st.n])}
