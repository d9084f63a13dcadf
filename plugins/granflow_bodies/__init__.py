"""Built-in bodies plugin: non-spherical (multi-sphere) and softening bodies.

* insertion ``bodies`` (:class:`BodiesInsertion`): bodies of a template at random
  positions and orientations with a size distribution, without overlaps; rigid or
  softening (``rigid: false``);
* integrator ``rigid_bodies`` (:class:`RigidBodiesIntegrator`, study section
  ``integration:``): makes the rigid ones rigid bodies of the kernel
  (:class:`granflow.engine.rigid_bodies.RigidBodies`) and integrates them;
* operation ``insert_bodies`` (:class:`InsertBodies`): rigid bodies inserted during the
  run, per firing of a schedule or at a mass or count rate;
* operations ``freeze`` / ``release`` (:class:`FreezeOperation`,
  :class:`ReleaseOperation`): freeze particles at a time or once they are at rest, and
  let them move again;
* bond ``joint_springs`` (:class:`JointSprings`): Natsui's ADEM joint springs between
  the sub-spheres of each softening body.

Templates (built-in coke shapes, explicit spheres, STL and ellipsoid lattice fills) are in
:mod:`granflow_bodies.templates`; plain-Python oracles of every kernel in
:mod:`granflow_bodies.reference`.
"""

from granflow.hooks import hookimpl

from .insert_ops import InsertBodies
from .insertion import BodiesInsertion
from .joint_springs import JointSprings
from .operations import FreezeOperation, ReleaseOperation, RigidBodiesIntegrator

__all__ = ["BodiesInsertion", "FreezeOperation", "InsertBodies", "JointSprings",
           "ReleaseOperation", "RigidBodiesIntegrator"]


@hookimpl
def granflow_register(registry):
    registry.add("insertion", BodiesInsertion)
    registry.add("integration", RigidBodiesIntegrator)
    registry.add("operation", FreezeOperation)
    registry.add("operation", ReleaseOperation)
    registry.add("operation", InsertBodies)
    registry.add("bond", JointSprings)
