"""Regions a lattice or random fill puts particles in, chosen by ``shape``.

A particle belongs to a region when its whole sphere is inside it::

    region: {shape: box, lower: [0, 0, 0], upper: [0.1, 0.1, 0.2]}
    region: {shape: cylinder, center: [0, 0], radius: 0.05, z_min: 0, z_max: 0.2}

The cylinder's axis is vertical (z); ``center`` is its (x, y).
"""

from __future__ import annotations

from abc import abstractmethod
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from .common import Finite, Positive, Vec3

#: relative slack so that a sphere exactly touching the boundary counts as inside
_EPS = 1e-12


class _Region(BaseModel):
    model_config = ConfigDict(extra="forbid")

    @abstractmethod
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        ...

    @abstractmethod
    def volume(self) -> float:
        ...

    @abstractmethod
    def contains(self, points: np.ndarray, radius: np.ndarray,
                 jitter: float = 0.0) -> np.ndarray:
        """Mask of spheres (points (k, 3), radius (k,)) wholly inside the region, also
        after any displacement of up to ``jitter`` along each axis."""
        ...

    @abstractmethod
    def fits(self, radius: float) -> bool:
        """Whether a sphere of ``radius`` fits in the region at all."""
        ...

    @abstractmethod
    def sample(self, rng: np.random.Generator, radius: np.ndarray) -> np.ndarray:
        """One uniformly random center per radius such that the sphere is inside."""
        ...

    def _slack(self) -> float:
        lo, hi = self.bounds()
        return _EPS * float(np.max(np.abs(np.concatenate([lo, hi]))) + 1.0)


class BoxRegion(_Region):
    """Axis-aligned box from ``lower`` to ``upper`` corner."""

    shape: Literal["box"] = "box"
    lower: Vec3
    upper: Vec3

    @model_validator(mode="after")
    def _ordered(self) -> BoxRegion:
        for axis, lo, hi in zip("xyz", self.lower, self.upper, strict=True):
            if not hi > lo:
                raise ValueError(f"upper {axis} = {hi} is not > lower {axis} = {lo}")
        return self

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.lower, dtype=np.float64), np.array(self.upper, dtype=np.float64)

    def volume(self) -> float:
        lo, hi = self.bounds()
        return float(np.prod(hi - lo))

    def contains(self, points: np.ndarray, radius: np.ndarray,
                 jitter: float = 0.0) -> np.ndarray:
        lo, hi = self.bounds()
        r = radius[:, None] + jitter - self._slack()
        return np.all((points - r >= lo) & (points + r <= hi), axis=1)

    def fits(self, radius: float) -> bool:
        lo, hi = self.bounds()
        return bool(np.all(hi - lo >= 2.0 * radius))

    def sample(self, rng: np.random.Generator, radius: np.ndarray) -> np.ndarray:
        lo, hi = self.bounds()
        r = radius[:, None]
        return lo + r + rng.random((len(radius), 3)) * (hi - lo - 2.0 * r)


class CylinderRegion(_Region):
    """Vertical cylinder of ``radius`` about (x, y) = ``center``, from ``z_min`` to ``z_max``."""

    shape: Literal["cylinder"] = "cylinder"
    center: tuple[Finite, Finite]
    radius: Positive
    z_min: Finite
    z_max: Finite

    @model_validator(mode="after")
    def _ordered(self) -> CylinderRegion:
        if not self.z_max > self.z_min:
            raise ValueError(f"z_max = {self.z_max} is not > z_min = {self.z_min}")
        return self

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        cx, cy = self.center
        R = self.radius
        return (np.array([cx - R, cy - R, self.z_min]), np.array([cx + R, cy + R, self.z_max]))

    def volume(self) -> float:
        return float(np.pi * self.radius**2 * (self.z_max - self.z_min))

    def contains(self, points: np.ndarray, radius: np.ndarray,
                 jitter: float = 0.0) -> np.ndarray:
        r = radius - self._slack()
        rho = np.hypot(points[:, 0] - self.center[0], points[:, 1] - self.center[1])
        # a displacement of up to `jitter` per axis moves a point sqrt(2) * jitter sideways
        return ((rho + r + np.sqrt(2.0) * jitter <= self.radius)
                & (points[:, 2] - r - jitter >= self.z_min)
                & (points[:, 2] + r + jitter <= self.z_max))

    def fits(self, radius: float) -> bool:
        return self.radius >= radius and self.z_max - self.z_min >= 2.0 * radius

    def sample(self, rng: np.random.Generator, radius: np.ndarray) -> np.ndarray:
        u = rng.random((len(radius), 3))
        # sqrt makes the centers uniform over the disc's area, not its radius
        rho = (self.radius - radius) * np.sqrt(u[:, 0])
        phi = 2.0 * np.pi * u[:, 1]
        z = self.z_min + radius + u[:, 2] * (self.z_max - self.z_min - 2.0 * radius)
        return np.column_stack([self.center[0] + rho * np.cos(phi),
                                self.center[1] + rho * np.sin(phi), z])


Region = Annotated[BoxRegion | CylinderRegion, Field(discriminator="shape")]
