"""Built-in gas plugin: drag laws (kind ``drag``), fluid solvers (kind ``fluid_solver``)
and gas analyses.

* drag laws (:mod:`granflow_gas.drag_laws`): ``schiller_naumann``, ``di_felice``,
  ``ergun_wen_yu`` (Gidaspow's switch at eps = 0.8), ``beetstra``, ``koch_hill``,
  ``tenneti``, each returning ``F = F_d / (3 pi mu d eps |u - v|)`` of ``Re`` and ``eps``;
* fluid solvers: ``prescribed`` (:mod:`granflow_gas.prescribed`), a gas of given
  velocity, density and viscosity, its void fraction mapped from the particles on a grid
  or taken as given; ``unresolved`` (:mod:`granflow_gas.unresolved`), the transient
  volume-averaged gas on a staggered grid (:mod:`granflow_gas.staggered`), Model A or
  B, one- or two-way coupled, a CFD step every ``coupling_interval`` DEM steps;
* analyses of the coupled gas (:mod:`granflow_gas.gas_analyses`): ``gas_pressure_drop``
  between planes, ``gas_layer_velocity`` (mean gas velocity and void fraction per layer
  of cells);
* steady flow through a frozen bed, as analyses (during a run, or on a written trajectory
  with ``granflow analyse``): ``porous_bed_flow`` (:class:`PorousBedFlow`), the
  volume-averaged Darcy-Forchheimer / Ergun pressure equation on a cell grid
  (:mod:`granflow_gas.porous_solver`); ``pore_flow`` (:class:`PoreFlow`), steady
  incompressible flow on voxels through the bed's pores (:mod:`granflow_gas.pore_stokes`),
  effective and ineffective voids and the multi-diameter circular tube estimate of the
  pressure drop (:mod:`granflow_gas.pore_voids`).

A study with coupled gas names both: ``drag: {type: di_felice}`` and ``gas: {type:
prescribed, ...}``; the force stage ``drag`` of :mod:`granflow.engine.forces` applies
them.
"""

from granflow.hooks import hookimpl

from .drag_laws import (
    DRAG_LAWS,
    Beetstra,
    DiFelice,
    ErgunWenYu,
    KochHill,
    SchillerNaumann,
    Tenneti,
)
from .gas_analyses import GasLayerVelocity, GasPressureDrop
from .pore_analysis import PoreFlow
from .porous_analysis import PorousBedFlow
from .prescribed import PrescribedGas
from .unresolved import UnresolvedGas

__all__ = ["Beetstra", "DiFelice", "ErgunWenYu", "GasLayerVelocity", "GasPressureDrop",
           "KochHill", "PoreFlow", "PorousBedFlow", "PrescribedGas", "SchillerNaumann",
           "Tenneti", "UnresolvedGas"]


@hookimpl
def granflow_register(registry):
    for law in DRAG_LAWS:
        registry.add("drag", law)
    registry.add("fluid_solver", PrescribedGas)
    registry.add("fluid_solver", UnresolvedGas)
    registry.add("analysis", GasPressureDrop)
    registry.add("analysis", GasLayerVelocity)
    registry.add("analysis", PorousBedFlow)
    registry.add("analysis", PoreFlow)
