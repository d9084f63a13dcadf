"""Plumbing shared by wall plugins: the contact writer and rigid motions.

Any wall plugin (built-in or third party) may use these to fill
:class:`granflow.interfaces.WallContacts` from one numba kernel: unpack
:func:`contact_buffers` once at the top of the kernel and call :func:`emit` per contact.
No geometry lives here, only the contract's bookkeeping.
"""

from __future__ import annotations

from abc import abstractmethod

import numba
import numpy as np

from granflow.interfaces import Wall, WallContacts


def rigid_motion(displacement: np.ndarray, rotation: np.ndarray | None,
                 origin: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Checked (rotation, origin, displacement) of x -> R (x - o) + o + d.

    A missing rotation is the identity and a missing origin is (0, 0, 0).
    """
    d = np.asarray(displacement, dtype=np.float64).reshape(3)
    rot = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
    o = np.zeros(3) if origin is None else np.asarray(origin, dtype=np.float64).reshape(3)
    if rot.shape != (3, 3):
        raise ValueError(f"rotation must be a 3x3 matrix, got shape {rot.shape}")
    if not (np.isfinite(d).all() and np.isfinite(rot).all() and np.isfinite(o).all()):
        raise ValueError("displacement, rotation and origin must be finite")
    # a non-rotation would silently shear or mirror the geometry
    if (not np.allclose(rot @ rot.T, np.eye(3), atol=1e-9)
            or not np.linalg.det(rot) > 0.0):
        raise ValueError("rotation is not a proper rotation matrix (orthonormal, det +1)")
    return rot, o, d


def move_points(points: np.ndarray, rot: np.ndarray, origin: np.ndarray,
                d: np.ndarray) -> np.ndarray:
    return (points - origin) @ rot.T + origin + d


# ----------------------------------------------------------------------------- contacts

def contact_buffers(contacts: WallContacts) -> tuple:
    """The arrays the kernels write, as one tuple (numba takes heterogeneous tuples)."""
    return (contacts.particle, contacts.wall, contacts.material, contacts.primitive,
            contacts.normal, contacts.overlap, contacts.point, contacts.wall_vel,
            contacts.wall_omega)


# inlined: passing the tuple of nine buffers to a real call costs ~100 ns per contact
@numba.njit(cache=True, inline="always")
def emit(k, particle_a, wall_a, material_a, primitive_a, normal, overlap_a, point, wall_vel,
         wall_omega, i, wall, material, primitive, nx, ny, nz, overlap, px, py, pz, motion):
    """Write contact ``k`` if it fits and return k + 1 (past capacity: count only).

    The wall velocity at the contact point is v + w x (p - o) from ``motion``. The
    kernels unpack the buffer tuple once, outside their loops: unpacking it per contact
    costs reference counting on nine arrays (measured ~120 ns per contact).
    """
    if k < particle_a.shape[0]:
        particle_a[k] = i
        wall_a[k] = wall
        material_a[k] = material
        primitive_a[k] = primitive
        normal[k, 0] = nx
        normal[k, 1] = ny
        normal[k, 2] = nz
        overlap_a[k] = overlap
        point[k, 0] = px
        point[k, 1] = py
        point[k, 2] = pz
        wx = motion[3]
        wy = motion[4]
        wz = motion[5]
        rx = px - motion[6]
        ry = py - motion[7]
        rz = pz - motion[8]
        wall_vel[k, 0] = motion[0] + wy * rz - wz * ry
        wall_vel[k, 1] = motion[1] + wz * rx - wx * rz
        wall_vel[k, 2] = motion[2] + wx * ry - wy * rx
        wall_omega[k, 0] = wx
        wall_omega[k, 1] = wy
        wall_omega[k, 2] = wz
    return k + 1


class KernelWall(Wall):
    """A wall whose :meth:`detect` is one numba kernel call (see :meth:`_run`)."""

    def detect(self, n: int, pos: np.ndarray, radius: np.ndarray,
               contacts: WallContacts) -> int:
        """Append the contacts of the first ``n`` particles and return the total count.

        When everything fits, ``contacts.count`` is advanced to the total; when it does not,
        ``contacts.count`` is left alone so the caller can grow the buffers and call again.
        """
        total = self._run(n, pos, radius, contacts.count, contact_buffers(contacts))
        if total <= contacts.capacity:
            contacts.count = total
        return total

    @abstractmethod
    def _run(self, n: int, pos: np.ndarray, radius: np.ndarray, start: int,
             out: tuple) -> int:
        """Run the wall's kernel over the first ``n`` particles, writing from ``start``
        into the buffers ``out`` (:func:`contact_buffers`); return the total count."""
