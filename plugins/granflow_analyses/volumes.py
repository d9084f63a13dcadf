"""Exact volumes of spheres inside regions: the kernels every solid fraction here uses.

Notation: a sphere of radius ``R`` [m] about ``c`` = (cx, cy, cz); heights ``u`` relative
to its centre. Its horizontal section at height ``u`` is a disc of radius
``rho(u) = sqrt(R^2 - u^2)``, and its volume between two heights ``a < b`` (in [-R, R]) is

    V(a, b) = pi (R^2 (b - a) - (b^3 - a^3) / 3)                                [m^3]

**Slabs of a box** (:func:`slab_solid_volumes`, the void-fraction profile and the solid
fraction of a box): the volume of a sphere inside the slab ``z0 <= z < z1`` and the box's
x/y rectangle. A sphere whose horizontal extent lies inside the rectangle gets ``V(a, b)``
with ``a, b`` the slab's ends relative to the centre, clipped to the sphere: exact. A
sphere that crosses a side of the rectangle is clipped there exactly too: the area of each
horizontal disc inside the rectangle is exact (closed form, :func:`disc_rectangle_area`),
and it is integrated over height by Gauss-Legendre quadrature (``GAUSS_POINTS`` a piece)
on the pieces between the heights where the disc reaches a side or a corner, in the polar
angle of the sphere (``u = R sin(theta)``: the disc radius ``R cos(theta)`` is smooth at
the poles) and with a smoothstep change of variable that takes away the
``(theta - theta_0)^{3/2}`` behaviour of a disc becoming tangent to a side. Not exact
then, but close: against the same quadrature with 400 points the error was at most 3e-13
of the sphere's volume over 3000 random and near-tangent cases.

**Vertical cylinder or annulus** (:func:`cylinder_volumes`): the same height integral of
the exact area of the disc ``rho(u)`` inside the cylinder's circle (radius ``Rc``, axis at
horizontal distance ``d`` from the centre), the lens of two circles:

    A(rho, Rc, d) = rho^2 acos((d^2 + rho^2 - Rc^2) / (2 d rho))
                  + Rc^2 acos((d^2 + Rc^2 - rho^2) / (2 d Rc))
                  - sqrt((-d + rho + Rc)(d + rho - Rc)(d - rho + Rc)(d + rho + Rc)) / 2

(``pi min(rho, Rc)^2`` when one circle holds the other, 0 when they are apart), minus the
same for the inner radius of an annulus; the pieces break where ``rho = |d - Rc|`` or
``rho = d + Rc`` (a circle tangent to the other). Same quadrature, same accuracy.

**Ball** (:func:`ball_volumes`): two spheres of radii ``R``, ``Rs`` whose centres are
``d`` apart share the lens

    V = pi (R + Rs - d)^2 (d^2 + 2 d (R + Rs) - 3 (R - Rs)^2) / (12 d)           [m^3]

(the smaller sphere's volume when one holds the other, 0 when apart): exact.

**Half space** (:func:`half_space_volumes`): with ``s`` the signed distance of the centre
from the plane (positive inside), the part inside is a cap of height
``h = clip(R + s, 0, 2R)``: ``V = pi h^2 (3R - h) / 3``: exact.

Overlaps between spheres (lenses of order ``delta^2 R`` for an overlap ``delta``) are
counted once per sphere, so twice in all: a relative error below 1e-4 at DEM overlaps.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from granflow.geometry.regions import (
    BaseRegion,
    BoxRegion,
    CylinderRegion,
    HalfSpaceRegion,
    SphereRegion,
)

#: Gauss-Legendre points per piece of a clipped sphere's height integral
GAUSS_POINTS = 24
#: slab count rounded to an integer when the box height is within this many slab
#: thicknesses of a multiple of it (so 0.3 / 0.005 makes 60 slabs, not 60 and a sliver)
SLAB_ROUNDING = 1e-9

_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(GAUSS_POINTS)
#: nodes and weights on [0, 1]
GAUSS_T = np.ascontiguousarray(0.5 * (_NODES + 1.0))
GAUSS_W = np.ascontiguousarray(0.5 * _WEIGHTS)


# ----------------------------------------------------------------------------- kernels


@numba.njit(cache=True, inline="always")
def _h_int(r: float, x: float) -> float:
    """integral_{-r}^x sqrt(r^2 - t^2) dt (the half chords of the disc), x clipped to
    [-r, r]."""
    x = min(max(x, -r), r)
    return 0.5 * (x * math.sqrt(max(r * r - x * x, 0.0)) + r * r * math.asin(x / r)) \
        + 0.25 * math.pi * r * r


@numba.njit(cache=True)
def quadrant_area(r: float, X: float, Y: float) -> float:
    """Area of the disc of radius ``r`` about the origin with x <= X and y <= Y."""
    if r <= 0.0 or X <= -r or Y <= -r:
        return 0.0
    xc = min(X, r)
    if Y >= r:
        return 2.0 * _h_int(r, xc)
    xs = math.sqrt(r * r - Y * Y)  # where the chord's upper end reaches y = Y
    if Y >= 0.0:
        # below y = Y: the whole chord where |x| >= xs, else the chord's lower half + Y
        area = _h_int(r, xc) + _h_int(r, min(xc, -xs))
        if xc > -xs:
            area += Y * (min(xc, xs) + xs)
        if xc > xs:
            area += _h_int(r, xc) - _h_int(r, xs)
        return area
    if xc <= -xs:
        return 0.0
    b = min(xc, xs)
    return Y * (b + xs) + _h_int(r, b) - _h_int(r, -xs)


@numba.njit(cache=True)
def disc_rectangle_area(r: float, cx: float, cy: float, x0: float, x1: float, y0: float,
                        y1: float) -> float:
    """Area of the disc (centre (cx, cy), radius r) inside [x0, x1] x [y0, y1]: exact."""
    a = (quadrant_area(r, x1 - cx, y1 - cy) - quadrant_area(r, x0 - cx, y1 - cy)
         - quadrant_area(r, x1 - cx, y0 - cy) + quadrant_area(r, x0 - cx, y0 - cy))
    return max(a, 0.0)


@numba.njit(cache=True, inline="always")
def _cap_volume(R: float, a: float, b: float) -> float:
    """Volume of the sphere of radius R about 0 between heights a < b (in [-R, R])."""
    return math.pi * (R * R * (b - a) - (b * b * b - a * a * a) / 3.0)


@numba.njit(cache=True)
def _signed_sorted(breaks: np.ndarray, nb: int) -> np.ndarray:
    """Both signs of the first ``nb`` breaks, sorted."""
    bs = np.empty(2 * nb)
    for k in range(nb):
        bs[2 * k] = -breaks[k]
        bs[2 * k + 1] = breaks[k]
    bs.sort()
    return bs


@numba.njit(cache=True)
def _section_area(shape: int, rho: float, p0: float, p1: float, p2: float, p3: float,
                  p4: float, p5: float) -> float:
    """Area of the horizontal disc of radius ``rho`` inside the region's cross-section:
    ``shape`` 0 the rectangle (p0, p1) = disc centre, x0, x1, y0, y1 = p2..p5; ``shape`` 1
    the annulus at distance d = p0 from the disc centre, r_out = p1, r_in = p2."""
    if shape == 0:
        return disc_rectangle_area(rho, p0, p1, p2, p3, p4, p5)
    return _annulus_area(rho, p0, p1, p2)


@numba.njit(cache=True, inline="always")
def polar_piece(lo: float, hi: float, R: float) -> tuple[float, float]:
    """Start and span of the polar angle ``th`` (height ``u = R sin th``) over the heights
    ``lo``..``hi`` of a sphere of radius ``R``: in it the disc radius ``R cos th`` has no
    square-root point at the poles, which may lie just beyond a piece."""
    th0 = math.asin(min(max(lo / R, -1.0), 1.0))
    return th0, math.asin(min(max(hi / R, -1.0), 1.0)) - th0


@numba.njit(cache=True, inline="always")
def polar_node(th0: float, span: float, R: float, t: float) -> tuple[float, float]:
    """Disc radius ``rho`` and ``d th / d t`` at the quadrature node ``t`` in [0, 1] of the
    smoothstep ``th = th0 + span t^2 (3 - 2 t)``: ``th - th0 ~ t^2`` near each end, so a
    ``(th - th_b)^1.5`` tangency becomes ``t^3`` and the integrand stays smooth."""
    th = th0 + span * t * t * (3.0 - 2.0 * t)
    return R * math.cos(th), span * 6.0 * t * (1.0 - t)

@numba.njit(cache=True)
def _sectioned_volume(R: float, a: float, b: float, breaks: np.ndarray, n_breaks: int,
                      shape: int, p0: float, p1: float, p2: float, p3: float, p4: float,
                      p5: float, gt: np.ndarray, gw: np.ndarray) -> float:
    """Volume of the sphere (radius R) between heights a < b inside the region's
    cross-section (:func:`_section_area`): the section areas integrated piece by piece
    between the first ``n_breaks`` of ``breaks`` (sorted heights where the area has a
    kink: a disc reaching a side, a corner or the other circle)."""
    total = 0.0
    lo = a
    for k in range(n_breaks + 1):
        hi = b if k == n_breaks else min(max(breaks[k], a), b)
        if hi > lo:
            # in the polar angle (u = R sin th, disc radius R cos th) the disc radius has
            # no square-root point at the poles, which may lie just beyond a piece
            th0, span = polar_piece(lo, hi, R)
            acc = 0.0
            for g in range(gt.shape[0]):
                rho, dth = polar_node(th0, span, R, gt[g])
                acc += gw[g] * dth * rho * _section_area(shape, rho, p0, p1, p2, p3, p4,
                                                         p5)
            total += acc
            lo = hi
    return total


@numba.njit(cache=True)
def clipped_slab_volume(R: float, cx: float, cy: float, a: float, b: float, x0: float,
                        x1: float, y0: float, y1: float, breaks: np.ndarray, gt: np.ndarray,
                        gw: np.ndarray) -> float:
    """Volume of the sphere (radius R, centre (cx, cy, 0)) between heights a < b inside
    the rectangle, integrated piece by piece between ``breaks`` (sorted heights where a
    disc reaches a side or a corner)."""
    return _sectioned_volume(R, a, b, breaks, breaks.shape[0], 0, cx, cy, x0, x1, y0, y1,
                             gt, gw)


@numba.njit(cache=True)
def slab_solid_volumes(position, radius, weight, group, n_groups, box_lo, box_hi, edges,
                       gt, gw):
    """Solid volume per slab and group, (n_slabs, n_groups).

    Sphere i counts ``weight[i]`` times its volume inside slab ``[edges[j], edges[j+1])``
    and the box's x/y rectangle, in group ``group[i]`` (a material, or 0). Exact for
    spheres inside the rectangle; clipped ones by :func:`clipped_slab_volume`."""
    n_slabs = edges.shape[0] - 1
    out = np.zeros((n_slabs, n_groups))
    x0, y0 = box_lo[0], box_lo[1]
    x1, y1 = box_hi[0], box_hi[1]
    breaks = np.empty(8)
    for i in range(position.shape[0]):
        R = radius[i]
        cx, cy, cz = position[i, 0], position[i, 1], position[i, 2]
        if (cz + R <= edges[0] or cz - R >= edges[n_slabs] or cx + R <= x0 or cx - R >= x1
                or cy + R <= y0 or cy - R >= y1):
            continue
        inside = cx - R >= x0 and cx + R <= x1 and cy - R >= y0 and cy + R <= y1
        nb = 0
        if not inside:
            # heights (relative to the centre) where the disc reaches a side or a corner
            for d in (cx - x0, x1 - cx, cy - y0, y1 - cy,
                      math.hypot(cx - x0, cy - y0), math.hypot(cx - x0, cy - y1),
                      math.hypot(cx - x1, cy - y0), math.hypot(cx - x1, cy - y1)):
                if abs(d) < R:
                    breaks[nb] = math.sqrt(R * R - d * d)
                    nb += 1
        bs = _signed_sorted(breaks, nb)
        j0 = max(np.searchsorted(edges, cz - R, side="right") - 1, 0)
        g = group[i]
        w = weight[i]
        for j in range(j0, n_slabs):
            if edges[j] >= cz + R:
                break
            a = max(edges[j], cz - R) - cz
            b = min(edges[j + 1], cz + R) - cz
            if b <= a:
                continue
            if inside:
                v = _cap_volume(R, a, b)
            else:
                v = clipped_slab_volume(R, cx, cy, a, b, x0, x1, y0, y1, bs, gt, gw)
            out[j, g] += w * v
    return out


# ----------------------------------------------------------------------------- cylinder


@numba.njit(cache=True)
def circle_lens_area(r1: float, r2: float, d: float) -> float:
    """Area common to two discs of radii ``r1``, ``r2`` whose centres are ``d`` apart."""
    if r1 <= 0.0 or r2 <= 0.0 or d >= r1 + r2:
        return 0.0
    if d <= abs(r1 - r2):
        m = min(r1, r2)
        return math.pi * m * m
    c1 = min(max((d * d + r1 * r1 - r2 * r2) / (2.0 * d * r1), -1.0), 1.0)
    c2 = min(max((d * d + r2 * r2 - r1 * r1) / (2.0 * d * r2), -1.0), 1.0)
    k = (-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2)
    return r1 * r1 * math.acos(c1) + r2 * r2 * math.acos(c2) - 0.5 * math.sqrt(max(k, 0.0))


@numba.njit(cache=True)
def _annulus_area(rho: float, d: float, r_out: float, r_in: float) -> float:
    a = circle_lens_area(rho, r_out, d)
    if r_in > 0.0:
        a -= circle_lens_area(rho, r_in, d)
    return max(a, 0.0)


@numba.njit(cache=True)
def cylinder_volumes(position, radius, ax, ay, r_out, r_in, z0, z1, gt, gw):
    """Volume [m^3] of each sphere inside the vertical annulus ``r_in <= dist <= r_out``
    from the axis (ax, ay), ``z0 <= z <= z1`` (``r_in`` 0: a cylinder)."""
    n = position.shape[0]
    out = np.zeros(n)
    breaks = np.empty(4)
    for i in range(n):
        R = radius[i]
        cz = position[i, 2]
        d = math.hypot(position[i, 0] - ax, position[i, 1] - ay)
        a = max(z0 - cz, -R)
        b = min(z1 - cz, R)
        if b <= a or d >= r_out + R or (r_in > 0.0 and d + R <= r_in):
            continue
        if d + R <= r_out and (r_in <= 0.0 or d >= r_in + R):
            out[i] = math.pi * (R * R * (b - a) - (b * b * b - a * a * a) / 3.0)
            continue
        # disc radii where a circle becomes tangent to the other: kinks of the area
        nb = 0
        radii = (abs(d - r_out), d + r_out, abs(d - r_in), d + r_in)
        for k in range(4 if r_in > 0.0 else 2):
            rb = radii[k]
            if 0.0 < rb < R:
                breaks[nb] = math.sqrt(R * R - rb * rb)
                nb += 1
        bs = _signed_sorted(breaks, nb)
        out[i] = _sectioned_volume(R, a, b, bs, 2 * nb, 1, d, r_out, r_in, 0.0, 0.0,
                                   0.0, gt, gw)
    return out


# ----------------------------------------------------------------------------- ball, plane


def ball_volumes(position: np.ndarray, radius: np.ndarray, centre: np.ndarray,
                 ball_radius: float) -> np.ndarray:
    """Volume [m^3] of each sphere inside the ball (``centre``, ``ball_radius``): the
    lens of two spheres, exact."""
    d = np.linalg.norm(position - centre, axis=1)
    R, S = radius, float(ball_radius)
    with np.errstate(divide="ignore", invalid="ignore"):
        lens = (np.pi * (R + S - d) ** 2 * (d * d + 2.0 * d * (R + S) - 3.0 * (R - S) ** 2)
                / (12.0 * d))
    small = 4.0 / 3.0 * np.pi * np.minimum(R, S) ** 3
    return np.where(d >= R + S, 0.0, np.where(d <= np.abs(R - S), small, lens))


def half_space_volumes(position: np.ndarray, radius: np.ndarray, point: np.ndarray,
                       normal: np.ndarray) -> np.ndarray:
    """Volume [m^3] of each sphere on the side ``normal`` points to of the plane through
    ``point``: a spherical cap, exact."""
    n = np.asarray(normal, dtype=np.float64)
    s = (position - point) @ (n / np.linalg.norm(n))
    h = np.clip(radius + s, 0.0, 2.0 * radius)
    return np.pi * h * h * (3.0 * radius - h) / 3.0


def volumes_inside(region: BaseRegion, position: np.ndarray,
                   radius: np.ndarray) -> np.ndarray:
    """Volume [m^3] of each sphere (centres ``position`` (n, 3), ``radius`` (n,)) inside
    ``region`` (a :mod:`granflow.geometry.regions` region): exact for a box's spheres
    inside its x/y extent, a ball and a half space; by the quadrature above (relative
    error ~1e-13) for spheres cut by a box's sides or a cylinder's wall."""
    position = np.ascontiguousarray(position, dtype=np.float64).reshape(-1, 3)
    radius = np.ascontiguousarray(radius, dtype=np.float64).reshape(-1)
    if isinstance(region, BoxRegion):
        lo, hi = region.bounds()
        n = len(radius)
        edges = np.array([lo[2], hi[2]])
        # one slab per sphere (its own group) gives each sphere's volume in the box
        v = slab_solid_volumes(position, radius, np.ones(n), np.arange(n, dtype=np.int64),
                               n, lo, hi, edges, GAUSS_T, GAUSS_W)
        return v[0] if n else np.zeros(0)
    if isinstance(region, CylinderRegion):
        return cylinder_volumes(position, radius, float(region.center[0]),
                                float(region.center[1]), float(region.radius),
                                float(region.inner_radius), float(region.z_min),
                                float(region.z_max), GAUSS_T, GAUSS_W)
    if isinstance(region, SphereRegion):
        return ball_volumes(position, radius, np.asarray(region.center, dtype=np.float64),
                            region.radius)
    if isinstance(region, HalfSpaceRegion):
        return half_space_volumes(position, radius, np.asarray(region.point, np.float64),
                                  np.asarray(region.normal, np.float64))
    raise TypeError(f"no sphere volumes for a {type(region).__name__}")
