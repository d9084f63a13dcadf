"""Pieces every built-in wall shares: config checks, rigid motions, the contact writer."""

from __future__ import annotations

import math

import numpy as np

from granflow.contact.wall_support import (  # noqa: F401 - re-exported to the wall modules
    KernelWall,
    contact_buffers,
    emit,
    move_points,
    rigid_motion,
)

Vec3 = tuple[float, float, float]


# ----------------------------------------------------------------------------- config checks
# Each check raises ValueError with the field name, the value and what is valid; pydantic
# reports it at the field's location ("walls[2].radius: ...").

def check_finite(name: str, value: float) -> float:
    if not math.isfinite(value):
        raise ValueError(f"{name} is not a finite number: got {value!r}")
    return value


def check_positive(name: str, value: float) -> float:
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} is not a positive finite number: got {value!r}; "
                         f"give a value > 0")
    return value


def check_non_negative(name: str, value: float) -> float:
    if not (math.isfinite(value) and value >= 0.0):
        raise ValueError(f"{name} is not a finite number >= 0: got {value!r}")
    return value


def check_vector(name: str, value: Vec3) -> Vec3:
    if not all(math.isfinite(c) for c in value):
        raise ValueError(f"{name} is not a finite vector: got {list(value)!r}")
    return value


def check_direction(name: str, value: Vec3) -> Vec3:
    """A finite, non-zero direction, returned normalised."""
    check_vector(name, value)
    length = math.sqrt(sum(c * c for c in value))
    if not length > 0.0:
        raise ValueError(f"{name} is not a valid direction: got {list(value)!r}; "
                         f"give a non-zero vector")
    return (value[0] / length, value[1] / length, value[2] / length)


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
