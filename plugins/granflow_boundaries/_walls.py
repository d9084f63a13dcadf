"""What this package's walls share beyond the kernel's wall plumbing
(:mod:`granflow.contact.wall_support`: the contact writer, ``detect()``, rigid motions)."""

from __future__ import annotations

import numpy as np

from granflow.contact.wall_support import KernelWall, emit, move_points, rigid_motion

__all__ = ["BufferWall", "emit", "move_point", "rigid_motion", "rotate_frame"]

#: this package's name for the kernel's one-kernel-call wall base
BufferWall = KernelWall


def move_point(p: np.ndarray, rot: np.ndarray, o: np.ndarray, d: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(move_points(p, rot, o, d))


def rotate_frame(vectors: list[np.ndarray], rot: np.ndarray) -> list[np.ndarray]:
    """Rotate unit vectors and renormalise, so repeated moves do not drift."""
    out = []
    for v in vectors:
        w = rot @ v
        out.append(np.ascontiguousarray(w / np.linalg.norm(w)))
    return out
