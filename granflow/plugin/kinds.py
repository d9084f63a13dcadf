"""The plugin kinds, declared once.

Each kind names its base class (:mod:`granflow.plugin.contracts`), the study section that
selects its plugins by ``type:``, whether that section holds one plugin or a list, where
the running simulation keeps them, and which part of a step runs them. The registry
checks plugins against this table, the study model makes its sections from it, the
simulation builds and attaches them by it, and ``granflow plugins`` lists it, so a new
kind (``drag``, ``fluid_solver``) is one entry here, one base class and, if it adds
forces, one stage of :data:`granflow.engine.forces.FORCE_STAGES`.
"""

from __future__ import annotations

from dataclasses import dataclass

from granflow.plugin.contracts import (
    Analysis,
    Bond,
    ContactLaw,
    DragLaw,
    FluidSolver,
    Insertion,
    Integrator,
    Operation,
    Plugin,
    RollingLaw,
    Wall,
)


@dataclass(frozen=True)
class PluginKind:
    name: str
    base: type[Plugin]
    #: the study section: ``contact: {type: ...}`` or ``walls: [{type: ...}, ...]``
    section: str
    #: a list of plugins (True) or one (False)
    many: bool
    #: a single-plugin section the study must give
    required: bool
    #: ``sim.<attribute>`` holds the plugin (or the list) while the simulation runs
    attribute: str
    #: where in a step its plugins run (see granflow.engine.simulation's step order)
    runs: str


KINDS: tuple[PluginKind, ...] = (
    PluginKind("contact", ContactLaw, "contact", False, True, "contact_law",
               "force stage 'contacts': particle-particle and particle-wall contacts"),
    PluginKind("rolling", RollingLaw, "rolling", False, False, "rolling_law",
               "force stage 'rolling', after the contact law on the same contacts"),
    PluginKind("wall", Wall, "walls", True, False, "walls",
               "force stage 'contacts': detection of particle-wall contacts"),
    PluginKind("insertion", Insertion, "particles", True, False, "",
               "set-up: the particles present when the run starts"),
    PluginKind("bond", Bond, "bonds", True, False, "bonds",
               "force stage 'bonds': add_forces after rolling resistance"),
    PluginKind("integration", Integrator, "integration", True, False, "integrators",
               "drift after the spheres' kick-drift, kick after their second kick"),
    PluginKind("operation", Operation, "operations", True, False, "operations",
               "before_step; force stage 'operations' (add_forces); after_step"),
    PluginKind("analysis", Analysis, "analyses", True, False, "analyses",
               "after a step its `when` selects (default: output frames), and on a "
               "written trajectory (granflow analyse)"),
    PluginKind("drag", DragLaw, "drag", False, False, "drag_law",
               "force stage 'drag': the fluid-particle drag coefficient (with `gas:`)"),
    PluginKind("fluid_solver", FluidSolver, "gas", False, False, "fluid_solver",
               "force stage 'drag': the gas at the particles, and the force they give it"),
)

#: kind name -> its declaration
BY_NAME: dict[str, PluginKind] = {k.name: k for k in KINDS}
