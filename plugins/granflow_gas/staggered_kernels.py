"""Numba kernels of the staggered gas step (orchestration in :mod:`granflow_gas.staggered`).

A CFD step on the small grids of the studies (hundreds to thousands of cells) is a few
dozen array operations on a few thousand faces, each costing more in numpy's call
overhead than in arithmetic; here they are three passes. Every value is computed with the
same operations in the same order as the numpy form (the sparse cells-to-faces product
row by row, the scatter-adds in index order), so the step gives the same numbers bit for
bit (``tests/plugins/granflow_gas/test_staggered.py``).
"""

from __future__ import annotations

import numba
import numpy as np

_jit = numba.njit(cache=True, nogil=True)


@_jit
def face_terms(indptr, indices, weights, eps0, eps1, k_cell, source, face_axis, face_u,
               area, gravity, free, given, rho_over_dt, rho, model_a, explicit_force,
               has_explicit):
    """Per face (all axes): the momentum equation's ``coef = e1 rho/dt + K``, its
    right-hand side ``b``, the pressure factor ``c`` (``e1`` in Model A, 1 in B), and
    the flux's conductance ``A e1 c / coef`` and advected part ``A e1 b / coef + A
    given`` (free faces; a fixed face has only its given flux). The cells' values reach
    the faces by the sparse map ``(indptr, indices, weights)``. With ``has_explicit``
    the face's ``explicit_force`` (convection and viscous stress, :func:`momentum_terms`)
    joins ``b``; without, ``b`` is what it was before those terms existed."""
    m = indptr.size - 1
    coef = np.empty(m)
    b = np.empty(m)
    c = np.empty(m)
    e1_faces = np.empty(m)
    conduct = np.empty(m)
    advect = np.empty(m)
    for f in range(m):
        a = face_axis[f]
        e0 = 0.0
        e1 = 0.0
        kf = 0.0
        sf = 0.0
        for s in range(indptr[f], indptr[f + 1]):
            j = indices[s]
            w = weights[s]
            e0 += w * eps0[j]
            e1 += w * eps1[j]
            kf += w * k_cell[j]
            sf += w * source[j, a]
        cf = e1 * rho_over_dt + kf
        bf = e0 * rho_over_dt * face_u[f] + sf
        if has_explicit:
            bf = bf + explicit_force[f]
        if model_a:
            bf = bf + (rho * gravity[f]) * e1
            pf = e1
        else:
            bf = bf + (rho * gravity[f]) * 1.0
            pf = 1.0
        coef[f] = cf
        b[f] = bf
        c[f] = pf
        e1_faces[f] = e1
        conduct[f] = free[f] * (area[f] * e1 * pf / cf)
        advect[f] = free[f] * (area[f] * e1 * bf / cf) + area[f] * given[f]
    return coef, b, c, e1_faces, conduct, advect


@_jit
def pressure_system(nnz, pinned_data, entry_slot, entry_scale, entry_face, conduct,
                    advect, d_eps, volume_over_dt, flux_cells, flux_sign, flux_face,
                    outlet_cells, outlet_scale, outlet_pressure, outlet_face, pinned,
                    data):
    """The pressure equation's matrix values (into ``data``, the fixed pattern's) and its
    right-hand side: the faces' conductances into their slots, the advected fluxes and
    the outlets' pressures into their cells, ``-d_eps V / dt`` from the void fraction's
    change; pinned cells' rows read 0."""
    n = d_eps.size
    added = np.zeros(nnz)
    for k in range(entry_slot.size):
        added[entry_slot[k]] += entry_scale[k] * conduct[entry_face[k]]
    for s in range(nnz):
        data[s] = pinned_data[s] + added[s]
    rhs = np.empty(n)
    fluxes = np.zeros(n)
    for i in range(n):
        rhs[i] = -d_eps[i] * volume_over_dt
    for k in range(flux_cells.size):
        fluxes[flux_cells[k]] += flux_sign[k] * advect[flux_face[k]]
    for i in range(n):
        rhs[i] += fluxes[i]
    if outlet_cells.size:
        outlets = np.zeros(n)
        for k in range(outlet_cells.size):
            outlets[outlet_cells[k]] += (outlet_scale[k] * outlet_pressure[k]
                                         * conduct[outlet_face[k]])
        for i in range(n):
            rhs[i] += outlets[i]
    for i in range(n):
        if pinned[i]:
            rhs[i] = 0.0
    return rhs


