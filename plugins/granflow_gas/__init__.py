"""Built-in gas plugin: gas flow through granular beds.

Steady flow through a frozen bed, as analyses (during a run, or on a written trajectory
with ``granflow analyse``):

* ``porous_bed_flow`` (:class:`PorousBedFlow`): the volume-averaged Darcy-Forchheimer /
  Ergun pressure equation on a cell grid (:mod:`granflow_gas.porous_solver`);
* ``pore_flow`` (:class:`PoreFlow`): steady incompressible flow on voxels through the
  bed's pores (:mod:`granflow_gas.pore_stokes`), effective and ineffective voids and the
  multi-diameter circular tube estimate of the pressure drop (:mod:`granflow_gas.pore_voids`).
"""

from granflow.hooks import hookimpl

from .pore_analysis import PoreFlow
from .porous_analysis import PorousBedFlow

__all__ = ["PoreFlow", "PorousBedFlow"]


@hookimpl
def granflow_register(registry):
    registry.add("analysis", PorousBedFlow)
    registry.add("analysis", PoreFlow)
