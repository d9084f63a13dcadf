"""Pieces every built-in wall shares: config checks, rigid motions, the contact writer."""

from __future__ import annotations

import numpy as np

from granflow.contact.wall_support import (  # noqa: F401 - re-exported to the wall modules
    KernelWall,
    contact_buffers,
    emit,
    move_points,
    rigid_motion,
)
from granflow.interfaces import OutputDeclaration, OutputDimension, OutputVariable
from granflow.plugin import fields

#: checked by the check_* validators below, which name the field
Vec3 = tuple[float, float, float]


# ----------------------------------------------------------------------------- config checks
# The checks of granflow.plugin.fields with the field's name in the message: each raises
# ValueError with the field name, the value and what is valid; pydantic reports it at the
# field's location ("walls[2].radius: radius is not a positive finite number: got -1.0").

def check_finite(name: str, value: float) -> float:
    return fields.finite(value, name)


def check_positive(name: str, value: float) -> float:
    return fields.positive(value, name)


def check_non_negative(name: str, value: float) -> float:
    return fields.non_negative(value, name)


def check_vector(name: str, value: Vec3) -> Vec3:
    return fields.finite_vector(value, name)


def check_direction(name: str, value: Vec3) -> Vec3:
    """A finite, non-zero direction, returned normalised."""
    return fields.unit_vector(value, name)


# ----------------------------------------------------------------------------- rigid motions

def rotate_unit(vectors: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """Rotate unit vectors (k, 3) and renormalise so repeated moves do not drift."""
    v = vectors @ rot.T
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def perpendicular(e: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to the unit vector ``e``."""
    helper = np.zeros(3)
    helper[int(np.argmin(np.abs(e)))] = 1.0
    u = np.cross(e, helper)
    return u / np.linalg.norm(u)


# ----------------------------------------------------------------------------- recorded pose

#: the output group the poses of moved walls go to
POSE_GROUP = "wall_motion"


class RecordedPose:
    """The wall's rigid pose relative to its configured place, ``x = R x0 + t`` for a
    point ``x0`` of the configured wall (kept by every :meth:`move`), and written to the
    trajectory at every frame when an operation moves the wall (it is then in the
    simulation's ``wall_owners``: ``move_walls``, ``vibrate_walls``, ``servo``), so that
    pictures show the wall where it was: group ``wall_motion``, variables
    ``translation_<k>`` (time, spatial) [m] and ``rotation_<k>`` (time, spatial, column)
    for the wall of index k. A wall nothing moves writes nothing.

    Mixed in before the wall's base class; a subclass's :meth:`move` calls
    :meth:`track_pose` with the checked motion once per move."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        # numpy arrays, so that a mover's checkpoint (WallPoses) keeps them as well
        self.pose_rotation = np.eye(3)
        self.pose_translation = np.zeros(3)

    def track_pose(self, rot: np.ndarray, origin: np.ndarray, d: np.ndarray) -> None:
        """Compose the move x -> rot (x - origin) + origin + d into the pose."""
        self.pose_rotation = rot @ self.pose_rotation
        self.pose_translation = rot @ (self.pose_translation - origin) + origin + d

    def _pose_names(self) -> tuple[str, str]:
        return (f"{POSE_GROUP}/translation_{self.index}", f"{POSE_GROUP}/rotation_{self.index}")

    def output_variables(self, sim) -> OutputDeclaration | None:
        owners = sim.resource("wall_owners") or {}
        if self.name not in owners:
            return None
        translation, rotation = self._pose_names()
        attrs = {"wall_name": self.name, "wall_index": self.index}
        return OutputDeclaration(
            dimensions=[OutputDimension(f"{POSE_GROUP}/column", 3)],
            variables=[
                OutputVariable(translation, ("time", "spatial"), "m",
                               f"translation t of wall {self.name!r}: a point x0 of the "
                               f"configured wall is at R x0 + t", attrs=attrs),
                OutputVariable(rotation, ("time", "spatial", "column"), "1",
                               f"rotation matrix R of wall {self.name!r} (see translation_"
                               f"{self.index})", attrs=attrs)],
            group_attrs={POSE_GROUP: {"description": "rigid pose of each moved wall "
                                      "relative to its configured place, per frame"}})

    def frame_output(self, sim) -> dict:
        translation, rotation = self._pose_names()
        return {translation: self.pose_translation.copy(),
                rotation: self.pose_rotation.copy()}
