"""Built-in gas plugin: drag laws (kind ``drag``) and fluid solvers (kind
``fluid_solver``).

* drag laws (:mod:`granflow_gas.drag_laws`): ``schiller_naumann``, ``di_felice``,
  ``ergun_wen_yu`` (Gidaspow's switch at eps = 0.8), ``beetstra``, ``koch_hill``,
  ``tenneti``, each returning ``F = F_d / (3 pi mu d eps |u - v|)`` of ``Re`` and ``eps``;
* fluid solvers: ``prescribed`` (:mod:`granflow_gas.prescribed`), a gas of given
  velocity, density and viscosity, its void fraction mapped from the particles on a grid
  or taken as given; ``unresolved`` (:mod:`granflow_gas.unresolved`), the transient
  volume-averaged gas on a staggered grid (:mod:`granflow_gas.staggered`), Model A or
  B, one- or two-way coupled, a CFD step every ``coupling_interval`` DEM steps.

* analyses (:mod:`granflow_gas.gas_analyses`): ``gas_pressure_drop`` between planes,
  ``gas_layer_velocity`` (mean gas velocity and void fraction per layer of cells).

A study with gas names both: ``drag: {type: di_felice}`` and ``gas: {type: prescribed,
...}``; the force stage ``drag`` of :mod:`granflow.engine.forces` applies them.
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
from .prescribed import PrescribedGas
from .unresolved import UnresolvedGas

__all__ = ["Beetstra", "DiFelice", "ErgunWenYu", "GasLayerVelocity", "GasPressureDrop",
           "KochHill", "PrescribedGas",
           "SchillerNaumann", "Tenneti", "UnresolvedGas"]


@hookimpl
def granflow_register(registry):
    for law in DRAG_LAWS:
        registry.add("drag", law)
    registry.add("fluid_solver", PrescribedGas)
    registry.add("fluid_solver", UnresolvedGas)
    registry.add("analysis", GasPressureDrop)
    registry.add("analysis", GasLayerVelocity)
