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
the velocities follow from it exactly).

Convection and viscous stress, on request (``convection``, ``viscous_stress``): in a
packed or fluidised bed the drag outweighs both (``K L / (rho |u|)`` is 10^2-10^4
there), a free jet (a tuyere's raceway) needs them; a study that asks for neither runs
the step above unchanged, bit for bit. Both are explicit (from the step's starting
velocities and void fraction ``eps0``) and join ``b`` as a force per unit volume
(:func:`~granflow_gas.staggered_kernels.momentum_terms`), so the face equation stays
diagonal and the pressure equation one symmetric solve:

* the form, the same in Model A and B (the models differ in the pressure term and the
  particle force): ``-div(eps rho u u) + div(eps mu grad u)``, the void fraction inside
  both divergences, on each face's control volume (the halves of the two cells beside
  it), conservative: each side's flux is computed alike for the two volumes it bounds,
  so the fluxes cancel in the sum and move no momentum (tested with the two-way
  coupling's balance);
* the viscosity is the gas's ``mu``, not a mixture viscosity: the particles' resistance
  to the gas is the drag law's, the whole of the momentum exchange; a suspension
  viscosity would count it again. The stress is the Laplacian form ``mu grad u``; its
  transpose part, whose divergence vanishes where eps is uniform, is left out;
* convection: first-order upwind, or van Leer's limiter in Sweby's single-step form
  (second order where the field is smooth, no new extrema: TVD to a Courant number 1);
* boundaries: walls no-slip (velocity 0 half a cell away; a face the walls close beside a
  face is a wall) or free-slip (no shear), for the viscous term; an inlet's gas enters
  normal to its face (the tangential velocity 0 there); outlets zero-gradient (the face's
  own velocity convected out, no viscous flux); periodic faces wrap;
* stability: :meth:`StaggeredGas._stability`, the terms' weight on a face's own
  velocity over its inertia (with the implicit drag's damping), at most 1; without drag
  ``dt (sum_d |u_d| / h_d + nu sum_d w_d / h_d^2)``, ``w_d`` 2, 3 beside a wall. The
  viscous part is ``dt <= h^2 / (6 nu)`` alone, 10 s for air in 3 cm cells: it never
  binds; the convective one does (a 20 m/s jet in 5 cm cells: 2.5 ms). The unresolved
  solver reports it, warns, and stops a run whose step exceeds it.

Boundaries, per face of the grid box: ``wall`` (no flow through it), ``inlet`` (a given
superficial velocity into the grid, on the whole face or on a rectangular patch, wall
elsewhere; where walls close the cells next to the face, the gas enters each row at its
first open cell), ``outlet`` (a given pressure), ``periodic`` (the study's periodic axis).
Cells the walls close (``open_fraction`` 0) hold no gas: their faces are walls.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from granflow.fields.grid import CellGrid

from .pressure_solver import PressureSolver
from .staggered_kernels import (
    INLET_SIDE,
    NO_CONVECTION,
    OPEN_SIDE,
    UPWIND,
    VAN_LEER,
    WALL_SIDE,
    cell_gradients,
    cell_means,
    face_terms,
    face_velocities,
    momentum_terms,
    pressure_system,
)

if TYPE_CHECKING:   # scipy.sparse is imported where the grid is built, not at start-up
    import scipy.sparse as sp

#: the convection schemes a study may ask for, and the kernel's code of each
CONVECTION_SCHEMES = {"none": NO_CONVECTION, "upwind": UPWIND, "van_leer": VAN_LEER}


def _flat(cells: np.ndarray) -> np.ndarray:
    """A cell array as one contiguous float64 row (what the kernels take)."""
    return np.ascontiguousarray(cells, dtype=np.float64).ravel()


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
    #: the explicit momentum terms: convection scheme (none, upwind, van_leer), the
    #: viscous stress, and free-slip walls for it (no-slip otherwise)
    convection: str = "none"
    viscous_stress: bool = False
    free_slip: bool = False

    def __post_init__(self) -> None:
        g = self.grid
        if not self.face_velocity:
            self.face_velocity = [np.zeros(self._face_shape(a)) for a in range(3)]
        if self.pressure is None:
            self.pressure = np.zeros(g.shape)
        self.open = g.open_fraction > 0.0
        self._face_shapes = [self._face_shape(a) for a in range(3)]
        self.has_outlet = any(b.kind == "outlet" for side in self.boundaries for b in side)
        # everything below depends on the grid, its walls and the boundaries only: built
        # once, so that a step is a few array operations, one matrix fill and one solve
        self._to_faces = [self._face_mean_operator(a) for a in range(3)]
        self._fixed = [self._fixed_faces(a) for a in range(3)]
        self._free = [(~f).astype(np.float64) for f in self._fixed]
        self._given_flux = [self._given_superficial_velocity(a) for a in range(3)]
        self._build_pattern()
        self._build_face_maps()
        self.pressure_solver = PressureSolver()
        self._scheme = CONVECTION_SCHEMES[self.convection]
        self.has_momentum_terms = self._scheme != NO_CONVECTION or self.viscous_stress
        #: the last step's largest stability number of the explicit terms, and its face
        self.stability_number = 0.0
        self.stability_face = -1
        self._no_force = np.zeros(1)
        if self.has_momentum_terms:
            self._build_momentum_stencil()

    def _face_shape(self, a: int) -> tuple[int, ...]:
        s = list(self.grid.shape)
        s[a] += 1
        return tuple(s)

    # ------------------------------------------------------------------ face helpers
    def _face_mean_operator(self, a: int) -> sp.csr_matrix:
        """The sparse map from cell values to the mean of the two cells beside each face
        normal to ``a`` (a boundary face: its cell; the two periodic end faces: the
        wrapped pair). Drag coefficients and sources go to faces by the same map: a
        face takes half of each cell beside it, and a boundary face a whole cell, so that
        what the faces take sums to what the cells hold."""
        import scipy.sparse as sp

        g = self.grid
        n = g.shape[a]
        face_index = np.arange(int(np.prod(self._face_shape(a)))).reshape(self._face_shape(a))
        cell_index = np.arange(g.n_cells).reshape(g.shape)
        rows, cols, vals = [], [], []
        for i in range(n + 1):
            faces = np.take(face_index, i, axis=a).ravel()
            if g.periodic[a]:
                beside = [(n - 1, 0.5), (0, 0.5)] if i in (0, n) else [(i - 1, 0.5), (i, 0.5)]
            elif i == 0:
                beside = [(0, 1.0)]
            elif i == n:
                beside = [(n - 1, 1.0)]
            else:
                beside = [(i - 1, 0.5), (i, 0.5)]
            for layer, weight in beside:
                rows.append(faces)
                cols.append(np.take(cell_index, layer, axis=a).ravel())
                vals.append(np.full(faces.size, weight))
        return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows),
                                                     np.concatenate(cols))),
                             shape=(face_index.size, g.n_cells))

    def _face_mean(self, cell: np.ndarray, a: int) -> np.ndarray:
        """The mean of the two cells beside each face (a boundary face: its cell)."""
        return (self._to_faces[a] @ cell.ravel()).reshape(self._face_shape(a))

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

    def _given_superficial_velocity(self, a: int) -> np.ndarray:
        """Superficial velocity ``eps u`` of the fixed faces along +a (inlets; zero
        elsewhere). An inlet's gas enters each row of cells along ``a`` at the row's first
        open cell from its face: where the walls close the cells next to the grid's face
        (a tuyere in a curved wall), through the face between the last closed cell and
        the first open one."""
        n = self.grid.shape[a]
        flux = np.zeros(self._face_shape(a))
        if self.grid.periodic[a]:
            return flux
        row_open = self.open.any(axis=a)
        for side, sign in ((0, 1.0), (1, -1.0)):
            b = self.boundaries[a][side]
            if b.kind != "inlet":
                continue
            inflow = row_open & (b.mask if b.mask is not None else True)
            if side == 0:
                face = np.argmax(self.open, axis=a)  # the low face of the first open cell
            else:  # the high face of the last open cell
                face = n - np.argmax(np.flip(self.open, axis=a), axis=a)
            values = np.where(inflow, sign * b.velocity, 0.0)
            np.put_along_axis(flux, np.expand_dims(face, a), np.expand_dims(values, a),
                              axis=a)
        return flux

    def _build_pattern(self) -> None:
        """The pressure equation's sparsity pattern and where each face's conductance
        and flux go in it (in the faces of all three axes, concatenated)."""
        import scipy.sparse as sp

        g = self.grid
        shape = g.shape
        index = np.arange(g.n_cells).reshape(shape)
        offsets = np.cumsum([0] + [int(np.prod(self._face_shape(a))) for a in range(3)])
        rows, cols, entry_face, entry_scale = [], [], [], []
        flux_cells, flux_face, flux_sign = [], [], []
        outlet_cells, outlet_face, outlet_scale, outlet_pressure = [], [], [], []
        for a in range(3):
            n = shape[a]
            h = g.spacing[a]
            faces = np.arange(offsets[a], offsets[a + 1]).reshape(self._face_shape(a))
            lower = np.take(index, np.arange(n - 1), axis=a).ravel()
            upper = np.take(index, np.arange(1, n), axis=a).ravel()
            inner = np.take(faces, np.arange(1, n), axis=a).ravel()
            if g.periodic[a]:  # face 0 joins the last cell (below) to the first
                lower = np.concatenate([lower, np.take(index, n - 1, axis=a).ravel()])
                upper = np.concatenate([upper, np.take(index, 0, axis=a).ravel()])
                inner = np.concatenate([inner, np.take(faces, 0, axis=a).ravel()])
            # flux eps u A out of the lower cell, into the upper one
            rows += [lower, lower, upper, upper]
            cols += [lower, upper, upper, lower]
            entry_face += [inner] * 4
            entry_scale += [np.full(inner.size, s / h) for s in (1.0, -1.0, 1.0, -1.0)]
            flux_cells += [lower, upper]
            flux_face += [inner, inner]
            flux_sign += [np.full(inner.size, -1.0), np.full(inner.size, 1.0)]
            if g.periodic[a]:
                continue
            for side, end, layer in ((0, 0, 0), (1, n, n - 1)):
                cells = np.take(index, layer, axis=a).ravel()
                bface = np.take(faces, end, axis=a).ravel()
                # +axis flux enters through the low face and leaves through the high one
                flux_cells.append(cells)
                flux_face.append(bface)
                flux_sign.append(np.full(cells.size, 1.0 if side == 0 else -1.0))
                bnd = self.boundaries[a][side]
                if bnd.kind == "outlet":
                    # the face's gradient is taken over half a cell to the outlet pressure
                    rows.append(cells)
                    cols.append(cells)
                    entry_face.append(bface)
                    entry_scale.append(np.full(cells.size, 2.0 / h))
                    outlet_cells.append(cells)
                    outlet_face.append(bface)
                    outlet_scale.append(np.full(cells.size, 2.0 / h))
                    outlet_pressure.append(np.full(cells.size, bnd.pressure))
        r = np.concatenate(rows)
        c = np.concatenate(cols)
        face = np.concatenate(entry_face)
        scale = np.concatenate(entry_scale)
        open_flat = self.open.ravel()
        # closed cells: p = 0; with no outlet the level of p is free: the first open
        # cell's is 0 (its row and column leave the matrix, which stays symmetric)
        self._pinned = ~open_flat
        if not self.has_outlet:
            self._pinned[int(np.flatnonzero(open_flat)[0])] = True
        keep = ~(self._pinned[r] | self._pinned[c])
        r, c, face, scale = r[keep], c[keep], face[keep], scale[keep]
        pinned = np.flatnonzero(self._pinned)
        r_all = np.concatenate([r, pinned])
        c_all = np.concatenate([c, pinned])
        pattern = sp.csr_matrix((np.arange(1, r_all.size + 1, dtype=np.float64),
                                 (r_all, c_all)), shape=(g.n_cells, g.n_cells))
        pattern.sum_duplicates()
        pattern.sort_indices()
        # the slot in the matrix's data of every entry
        lookup = sp.csr_matrix((np.arange(pattern.nnz, dtype=np.float64),
                                pattern.indices, pattern.indptr), shape=pattern.shape)
        slots = np.asarray(lookup[r_all, c_all]).ravel().astype(np.int64)
        self._matrix = sp.csr_matrix((np.zeros(pattern.nnz), pattern.indices.copy(),
                                      pattern.indptr.copy()), shape=pattern.shape)
        self._entry_slot = slots[: r.size]
        self._entry_face = face
        self._entry_scale = scale
        self._pinned_data = np.bincount(slots[r.size:], minlength=pattern.nnz).astype(
            np.float64)
        self._flux_cells = np.concatenate(flux_cells)
        self._flux_face = np.concatenate(flux_face)
        self._flux_sign = np.concatenate(flux_sign)

        def cat(parts: list, dtype: type) -> np.ndarray:
            return np.concatenate(parts) if parts else np.zeros(0, dtype)

        self._outlet_cells = cat(outlet_cells, np.int64)
        self._outlet_face = cat(outlet_face, np.int64)
        self._outlet_scale = cat(outlet_scale, np.float64)
        self._outlet_pressure = cat(outlet_pressure, np.float64)

    def _build_face_maps(self) -> None:
        """Index arrays over the faces of all three axes (concatenated, each axis's in
        C order), so that a step and the cell fields are a few whole-array operations
        and not a loop over the axes: each face's axis, area and gravity component, the
        cells beside it for its gradient, each cell's low and high face per axis."""
        import scipy.sparse as sp

        g = self.grid
        sizes = [int(np.prod(s)) for s in self._face_shapes]
        self._face_offsets = np.cumsum([0] + sizes)
        axis = np.concatenate([np.full(m, a) for a, m in enumerate(sizes)])
        self._face_axis = axis
        self._face_area = (g.cell_volume / g.spacing)[axis]
        self._face_gravity = np.asarray(self.gravity, np.float64)[axis]
        self._to_faces_all = sp.vstack(self._to_faces).tocsr()
        self._free_all = np.concatenate([f.ravel() for f in self._free])
        self._given_all = np.concatenate([f.ravel() for f in self._given_flux])
        index = np.arange(g.n_cells).reshape(g.shape)
        grad_faces, grad_upper, grad_lower, grad_h = [], [], [], []
        out_faces, out_cells, out_high, out_pressure, out_h = [], [], [], [], []
        lo_faces, hi_faces, lo_known, hi_known = [], [], [], []
        for a in range(3):
            n = g.shape[a]
            h = float(g.spacing[a])
            faces = (self._face_offsets[a]
                     + np.arange(sizes[a]).reshape(self._face_shapes[a]))
            # a face's gradient: (p above - p below) / h, periodic ends from the wrap
            inner = [(np.take(faces, np.arange(1, n), axis=a),
                      np.take(index, np.arange(1, n), axis=a),
                      np.take(index, np.arange(n - 1), axis=a))]
            if g.periodic[a]:
                for end in (0, n):
                    inner.append((np.take(faces, [end], axis=a),
                                  np.take(index, [0], axis=a),
                                  np.take(index, [n - 1], axis=a)))
            for f, up, low in inner:
                grad_faces.append(f.ravel())
                grad_upper.append(up.ravel())
                grad_lower.append(low.ravel())
                grad_h.append(np.full(f.size, h))
            lo_faces.append(np.take(faces, np.arange(n), axis=a).ravel())
            hi_faces.append(np.take(faces, np.arange(1, n + 1), axis=a).ravel())
            known_lo = np.ones(g.shape, bool)
            known_hi = np.ones(g.shape, bool)
            if not g.periodic[a]:
                for side, end, layer, known in ((0, 0, 0, known_lo), (1, n, n - 1, known_hi)):
                    bnd = self.boundaries[a][side]
                    if bnd.kind != "outlet":
                        idx = [slice(None)] * 3
                        idx[a] = layer
                        known[tuple(idx)] = False
                        continue
                    cells = np.take(index, layer, axis=a).ravel()
                    out_faces.append(np.take(faces, end, axis=a).ravel())
                    out_cells.append(cells)
                    out_high.append(np.full(cells.size, side == 1))
                    out_pressure.append(np.full(cells.size, float(bnd.pressure)))
                    out_h.append(np.full(cells.size, 0.5 * h))
            lo_known.append(known_lo.ravel())
            hi_known.append(known_hi.ravel())

        def cat(parts: list, dtype: type) -> np.ndarray:
            return np.concatenate(parts) if parts else np.zeros(0, dtype)

        self._grad_faces = cat(grad_faces, np.int64)
        self._grad_upper = cat(grad_upper, np.int64)
        self._grad_lower = cat(grad_lower, np.int64)
        self._grad_h = cat(grad_h, np.float64)
        self._out_faces = cat(out_faces, np.int64)
        self._out_cells = cat(out_cells, np.int64)
        self._out_high = cat(out_high, bool)
        self._out_pressure = cat(out_pressure, np.float64)
        self._out_h = cat(out_h, np.float64)
        # (3, n_cells): per axis each cell's low and high face, and whether its gradient
        # is known there (an outlet, or an inner or periodic face)
        self._cell_lo_face = np.stack(lo_faces)
        self._cell_hi_face = np.stack(hi_faces)
        self._lo_known = np.stack(lo_known)
        self._hi_known = np.stack(hi_known)
        self._periodic_axis = np.asarray(g.periodic, bool)[:, None]

    def _inlet_codes(self, mask: np.ndarray, a: int, d: int,
                     index: np.ndarray) -> np.ndarray:
        """The code beyond an inlet face (normal to ``d``) of each face of axis ``a`` at
        ``index``: ``INLET_SIDE`` where the inlet's ``mask`` covers a cell beside the
        face's place on that boundary, ``WALL_SIDE`` elsewhere (the wall part of a
        patched face: free-slip where the walls are)."""
        g = self.grid
        others = [b for b in range(3) if b != d]
        near = []
        for b in others:
            i = index[b]
            if b == a:  # a face index along its own axis: the cells on either side
                low, high = i - 1, i
                if g.periodic[a]:
                    low, high = low % g.shape[a], high % g.shape[a]
                near.append((np.clip(low, 0, g.shape[a] - 1), np.clip(high, 0, g.shape[a] - 1)))
            else:
                near.append((i, i))
        covered = np.zeros(index[0].shape, bool)
        for first in near[0]:
            for second in near[1]:
                covered |= mask[first, second]
        return np.where(covered, INLET_SIDE, WALL_SIDE)

    def _build_momentum_stencil(self) -> None:
        """Per face, the faces of its axis at offsets -2, -1, +1, +2 along each axis
        (``(n_faces, 3, 4)``; a periodic axis wraps, its face n being face 0), or where
        none is there the code of what is: the grid's boundary on that side (an outlet
        ``OPEN_SIDE``, an inlet ``INLET_SIDE``, a wall ``WALL_SIDE``); a face the walls
        close beside it (across the flow: along another axis) is a wall too."""
        g = self.grid
        codes = {"wall": WALL_SIDE, "outlet": OPEN_SIDE, "inlet": INLET_SIDE}
        closed = np.concatenate([(self._fixed[a] & (self._given_flux[a] == 0.0)).ravel()
                                 for a in range(3)])
        stencil = np.empty((self._face_offsets[-1], 3, 4), np.int64)
        for a in range(3):
            shape = self._face_shapes[a]
            index = np.indices(shape)
            if g.periodic[a]:
                index[a] %= g.shape[a]
            rows = slice(self._face_offsets[a], self._face_offsets[a + 1])
            for d in range(3):
                extent = shape[d]
                for slot, offset in enumerate((-2, -1, 1, 2)):
                    moved = index.copy()
                    position = index[d] + offset
                    if g.periodic[d]:
                        position %= g.shape[d]
                        inside = np.ones(position.shape, bool)
                        outside_code = WALL_SIDE  # never used
                    else:
                        inside = (position >= 0) & (position < extent)
                        boundary = self.boundaries[d][0 if offset < 0 else 1]
                        outside_code = codes[boundary.kind]
                        if boundary.kind == "inlet" and boundary.mask is not None:
                            outside_code = self._inlet_codes(boundary.mask, a, d, index)
                    moved[d] = np.clip(position, 0, extent - 1)
                    faces = self._face_offsets[a] + np.ravel_multi_index(tuple(moved), shape)
                    found = np.where(inside, faces, outside_code).ravel()
                    if d != a:
                        found = np.where((found >= 0) & closed[np.maximum(found, 0)],
                                         WALL_SIDE, found)
                    stencil[rows, d, slot] = found
        self._stencil = stencil
        # per face and axis d, the faces normal to d that bound the cells beside the face
        # on its low and high side along d, with the cells-to-face weights
        to_faces = self._to_faces_all
        count = np.diff(to_faces.indptr)
        self._edge_count = count.astype(np.int64)
        self._edge_weight = np.zeros((count.size, 2))
        self._edge_faces = np.zeros((count.size, 3, 2, 2), np.int64)
        for k in range(2):
            has = count > k
            slot = to_faces.indptr[:-1][has] + k
            cells = to_faces.indices[slot]
            self._edge_weight[has, k] = to_faces.data[slot]
            for d in range(3):
                self._edge_faces[has, d, 0, k] = self._cell_lo_face[d, cells]
                self._edge_faces[has, d, 1, k] = self._cell_hi_face[d, cells]
        self._flat_axis = np.asarray(g.periodic, bool) & (np.asarray(g.shape) == 1)

    def _face_velocity_all(self) -> np.ndarray:
        return np.concatenate([u.ravel() for u in self.face_velocity])

    def _split_faces(self, values: np.ndarray) -> list[np.ndarray]:
        """Per axis, its faces' part of a concatenated face array (views)."""
        o = self._face_offsets
        return [values[o[a]:o[a + 1]].reshape(self._face_shapes[a]) for a in range(3)]

    # ------------------------------------------------------------------ one step
    def step(self, dt: float, eps0: np.ndarray, eps1: np.ndarray, k_cell: np.ndarray,
             source_cell: np.ndarray) -> None:
        """Advance by ``dt``: void fraction ``eps0 -> eps1`` (cells), the particles'
        drag coefficient ``k_cell`` [kg m-3 s-1] and velocity source ``source_cell``
        (cells, 3) [N m-3], both per unit cell volume."""
        g = self.grid
        to_faces = self._to_faces_all
        face_u = self._face_velocity_all()
        explicit_force = self._no_force
        if self.has_momentum_terms:
            eps_faces = to_faces @ _flat(eps0)
            explicit_force, diagonal = momentum_terms(
                self._face_axis, self._free_all, face_u, eps_faces * face_u, eps_faces,
                self._stencil, self._edge_faces, self._edge_weight, self._edge_count,
                np.asarray(g.spacing, np.float64),
                self.density, self.viscosity, self._scheme, self.viscous_stress,
                self.free_slip, dt, self._flat_axis)
        coef, b, c, e1, conduct, advect = face_terms(
            to_faces.indptr, to_faces.indices, to_faces.data, _flat(eps0), _flat(eps1),
            _flat(k_cell), np.ascontiguousarray(source_cell.reshape(-1, 3), np.float64),
            self._face_axis, face_u, self._face_area,
            self._face_gravity, self._free_all, self._given_all, self.density / dt,
            self.density, self.model == "A", explicit_force, self.has_momentum_terms)
        if self.has_momentum_terms:
            self._stability(dt, eps_faces, coef, diagonal)
        matrix = self._matrix
        rhs = pressure_system(
            matrix.nnz, self._pinned_data, self._entry_slot, self._entry_scale,
            self._entry_face, conduct, advect, _flat(eps1 - eps0), g.cell_volume / dt,
            self._flux_cells, self._flux_sign, self._flux_face, self._outlet_cells,
            self._outlet_scale, self._outlet_pressure, self._outlet_face, self._pinned,
            matrix.data)
        p = self.pressure_solver.solve(matrix, rhs, self.pressure.ravel())
        self.pressure = p.reshape(g.shape)
        u = face_velocities(self._face_gradient_all(), coef, b, c, e1, self._free_all,
                            self._given_all)
        self.face_velocity = self._split_faces(u)

    def _stability(self, dt: float, eps_faces: np.ndarray, coef: np.ndarray,
                   diagonal: np.ndarray) -> None:
        """The explicit terms' stability number of the step just taken: per free face
        their diagonal weight over ``max(e0 rho/dt, (e0 rho/dt + coef) / 2)``. At most 1,
        the new velocity is a combination of the old ones with weights that keep it
        bounded (no weight negative while the weight is below ``e0 rho / dt``; above
        it, the implicit drag in ``coef`` still damps the overshoot); above 1 the
        explicit update can grow. Without drag it reads ``dt (c sum|u_d|/h_d +
        nu sum w_d/h_d^2)``, w_d 2 (3 beside a wall), for both schemes (van Leer's in
        Sweby's form is TVD to a Courant number 1 along one axis)."""
        inertia = eps_faces * (self.density / dt)
        bound = np.maximum(inertia, 0.5 * (inertia + coef))
        number = self._free_all * diagonal / np.where(bound > 0.0, bound, 1.0)
        self.stability_face = int(np.argmax(number))
        self.stability_number = float(number[self.stability_face])

    # ------------------------------------------------------------------ derived fields
    def _face_gradient_all(self) -> np.ndarray:
        """dp/dx_a on the faces of all axes, concatenated (see :meth:`face_gradient`)."""
        p = self.pressure.ravel()
        grad = np.zeros(self._face_offsets[-1])
        grad[self._grad_faces] = (p[self._grad_upper] - p[self._grad_lower]) / self._grad_h
        if self._out_faces.size:
            pc = p[self._out_cells]
            above = np.where(self._out_high, self._out_pressure, pc)
            below = np.where(self._out_high, pc, self._out_pressure)
            grad[self._out_faces] = (above - below) / self._out_h
        return grad

    def face_gradient(self, a: int) -> np.ndarray:
        """dp/dx_a on the faces normal to ``a`` (from the outlet pressure on an outlet
        face; zero on walls and inlets, where no gradient enters a flux)."""
        return self._split_faces(self._face_gradient_all())[a].copy()

    def _cell_means(self, face_values: np.ndarray) -> np.ndarray:
        """(nx, ny, nz, 3): per axis the mean of each cell's two faces."""
        out = np.empty((self._cell_lo_face.shape[1], 3))
        cell_means(face_values, self._cell_lo_face, self._cell_hi_face, out)
        return out.reshape(*self.grid.shape, 3)

    def cell_velocity(self) -> np.ndarray:
        """Interstitial velocity at cell centres (nx, ny, nz, 3): the mean of each cell's
        two faces."""
        return self._cell_means(self._face_velocity_all())

    def cell_superficial_velocity(self, eps: np.ndarray) -> np.ndarray:
        """The gas flux per unit area at cell centres (nx, ny, nz, 3): the mean of each
        cell's two faces' ``eps u`` (face void fraction from ``eps``, the cells')."""
        return self._cell_means((self._to_faces_all @ eps.ravel())
                                * self._face_velocity_all())

    def cell_pressure_gradient(self) -> np.ndarray:
        """grad p at cell centres (nx, ny, nz, 3): the mean of the gradients on a cell's
        two faces, or of the one face that has one (next to a wall or an inlet); zero
        along an axis one cell thick between walls."""
        out = np.empty((self._cell_lo_face.shape[1], 3))
        cell_gradients(self._face_gradient_all(), self._cell_lo_face, self._cell_hi_face,
                       self._lo_known, self._hi_known, self._periodic_axis[:, 0], out)
        return out.reshape(*self.grid.shape, 3)
