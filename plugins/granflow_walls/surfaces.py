"""Triangle surfaces of the built-in walls, for pictures and export
(:meth:`granflow.interfaces.Wall.surface_mesh`).

Every function returns ``(vertices (v, 3), triangles (t, 3))`` with each triangle wound
counter-clockwise seen from the side the particles belong on, so the right-hand normal
``(b - a) x (c - a)`` points to the particles. Curved surfaces are faceted with
``SEGMENTS`` facets around the axis: the facet corners lie on the surface, and a facet's
middle is at most ``R (1 - cos(pi / SEGMENTS))`` (1.2e-3 R) from it.
"""

from __future__ import annotations

import math

import numpy as np

#: facets around the axis of a cylinder or cone
SEGMENTS = 64

#: vertices (v, 3) and triangles (t, 3); a box given by its lower and upper corners
Mesh = tuple[np.ndarray, np.ndarray]
Domain = tuple[np.ndarray, np.ndarray]


def _domain_corners(domain: Domain) -> np.ndarray:
    lo, hi = (np.asarray(c, dtype=np.float64).reshape(3) for c in domain)
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                     for z in (lo[2], hi[2])])


def plane_patch(point: np.ndarray, normal: np.ndarray, u: np.ndarray,
                domain: Domain | None) -> Mesh | None:
    """A square piece of the plane through ``point`` with unit ``normal``, centred on the
    foot of the domain's centre and as wide as the domain's diagonal, so that it spans
    the domain whatever the plane's tilt; ``u``: a unit vector in the plane. None
    without a domain (an infinite plane has no size of its own)."""
    if domain is None:
        return None
    corners = _domain_corners(domain)
    centre = corners.mean(axis=0)
    foot = centre - float((centre - point) @ normal) * normal
    half = 0.5 * float(np.linalg.norm(corners.max(axis=0) - corners.min(axis=0)))
    if not half > 0.0:
        return None
    v = np.cross(normal, u)  # u x v = normal: the order below is counter-clockwise
    vertices = np.array([foot - half * u - half * v, foot + half * u - half * v,
                         foot + half * u + half * v, foot - half * u + half * v])
    return vertices, np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64)


def box_faces(corners: np.ndarray, open_top: bool) -> Mesh:
    """The inner faces of a box from its 8 corners, indexed ``4 ix + 2 iy + iz`` (the
    corner at the lower or upper end of each local axis), the local +z face left out
    when ``open_top``."""
    triangles = []
    for axis in range(3):
        a1, a2 = (axis + 1) % 3, (axis + 2) % 3  # e_a1 x e_a2 = e_axis
        for side in (0, 1):
            if open_top and axis == 2 and side == 1:
                continue
            quad = []
            for b1, b2 in ((0, 0), (1, 0), (1, 1), (0, 1)):  # counter-clockwise about e_axis
                bits = [0, 0, 0]
                bits[axis], bits[a1], bits[a2] = side, b1, b2
                quad.append(4 * bits[0] + 2 * bits[1] + bits[2])
            if side == 1:  # the inside is towards -e_axis
                quad = quad[::-1]
            triangles += [[quad[0], quad[1], quad[2]], [quad[0], quad[2], quad[3]]]
    return np.asarray(corners, dtype=np.float64).copy(), np.array(triangles, dtype=np.int64)


def revolution(axis_point: np.ndarray, axis: np.ndarray, u: np.ndarray, t0: float,
               t1: float, r0: float, r1: float, bottom: bool, top: bool,
               segments: int = SEGMENTS) -> Mesh:
    """The inner surface of a frustum (a cylinder when r0 = r1) between axial
    coordinates t0 and t1 (radius r0 at t0, r1 at t1), with flat caps at the ends
    asked for; the particles are inside. ``u`` is a unit vector normal to ``axis``."""
    e = np.asarray(axis, dtype=np.float64)
    w = np.cross(e, u)
    phi = 2.0 * math.pi * np.arange(segments) / segments
    radial = np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * w  # (segments, 3)
    c0 = axis_point + t0 * e
    c1 = axis_point + t1 * e
    vertices = [c0 + r0 * radial, c1 + r1 * radial, c0[None, :], c1[None, :]]
    ring0 = np.arange(segments)
    ring1 = segments + ring0
    nxt0, nxt1 = np.roll(ring0, -1), np.roll(ring1, -1)
    centre0, centre1 = 2 * segments, 2 * segments + 1
    # (ring1 - ring0) x (next ring1 - ring0) points towards the axis: inward; at an
    # apex (radius 0) the triangles of one of the two kinds are degenerate: left out
    triangles = [np.stack([ring0, ring1, nxt1], axis=1) if r1 > 0.0 else None,
                 np.stack([ring0, nxt1, nxt0], axis=1) if r0 > 0.0 else None]
    if bottom and r0 > 0.0:  # inward normal +axis
        triangles.append(np.stack([np.full(segments, centre0), ring0, nxt0], axis=1))
    if top and r1 > 0.0:  # inward normal -axis
        triangles.append(np.stack([np.full(segments, centre1), nxt1, ring1], axis=1))
    tris = np.concatenate([t for t in triangles if t is not None]).astype(np.int64)
    return _drop_unused(np.concatenate(vertices), tris)


def axial_range(axis_point: np.ndarray, axis: np.ndarray, t0: float, t1: float,
                domain: Domain | None) -> tuple[float, float] | None:
    """[t0, t1] with infinite ends cut to the axial extent of ``domain``; None when an
    end is infinite and there is no domain, or nothing of the range is in it."""
    if math.isfinite(t0) and math.isfinite(t1):
        return t0, t1
    if domain is None:
        return None
    along = (_domain_corners(domain) - axis_point) @ axis
    lo, hi = max(t0, float(along.min())), min(t1, float(along.max()))
    return (lo, hi) if hi > lo else None


def triangle_soup(triangles: np.ndarray) -> Mesh:
    """Vertices and indices of triangles given as corners (t, 3, 3), kept as given."""
    tris = np.asarray(triangles, dtype=np.float64)
    return tris.reshape(-1, 3).copy(), np.arange(3 * len(tris), dtype=np.int64).reshape(-1, 3)


def _drop_unused(vertices: np.ndarray, triangles: np.ndarray) -> Mesh:
    used = np.unique(triangles)
    remap = np.full(len(vertices), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return vertices[used], remap[triangles]
