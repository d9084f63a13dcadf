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