@_jit
def face_velocities(grad, coef, b, c, e1, free, given):
    """``u = (b - c dp/dx) / coef`` on free faces, the given flux over ``e1`` on fixed
    ones."""
    u = np.empty(grad.size)
    for f in range(grad.size):
        u[f] = free[f] * ((b[f] - c[f] * grad[f]) / coef[f]) \
            + (1.0 - free[f]) * (given[f] / e1[f])
    return u


#: ``momentum_terms``' convection schemes
NO_CONVECTION, UPWIND, VAN_LEER = 0, 1, 2
#: neighbour codes of ``momentum_terms``' stencil where no face of the grid is there
WALL_SIDE, OPEN_SIDE, INLET_SIDE = -1, -2, -3


@_jit
def _side_value(code, face_u, u_own):
    """The velocity a stencil slot holds: its face's, or at a boundary the zero-gradient
    value (an outlet) or zero (a wall, or an inlet whose gas enters normal to it)."""
    if code >= 0:
        return face_u[code]
    if code == OPEN_SIDE:
        return u_own
    return 0.0


@_jit
def momentum_terms(face_axis, free, face_u, face_flux, face_eps, neighbours, edge_faces,
                   edge_weight, edge_count, spacing, rho, mu, scheme, viscous, free_slip,
                   dt, flat_axis):
    """The explicit convection ``-div(eps rho u u_a)`` and viscous stress
    ``div(eps mu grad u_a)`` of every free face's momentum control volume (the cells'
    halves beside the face), per unit volume [N m-3], and each face's diagonal weight of
    them [kg m-3 s-1] (what the stability number is made of).

    ``neighbours[f, d]``: the faces of ``f``'s axis at offsets -2, -1, +1, +2 along axis
    ``d`` (periodic wraps resolved), or a code where there is none: ``WALL_SIDE`` (a
    wall, or a face the walls close), ``OPEN_SIDE`` (an outlet), ``INLET_SIDE``.
    ``face_flux``: every face's superficial velocity ``eps u``. The transport flux
    through a control-volume side along the face's own axis is the mean of the two
    faces' fluxes (a cell centre), along another axis ``d`` the sum, with the
    cells-to-face weights ``edge_weight[f]``, of the fluxes through the faces
    ``edge_faces[f, d, side]`` (normal to ``d``, on the low or high side of each of the
    ``edge_count[f]`` cells beside ``f``: an edge); the transported velocity there is
    the upwind face's, or with van Leer's limiter (``scheme`` 2) in Sweby's single-step
    form the upwind one plus
    ``(1 - C) du dd / (du + dd)`` where the successive differences ``du``, ``dd`` have
    one sign (``0.5 psi(r) (1 - C) dd`` with ``psi(r) = (r + |r|) / (1 + |r|)``, ``C``
    the side's Courant number ``|eps u| dt / (eps h)``: second order in space and time
    with the one explicit evaluation of a step, TVD for ``C <= 1``; first order where
    the stencil leaves the grid). The viscous flux between two faces is ``mu`` times
    their mean ``eps`` times their velocity difference over the spacing; to a wall or an
    inlet (no-slip: velocity 0 half a cell away; free-slip walls: none), to an outlet
    none. Along an axis of one periodic cell (``flat_axis``) nothing varies: it adds
    neither force nor weight."""
    m = face_u.size
    force = np.zeros(m)
    diagonal = np.zeros(m)
    for f in range(m):
        if free[f] == 0.0:
            continue
        a = face_axis[f]
        u_own = face_u[f]
        convected = 0.0
        outflow = 0.0
        stress = 0.0
        stress_weight = 0.0
        for d in range(3):
            if flat_axis[d]:
                continue  # one periodic cell along d: nothing varies, nothing flows
            h = spacing[d]
            for side in range(2):
                upper = side == 1
                near = neighbours[f, d, 2] if upper else neighbours[f, d, 1]
                if scheme != NO_CONVECTION:
                    if d == a:
                        if near < 0:
                            flux = face_flux[f]
                        elif upper:
                            flux = 0.5 * (face_flux[f] + face_flux[near])
                        else:
                            flux = 0.5 * (face_flux[near] + face_flux[f])
                    else:
                        flux = 0.0
                        for k in range(edge_count[f]):
                            flux += edge_weight[f, k] * face_flux[edge_faces[f, d, side, k]]
                    forward = flux >= 0.0
                    if upper:
                        up, down = (f, near) if forward else (near, f)
                        far = neighbours[f, d, 1] if forward else neighbours[f, d, 3]
                    else:
                        up, down = (near, f) if forward else (f, near)
                        far = neighbours[f, d, 0] if forward else neighbours[f, d, 2]
                    value = _side_value(up, face_u, u_own)
                    if scheme == VAN_LEER and up >= 0 and down >= 0 and far >= 0:
                        du = value - face_u[far]
                        dd = face_u[down] - value
                        if du * dd > 0.0:
                            e = 0.5 * (face_eps[f] + face_eps[near])
                            courant = abs(flux) * dt / (e * h)
                            value += max(1.0 - courant, 0.0) * du * dd / (du + dd)
                    if upper:
                        convected += flux * value / h
                        outflow += max(flux, 0.0) / h
                    else:
                        convected -= flux * value / h
                        outflow += max(-flux, 0.0) / h
                if viscous:
                    if near >= 0:
                        e = 0.5 * (face_eps[f] + face_eps[near])
                        stress += e * (face_u[near] - u_own) / (h * h)
                        stress_weight += e / (h * h)
                    elif near == INLET_SIDE or (near == WALL_SIDE and not free_slip):
                        stress -= 2.0 * face_eps[f] * u_own / (h * h)
                        stress_weight += 2.0 * face_eps[f] / (h * h)
        force[f] = mu * stress - rho * convected
        diagonal[f] = rho * outflow + mu * stress_weight
    return force, diagonal


