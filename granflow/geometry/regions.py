"""Regions of space, chosen by ``shape``: what insertions fill and what operations select.

::

    region: {shape: box, lower: [0, 0, 0], upper: [0.1, 0.1, 0.2]}
    region: {shape: cylinder, center: [0, 0], radius: 0.05, z_min: 0, z_max: 0.2}
    region: {shape: cylinder, center: [0, 0], radius: 0.11, inner_radius: 0.06,
             z_min: 0, z_max: 0.1}                                   # an annulus
    region: {shape: sphere, center: [0.1, 0, 0.2], radius: 0.05}
    region: {shape: half_space, point: [0, 0, 0.5], normal: [0, 0, 1]}   # z >= 0.5
    region: {shape: slab, point: [0, 0, 0], normal: [0, 1, 0], thickness: 0.01}
                                                          # |y| <= 0.005: a vertical section
    region: {shape: sector, center: [0, 0], radius: 0.1, inner_radius: 0.05,
             start_angle: 0, angle: 45, z_min: 0, z_max: 0.2}    # part of an annulus

The cylinder's axis is vertical (z); ``center`` is its (x, y); ``inner_radius`` (default
0) makes it an annulus. A half space is every point on the side ``normal`` points to of
the plane through ``point``; a slab every point within ``thickness / 2`` of the plane
through ``point`` with that ``normal`` (unbounded along the plane, like a half space); a
sector the part of a cylinder or annulus between the angles ``start_angle`` and
``start_angle + angle`` [degrees, from +x towards +y], ``angle`` at most 180.

Every region answers two membership questions, used by different plugins:

* :meth:`~BaseRegion.contains_centre` -- the particle's centre is inside (removal
  zones, selections for analyses); boundaries count as inside, exactly;
* :meth:`~BaseRegion.contains_sphere` -- the whole sphere is inside (insertion: a
  particle placed in a region must not stick out of it); a sphere touching the
  boundary counts as inside within a relative 1e-12 of the region's size;

and gives :meth:`~BaseRegion.volume` (``inf`` for a half space) and
:meth:`~BaseRegion.bounds` (the axis-aligned bounding box, None where unbounded).
Insertion also needs :meth:`~BaseRegion.fits` and :meth:`~BaseRegion.sample` (uniform
centres with the whole sphere inside); a half space cannot be sampled and says so.

Use :data:`Region` (every shape) for a field that selects particles and
:data:`FillRegion` (box, cylinder, sphere: the shapes particles can be placed in) for a
field that places them, so that a half space given to an insertion is refused when the
study is read, with the valid shapes listed.
"""

from __future__ import annotations

import math
from abc import abstractmethod
from typing import Annotated, ClassVar, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from granflow.plugin.fields import Direction, Finite, NonNegative, Positive, Vec3

__all__ = ["BaseRegion", "BoxRegion", "CylinderRegion", "FillRegion", "HalfSpaceRegion",
           "Region", "SectorRegion", "SlabRegion", "SphereRegion"]

#: relative slack so that a sphere exactly touching the boundary counts as inside
_EPS = 1e-12


def _radii(points: np.ndarray, radius: np.ndarray | float) -> np.ndarray:
    return np.broadcast_to(np.asarray(radius, dtype=np.float64), (len(points),))



def _check_vertical_annulus(region: CylinderRegion | SectorRegion) -> None:
    """A cylinder's or a sector's heights and radii in order, else :class:`ValueError`."""
    if not region.z_max > region.z_min:
        raise ValueError(f"z_max = {region.z_max} is not > z_min = {region.z_min}")
    if not region.inner_radius < region.radius:
        raise ValueError(f"inner_radius {region.inner_radius} is not < radius "
                         f"{region.radius}")


