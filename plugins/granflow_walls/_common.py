"""Pieces every built-in wall shares: config checks, rigid motions, the contact writer."""

from __future__ import annotations

import math

import numba
import numpy as np

from granflow.interfaces import Wall, WallContacts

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

    def _run(self, n: int, pos: np.ndarray, radius: np.ndarray, start: int,
             out: tuple) -> int:
        raise NotImplementedError
