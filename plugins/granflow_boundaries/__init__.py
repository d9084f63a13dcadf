"""Built-in process boundaries: moving, vibrated and force-controlled walls, outlets,
removal zones, shrink lines, charging, the mass balance and sector walls.

Operations (``operations:`` in a study; schedules from :mod:`granflow.plugin.schedule`):

* ``move_walls`` / ``vibrate_walls`` (:mod:`.motion`): prescribed translation and rotation,
  and sine vibration; wall positions are exact functions of time.
* ``servo_wall`` (:mod:`.servo`): a wall that holds a force or pressure on the bed.
* ``free_wall`` (:mod:`.servo_free`): a plate of a mass moved by its contacts and gravity.
* ``outlet`` (:mod:`.outlet`): opens / closes an ``outlet_plane``'s openings, removes and
  counts the outflow.
* ``remove_zone`` (:mod:`.removal`): removes particles in a region (on entry or at a rate).
* ``shrink`` (:mod:`.shrink`): new radii (or removal) at lines a particle crosses.
* ``charge_layers`` / ``feed`` (:mod:`.charging`): layered charging on the bed, continuous
  feed through an inlet.
* ``mass_balance`` (:mod:`.balance`): charged = present + removed (+ consumed) at frames.

Walls: ``outlet_plane`` (:mod:`.outlet`, a thin plate with openings) and ``sector``
(:mod:`.sector`, the two cut planes of a pie-slice domain).

Periodic boundaries are not here: they need the kernel's neighbour search.
"""

from granflow.hooks import hookimpl

from .balance import MassBalance, MassBalanceError
from .charging import ChargeLayers, Feed
from .motion import MoveWalls, VibrateWalls
from .outlet import Outlet, OutletPlaneWall
from .removal import RemoveZone
from .sector import SectorWall
from .servo import ServoWall
from .servo_free import FreeWall
from .shrink import Shrink

__all__ = ["ChargeLayers", "Feed", "FreeWall", "MassBalance", "MassBalanceError", "MoveWalls",
           "Outlet", "OutletPlaneWall", "RemoveZone", "SectorWall", "ServoWall", "Shrink",
           "VibrateWalls"]

OPERATIONS = (MoveWalls, VibrateWalls, ServoWall, FreeWall, Outlet, RemoveZone, Shrink,
              ChargeLayers, Feed, MassBalance)
WALLS = (OutletPlaneWall, SectorWall)


@hookimpl
def granflow_register(registry) -> None:
    for cls in OPERATIONS:
        registry.add("operation", cls)
    for cls in WALLS:
        registry.add("wall", cls)
