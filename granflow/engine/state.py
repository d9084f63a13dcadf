"""Particle state as a structure of arrays.

Arrays are allocated with spare capacity so that inserting particles during a run does
not reallocate every step; only the first ``n`` rows are live. Removal compacts the live
rows in order (stable), so index order stays permanent-id order.
"""

from __future__ import annotations

import numpy as np

from granflow.interfaces import ParticleBatch

#: flag bits
FIXED = np.uint8(1)        # not integrated; still acts as an obstacle
BODY_MEMBER = np.uint8(2)  # moved by its rigid body, not integrated as a sphere
NOT_INTEGRATED = FIXED | BODY_MEMBER


class ParticleState:
    """Live particles: ids, kinematics, radius, mass, inertia, material, body, flags."""

    def __init__(self, capacity: int = 1024) -> None:
        self.n = 0
        self.next_id = 0
        self._allocate(max(capacity, 16))

    def _allocate(self, capacity: int) -> None:
        old = self.__dict__.get("position")
        n = self.n
        fields3 = ("position", "velocity", "angular_velocity", "force", "torque",
                   "position_at_build")
        fields1 = {"radius": np.float64, "mass": np.float64, "contact_mass": np.float64,
                   "inertia": np.float64,
                   "inv_mass": np.float64, "inv_inertia": np.float64,
                   "inserted_at": np.float64, "material": np.int32, "body": np.int64,
                   "flags": np.uint8, "ids": np.int64}
        new3 = {f: np.zeros((capacity, 3)) for f in fields3}
        #: periodic image flags: how many periods each particle was wrapped by, per axis
        new3["image"] = np.zeros((capacity, 3), np.int32)
        new1 = {f: np.zeros(capacity, dt) for f, dt in fields1.items()}
        new1["body"][:] = -1
        if old is not None:
            for f in (*fields3, "image"):
                new3[f][:n] = getattr(self, f)[:n]
            for f in fields1:
                new1[f][:n] = getattr(self, f)[:n]
        for f, a in {**new3, **new1}.items():
            setattr(self, f, a)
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
        for name in ("position", "velocity", "angular_velocity", "force", "torque",
                     "position_at_build", "radius", "mass", "contact_mass", "inertia",
                     "inv_mass",
                     "inv_inertia", "inserted_at", "material", "body", "flags", "ids",
                     "image"):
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
