"""What this package's walls share: the contact writer, detect(), rigid motions.

Kept here (and not imported from ``granflow_walls``) so that the two plugins only share
the kernel's contract (:class:`granflow.interfaces.WallContacts`, ``Wall.motion``).
"""

from __future__ import annotations

import numba
import numpy as np

from granflow.interfaces import Wall, WallContacts


def contact_buffers(contacts: WallContacts) -> tuple:
    """The arrays a kernel writes, as one tuple (unpacked once per kernel call)."""
    return (contacts.particle, contacts.wall, contacts.material, contacts.primitive,
            contacts.normal, contacts.overlap, contacts.point, contacts.wall_vel,
            contacts.wall_omega)


@numba.njit(cache=True, inline="always")
def emit(k, pa, wa, ma, pra, nrm, ova, pt, wv, wo, i, wall, material, primitive, nx, ny, nz,
         overlap, px, py, pz, motion):
    """Write contact ``k`` if it fits and return k + 1 (past capacity: count only).

    The wall velocity at the contact point p is ``v + w x (p - o)`` from ``motion``
    (v, w, o = motion[0:3], motion[3:6], motion[6:9]).
    """
    if k < pa.shape[0]:
        pa[k] = i
        wa[k] = wall
        ma[k] = material
        pra[k] = primitive
        nrm[k, 0] = nx
        nrm[k, 1] = ny
        nrm[k, 2] = nz
        ova[k] = overlap
        pt[k, 0] = px
        pt[k, 1] = py
        pt[k, 2] = pz
        rx = px - motion[6]
        ry = py - motion[7]
        rz = pz - motion[8]
        wv[k, 0] = motion[0] + motion[4] * rz - motion[5] * ry
        wv[k, 1] = motion[1] + motion[5] * rx - motion[3] * rz
        wv[k, 2] = motion[2] + motion[3] * ry - motion[4] * rx
        wo[k, 0] = motion[3]
        wo[k, 1] = motion[4]
        wo[k, 2] = motion[5]
    return k + 1


class BufferWall(Wall):
    """A wall whose :meth:`detect` is one numba kernel call, ``_run``."""

    def detect(self, n: int, pos: np.ndarray, radius: np.ndarray,
               contacts: WallContacts) -> int:
        """Append the contacts of the first ``n`` particles and return the total count;
        ``contacts.count`` advances only when everything fitted."""
        total = self._run(n, pos, radius, contacts.count, contact_buffers(contacts))
        if total <= contacts.capacity:
            contacts.count = total
        return total

    def _run(self, n: int, pos: np.ndarray, radius: np.ndarray, start: int,
             out: tuple) -> int:
        raise NotImplementedError


def rigid_motion(displacement: np.ndarray, rotation: np.ndarray | None,
                 origin: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Checked (rotation, origin, displacement) of ``x -> R (x - o) + o + d``."""
    d = np.asarray(displacement, dtype=np.float64).reshape(3)
    rot = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
    o = np.zeros(3) if origin is None else np.asarray(origin, dtype=np.float64).reshape(3)
    if rot.shape != (3, 3):
        raise ValueError(f"rotation must be a 3x3 matrix, got shape {rot.shape}")
    if not (np.isfinite(d).all() and np.isfinite(rot).all() and np.isfinite(o).all()):
        raise ValueError("displacement, rotation and origin must be finite")
    if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-9) or not np.linalg.det(rot) > 0.0:
        raise ValueError("rotation is not a proper rotation matrix (orthonormal, det +1)")
    return rot, o, d


def move_point(p: np.ndarray, rot: np.ndarray, o: np.ndarray, d: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray((p - o) @ rot.T + o + d)


def rotate_frame(vectors: list[np.ndarray], rot: np.ndarray) -> list[np.ndarray]:
    """Rotate unit vectors and renormalise, so repeated moves do not drift."""
    out = []
    for v in vectors:
        w = rot @ v
        out.append(np.ascontiguousarray(w / np.linalg.norm(w)))
    return out
