"""The ``rigid_bodies`` integrator and the ``freeze`` / ``release`` operations.

``rigid_bodies`` (an integration method, no settings)::

    integration:
      - type: rigid_bodies

When the simulation starts it turns every rigid ``bodies`` insertion's sub-spheres into
rigid bodies (:class:`granflow.engine.rigid_bodies.RigidBodies`, appended to ``sim.extensions``; the
insertions' :class:`~.insertion.BodyLayout` from the layout book, turned into bodies by
:meth:`~granflow.engine.rigid_bodies.RigidBodies.add_bodies`) and adds one line per insertion to
``sim.messages`` (template, count, d_v, sphericity). Bodies inserted during the run are
the ``insert_bodies`` operation's (:mod:`.insert_ops`), which needs no ``rigid_bodies``.

``freeze``: freeze particles (``state.set_fixed``: zero velocity, not integrated, no
weight; they stay obstacles) once a time is reached, optionally only when they have come
to rest, as Natsui et al. fix the packed coke bed when every speed is below 0.01 m/s::

    operations:
      - type: freeze
        time: 0.5              # earliest time [s]
        materials: [coke]      # default: every material
        max_speed: 0.01        # optional: wait until every selected speed is below [m/s]
        check_every: 100       # steps between speed checks

A rigid body freezes whole: all its members are frozen together (and it is frozen when
its members are). The operation fires once.

``release``: the reverse, once at a time: frozen particles of the materials move again
(from rest, with their weight). With ``freeze`` at time 0 it holds a charge in the air
until the bed below has settled, as Natsui et al. charge the ore after packing the coke::

    operations:
      - {type: freeze, time: 0.0, materials: [ore]}
      - {type: release, time: 0.45, materials: [ore]}
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from granflow.engine.rigid_bodies import RigidBodies
from granflow.engine.state import FIXED
from granflow.interfaces import Integrator, Operation, PluginConfig
from granflow.io.study import StudyError
from granflow.plugin.fields import NonNegative, Positive, PositiveInt

from .insertion import BodiesInsertion, layouts


def make_rigid(sim) -> RigidBodies | None:
    """Turn the rigid layouts of the simulation into bodies (once each); returns the
    extension (None when the study has no rigid ``bodies`` insertion)."""
    todo = [lay for lay in layouts(sim) if lay.rigid]
    if not todo:
        return None
    ext = RigidBodies.attach_to(sim)
    density = sim.materials.density
    for lay in todo:
        if lay.made:
            continue
        t = ext.add_template(lay.template)
        ext.add_bodies(sim, lay.new_bodies(t, float(density[lay.material])),
                       energy="reference")
        lay.made = True
        nb = lay.count
        sim.messages.append(BodiesInsertion.describe(lay) + "; body mass "
                            f"{ext.mass[ext.n - nb: ext.n].mean():.6g} kg (mean)")
    return ext


class RigidBodiesIntegrator(Integrator):
    """Rigid multi-sphere bodies: the rigid `bodies` insertions' sub-spheres move as one
    body each (velocity Verlet of the centre of mass, a symplectic splitting of the free
    rotation; see granflow.engine.rigid_bodies)."""

    summary = "integrate the rigid `bodies` insertions as rigid multi-sphere bodies"

    class Config(PluginConfig):
        type: Literal["rigid_bodies"] = "rigid_bodies"

    def attach(self, sim) -> None:
        make_rigid(sim)

    def check_setup(self, sim) -> None:
        # every plugin is attached: what makes bodies, and what holds softening ones
        ops = {op.type_name() for op in sim.operations}
        bonds = {b.type_name() for b in sim.bonds}
        if not sim.extensions and not any(not lay.rigid for lay in layouts(sim)) \
                and "insert_bodies" not in ops:
            raise StudyError("integration: rigid_bodies is listed but no `bodies` insertion "
                             "or `insert_bodies` operation makes rigid bodies")
        for lay in layouts(sim):
            if not lay.rigid and "joint_springs" not in bonds:
                raise StudyError(
                    f"{lay.location}: softening bodies (rigid: false) need a joint_springs "
                    f"bond (bonds: - type: joint_springs); without it their sub-spheres "
                    f"would be loose spheres")


def _whole_bodies(st, sel: np.ndarray) -> np.ndarray:
    """``sel`` widened to every member of each body one of whose members it selects."""
    body = st.body[: st.n]
    members = sel & (body >= 0)
    if members.any():
        sel = sel | (np.isin(body, np.unique(body[members])) & (body >= 0))
    return sel


class FreezeOperation(Operation):
    summary = "freeze particles (not integrated, no weight) at a time or when at rest"

    class Config(PluginConfig):
        type: Literal["freeze"] = "freeze"
        time: NonNegative = Field(0.0, description="earliest time to freeze at [s], >= 0")
        materials: list[str] | None = Field(
            None, description="materials to freeze (default: every material)")
        max_speed: Positive | None = Field(
            None, description="wait until every selected particle is slower than this "
            "[m/s], > 0 (default: freeze at `time`)")
        check_every: PositiveInt = Field(100, description="steps between speed checks, > 0")

    def __init__(self, config: Config) -> None:
        super().__init__(config)
        self.done = False
        self.frozen_at: float | None = None
        self.frozen_count = 0

    def attach(self, sim) -> None:
        names = sim.materials.names
        self._materials = None
        if self.config.materials is not None:
            bad = [m for m in self.config.materials if m not in names]
            if bad:
                raise StudyError(f"operations: freeze.materials: {bad[0]!r} is not a "
                                 f"defined material; defined: {', '.join(names)}")
            self._materials = np.array([names.index(m) for m in self.config.materials])

    def _selected(self, sim) -> np.ndarray:
        st = sim.state
        if self._materials is None:
            return np.ones(st.n, bool)
        return np.isin(st.material[: st.n], self._materials)

    def after_step(self, sim) -> None:
        c = self.config
        if self.done or sim.time < c.time:
            return
        sel = self._selected(sim)
        if c.max_speed is not None:
            if sim.step_count % c.check_every:
                return
            v = sim.state.velocity[: sim.state.n][sel]
            if len(v) and float(np.max(np.einsum("ij,ij->i", v, v))) >= c.max_speed**2:
                return
        st = sim.state
        sel = _whole_bodies(st, sel)  # a body freezes whole
        st.set_fixed(sel)
        self.done = True
        self.frozen_at = sim.time
        self.frozen_count = int(sel.sum())
        sim.messages.append(f"freeze: {self.frozen_count} particles frozen at t = "
                            f"{sim.time:.6g} s")

    def state_arrays(self) -> dict[str, np.ndarray]:
        return {"done": np.array([self.done, self.frozen_count], np.int64),
                "frozen_at": np.array([np.nan if self.frozen_at is None else self.frozen_at])}

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        self.done = bool(arrays["done"][0])
        self.frozen_count = int(arrays["done"][1])
        t = float(arrays["frozen_at"][0])
        self.frozen_at = None if np.isnan(t) else t


class ReleaseOperation(FreezeOperation):
    summary = "release frozen particles (integrated again, with weight) at a time"

    class Config(PluginConfig):
        type: Literal["release"] = "release"
        time: NonNegative = Field(0.0, description="time to release at [s], >= 0")
        materials: list[str] | None = Field(
            None, description="materials to release (default: every material)")

    def after_step(self, sim) -> None:
        if self.done or sim.time < self.config.time:
            return
        st = sim.state
        sel = _whole_bodies(st, self._selected(sim) & ((st.flags[: st.n] & FIXED) != 0))
        st.flags[: st.n][sel] &= ~FIXED
        # pairs of two frozen particles were left out of the neighbour list
        sim.neighbours.needs_build = True
        self.done = True
        self.frozen_at = sim.time
        self.frozen_count = int(sel.sum())
        sim.messages.append(f"release: {self.frozen_count} particles released at t = "
                            f"{sim.time:.6g} s")
