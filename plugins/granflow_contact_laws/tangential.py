"""The incremental tangential spring with dashpot and Coulomb limit, shared by the laws.

``xi`` (the shear displacement kept in the contact history) is first rotated onto the
current tangent plane keeping its length, so a contact rolling round a grain keeps its
stored spring, then incremented by ``vt dt``. ``Ft = -kt xi - ct vt``; if
``|Ft| > mu Fn`` the force is scaled back to ``mu Fn`` along the same direction and the
spring truncated to ``xi = -Ft / kt``, so that ``kt |xi|`` is exactly the Coulomb limit
(sliding, no damping beyond it).

Written without branches (conditional expressions only) so that the batched pair loops
of :mod:`granflow.contact.batch` vectorise; it is also used by the wall kernels.
"""

from __future__ import annotations

import math

import numba


@numba.njit(inline="always", error_model="numpy")
def tangential_spring(hx, hy, hz, nx, ny, nz, vtx, vty, vtz, kt, ct, flim, dt):
    """Updated spring ``(hx, hy, hz)`` and tangential force on i, in that order."""
    h2 = hx * hx + hy * hy + hz * hz
    hn = hx * nx + hy * ny + hz * nz
    px = hx - hn * nx
    py = hy - hn * ny
    pz = hz - hn * nz
    p2 = px * px + py * py + pz * pz
    # rotate onto the tangent plane keeping the length (nothing to rotate if p2 = 0)
    s = math.sqrt(h2 / p2) if p2 > 0.0 else 0.0
    hx = px * s + vtx * dt
    hy = py * s + vty * dt
    hz = pz * s + vtz * dt
    ftx = -kt * hx - ct * vtx
    fty = -kt * hy - ct * vty
    ftz = -kt * hz - ct * vtz
    ft2 = ftx * ftx + fty * fty + ftz * ftz
    sliding = ft2 > flim * flim
    scale = flim / math.sqrt(ft2) if sliding else 1.0
    ftx *= scale
    fty *= scale
    ftz *= scale
    inv_kt = -1.0 / kt
    hx = ftx * inv_kt if sliding else hx
    hy = fty * inv_kt if sliding else hy
    hz = ftz * inv_kt if sliding else hz
    return hx, hy, hz, ftx, fty, ftz
