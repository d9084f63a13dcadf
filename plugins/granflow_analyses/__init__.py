"""Built-in analyses plugin: measurements recorded in their own output group, during a
run (study section ``analyses:``) or on a written trajectory (``granflow analyse``).

* ``void_fraction_profile`` (:class:`VoidFractionProfile`): solid and void fraction in
  horizontal slabs of a box, per material on request
  (:mod:`granflow_analyses.void_fraction`);
* ``bed_height`` (:class:`BedHeight`): mean highest sphere top over lateral columns above
  the floor [m];
* ``solid_fraction`` (:class:`SolidFraction`): solid volume in a box, cylinder or sphere
  over its volume [1];
* ``coordination`` (:class:`Coordination`): mean number of contacts per particle
  (overlap > 0, from positions and radii) [1];
* ``wall_force`` (:class:`WallForce`): the particles' force on walls [N] and its
  component along gravity (on a floor: the floor force).
* ``frictional_work`` (:class:`FrictionalWork`): accumulated Coulomb sliding work and
  dissipated energy by mechanism [J], with the run's energy balance
  (:mod:`granflow_analyses.dissipation`; during a run only).

Definitions with equations and units are in :mod:`granflow_analyses.bed` and
:mod:`granflow_analyses.void_fraction`; the exact sphere-region volumes they use in
:mod:`granflow_analyses.volumes`. Every analysis here reads only the
:class:`granflow.interfaces.ParticleView`, so each runs after the fact too, but
``frictional_work``, which needs the live contacts.
"""

from granflow.hooks import hookimpl

from .bed import BedHeight, Coordination, SolidFraction, WallForce
from .dissipation import FrictionalWork
from .void_fraction import VoidFractionProfile

__all__ = ["BedHeight", "Coordination", "SolidFraction", "VoidFractionProfile", "WallForce"]
__all__ += ["FrictionalWork"]


@hookimpl
def granflow_register(registry):
    registry.add("analysis", VoidFractionProfile)
    registry.add("analysis", BedHeight)
    registry.add("analysis", SolidFraction)
    registry.add("analysis", Coordination)
    registry.add("analysis", WallForce)
    registry.add("analysis", FrictionalWork)
