"""Numba kernels of the porous-bed model: the solid volume of spheres in each cell of a
grid, and the solver's passes over the cells (the 7-point matrix's pattern and values,
each cell's speed; orchestration in :mod:`granflow_gas.porous_solver`).

For a box cell ``[x0, x1] x [y0, y1] x [z0, z1]`` the volume of a sphere inside it is the
height integral of the area of its horizontal discs inside the cell's rectangle
(:func:`granflow_analyses.volumes.clipped_slab_volume`, the same quadrature the slab void
fraction uses: relative error ~1e-13 of the sphere's volume), or the exact cap volume
``pi (R^2 (b - a) - (b^3 - a^3) / 3)`` when the sphere's horizontal extent lies inside the
rectangle. Parts of a sphere outside the grid are not counted.

Besides the solid volume ``V_c = sum_i w_i V_ic`` the kernel sums ``sum_i w_i V_ic / d_i``
(``d_i = 2 R_i``), so that the Sauter mean diameter of the solid in a cell is
``d_32 = V_c / sum_i w_i V_ic / d_i`` (``1 / d_32`` is the volume-weighted mean of
``1 / d``: surface over volume of the solid, ``6 / d_32``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from granflow_analyses.volumes import clipped_slab_volume


@numba.njit(cache=True)
def _sorted_breaks(R: float, cx: float, cy: float, x0: float, x1: float, y0: float,
                   y1: float) -> np.ndarray:
    """Heights (relative to the centre, both signs, sorted) where the disc of the sphere
    reaches a side or a corner of the rectangle: the kinks of its area inside."""
    found = np.empty(16)
    nb = 0
    for d in (cx - x0, x1 - cx, cy - y0, y1 - cy,
              math.hypot(cx - x0, cy - y0), math.hypot(cx - x0, cy - y1),
              math.hypot(cx - x1, cy - y0), math.hypot(cx - x1, cy - y1)):
        if abs(d) < R:
            h = math.sqrt(R * R - d * d)
            found[nb] = -h
            found[nb + 1] = h
            nb += 2
    out = found[:nb].copy()
    out.sort()
    return out


@numba.njit(cache=True)
def cell_solid_volumes(position, radius, weight, lower, spacing, shape, gt, gw):
    """Per cell of the grid (corner ``lower``, cell sides ``spacing``, cell counts
    ``shape``): the solid volume [m^3] and the sum of solid volume over diameter [m^2].

    Sphere i counts ``weight[i]`` times its volume inside each cell. Returns two arrays of
    ``shape``."""
    nx, ny, nz = shape[0], shape[1], shape[2]
    volume = np.zeros((nx, ny, nz))
    over_d = np.zeros((nx, ny, nz))
    hx, hy, hz = spacing[0], spacing[1], spacing[2]
    for i in range(position.shape[0]):
        R = radius[i]
        cx, cy, cz = position[i, 0], position[i, 1], position[i, 2]
        w = weight[i]
        i0 = max(int(math.floor((cx - R - lower[0]) / hx)), 0)
        i1 = min(int(math.floor((cx + R - lower[0]) / hx)), nx - 1)
        j0 = max(int(math.floor((cy - R - lower[1]) / hy)), 0)
        j1 = min(int(math.floor((cy + R - lower[1]) / hy)), ny - 1)
        k0 = max(int(math.floor((cz - R - lower[2]) / hz)), 0)
        k1 = min(int(math.floor((cz + R - lower[2]) / hz)), nz - 1)
        for a in range(i0, i1 + 1):
            x0 = lower[0] + a * hx
            x1 = x0 + hx
            for b in range(j0, j1 + 1):
                y0 = lower[1] + b * hy
                y1 = y0 + hy
                inside = cx - R >= x0 and cx + R <= x1 and cy - R >= y0 and cy + R <= y1
                breaks = _sorted_breaks(R, cx, cy, x0, x1, y0, y1)
                for c in range(k0, k1 + 1):
                    z0 = lower[2] + c * hz
                    lo = max(z0, cz - R) - cz
                    hi = min(z0 + hz, cz + R) - cz
                    if hi <= lo:
                        continue
                    if inside:
                        v = math.pi * (R * R * (hi - lo) - (hi * hi * hi - lo * lo * lo) / 3.0)
                    else:
                        v = clipped_slab_volume(R, cx, cy, lo, hi, x0, x1, y0, y1, breaks,
                                                gt, gw)
                    volume[a, b, c] += w * v
                    over_d[a, b, c] += w * v / (2.0 * R)
    return volume, over_d


@numba.njit(cache=True)
def seven_point_pattern(n0, n1, n2):
    """The CSR pattern (``indptr``, ``indices``, int32) of the 7-point matrix on an
    ``n0 x n1 x n2`` grid, cell ``(i, j, k)`` at row ``(i n1 + j) n2 + k``: per row its
    neighbours along axes 0, 1, 2 (those that exist) and itself, columns ascending."""
    n = n0 * n1 * n2
    indptr = np.empty(n + 1, np.int32)
    indices = np.empty(7 * n - 2 * (n1 * n2 + n0 * n2 + n0 * n1), np.int32)
    s0 = n1 * n2
    slot = 0
    for i in range(n0):
        for j in range(n1):
            for k in range(n2):
                c = (i * n1 + j) * n2 + k
                indptr[c] = slot
                if i > 0:
                    indices[slot] = c - s0
                    slot += 1
                if j > 0:
                    indices[slot] = c - n2
                    slot += 1
                if k > 0:
                    indices[slot] = c - 1
                    slot += 1
                indices[slot] = c
                slot += 1
                if k < n2 - 1:
                    indices[slot] = c + 1
                    slot += 1
                if j < n1 - 1:
                    indices[slot] = c + n2
                    slot += 1
                if i < n0 - 1:
                    indices[slot] = c + s0
                    slot += 1
    indptr[n] = slot
    return indptr, indices


@numba.njit(cache=True, error_model="numpy")
def fill_matrix(face_a0, face_b0, both0, face_a1, face_b1, both1, face_a2, face_b2,
                both2, speed, scale, outlet_area, outlet_half_h, alpha_mu, beta_rho,
                outlet_open,
                active, n0, n1, n2, data, g0, g1, g2):
    """The porous-bed matrix's values into the CSR ``data`` of :func:`seven_point_pattern`
    and the faces' conductances ``g_a = scale[a] / (a_f + b_f (s_lo + s_hi))`` per axis
    (0 unless both cells of the face take part) into ``g0, g1, g2``: ``-g`` off the
    diagonal; on it the sum of the cell's six faces' ``g`` (added in the order x-, x+,
    y-, y+, z-, z+), plus, on an open outlet cell (``k = n2 - 1``), the outlet face's
    ``outlet_area / (outlet_half_h (alpha_mu + beta_rho s))``; 1 on a cell taking no
    part."""
    s0 = n1 * n2
    slot = 0
    for i in range(n0):
        for j in range(n1):
            for k in range(n2):
                c = (i * n1 + j) * n2 + k
                f1 = (i * (n1 - 1) + j) * n2 + k      # the face to j + 1 (axis 1)
                f2 = (i * n1 + j) * (n2 - 1) + k      # the face to k + 1 (axis 2)
                # one pass: the faces to i + 1, j + 1, k + 1 here, the others were
                # those of an earlier cell
                if i < n0 - 1:
                    g0[c] = (scale[0] / (face_a0[c] + face_b0[c] * (speed[c] + speed[c + s0]))
                             if both0[c] else 0.0)
                if j < n1 - 1:
                    g1[f1] = (scale[1] / (face_a1[f1] + face_b1[f1]
                                          * (speed[c] + speed[c + n2]))
                              if both1[f1] else 0.0)
                if k < n2 - 1:
                    g2[f2] = (scale[2] / (face_a2[f2] + face_b2[f2] * (speed[c] + speed[c + 1]))
                              if both2[f2] else 0.0)
                diagonal = 0.0
                if i > 0:
                    g = g0[c - s0]
                    diagonal += g
                    data[slot] = -g
                    slot += 1
                if i < n0 - 1:
                    diagonal += g0[c]
                if j > 0:
                    g = g1[f1 - n2]
                    diagonal += g
                    data[slot] = -g
                    slot += 1
                if j < n1 - 1:
                    diagonal += g1[f1]
                if k > 0:
                    g = g2[f2 - 1]
                    diagonal += g
                    data[slot] = -g
                    slot += 1
                if k < n2 - 1:
                    diagonal += g2[f2]
                elif outlet_open[i * n1 + j]:
                    diagonal += outlet_area / (outlet_half_h
                                               * (alpha_mu[c] + beta_rho[c] * speed[c]))
                if not active[c]:
                    diagonal = 1.0
                data[slot] = diagonal
                slot += 1
                if k < n2 - 1:
                    data[slot] = -g2[f2]
                    slot += 1
                if j < n1 - 1:
                    data[slot] = -g1[f1]
                    slot += 1
                if i < n0 - 1:
                    data[slot] = -g0[c]
                    slot += 1


@numba.njit(cache=True, error_model="numpy")
def cell_speeds(p, g0, g1, g2, area, outlet_half_h, alpha_mu, beta_rho, speed,
                outlet_open, inlet_open, inlet_face_velocity, active, n0, n1, n2, out):
    """Each cell's superficial speed ``|u|`` into ``out``: per axis ``u_a`` the mean of
    its two faces' fluxes ``g (p_lo - p_hi)`` over the face area, the outlet face's flux
    ``area / (outlet_half_h (alpha_mu + beta_rho s)) p`` and the inlet's velocity
    included; 0 on
    a cell taking no part. (The numpy form: ``PorousSolver._cell_velocity``.)"""
    s0 = n1 * n2
    for i in range(n0):
        for j in range(n1):
            for k in range(n2):
                c = (i * n1 + j) * n2 + k
                if not active[c]:
                    out[c] = 0.0
                    continue
                f1 = (i * (n1 - 1) + j) * n2 + k
                f2 = (i * n1 + j) * (n2 - 1) + k
                u0 = 0.0
                if i < n0 - 1:
                    u0 += 0.5 * (g0[c] * (p[c] - p[c + s0])) / area[0]
                if i > 0:
                    u0 += 0.5 * (g0[c - s0] * (p[c - s0] - p[c])) / area[0]
                u1 = 0.0
                if j < n1 - 1:
                    u1 += 0.5 * (g1[f1] * (p[c] - p[c + n2])) / area[1]
                if j > 0:
                    u1 += 0.5 * (g1[f1 - n2] * (p[c - n2] - p[c])) / area[1]
                u2 = 0.0
                if k < n2 - 1:
                    u2 += 0.5 * (g2[f2] * (p[c] - p[c + 1])) / area[2]
                if k > 0:
                    u2 += 0.5 * (g2[f2 - 1] * (p[c - 1] - p[c])) / area[2]
                if k == n2 - 1 and outlet_open[i * n1 + j]:
                    conductance = area[2] / (outlet_half_h
                                             * (alpha_mu[c] + beta_rho[c] * speed[c]))
                    flux = conductance * p[c]
                    u2 += 0.5 * flux / area[2]
                if k == 0 and inlet_open[i * n1 + j]:
                    u2 += 0.5 * inlet_face_velocity
                out[c] = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)


@numba.njit(cache=True, error_model="numpy")
def anderson_combination(speed, f, w, gamma, history_s, history_f, out):
    """The Anderson step's next speed, ``max(s + w f - sum_k gamma_k (ds_k + w df_k), 0)``
    per cell (``history_s``, ``history_f``: tuples of the history's differences), in one
    pass, each term in the order of the numpy form (``PorousSolver._anderson``); a NaN
    stays a NaN as under ``np.maximum``."""
    for i in range(speed.size):
        step = w * f[i]
        for k in range(len(history_s)):
            step -= gamma[k] * (history_s[k][i] + w * history_f[k][i])
        v = speed[i] + step
        out[i] = v if (v >= 0.0 or math.isnan(v)) else 0.0
