"""Containers of revolution: the ``cylinder`` and the ``cone`` (frustum) inner surfaces.

Both are described in axial coordinates: a point x has axial coordinate
t = (x - axis_point) . axis and radial distance rho from the axis. The lateral surface is
the generator segment from (length_min, R0) to (length_max, R1) in the (t, rho) meridian
half-plane, turned about the axis; a cylinder is the case R0 = R1 (and may be infinite).
Because the surface is one of revolution, the closest point of the lateral surface to a
point lies in that point's meridian half-plane, so the 3-D problem is a 2-D point-segment
problem, exact for slanted walls.

Primitives: 0 is the lateral surface, then the optional flat cap at length_min ("bottom")
and the one at length_max ("top"), numbered in that order.

For a point whose foot on the generator line lies within the segment the distance is
signed (positive inside). A closed wall (every finite end capped or narrowed to a point)
has an outside no particle can reach but through the wall, so a sphere whose centre has
crossed it is pushed back in. A wall with an open end (a hopper's outlet, a silo's open
top) is a thin sheet that particles may pass around: one that left through the open end
and came back against the outside (a pile under a hopper, an overflow falling down a
bin) touches the outside, pushed off outwards, as on a two-sided mesh. (A centre that
crossed the sheet itself would have overlapped it by its whole radius first, which the
stability guard does not let a run reach.) Beyond an end the closest point is the rim
circle, from either side. A rim contact is dropped when the same rim point already counts
as the contact with the cap there, so a sphere at a capped rim gets one contact, not two,
as on a mesh.

``signed_distance`` keeps telling the particles' side (the inside) from the outside, for
the set-up check, insertion and the gas grid's cut cells.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import numba
import numpy as np
from pydantic import Field, ValidationInfo, field_validator

from granflow.interfaces import PluginConfig

from ._common import (
    KernelWall,
    RecordedPose,
    Vec3,
    check_direction,
    check_finite,
    check_non_negative,
    check_positive,
    check_vector,
    emit,
    move_points,
    perpendicular,
    rigid_motion,
    rotate_unit,
)
from .surfaces import Domain, Mesh, axial_range, revolution

# geo array layout (axial coordinates of the generator)
_L0, _L1, _R0, _R1, _SLOPE, _TREF, _RREF = range(7)


@numba.njit(cache=True)
def _meridian(points, i, a, e, u):
    """Axial coordinate t, radial distance rho and radial unit vector h of points[i]."""
    dx = points[i, 0] - a[0]
    dy = points[i, 1] - a[1]
    dz = points[i, 2] - a[2]
    t = dx * e[0] + dy * e[1] + dz * e[2]
    wx = dx - t * e[0]
    wy = dy - t * e[1]
    wz = dz - t * e[2]
    rho = math.sqrt(wx * wx + wy * wy + wz * wz)
    if rho > 0.0:
        return t, rho, wx / rho, wy / rho, wz / rho
    # on the axis every meridian is as close: take a fixed one
    return t, 0.0, u[0], u[1], u[2]


@numba.njit(cache=True)
def _lateral(t, rho, geo):
    """Closest point (tq, rq) of the generator segment to the meridian point (t, rho).

    Returns (d, tq, rq, end): end = 0 when the foot of the perpendicular lies on the
    segment, d then being the signed distance (positive inside); end = 1 or 2 when the
    closest point is the rim at length_min or length_max, d then being the distance.
    """
    slope = geo[_SLOPE]
    t_ref = geo[_TREF]
    r_ref = geo[_RREF]
    s2 = 1.0 + slope * slope
    # the generator line rho = r_ref + slope (t - t_ref) is never normal to the axis, so
    # the axial coordinate of the foot tells on which side of the segment it lies; this
    # also works for an infinite cylinder (slope 0, infinite ends)
    foot = t_ref + ((t - t_ref) + slope * (rho - r_ref)) / s2
    if foot < geo[_L0]:
        te = geo[_L0]
        re = geo[_R0]
        end = 1
    elif foot > geo[_L1]:
        te = geo[_L1]
        re = geo[_R1]
        end = 2
    else:
        sq = math.sqrt(s2)
        d = (slope * (t - t_ref) - (rho - r_ref)) / sq
        return d, t - d * slope / sq, rho + d / sq, 0
    return math.sqrt((t - te) ** 2 + (rho - re) ** 2), te, re, end


@numba.njit(cache=True)
def _cap(t, rho, end, r_end, sign):
    """Closest point of the disc at axial ``end`` (radius r_end, inward normal sign*axis).

    Returns (d, tq, rq, rim): d is signed (positive inside) over the disc, the distance
    to the rim circle beyond it (rim = True).
    """
    if rho <= r_end:
        return sign * (t - end), end, rho, False
    return math.sqrt((t - end) ** 2 + (rho - r_end) ** 2), end, r_end, True


@numba.njit(cache=True)
def axisym_kernel(n, pos, radius, a, e, u, geo, caps, two_sided, wall, material, prim0,
                  motion, k, out):
    """Contacts of the first ``n`` spheres with the lateral surface and the caps.

    ``caps`` (2,) holds the local primitive ids of the caps at length_min / length_max,
    -1 where there is none. Slot 0 is the lateral surface, slots 1, 2 the caps.
    ``two_sided``: an end is open, so a centre on the outside touches the outside.
    """
    pa, wa, ma, pra, nrm, ova, pt, wv, wo = out  # once, outside the loops
    slope = geo[_SLOPE]
    sq = math.sqrt(1.0 + slope * slope)
    lat_ne = slope / sq      # inward lateral normal = lat_ne * axis + lat_nh * radial
    lat_nh = -1.0 / sq
    active = np.zeros(3, np.bool_)
    dist = np.zeros(3)
    tq = np.zeros(3)
    rq = np.zeros(3)
    rim = np.zeros(3, np.int64)   # slot 0: rim end (0 none, 1, 2); caps: 1 when at rim
    accepted = np.zeros(3, np.bool_)
    order = np.zeros(3, np.int64)
    outward = np.zeros(3, np.bool_)  # touching from the outside (two-sided walls)
    prim = np.zeros(3, np.int64)
    prim[1] = caps[0]
    prim[2] = caps[1]
    for i in range(n):
        r = radius[i]
        t, rho, hx, hy, hz = _meridian(pos, i, a, e, u)
        d, tq[0], rq[0], rim[0] = _lateral(t, rho, geo)
        outward[0] = two_sided and d < 0.0  # (a rim distance is never negative)
        dist[0] = -d if outward[0] else d
        active[0] = r - dist[0] > 0.0
        for s in range(1, 3):
            active[s] = False
            if caps[s - 1] >= 0:
                end = geo[_L0] if s == 1 else geo[_L1]
                r_end = geo[_R0] if s == 1 else geo[_R1]
                sign = 1.0 if s == 1 else -1.0
                d, tq[s], rq[s], at_rim = _cap(t, rho, end, r_end, sign)
                outward[s] = two_sided and d < 0.0
                dist[s] = -d if outward[s] else d
                rim[s] = 1 if at_rim else 0
                active[s] = r - dist[s] > 0.0
        if not (active[0] or active[1] or active[2]):
            continue
        # the mesh rule: take candidates nearest first, drop one whose closest point lies
        # on a primitive already taken; here that only happens at a rim (cap <-> lateral)
        m = 0
        for s in range(3):
            if active[s]:
                order[m] = s
                m += 1
        for x in range(1, m):
            y = x
            while y > 0 and (dist[order[y]] < dist[order[y - 1]] or (
                    dist[order[y]] == dist[order[y - 1]] and order[y] < order[y - 1])):
                tmp = order[y]
                order[y] = order[y - 1]
                order[y - 1] = tmp
                y -= 1
        accepted[0] = False
        accepted[1] = False
        accepted[2] = False
        for x in range(m):
            s = order[x]
            if s == 0:
                keep = not (rim[0] > 0 and accepted[rim[0]])
            else:
                keep = not (rim[s] == 1 and accepted[0])
            accepted[s] = keep
        for s in range(3):
            if not accepted[s]:
                continue
            # 3-D closest point from its meridian coordinates
            px = a[0] + tq[s] * e[0] + rq[s] * hx
            py = a[1] + tq[s] * e[1] + rq[s] * hy
            pz = a[2] + tq[s] * e[2] + rq[s] * hz
            # at a rim, (centre - point) / distance is round-off when the centre is on it
            on_rim = dist[s] <= 1e-9 * r + 1e-13 * (abs(t) + rho)
            if rim[s] == 0 or on_rim:
                if s == 0:
                    nx = lat_ne * e[0] + lat_nh * hx
                    ny = lat_ne * e[1] + lat_nh * hy
                    nz = lat_ne * e[2] + lat_nh * hz
                else:
                    sign = 1.0 if s == 1 else -1.0
                    nx = sign * e[0]
                    ny = sign * e[1]
                    nz = sign * e[2]
                if outward[s]:
                    nx, ny, nz = -nx, -ny, -nz
            else:
                # at a rim the normal is the direction from the rim point to the centre
                de = (t - tq[s]) / dist[s]
                dh = (rho - rq[s]) / dist[s]
                nx = de * e[0] + dh * hx
                ny = de * e[1] + dh * hy
                nz = de * e[2] + dh * hz
            lid = 0 if s == 0 else prim[s]
            k = emit(k, pa, wa, ma, pra, nrm, ova, pt, wv, wo, i, wall, material,
                     prim0 + lid, nx, ny, nz, r - dist[s],
                     px, py, pz, motion)
    return k


@numba.njit(cache=True)
def axisym_signed_distance(points, a, e, u, geo, caps, out):
    """Distance to the nearest surface, negative inside the wall or behind a cap.

    Beyond an open end is free space (positive): the distance there is to the rim.
    """
    for i in range(points.shape[0]):
        t, rho, _, _, _ = _meridian(points, i, a, e, u)
        dmin = abs(_lateral(t, rho, geo)[0])
        if caps[0] >= 0:
            dmin = min(dmin, abs(_cap(t, rho, geo[_L0], geo[_R0], 1.0)[0]))
        if caps[1] >= 0:
            dmin = min(dmin, abs(_cap(t, rho, geo[_L1], geo[_R1], -1.0)[0]))
        if t < geo[_L0]:
            inside = caps[0] < 0
        elif t > geo[_L1]:
            inside = caps[1] < 0
        else:
            inside = rho <= geo[_RREF] + geo[_SLOPE] * (t - geo[_TREF])
        out[i] = dmin if inside else -dmin


class _AxisymmetricWall(RecordedPose, KernelWall):
    """Shared state and methods of the cylinder and the cone."""

    def _setup(self, axis_point: Vec3, axis: Vec3, l0: float, l1: float, r0: float,
               r1: float, bottom: bool, top: bool) -> None:
        self._a = np.array(axis_point, dtype=np.float64)
        self._e = np.array(axis, dtype=np.float64)
        self._u = perpendicular(self._e)
        if r0 == r1:
            # a cylinder: reference at t = 0 so that infinite ends never enter arithmetic
            slope, t_ref = 0.0, 0.0
        else:
            slope, t_ref = (r1 - r0) / (l1 - l0), l0
        self._geo = np.array([l0, l1, r0, r1, slope, t_ref, r0], dtype=np.float64)
        caps = [-1, -1]
        next_id = 1
        if bottom:
            caps[0] = next_id
            next_id += 1
        if top:
            caps[1] = next_id
            next_id += 1
        self._caps = np.array(caps, dtype=np.int64)
        self._n_primitives = next_id
        # an open end: finite, uncapped and wider than a point (see the module notes)
        self._two_sided = any(math.isfinite(length) and not capped and radius > 0.0
                              for length, capped, radius in ((l0, bottom, r0), (l1, top, r1)))

    @property
    def n_primitives(self) -> int:
        return self._n_primitives

    def _run(self, n, pos, radius, start, out):
        return axisym_kernel(n, pos, radius, self._a, self._e, self._u, self._geo,
                             self._caps, self._two_sided, self.index, self.material_index,
                             self.primitive_offset, self.motion, start, out)

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        p = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        out = np.empty(p.shape[0])
        axisym_signed_distance(p, self._a, self._e, self._u, self._geo, self._caps, out)
        return out

    def bounds(self) -> tuple[np.ndarray, np.ndarray] | None:
        l0, l1, r0, r1 = self._geo[:4]
        if not (np.isfinite(l0) and np.isfinite(l1)):
            return None
        # a disc of radius R about axis e extends R sqrt(1 - e_j^2) along coordinate j
        spread = np.sqrt(np.maximum(0.0, 1.0 - self._e**2))
        ends = [(self._a + t * self._e, rr * spread) for t, rr in ((l0, r0), (l1, r1))]
        lower = np.minimum(ends[0][0] - ends[0][1], ends[1][0] - ends[1][1])
        upper = np.maximum(ends[0][0] + ends[0][1], ends[1][0] + ends[1][1])
        return lower, upper

    def surface_mesh(self, domain: Domain | None = None) -> Mesh | None:
        """The lateral surface and the caps, faceted (see
        :mod:`granflow_walls.surfaces`); an infinite end is cut at ``domain``."""
        l0, l1 = (float(x) for x in self._geo[:2])
        span = axial_range(self._a, self._e, l0, l1, domain)
        if span is None:
            return None
        t0, t1 = span
        # the radius along the generator (constant for a cylinder, whose ends may be cut)
        r_ref, slope, t_ref = (float(self._geo[k]) for k in (_RREF, _SLOPE, _TREF))
        r0, r1 = r_ref + slope * (t0 - t_ref), r_ref + slope * (t1 - t_ref)
        return revolution(self._a, self._e, self._u, t0, t1, max(r0, 0.0), max(r1, 0.0),
                          bool(self._caps[0] >= 0), bool(self._caps[1] >= 0))

    def describe(self) -> str:
        l0, l1, r0, r1 = (float(x) for x in self._geo[:4])
        a, e, num = self._a, self._e, self.number_text
        name = self.axis_name(e)
        if name is not None:  # along a coordinate: say where in that coordinate
            c = name[-1]
            k = "xyz".index(c)
            sign = -1.0 if name[0] == "-" else 1.0
            axis = f"axis {c} (at " + ", ".join(
                f"{'xyz'[j]} = {num(a[j])}" for j in range(3) if j != k) + ")"

            def at(t: float) -> str:
                return f"{c} = {num(a[k] + sign * t)}"
        else:
            c, sign = "t", 1.0
            axis = (f"axis along {self.vector_text(e)} through {self.vector_text(a)} "
                    f"(t: distance along it)")

            def at(t: float) -> str:
                return f"t = {num(t)}"
        if math.isinf(l0) and math.isinf(l1):
            extent = f"{axis}, infinite"
        else:
            extent = f"{axis} from {at(l0)} to {at(l1)} m"
        if r0 == r1:
            shape = f"radius {num(r0)} m"
        else:
            wider = "widens" if (r1 - r0) * sign > 0 else "narrows"
            shape = (f"radius {num(r0)} m at {at(l0)} -> {num(r1)} m at {at(l1)} "
                     f"({wider} towards +{c})")
        caps = [f"cap at {at(t)}" for t, cap in ((l0, self._caps[0]), (l1, self._caps[1]))
                if cap >= 0]
        ends = ", ".join(caps) if caps else "open ends"
        outside = (" (and on the outside: particles that pass around an open end are "
                   "pushed off it)") if self._two_sided else ""
        return f"{self.describe_head()}: {extent}, {shape}, {ends}; particles inside{outside}"

    def move(self, displacement, rotation=None, origin=None) -> None:
        rot, o, d = rigid_motion(displacement, rotation, origin)
        self.track_pose(rot, o, d)
        self._a = move_points(self._a[None, :], rot, o, d)[0]
        self._e = rotate_unit(self._e[None, :], rot)[0]
        # keep u exactly perpendicular to e after the rotation
        u = self._u @ rot.T
        u -= (u @ self._e) * self._e
        self._u = u / np.linalg.norm(u)


class _AxisConfig(PluginConfig):
    """The checks of the axis fields (axis_point, axis) the axisymmetric walls' configs
    share; each config declares the fields itself."""

    @field_validator("axis_point", check_fields=False)
    @classmethod
    def _axis_point(cls, v: Vec3, info: ValidationInfo) -> Vec3:
        return check_vector(info.field_name, v)

    @field_validator("axis", check_fields=False)
    @classmethod
    def _axis(cls, v: Vec3, info: ValidationInfo) -> Vec3:
        return check_direction(info.field_name, v)


def _above_length_min(v: float, info: ValidationInfo) -> float:
    """``v`` (length_max), when it is greater than length_min (where that is given)."""
    lo = info.data.get("length_min")
    if lo is not None and not v > lo:
        raise ValueError(f"length_max is not greater than length_min: got "
                         f"length_max {v!r}, length_min {lo!r}")
    return v


class CylinderWall(_AxisymmetricWall):
    """Inner surface of a cylinder, finite or infinite, with optional flat end caps."""

    summary = "inner surface of a (finite) cylinder, optional end caps"

    class Config(_AxisConfig):
        type: Literal["cylinder"] = "cylinder"
        name: str = Field(description="wall name (unique; operations refer to it)")
        material: str = Field(description="material name (a key of `materials`)")
        axis_point: Vec3 = Field(description="a point on the axis [m]")
        axis: Vec3 = Field(description="axis direction (normalised)")
        radius: float = Field(description="inner radius [m]")
        length_min: float | None = Field(
            None, description="start along the axis from axis_point [m]; none: infinite")
        length_max: float | None = Field(
            None, description="end along the axis from axis_point [m]; none: infinite")
        bottom: bool = Field(False, description="flat cap at length_min")
        top: bool = Field(False, description="flat cap at length_max")

        @field_validator("radius")
        @classmethod
        def _radius(cls, v: float, info: ValidationInfo) -> float:
            return check_positive(info.field_name, v)

        @field_validator("length_min")
        @classmethod
        def _length_min(cls, v: float | None) -> float | None:
            if v is not None and (math.isnan(v) or v == math.inf):
                raise ValueError(f"length_min is not a number below +inf: got {v!r}; give "
                                 f"a finite value, or leave it out for an infinite end")
            return None if v == -math.inf else v

        @field_validator("length_max")
        @classmethod
        def _length_max(cls, v: float | None, info: ValidationInfo) -> float | None:
            if v is not None and (math.isnan(v) or v == -math.inf):
                raise ValueError(f"length_max is not a number above -inf: got {v!r}; give "
                                 f"a finite value, or leave it out for an infinite end")
            v = None if v == math.inf else v
            return v if v is None else _above_length_min(v, info)

        @field_validator("bottom")
        @classmethod
        def _bottom(cls, v: bool, info: ValidationInfo) -> bool:
            if v and "length_min" in info.data and info.data["length_min"] is None:
                raise ValueError("bottom is not possible on an infinite end: give a finite "
                                 "length_min for the bottom cap")
            return v

        @field_validator("top")
        @classmethod
        def _top(cls, v: bool, info: ValidationInfo) -> bool:
            if v and "length_max" in info.data and info.data["length_max"] is None:
                raise ValueError("top is not possible on an infinite end: give a finite "
                                 "length_max for the top cap")
            return v

    def __init__(self, config: Config, study_dir: Path) -> None:
        super().__init__(config, study_dir)
        l0 = -math.inf if config.length_min is None else config.length_min
        l1 = math.inf if config.length_max is None else config.length_max
        self._setup(config.axis_point, config.axis, l0, l1, config.radius, config.radius,
                    config.bottom, config.top)


class ConeWall(_AxisymmetricWall):
    """Inner surface of a frustum (expanding or converging shaft), optional end caps.

    The radius varies linearly from radius_min at length_min to radius_max at length_max
    (the names say where, not which is smaller: radius_max < radius_min converges).
    """

    summary = "inner surface of a frustum (hopper, shaft), optional end caps"

    class Config(_AxisConfig):
        type: Literal["cone"] = "cone"
        name: str = Field(description="wall name (unique; operations refer to it)")
        material: str = Field(description="material name (a key of `materials`)")
        axis_point: Vec3 = Field(description="a point on the axis [m]")
        axis: Vec3 = Field(description="axis direction (normalised)")
        radius_min: float = Field(description="inner radius at length_min [m], >= 0")
        radius_max: float = Field(description="inner radius at length_max [m], >= 0")
        length_min: float = Field(description="start along the axis from axis_point [m]")
        length_max: float = Field(description="end along the axis from axis_point [m]")
        bottom: bool = Field(False, description="flat cap at length_min")
        top: bool = Field(False, description="flat cap at length_max")

        @field_validator("radius_min")
        @classmethod
        def _radius_min(cls, v: float, info: ValidationInfo) -> float:
            return check_non_negative(info.field_name, v)

        @field_validator("radius_max")
        @classmethod
        def _radius_max(cls, v: float, info: ValidationInfo) -> float:
            check_non_negative(info.field_name, v)
            if v == 0.0 and info.data.get("radius_min") == 0.0:
                raise ValueError("radius_max is not valid: radius_min and radius_max are "
                                 "both 0; at least one must be > 0")
            return v

        @field_validator("length_min")
        @classmethod
        def _length_min(cls, v: float, info: ValidationInfo) -> float:
            return check_finite(info.field_name, v)

        @field_validator("length_max")
        @classmethod
        def _length_max(cls, v: float, info: ValidationInfo) -> float:
            check_finite(info.field_name, v)
            return _above_length_min(v, info)

        @field_validator("bottom")
        @classmethod
        def _bottom(cls, v: bool, info: ValidationInfo) -> bool:
            if v and info.data.get("radius_min") == 0.0:
                raise ValueError("bottom is not possible where radius_min is 0 (a cap of "
                                 "radius 0); set radius_min > 0 or bottom: false")
            return v

        @field_validator("top")
        @classmethod
        def _top(cls, v: bool, info: ValidationInfo) -> bool:
            if v and info.data.get("radius_max") == 0.0:
                raise ValueError("top is not possible where radius_max is 0 (a cap of "
                                 "radius 0); set radius_max > 0 or top: false")
            return v

    def __init__(self, config: Config, study_dir: Path) -> None:
        super().__init__(config, study_dir)
        self._setup(config.axis_point, config.axis, config.length_min, config.length_max,
                    config.radius_min, config.radius_max, config.bottom, config.top)