def _spheres_in_vertical_annulus(region: CylinderRegion | SectorRegion, rho: np.ndarray,
                                 z: np.ndarray, r: np.ndarray, side: float,
                                 jitter: float) -> np.ndarray:
    """Mask of spheres at axis distance ``rho`` and height ``z`` that keep ``r`` (radius
    less slack) from the walls, floor and roof of the region's annulus, also after moving
    ``side`` across and ``jitter`` up or down."""
    inside = ((rho + r + side <= region.radius)
              & (z - r - jitter >= region.z_min)
              & (z + r + jitter <= region.z_max))
    if region.inner_radius > 0.0:
        inside &= rho - r - side >= region.inner_radius
    return inside

class BaseRegion(BaseModel):
    """What every region offers. Points are arrays (k, 3) [m], radii (k,) or one float."""

    model_config = ConfigDict(extra="forbid")

    #: whether :meth:`sample` can draw positions in the region
    samplable: ClassVar[bool] = True

    @abstractmethod
    def contains_centre(self, points: np.ndarray) -> np.ndarray:
        """Mask (k,) of the points inside the region (on the boundary counts)."""

    @abstractmethod
    def contains_sphere(self, points: np.ndarray, radius: np.ndarray | float,
                        jitter: float = 0.0) -> np.ndarray:
        """Mask (k,) of spheres (centre, radius) wholly inside the region, also after any
        displacement of up to ``jitter`` [m] along each axis."""

    @abstractmethod
    def volume(self) -> float:
        """Volume [m^3] (``inf`` where unbounded)."""

    @abstractmethod
    def bounds(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Lower and upper corner of the axis-aligned bounding box [m]; None where the
        region is unbounded."""

    @abstractmethod
    def fits(self, radius: float) -> bool:
        """Whether a sphere of ``radius`` [m] fits in the region at all."""

    @abstractmethod
    def sample(self, rng: np.random.Generator, radius: np.ndarray) -> np.ndarray:
        """One uniformly random centre (k, 3) per radius (k,) such that the sphere is
        wholly inside the region."""

    def _slack(self) -> float:
        bounds = self.bounds()
        assert bounds is not None  # unbounded regions define their own
        lo, hi = bounds
        return _EPS * float(np.max(np.abs(np.concatenate([lo, hi]))) + 1.0)


class BoxRegion(BaseRegion):
    """Axis-aligned box from the ``lower`` to the ``upper`` corner."""

    shape: Literal["box"] = Field("box", description="an axis-aligned box")
    lower: Vec3 = Field(description="lower corner (x, y, z) [m]")
    upper: Vec3 = Field(description="upper corner (x, y, z) [m], > lower in every "
                        "component")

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

    def contains_centre(self, points: np.ndarray) -> np.ndarray:
        lo, hi = self.bounds()
        return np.all((points >= lo) & (points <= hi), axis=1)

    def contains_sphere(self, points: np.ndarray, radius: np.ndarray | float,
                        jitter: float = 0.0) -> np.ndarray:
        lo, hi = self.bounds()
        r = _radii(points, radius)[:, None] + jitter - self._slack()
        return np.all((points - r >= lo) & (points + r <= hi), axis=1)

    def fits(self, radius: float) -> bool:
        lo, hi = self.bounds()
        return bool(np.all(hi - lo >= 2.0 * radius))

    def sample(self, rng: np.random.Generator, radius: np.ndarray) -> np.ndarray:
        lo, hi = self.bounds()
        r = radius[:, None]
        return lo + r + rng.random((len(radius), 3)) * (hi - lo - 2.0 * r)


class CylinderRegion(BaseRegion):
    """Vertical cylinder of ``radius`` about (x, y) = ``center`` from ``z_min`` to
    ``z_max``; an annulus with ``inner_radius`` > 0."""

    shape: Literal["cylinder"] = Field("cylinder", description="a vertical (z) cylinder "
                                       "or annulus")
    center: tuple[Finite, Finite] = Field(description="(x, y) of the axis [m]")
    radius: Positive = Field(description="outer radius [m], > 0")
    inner_radius: NonNegative = Field(0.0, description="inner radius [m], >= 0 and < "
                                      "radius; > 0 makes an annulus")
    z_min: Finite = Field(description="bottom height [m]")
    z_max: Finite = Field(description="top height [m], > z_min")

    @model_validator(mode="after")
    def _ordered(self) -> CylinderRegion:
        _check_vertical_annulus(self)
        return self

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        cx, cy = self.center
        R = self.radius
        return (np.array([cx - R, cy - R, self.z_min]), np.array([cx + R, cy + R, self.z_max]))

    def volume(self) -> float:
        # with inner_radius 0 this is exactly pi R^2 h (R^2 - 0.0 rounds to R^2)
        return float(np.pi * (self.radius**2 - self.inner_radius**2) * (self.z_max - self.z_min))

    def contains_centre(self, points: np.ndarray) -> np.ndarray:
        rho2 = (points[:, 0] - self.center[0]) ** 2 + (points[:, 1] - self.center[1]) ** 2
        return ((rho2 <= self.radius**2) & (rho2 >= self.inner_radius**2)
                & (points[:, 2] >= self.z_min) & (points[:, 2] <= self.z_max))

    def contains_sphere(self, points: np.ndarray, radius: np.ndarray | float,
                        jitter: float = 0.0) -> np.ndarray:
        r = _radii(points, radius) - self._slack()
        rho = np.hypot(points[:, 0] - self.center[0], points[:, 1] - self.center[1])
        # a displacement of up to `jitter` per axis moves a point sqrt(2) * jitter sideways
        side = np.sqrt(2.0) * jitter
        return _spheres_in_vertical_annulus(self, rho, points[:, 2], r, side, jitter)

    def fits(self, radius: float) -> bool:
        wide = (self.radius >= radius if self.inner_radius == 0.0
                else self.radius - self.inner_radius >= 2.0 * radius)
        return wide and self.z_max - self.z_min >= 2.0 * radius

    def sample(self, rng: np.random.Generator, radius: np.ndarray) -> np.ndarray:
        u = rng.random((len(radius), 3))
        # sqrt makes the centres uniform over the disc's (annulus's) area, not its radius
        if self.inner_radius == 0.0:
            rho = (self.radius - radius) * np.sqrt(u[:, 0])
        else:
            a, b = self.inner_radius + radius, self.radius - radius
            rho = np.sqrt(a**2 + u[:, 0] * (b**2 - a**2))
        phi = 2.0 * np.pi * u[:, 1]
        z = self.z_min + radius + u[:, 2] * (self.z_max - self.z_min - 2.0 * radius)
        return np.column_stack([self.center[0] + rho * np.cos(phi),
                                self.center[1] + rho * np.sin(phi), z])


class SphereRegion(BaseRegion):
    """Ball of ``radius`` about ``center``."""

    shape: Literal["sphere"] = Field("sphere", description="a ball")
    center: Vec3 = Field(description="centre (x, y, z) [m]")
    radius: Positive = Field(description="radius [m], > 0")

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        c = np.array(self.center, dtype=np.float64)
        return c - self.radius, c + self.radius

    def volume(self) -> float:
        return 4.0 / 3.0 * math.pi * self.radius**3

    def contains_centre(self, points: np.ndarray) -> np.ndarray:
        return ((points - np.asarray(self.center)) ** 2).sum(axis=1) <= self.radius**2

    def contains_sphere(self, points: np.ndarray, radius: np.ndarray | float,
                        jitter: float = 0.0) -> np.ndarray:
        r = _radii(points, radius) - self._slack()
        d = np.linalg.norm(points - np.asarray(self.center), axis=1)
        # a displacement of up to `jitter` per axis moves a point up to sqrt(3) * jitter
        return d + r + np.sqrt(3.0) * jitter <= self.radius

    def fits(self, radius: float) -> bool:
        return self.radius >= radius

    def sample(self, rng: np.random.Generator, radius: np.ndarray) -> np.ndarray:
        u = rng.random((len(radius), 3))
        # cube root: uniform over the ball's volume; uniform cos(theta): over directions
        rho = (self.radius - radius) * np.cbrt(u[:, 0])
        cos_t = 2.0 * u[:, 1] - 1.0
        sin_t = np.sqrt(np.maximum(1.0 - cos_t**2, 0.0))
        phi = 2.0 * np.pi * u[:, 2]
        direction = np.column_stack([sin_t * np.cos(phi), sin_t * np.sin(phi), cos_t])
        return np.asarray(self.center) + rho[:, None] * direction


class _UnboundedRegion(BaseRegion):
    """A region without a bounding box (infinite volume), in which nothing can be
    placed: a filter for removal, analyses and such, never a fill region."""

    samplable: ClassVar[bool] = False

    def bounds(self) -> None:
        return None

    def volume(self) -> float:
        return math.inf

    def sample(self, rng: np.random.Generator, radius: np.ndarray) -> np.ndarray:
        raise ValueError(f"a {self.shape} region is unbounded, so particles cannot be placed "
                         "in it; use a box, cylinder or sphere")


class HalfSpaceRegion(_UnboundedRegion):
    """Every point on the side ``normal`` points to of the plane through ``point``."""

    shape: Literal["half_space"] = Field("half_space", description="the side of a plane")
    point: Vec3 = Field(description="a point on the bounding plane [m]")
    normal: Direction = Field(description="direction into the region (normalised on input)")

    def contains_centre(self, points: np.ndarray) -> np.ndarray:
        return (points - np.asarray(self.point)) @ np.asarray(self.normal) >= 0.0

    def contains_sphere(self, points: np.ndarray, radius: np.ndarray | float,
                        jitter: float = 0.0) -> np.ndarray:
        n = np.asarray(self.normal)
        slack = _EPS * (float(np.max(np.abs(self.point))) + 1.0)
        d = (points - np.asarray(self.point)) @ n
        # a displacement of up to `jitter` per axis moves the distance by |n|_1 * jitter
        return d - _radii(points, radius) - float(np.abs(n).sum()) * jitter >= -slack

    def fits(self, radius: float) -> bool:
        return True


class SlabRegion(_UnboundedRegion):
    """Every point within ``thickness / 2`` of the plane through ``point`` with
    ``normal``: a layer of space, unbounded along the plane (a vertical section, a height
    band)."""

    shape: Literal["slab"] = Field("slab", description="the space between two parallel "
                                   "planes")
    point: Vec3 = Field(description="a point on the slab's mid-plane [m]")
    normal: Direction = Field(description="normal of the planes (normalised on input)")
    thickness: Positive = Field(description="distance between the two planes [m], > 0")

    def _distance(self, points: np.ndarray) -> np.ndarray:
        return (points - np.asarray(self.point)) @ np.asarray(self.normal)

    def contains_centre(self, points: np.ndarray) -> np.ndarray:
        return np.abs(self._distance(points)) <= 0.5 * self.thickness

    def contains_sphere(self, points: np.ndarray, radius: np.ndarray | float,
                        jitter: float = 0.0) -> np.ndarray:
        n = np.asarray(self.normal)
        slack = _EPS * (float(np.max(np.abs(self.point))) + self.thickness + 1.0)
        # a displacement of up to `jitter` per axis moves the distance by |n|_1 * jitter
        reach = _radii(points, radius) + float(np.abs(n).sum()) * jitter
        return np.abs(self._distance(points)) + reach <= 0.5 * self.thickness + slack

    def fits(self, radius: float) -> bool:
        return self.thickness >= 2.0 * radius


class SectorRegion(BaseRegion):
    """The part of the vertical cylinder (annulus with ``inner_radius``) about (x, y) =
    ``center`` between the angles ``start_angle`` and ``start_angle + angle`` (degrees,
    from +x towards +y), from ``z_min`` to ``z_max``: a wedge of a sector model, an
    annular region of one."""

    shape: Literal["sector"] = Field("sector", description="a vertical cylinder or "
                                     "annulus cut to an angular range")
    center: tuple[Finite, Finite] = Field(description="(x, y) of the axis [m]")
    radius: Positive = Field(description="outer radius [m], > 0")
    inner_radius: NonNegative = Field(0.0, description="inner radius [m], >= 0 and < "
                                      "radius")
    start_angle: Finite = Field(description="angle where the sector starts [degrees], "
                                "from +x towards +y")
    angle: Positive = Field(description="opening angle [degrees], in (0, 180]")
    z_min: Finite = Field(description="bottom height [m]")
    z_max: Finite = Field(description="top height [m], > z_min")

    samplable: ClassVar[bool] = False

    @model_validator(mode="after")
    def _ordered(self) -> SectorRegion:
        _check_vertical_annulus(self)
        if not self.angle <= 180.0:
            raise ValueError(f"angle = {self.angle} degrees is above 180 (a sector is "
                             f"convex in angle); use two sectors")
        return self

    def _edge_normals(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit normals into the sector of its start and end half-planes."""
        s = math.radians(self.start_angle)
        e = math.radians(self.start_angle + self.angle)
        return np.array([-math.sin(s), math.cos(s)]), np.array([math.sin(e), -math.cos(e)])

    def _polar(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Offsets (k, 2) from the axis and whether their angle is in the range."""
        d = points[:, :2] - np.asarray(self.center, dtype=np.float64)
        turn = np.mod(np.degrees(np.arctan2(d[:, 1], d[:, 0])) - self.start_angle, 360.0)
        return d, turn <= self.angle

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        # the corners, and the outer arc where it passes an axis direction
        angles = [self.start_angle, self.start_angle + self.angle]
        angles += [a for a in (0.0, 90.0, 180.0, 270.0, 360.0, 450.0)
                   if 0.0 <= a - self.start_angle % 360.0 <= self.angle]
        xy = [(r * math.cos(math.radians(a)), r * math.sin(math.radians(a)))
              for a in angles for r in (self.inner_radius, self.radius)]
        xy = np.asarray(xy) + np.asarray(self.center, dtype=np.float64)
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        return np.array([lo[0], lo[1], self.z_min]), np.array([hi[0], hi[1], self.z_max])

    def volume(self) -> float:
        return float(self.angle / 360.0 * np.pi * (self.radius**2 - self.inner_radius**2)
                     * (self.z_max - self.z_min))

    def contains_centre(self, points: np.ndarray) -> np.ndarray:
        d, in_angle = self._polar(points)
        rho2 = (d**2).sum(axis=1)
        return (in_angle & (rho2 <= self.radius**2) & (rho2 >= self.inner_radius**2)
                & (points[:, 2] >= self.z_min) & (points[:, 2] <= self.z_max))

    def contains_sphere(self, points: np.ndarray, radius: np.ndarray | float,
                        jitter: float = 0.0) -> np.ndarray:
        r = _radii(points, radius) - self._slack()
        d, in_angle = self._polar(points)
        rho = np.hypot(d[:, 0], d[:, 1])
        side = np.sqrt(2.0) * jitter  # the most a per-axis jitter moves a point sideways
        n_start, n_end = self._edge_normals()
        return (in_angle & (d @ n_start - r - side >= 0.0) & (d @ n_end - r - side >= 0.0)
                & _spheres_in_vertical_annulus(self, rho, points[:, 2], r, side, jitter))

    def fits(self, radius: float) -> bool:
        # the roomiest place is on the bisector against the outer wall (rho = R - r): the
        # distance to the edges, rho sin(angle / 2), grows outwards
        rho = self.radius - radius
        return (self.z_max - self.z_min >= 2.0 * radius and rho >= self.inner_radius + radius
                and rho * math.sin(math.radians(self.angle / 2.0)) >= radius)

    def sample(self, rng: np.random.Generator, radius: np.ndarray) -> np.ndarray:
        raise ValueError("particles are not placed in a sector region; use a box, cylinder "
                         "or sphere (charge_layers has a sector footprint)")


#: every shape: for fields that select particles (by centre or by whole sphere)
Region = Annotated[BoxRegion | CylinderRegion | SphereRegion | HalfSpaceRegion | SlabRegion
                   | SectorRegion, Field(discriminator="shape")]

#: the shapes particles can be placed in: for fields of insertions
FillRegion = Annotated[BoxRegion | CylinderRegion | SphereRegion, Field(discriminator="shape")]
