"""An operation living outside granflow: ``example_push``, a constant force on every
particle of some materials from a time on (a stand-in for drag, a magnet, a gas jet).

It shows what an operation needs: a Config with a ``type`` tag and its own fields (each
with a description and its SI unit), ``attach`` checking the study against the
simulation (``sim.materials``), ``add_forces`` adding to ``sim.state.force``, and nothing
else. The work its force does on the particles is booked for it by the kernel (the
stability guard counts it as energy put in, and names ``operations[i] (example_push)``
if the energy ever grows beyond it), so the operation books nothing itself.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from granflow.interfaces import Operation, PluginConfig


class ConstantPush(Operation):
    summary = "a constant force on every particle of some materials"

    class Config(PluginConfig):
        type: Literal["example_push"] = "example_push"
        force: tuple[float, float, float] = Field(
            description="force on each particle [N]")
        materials: list[str] = Field(description="materials pushed")
        start: float = Field(0.0, ge=0.0, description="time the push starts [s]")

    def attach(self, sim) -> None:
        names = sim.materials.names
        unknown = [m for m in self.config.materials if m not in names]
        if unknown:
            # a ValueError becomes a clean study error naming this operation's section
            raise ValueError(f"materials: {unknown[0]!r} is not a material of the study; "
                             f"defined: {', '.join(names)}")
        self.selected = np.array([names.index(m) for m in self.config.materials])
        self.force = np.asarray(self.config.force, dtype=np.float64)

    def add_forces(self, sim) -> None:
        if sim.time + sim.dt < self.config.start:  # the force pass is for t + dt
            return
        st = sim.state
        pushed = np.isin(st.material[: st.n], self.selected)
        st.force[: st.n][pushed] += self.force
