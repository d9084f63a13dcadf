"""One time step of the volume-averaged incompressible gas on a staggered grid.

Unknowns: the pressure ``p`` at cell centres and the interstitial velocity component
``u_a`` on the faces normal to each axis ``a`` (``(nx+1, ny, nz)`` for x ...). A step from
``t`` to ``t + dt`` with the void fraction going from ``eps0`` to ``eps1``:

    (eps1 rho u - eps0 rho u0) / dt = -c grad p + eps rho g - K (u - v) [+ (1 - eps) rho g]

on every face, ``c = eps`` (Model A) or 1 (Model B, which also has the particles'
buoyancy, the bracket), ``K`` the particles' drag coefficient per unit volume and
``K v`` their velocity source, both mapped to cells and shared to faces by half-sums (so
that what the faces take sums to what the cells hold). The drag is implicit (stable at
any ``dt`` however dense the bed), the face momentum is then ``u = (b - c d_a p) / a``
with ``a = eps1 rho / dt + K``, and the continuity equation ``(eps1 - eps0) / dt +
div(eps u) = 0`` gives one sparse, symmetric equation for ``p`` (a pressure correction:
the velocities follow from it exactly). Convection and the viscous stress of the
averaged gas are not modelled: in a packed or fluidised bed the drag outweighs both
(``K L / (rho |u|)`` is 10^2-10^4 there); a free jet (a tuyere's raceway) needs them.

Boundaries, per face of the grid box: ``wall`` (no flow through it), ``inlet`` (a given
superficial velocity into the grid, on the whole face or on a rectangular patch, wall
elsewhere), ``outlet`` (a given pressure), ``periodic`` (the study's periodic axis).
Cells the walls close (``open_fraction`` 0) hold no gas: their faces are walls.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from granflow.fields.grid import CellGrid


@dataclass
class FaceBoundary:
    """What one face of the grid box is: ``kind`` wall, inlet, outlet or periodic; an
    inlet's superficial velocity into the grid [m/s] on the cells of ``mask`` (the face's
    cells, True: inflow), an outlet's pressure [Pa]."""

    kind: str = "wall"
    velocity: float = 0.0
    pressure: float = 0.0
    mask: np.ndarray | None = None


