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
  component along gravity (on a floor: the floor force);
* ``region_count`` (:class:`RegionCount`): count and mass by material inside regions
  (virtual boxes), entering and leaving them between records [1, kg];
* ``plane_crossing`` (:class:`PlaneCrossing`): particles crossing a plane per material,
  and the breakthrough curve (distinct particles crossed since the start) [1, kg];
* ``residence_time`` (:class:`ResidenceTime`): time from a particle's first record to its
  exit through a plane or by removal [s] (all three in :mod:`granflow_analyses.flow`);
* ``size_fraction`` (:class:`SizeFraction`): mass fraction per size class in regions and in
  the outflow per time window [1] (:mod:`granflow_analyses.sizes`);
* ``band_velocity`` (:class:`BandVelocity`): mean axial velocity per height band and
  annulus [m/s], the Wilcox-Swailes coefficient U_ws [1] and the plug / convergence flow
  boundary height [m];
* ``percolation_velocity`` (:class:`PercolationVelocity`): mean velocity of selected
  particles in a region or inside a bed of other materials [m/s] (both in
  :mod:`granflow_analyses.velocity`);
* ``layer_heights`` (:class:`LayerHeights`): interface heights h_max, h_min of a
  material's layer [m];
* ``tracer_timeline`` (:class:`TracerTimeline`): mean height of tracer layers per lateral
  bin of a vertical section [m] (both in :mod:`granflow_analyses.layers`);
* ``solid_fraction_profile`` (:class:`SolidFractionProfile`): solid fraction [1] in slabs
  along z (box or cylinder) or in annuli across a cylinder's radius, by material, from
  exact sphere volumes (:mod:`granflow_analyses.profiles`);
* ``radial_occupancy`` (:class:`RadialOccupancy`): chosen particles per annulus of a
  column by wall distance, the radial occupancy of Yang et al. 2008 [1]
  (:mod:`granflow_analyses.profiles`);
* ``voxel_phase_map`` (:class:`VoxelPhaseMap`): a 3D voxel grid of a box, per voxel the
  solid fraction [1], per material, and the material filling it
  (:mod:`granflow_analyses.voxels`);
* ``contact_statistics`` (:class:`ContactStatistics`, during a run only): contacts by
  material pair and with each wall, mean and largest normal force [N], per particle the
  compressive force [N] (:mod:`granflow_analyses.contacts`);
* ``kinetic_energy`` (:class:`KineticEnergy`): translational and rotational kinetic
  energy [J] and mean speed [m/s] by material (:mod:`granflow_analyses.contacts`);
* ``frictional_work`` (:class:`FrictionalWork`): accumulated Coulomb sliding work and
  dissipated energy by mechanism [J], with the run's energy balance
  (:mod:`granflow_analyses.dissipation`; during a run only).

Definitions with equations and units are in :mod:`granflow_analyses.bed` and
:mod:`granflow_analyses.void_fraction`; the exact sphere-region volumes they use in
:mod:`granflow_analyses.volumes`. Every analysis here reads only the
:class:`granflow.interfaces.ParticleView`, so each runs after the fact too, but
``contact_statistics`` and ``frictional_work``, which need the contact law's forces and
the live contacts of the running simulation.
"""

from granflow.hooks import hookimpl

from .bed import BedHeight, Coordination, SolidFraction, WallForce
from .contacts import ContactStatistics, KineticEnergy
from .dissipation import FrictionalWork
from .flow import PlaneCrossing, RegionCount, ResidenceTime
from .layers import LayerHeights, TracerTimeline
from .profiles import RadialOccupancy, SolidFractionProfile
from .sizes import SizeFraction
from .velocity import BandVelocity, PercolationVelocity
from .void_fraction import VoidFractionProfile
from .voxels import VoxelPhaseMap

__all__ = ["BandVelocity", "BedHeight", "ContactStatistics", "Coordination",
           "FrictionalWork", "KineticEnergy", "LayerHeights", "PercolationVelocity",
           "PlaneCrossing", "RadialOccupancy", "RegionCount", "ResidenceTime",
           "SizeFraction", "SolidFraction", "SolidFractionProfile", "TracerTimeline",
           "VoidFractionProfile", "VoxelPhaseMap", "WallForce"]


@hookimpl
def granflow_register(registry):
    registry.add("analysis", VoidFractionProfile)
    registry.add("analysis", BedHeight)
    registry.add("analysis", SolidFraction)
    registry.add("analysis", Coordination)
    registry.add("analysis", WallForce)
    registry.add("analysis", RegionCount)
    registry.add("analysis", PlaneCrossing)
    registry.add("analysis", ResidenceTime)
    registry.add("analysis", SizeFraction)
    registry.add("analysis", BandVelocity)
    registry.add("analysis", PercolationVelocity)
    registry.add("analysis", LayerHeights)
    registry.add("analysis", TracerTimeline)
    registry.add("analysis", SolidFractionProfile)
    registry.add("analysis", RadialOccupancy)
    registry.add("analysis", VoxelPhaseMap)
    registry.add("analysis", ContactStatistics)
    registry.add("analysis", KineticEnergy)
    registry.add("analysis", FrictionalWork)
