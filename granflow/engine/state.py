"""Particle state as a structure of arrays.

Arrays are allocated with spare capacity so that inserting particles during a run does
not reallocate every step; only the first ``n`` rows are live. Removal compacts the live
rows in order (stable), so index order stays permanent-id order.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from granflow.interfaces import ParticleBatch

#: flag bits
FIXED = np.uint8(1)        # not integrated; still acts as an obstacle
BODY_MEMBER = np.uint8(2)  # moved by its rigid body, not integrated as a sphere
NOT_INTEGRATED = FIXED | BODY_MEMBER


@dataclass(frozen=True)
class ParticleField:
    """A per-particle array of the state: ``width`` columns (0: a plain (n,) array).

    ``checkpoint``: saved in restart files. ``output``: written to the trajectory at every
    frame as ``(time, particle[, <name>_component])`` with these units and long name
    (None: not written). Registered fields are carried through insertion (set to
    ``default``), removal and compaction like the kernel's own."""

    name: str
    width: int = 0
    dtype: Any = np.float64
    default: float | int = 0
    checkpoint: bool = True
    units: str | None = None
    long_name: str = ""

    @property
    def shape_tail(self) -> tuple[int, ...]:
        return (self.width,) if self.width else ()


#: the kernel's own fields, in the order of the arrays (their defaults at insertion are
#: set by :meth:`ParticleState.add` from the batch)
CORE_FIELDS: tuple[ParticleField, ...] = (
    *(ParticleField(f, 3) for f in ("position", "velocity", "angular_velocity", "force",
                                    "torque", "position_at_build")),
    #: periodic image flags: how many periods each particle was wrapped by, per axis
    ParticleField("image", 3, np.int32),
    *(ParticleField(f) for f in ("radius", "mass", "contact_mass", "inertia", "inv_mass",
                                 "inv_inertia", "inserted_at")),
    ParticleField("material", 0, np.int32),
    ParticleField("body", 0, np.int64, default=-1),
    ParticleField("flags", 0, np.uint8),
    ParticleField("ids", 0, np.int64),
)


_CORE_NAMES = frozenset(f.name for f in CORE_FIELDS)


class ParticleState:
    """Live particles: ids, kinematics, radius, mass, inertia, material, body, flags, and
    the fields plugins registered (:meth:`register_field`)."""

    def __init__(self, capacity: int = 1024) -> None:
        self.n = 0
        self.next_id = 0
        self.fields: dict[str, ParticleField] = {f.name: f for f in CORE_FIELDS}
        #: names of the fields plugins registered, in registration order
        self.extra_fields: list[str] = []
        self.capacity = 0
        self._allocate(max(capacity, 16))

    def register_field(self, name: str, width: int = 0, dtype: Any = np.float64,
                       default: float | int = 0, checkpoint: bool = True,
                       units: str | None = None, long_name: str = "") -> np.ndarray:
        """Add a per-particle field (the drag force on each particle, the gas velocity
        there, ...): an array ``sim.state.<name>`` of shape (capacity[, width]) whose rows
        follow the particles through insertion, removal, checkpoint and (with ``units``)
        output. Registering the same field again with the same layout returns it; a
        different layout is an error. Returns the array (re-read it after insertions: a
        growing state reallocates)."""
        field = ParticleField(name, int(width), np.dtype(dtype).type, default, checkpoint,
                              units, long_name)
        if name in _CORE_NAMES:
            raise ValueError(f"particle field name {name!r} is the kernel's own; choose a "
                             f"new identifier")
        old = self.fields.get(name)
        if old is not None:
            if old != field:
                raise ValueError(f"particle field {name!r} is registered already as "
                                 f"{old}, not {field}")
            return getattr(self, name)
        if not name.isidentifier() or hasattr(self, name):
            raise ValueError(f"particle field name {name!r} must be a new identifier")
        if field.width < 0:
            raise ValueError(f"particle field {name!r}: width must be >= 0")
        self.fields[name] = field
        self.extra_fields.append(name)
        arr = np.full((self.capacity, *field.shape_tail), default, dtype=field.dtype)
        setattr(self, name, arr)
        return arr

    def _allocate(self, capacity: int) -> None:
        n = self.n
        for f in self.fields.values():
            new = np.zeros((capacity, *f.shape_tail), f.dtype)
            if f.default != 0:
                new[:] = f.default
            old = self.__dict__.get(f.name)
            if old is not None:
                new[:n] = old[:n]
            setattr(self, f.name, new)
        self.capacity = capacity

    def add(self, batch: ParticleBatch, density: np.ndarray, time: float) -> np.ndarray:
        """Append solid spheres of ``batch``; returns their new ids."""
        k = len(batch)
        if self.n + k > self.capacity:
            self._allocate(max(2 * self.capacity, self.n + k))
        s = slice(self.n, self.n + k)
        r = batch.radius
        m = density[batch.material] * (4.0 / 3.0) * np.pi * r**3
        inertia = 0.4 * m * r**2
        self.position[s] = batch.position
        self.velocity[s] = batch.velocity
        self.angular_velocity[s] = batch.angular_velocity
        self.force[s] = 0.0
        self.torque[s] = 0.0
        self.position_at_build[s] = batch.position
        self.image[s] = 0
        self.radius[s] = r
        self.mass[s] = m
        self.contact_mass[s] = m
        self.inertia[s] = inertia
        self.inv_mass[s] = 1.0 / m
        self.inv_inertia[s] = 1.0 / inertia
        self.inserted_at[s] = time
        self.material[s] = batch.material
        self.body[s] = -1
        self.flags[s] = 0
        for name in self.extra_fields:
            getattr(self, name)[s] = self.fields[name].default
        ids = np.arange(self.next_id, self.next_id + k, dtype=np.int64)
        self.ids[s] = ids
        self.next_id += k
        self.n += k
        return ids

    def remove(self, mask: np.ndarray) -> np.ndarray:
        """Remove live particles where ``mask`` (n,) is True, keeping order.

        Returns ``new_index`` (n,): the new index of each old particle, -1 if removed.
        """
        keep = ~mask
        new_index = np.full(self.n, -1, np.int64)
        new_n = int(keep.sum())
        new_index[keep] = np.arange(new_n)
        for name in self.fields:
            a = getattr(self, name)
            a[:new_n] = a[: self.n][keep]
        self.n = new_n
        return new_index

    def set_fixed(self, mask: np.ndarray) -> None:
        """Freeze particles where ``mask`` (n,) is True: zero velocity, not integrated."""
        self.flags[: self.n][mask] |= FIXED
        self.velocity[: self.n][mask] = 0.0
        self.angular_velocity[: self.n][mask] = 0.0

    def set_radius(self, index: np.ndarray, radius: np.ndarray, density: np.ndarray,
                   keep: str = "density") -> None:
        """Give particles ``index`` a new radius, keeping their ``density`` (mass scales
        with r^3) or their ``mass`` (density changes)."""
        if keep not in ("density", "mass"):
            raise ValueError(f"keep: {keep!r} is not 'density' or 'mass'")
        self.radius[index] = radius
        if keep == "density":
            m = density[self.material[index]] * (4.0 / 3.0) * np.pi * radius**3
            self.mass[index] = m
            self.contact_mass[index] = m
            self.inv_mass[index] = 1.0 / m
        inertia = 0.4 * self.mass[index] * radius**2
        self.inertia[index] = inertia
        self.inv_inertia[index] = 1.0 / inertia

    def live(self, name: str) -> np.ndarray:
        return getattr(self, name)[: self.n]