@dataclass
class StaggeredGas:
    """The gas state and one step of it."""

    grid: CellGrid
    density: float
    viscosity: float
    model: str
    gravity: np.ndarray
    #: boundaries[axis][0] low face, [1] high face
    boundaries: list[list[FaceBoundary]]
    face_velocity: list[np.ndarray] = field(default_factory=list)
    pressure: np.ndarray | None = None

    def __post_init__(self) -> None:
        g = self.grid
        if not self.face_velocity:
            self.face_velocity = [np.zeros(self._face_shape(a)) for a in range(3)]
        if self.pressure is None:
            self.pressure = np.zeros(g.shape)
        self.open = g.open_fraction > 0.0
        self.has_outlet = any(b.kind == "outlet" for side in self.boundaries for b in side)

    def _face_shape(self, a: int) -> tuple[int, ...]:
        s = list(self.grid.shape)
        s[a] += 1
        return tuple(s)

    # ------------------------------------------------------------------ face helpers
    def _face_sum(self, cell: np.ndarray, a: int) -> np.ndarray:
        """Half-sums of the two cells beside each face (a boundary face: half its cell;
        the two periodic end faces: the wrapped pair)."""
        n = self.grid.shape[a]
        out = np.zeros(self._face_shape(a) + cell.shape[3:])
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[a] = slice(0, n)
        hi[a] = slice(1, n + 1)
        out[tuple(hi)] += 0.5 * cell
        out[tuple(lo)] += 0.5 * cell
        if self.grid.periodic[a]:
            first = [slice(None)] * 3
            last = [slice(None)] * 3
            first[a] = 0
            last[a] = n
            wrap = out[tuple(first)] + out[tuple(last)]
            out[tuple(first)] = wrap
            out[tuple(last)] = wrap
        return out

    def _face_mean(self, cell: np.ndarray, a: int) -> np.ndarray:
        """The mean of the two cells beside each face (a boundary face: its cell)."""
        n = self.grid.shape[a]
        s = self._face_sum(cell, a)
        if not self.grid.periodic[a]:
            for end in (0, n):
                idx = [slice(None)] * 3
                idx[a] = end
                s[tuple(idx)] *= 2.0
        return s

    def _fixed_faces(self, a: int) -> np.ndarray:
        """Faces whose velocity is given (walls, inlets, closed cells): True."""
        n = self.grid.shape[a]
        fixed = np.zeros(self._face_shape(a), bool)
        closed = ~self.open
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[a] = slice(0, n)
        hi[a] = slice(1, n + 1)
        fixed[tuple(lo)] |= closed
        fixed[tuple(hi)] |= closed
        if not self.grid.periodic[a]:
            for side, end in ((0, 0), (1, n)):
                if self.boundaries[a][side].kind != "outlet":
                    idx = [slice(None)] * 3
                    idx[a] = end
                    fixed[tuple(idx)] = True
        return fixed

    def _given_velocity(self, a: int, eps_face: np.ndarray) -> np.ndarray:
        """Interstitial velocity of the fixed faces (inlets; zero elsewhere)."""
        n = self.grid.shape[a]
        u = np.zeros(self._face_shape(a))
        if self.grid.periodic[a]:
            return u
        for side, end, sign in ((0, 0, 1.0), (1, n, -1.0)):
            b = self.boundaries[a][side]
            if b.kind != "inlet":
                continue
            idx = [slice(None)] * 3
            idx[a] = end
            face_open = np.take(self.open, 0 if side == 0 else n - 1, axis=a)
            inflow = face_open & (b.mask if b.mask is not None else True)
            u[tuple(idx)] = np.where(inflow, sign * b.velocity / eps_face[tuple(idx)], 0.0)
        return u

    # ------------------------------------------------------------------ one step
    def step(self, dt: float, eps0: np.ndarray, eps1: np.ndarray, k_cell: np.ndarray,
             source_cell: np.ndarray) -> None:
        """Advance by ``dt``: void fraction ``eps0 -> eps1`` (cells), the particles'
        drag coefficient ``k_cell`` [kg m-3 s-1] and velocity source ``source_cell``
        (cells, 3) [N m-3], both per unit cell volume."""
        g = self.grid
        h = g.spacing
        n_cells = g.n_cells
        shape = g.shape
        index = np.arange(n_cells).reshape(shape)
        rows, cols, vals = [], [], []
        rhs = -(eps1 - eps0).ravel() * g.cell_volume / dt
        solved = []
        for a in range(3):
            area = g.cell_volume / h[a]
            e0 = self._face_mean(eps0, a)
            e1 = self._face_mean(eps1, a)
            kf = self._face_sum(k_cell, a)
            sf = self._face_sum(source_cell[..., a], a)
            if not g.periodic[a]:  # boundary faces hold half a cell: a whole one here
                for end in (0, shape[a]):
                    idx = [slice(None)] * 3
                    idx[a] = end
                    kf[tuple(idx)] *= 2.0
                    sf[tuple(idx)] *= 2.0
            coef = e1 * self.density / dt + kf
            b = (e0 * self.density * self.face_velocity[a] / dt
                 + e1 * self.density * self.gravity[a] + sf)
            if self.model == "B":
                b += (1.0 - e1) * self.density * self.gravity[a]
            c = e1 if self.model == "A" else np.ones_like(e1)
            fixed = self._fixed_faces(a)
            given = self._given_velocity(a, e1)
            # flux through a free face: eps u A = A e1 b / coef - A e1 c / coef d_a p
            conduct = np.where(fixed, 0.0, area * e1 * c / coef)
            advect = np.where(fixed, area * e1 * given, area * e1 * b / coef)
            solved.append((coef, b, c, fixed, given, conduct))
            n = shape[a]
            lower_cells = np.take(index, np.arange(n - 1), axis=a).ravel()
            upper_cells = np.take(index, np.arange(1, n), axis=a).ravel()
            inner = np.take(conduct, np.arange(1, n), axis=a).ravel() / h[a]
            inner_adv = np.take(advect, np.arange(1, n), axis=a).ravel()
            if g.periodic[a]:
                lower_cells = np.concatenate([lower_cells, np.take(index, [n - 1],
                                                                   axis=a).ravel()])
                upper_cells = np.concatenate([upper_cells, np.take(index, [0],
                                                                   axis=a).ravel()])
                inner = np.concatenate([inner, np.take(conduct, [0], axis=a).ravel() / h[a]])
                inner_adv = np.concatenate([inner_adv, np.take(advect, [0], axis=a).ravel()])
            # out of the lower cell, into the upper one
            rows += [lower_cells, lower_cells, upper_cells, upper_cells]
            cols += [lower_cells, upper_cells, upper_cells, lower_cells]
            vals += [inner, -inner, inner, -inner]
            np.subtract.at(rhs, lower_cells, inner_adv)
            np.add.at(rhs, upper_cells, inner_adv)
            if g.periodic[a]:
                continue
            for side, end, cell_layer in ((0, 0, 0), (1, n, n - 1)):
                cells = np.take(index, [cell_layer], axis=a).ravel()
                face_cond = np.take(conduct, [end], axis=a).ravel()
                face_adv = np.take(advect, [end], axis=a).ravel()
                bnd = self.boundaries[a][side]
                out_sign = -1.0 if side == 0 else 1.0  # +axis flux leaves via the high face
                if bnd.kind == "outlet":
                    # face gradient (p_b - p_c) / (h/2) on the high side, (p_c - p_b) on
                    # the low side; outflow = out_sign * (adv - cond dp)
                    g2 = 2.0 * face_cond / h[a]
                    rows.append(cells)
                    cols.append(cells)
                    vals.append(g2)
                    rhs[cells] += g2 * bnd.pressure - out_sign * face_adv
                else:
                    rhs[cells] -= out_sign * face_adv
        open_flat = self.open.ravel()
        # closed cells: p = 0; with no outlet the level of p is free: pin the first cell
        diag_fix = np.where(~open_flat, 1.0, 0.0)
        if not self.has_outlet:
            first = int(np.flatnonzero(open_flat)[0])
            diag_fix[first] = 1.0
            keep = np.concatenate(rows) != first
        else:
            keep = None
        r = np.concatenate(rows)
        cidx = np.concatenate(cols)
        v = np.concatenate(vals)
        if keep is not None:
            r, cidx, v = r[keep], cidx[keep], v[keep]
            rhs[first] = 0.0
        rhs[~open_flat] = 0.0
        matrix = sp.csr_matrix((v, (r, cidx)), shape=(n_cells, n_cells))
        matrix = matrix + sp.diags(diag_fix)
        p = spla.spsolve(matrix.tocsc(), rhs)
        self.pressure = p.reshape(shape)
        for a, (coef, b, c, fixed, given, _) in enumerate(solved):
            grad = self.face_gradient(a)
            self.face_velocity[a] = np.where(fixed, given, (b - c * grad) / coef)

    # ------------------------------------------------------------------ derived fields
    def face_gradient(self, a: int) -> np.ndarray:
        """dp/dx_a on the faces normal to ``a`` (from the outlet pressure on an outlet
        face; zero on walls and inlets, where no gradient enters a flux)."""
        g = self.grid
        n = g.shape[a]
        p = self.pressure
        h = g.spacing[a]
        grad = np.zeros(self._face_shape(a))
        inner = [slice(None)] * 3
        inner[a] = slice(1, n)
        grad[tuple(inner)] = np.diff(p, axis=a) / h
        if g.periodic[a]:
            wrap = (np.take(p, [0], axis=a) - np.take(p, [n - 1], axis=a)) / h
            for end in (0, n):
                idx = [slice(None)] * 3
                idx[a] = slice(end, end + 1)
                grad[tuple(idx)] = wrap
            return grad
        for side, end, layer in ((0, 0, 0), (1, n, n - 1)):
            bnd = self.boundaries[a][side]
            if bnd.kind != "outlet":
                continue
            idx = [slice(None)] * 3
            idx[a] = slice(end, end + 1)
            pc = np.take(p, [layer], axis=a)
            grad[tuple(idx)] = ((bnd.pressure - pc) if side == 1 else (pc - bnd.pressure)) \
                / (0.5 * h)
        return grad

    def cell_velocity(self) -> np.ndarray:
        """Interstitial velocity at cell centres (nx, ny, nz, 3): the mean of each cell's
        two faces."""
        out = np.zeros((*self.grid.shape, 3))
        for a in range(3):
            u = self.face_velocity[a]
            n = self.grid.shape[a]
            out[..., a] = 0.5 * (np.take(u, np.arange(n), axis=a)
                                 + np.take(u, np.arange(1, n + 1), axis=a))
        return out

    def cell_superficial_velocity(self, eps: np.ndarray) -> np.ndarray:
        """The gas flux per unit area at cell centres (nx, ny, nz, 3): the mean of each
        cell's two faces' ``eps u`` (face void fraction from ``eps``, the cells')."""
        out = np.zeros((*self.grid.shape, 3))
        for a in range(3):
            flux = self._face_mean(eps, a) * self.face_velocity[a]
            n = self.grid.shape[a]
            out[..., a] = 0.5 * (np.take(flux, np.arange(n), axis=a)
                                 + np.take(flux, np.arange(1, n + 1), axis=a))
        return out

    def cell_pressure_gradient(self) -> np.ndarray:
        """grad p at cell centres (nx, ny, nz, 3): the mean of the gradients on a cell's
        two faces, or of the one face that has one (next to a wall or an inlet); zero
        along an axis one cell thick between walls."""
        out = np.zeros((*self.grid.shape, 3))
        for a in range(3):
            grad = self.face_gradient(a)
            n = self.grid.shape[a]
            lo = np.take(grad, np.arange(n), axis=a)
            hi = np.take(grad, np.arange(1, n + 1), axis=a)
            if self.grid.periodic[a]:
                out[..., a] = 0.5 * (lo + hi)
                continue
            lo_known = np.ones(lo.shape, bool)
            hi_known = np.ones(hi.shape, bool)
            if self.boundaries[a][0].kind != "outlet":
                idx = [slice(None)] * 3
                idx[a] = 0
                lo_known[tuple(idx)] = False
            if self.boundaries[a][1].kind != "outlet":
                idx = [slice(None)] * 3
                idx[a] = n - 1
                hi_known[tuple(idx)] = False
            total = np.where(lo_known, lo, 0.0) + np.where(hi_known, hi, 0.0)
            count = lo_known.astype(float) + hi_known
            out[..., a] = np.where(count > 0, total / np.maximum(count, 1.0), 0.0)
        return out