@_jit
def cell_means(face_values, lo_face, hi_face, out):
    """``out[c, a]`` = the mean of cell ``c``'s two faces along axis ``a`` of the
    concatenated ``face_values`` (faces ``lo_face[a, c]``, ``hi_face[a, c]``)."""
    for a in range(3):
        for c in range(lo_face.shape[1]):
            out[c, a] = 0.5 * (face_values[lo_face[a, c]] + face_values[hi_face[a, c]])


@_jit
def cell_gradients(face_gradient, lo_face, hi_face, lo_known, hi_known, periodic, out):
    """``out[c, a]``: along a periodic axis the mean of cell ``c``'s two faces' gradient,
    otherwise the mean over those of its two faces that have one (``lo_known``,
    ``hi_known``), 0 where neither has."""
    for a in range(3):
        for c in range(lo_face.shape[1]):
            lo = face_gradient[lo_face[a, c]]
            hi = face_gradient[hi_face[a, c]]
            if periodic[a]:
                out[c, a] = 0.5 * (lo + hi)
                continue
            total = (lo if lo_known[a, c] else 0.0) + (hi if hi_known[a, c] else 0.0)
            count = (1.0 if lo_known[a, c] else 0.0) + (1.0 if hi_known[a, c] else 0.0)
            out[c, a] = total / max(count, 1.0) if count > 0 else 0.0
