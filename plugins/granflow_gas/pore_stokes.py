"""Steady incompressible gas flow on voxels through a frozen bed: a staggered-grid (MAC)
discretisation solved for the steady state directly.

**Equations.** In the gas voxels, with ``mu`` the viscosity [Pa s] and ``rho`` the
density [kg/m^3],

    -mu lap u + grad p = 0            (Stokes)
    rho (u . grad) u - mu lap u + grad p = 0     (Navier-Stokes, see ``density``)
    div u = 0

**Grid.** Cubic voxels of side ``h``; arrays ``(n0, n1, n2)`` with the flow along the last
axis (to +). Pressure at voxel centres, each velocity component at the centres of the
voxel faces normal to it (Harlow & Welch 1965). A face velocity is an unknown when both
voxels beside it are gas; on a face touching a solid voxel it is zero (no flow through a
solid, as in Natsui et al.). Only gas voxels linked to the outlet through gas take part
(others hold gas at rest).

**Viscous term.** The 7-point Laplacian of each component over its neighbouring faces.
A neighbour face that touches a solid voxel lies on the solid's surface: its value 0 at
distance ``h``. A neighbour face inside the solid (both its voxels solid), or beyond a
side wall, is a mirror point of a wall half a voxel away (ghost value ``-u``).

**Boundaries.** Side walls (lateral faces of the domain): no-slip, or free slip where
``side_walls`` says so (a symmetry plane; used for flow between plates). Along the flow
axis: the outlet face has ``p = 0`` (half a voxel from the last centres) and no normal
gradient of the velocity; the inlet has either a given velocity (``u0`` over the whole
inlet, through its gas faces: ``u0 n0 n1 / n_gas`` on each, no tangential velocity) or a
given pressure (``p_in``, no normal gradient of the velocity).

**Navier-Stokes** by Picard (Oseen) iteration: the convective term, in conservative
form on the face-centred control volumes, is linearised about the last iterate's
velocity. The matrix always takes the transported velocity first-order upwind (well
conditioned); ``convection`` picks the scheme of the converged solution: ``upwind``
itself, or ``central``, ``quick`` (Leonard 1979) or ``van_leer`` (a bounded, limited
linear-upwind) by deferred correction, the high-order minus upwind side values from the
last iterate on the right-hand side (Khosla & Rubin 1974). Upwind's numerical viscosity
``|u| h / 2`` grows with the velocity and so adds a pressure drop ~ u^2 that looks like
Ergun's inertial term; central and QUICK are second order (tested on a smooth field:
error ratios 3.9 and 4.5-4.8 for h halved), van Leer falls back to upwind at every
extremum of the velocity (first order there, as in the pores' centres). Each step solves
for ``y`` and moves ``x <- x + relaxation (y - x)`` (``PICARD_RELAXATION`` 0.7, velocity
and pressure together; Anderson-accelerated, and a step that would raise the residual
several times over is shortened, see ``RESIDUAL_GROWTH``); near the solution (below
``NEWTON_START``) Newton steps take over, with the whole Jacobian of upwind, central and
QUICK (the deferred correction differentiated: Newton's quadratic convergence where the
deferred correction alone contracts by about 0.85 a step); the iteration stops when the
relative residual of the full nonlinear equations at ``x`` is below
``picard_tolerance``. On a bed of 2.4 voxels a
diameter it converged at particle Reynolds numbers up to 100 (upwind, van Leer), 60
(QUICK) and 40 (central); at cell Reynolds numbers ``u h / nu`` of 25-40 the deferred
corrections of central and QUICK no longer converge (a limit cycle), and the record says
so (``converged``).

**Solution.** The coupled system ``[[A, G], [D, 0]]`` (scaled: momentum by ``h^2/mu``,
pressure as ``p h / mu``) is solved directly (SuperLU) up to ``DIRECT_LIMIT`` unknowns
(its fill-in grows fast on this indefinite system: 11,000 unknowns took 7 s) and otherwise
by GMRES with a block upper-triangular preconditioner: one pyamg V-cycle on
``A``, and for the Schur complement ``S = -D A^-1 G`` the scaled least-squares commutator
(LSC; Elman, Howle, Shadid, Shuttleworth & Tuminaro 2006, SIAM J. Sci. Comput. 27, 1651)

    S^-1 ~ -L^-1 (D Q^-1 A Q^-1 G) L^-1,   L = -D Q^-1 G,   Q = diag(A)

with one V-cycle for each ``L^-1`` (``L`` is an SPD pressure Laplacian weighted by the
pores' local viscous resistance; with convection ``Q`` and ``L`` are built from a Picard
step's ``A + C``, which gets smoothed aggregation in its nonsymmetric mode (AIR
multigrid, :mod:`granflow_gas.pore_amg`, where a fresh one stalls), and kept for
the next steps while GMRES converges with them, see ``REUSE_GROWTH``). On a dense
random bed (``python benchmarks/gas_frozen_bed.py --resolution 8 12 16 24 32``) GMRES took
29, 31, 33, 40 and 41 iterations at 8 to 32 voxels a diameter; the plain ``L^-1`` alone
(a SIMPLE-type Schur approximation, left-preconditioned) took 82, 82, 92, 110 and 128.
GMRES is right-preconditioned, so its stopping test is on the true residual. The hierarchies are
built with numpy's global generator seeded (:mod:`granflow_gas.pore_amg`), so a solve
repeats bit for bit.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy import ndimage
from scipy.linalg import solve_triangular
from scipy.linalg.blas import daxpy, ddot
from threadpoolctl import threadpool_limits

from .pore_amg import advection_amg, csr_levels, smoothed_aggregation
from .pore_options import CONVECTION_SCHEMES, PICARD_RELAXATION, ConvectionScheme

#: up to this many unknowns the coupled system is solved directly
DIRECT_LIMIT = 6_000
#: relative residual the GMRES solve stops at
GMRES_TOLERANCE = 1e-9
#: Krylov vectors kept (memory: GMRES_RESTART vectors of all unknowns; the solves take
#: 30-40 iterations, so they rarely restart)
GMRES_RESTART = 60
GMRES_MAX_ITERATIONS = 2000

#: a Picard step solves with the AMG hierarchies (and Q) built at an earlier step while
#: GMRES converges with them within this factor of the iterations of the first solve with
#: them; past that they are rebuilt from the step's matrix and GMRES goes on from there
REUSE_GROWTH = 1.5

#: GMRES iterations a solve with a fresh smoothed-aggregation V-cycle of a convective
#: momentum matrix may take before it counts as stalled and AIR is built instead (on
#: Natsui's bed of 1e5 voxels fresh solves took 4-40)
SA_STALL_ITERATIONS = 300

#: Anderson acceleration of the relaxed Picard map: how many earlier steps the next
#: iterate combines (0: plain relaxed Picard)
ANDERSON_DEPTH = 5
#: nearly dependent directions of the Anderson least-squares problem are cut at this
#: relative singular value of its normal equations
ANDERSON_RCOND = 1e-10
#: Newton steps (the whole Jacobian for upwind, central and QUICK, the upwind part for
#: van Leer) are tried once the relative nonlinear residual is below this (further from
#: the solution they overshoot; each is kept only if it reduces the residual, else a
#: Picard step is taken)
NEWTON_START = 1e-2
#: a Picard step that would raise the relative nonlinear residual more than this many
#: times is halved (its history dropped), up to ``BACKTRACKS`` times, keeping the
#: iterate of lowest residual if none is within the bound. On the dense bed of
#: ``benchmarks/gas_frozen_bed.py --resolution 8`` at Re_p 40 one whole step raised it
#: from 0.4 to 3 and the iteration never came back
RESIDUAL_GROWTH = 2.0
BACKTRACKS = 2
#: GMRES iterations a Newton step's solve may take (a Newton step is an option, not a
#: necessity: past this its correction so far is tried, and a Picard step taken where
#: it does not lower the residual). On Natsui's bed of 1e5 voxels Newton solves took
#: 55-153; on 1e6 voxels one ran for more than 10 CPU minutes
NEWTON_MAX_ITERATIONS = 200
#: a Picard step's linear solve stops at this fraction of the current nonlinear residual
#: (an inexact solve: the outer iteration does not gain from solving each linearised
#: system far below the error that the linearisation itself leaves)
FORCING = 0.01

_FACE = ndimage.generate_binary_structure(3, 1)


class ClosedBedError(ValueError):
    """No gas path links the inlet to the outlet."""


class LinearSolveError(RuntimeError):
    """GMRES did not reach its tolerance within its iterations (GMRES_MAX_ITERATIONS,
    or a capped solve's own); ``partial``: a capped solve's last iterate, ``iterations``
    its GMRES iterations."""

    def __init__(self, message: str, partial: np.ndarray | None = None,
                 iterations: int = 0) -> None:
        super().__init__(message)
        self.partial = partial
        self.iterations = iterations


@dataclass
class PoreFlowResult:
    """The steady solution (flow axis last)."""

    velocity: tuple[np.ndarray, np.ndarray, np.ndarray]   # face velocities [m/s]
    pressure: np.ndarray          # voxel pressure [Pa], NaN outside the flowing gas
    active: np.ndarray            # gas voxels that take part
    flow_rate: float              # through the outlet [m^3/s]
    superficial_velocity: float   # flow rate over the domain's cross-section [m/s]
    pressure_drop: float          # inlet minus outlet pressure [Pa]
    residual: float               # relative residual of the discrete equations at the
    #                               solution (Navier-Stokes: the full nonlinear ones)
    mass_error: float             # largest |net outflow| of a voxel over the inlet flow
    iterations: int               # linear iterations (0: direct), summed over Picard
    picard_iterations: int
    unknowns: int
    #: the nonlinear residual met the Picard tolerance (Stokes: always); False: the
    #: iteration stopped at ``max_picard`` and the state is not the steady solution
    converged: bool = True
    #: the last Picard step's largest velocity change over the largest velocity (0: Stokes)
    picard_change: float = 0.0
    #: the convection scheme (``none``: Stokes)
    convection: str = "none"
    #: CPU seconds of the solve's phases: ``assembly`` (the matrices, Picard steps'
    #: convection included), ``setup`` (AMG hierarchies, the pressure Laplacian, the
    #: direct factorisation), ``krylov`` (GMRES with its preconditioner applications)
    phase_cpu_seconds: dict[str, float] = field(default_factory=dict)
    #: AMG set-ups (of the momentum matrix with the pressure Laplacian; 0: direct)
    hierarchy_builds: int = 0
    #: the multigrid of the convective momentum matrices: ``sa`` (smoothed aggregation),
    #: ``air`` (after a smoothed-aggregation V-cycle stalled), ``""`` (Stokes, or direct)
    convective_multigrid: str = ""
    #: the relative nonlinear residual at each Picard iterate (empty: Stokes; a Newton
    #: step that did not reduce it repeats its iterate's value)
    picard_residuals: list[float] = field(default_factory=list)
    #: the accepted Newton steps among the linear solves
    newton_steps: int = 0
    #: Picard steps shortened (halved, and again) because the whole one would have
    #: raised the nonlinear residual more than ``RESIDUAL_GROWTH`` times
    backtracks: int = 0
    #: GMRES iterations of each Navier-Stokes linear solve (Newton tries included)
    step_iterations: list[int] = field(default_factory=list)
    #: a Navier-Stokes step's GMRES did not converge: the iteration stopped there (not
    #: converged) with the last iterate
    linear_solve_failed: bool = False

    def layer_pressure(self) -> np.ndarray:
        """Mean pressure of each layer's flowing voxels [Pa]."""
        return layer_mean_pressure(self.pressure, self.active)


def layer_mean_pressure(pressure: np.ndarray, active: np.ndarray) -> np.ndarray:
    """Mean pressure of each layer's (last axis) voxels of ``active`` [Pa]; NaN where a
    layer has none."""
    total = np.where(active, pressure, 0.0).sum(axis=(0, 1))
    count = active.sum(axis=(0, 1))
    return np.where(count > 0, total / np.maximum(count, 1), np.nan)


class MacSystem:
    """The discrete equations on one voxel geometry (see the module docstring)."""

    def __init__(self, fluid: np.ndarray, h: float, viscosity: float,
                 inlet_velocity: float | None = None, inlet_pressure: float | None = None,
                 side_walls: tuple[bool, bool] = (True, True)) -> None:
        if (inlet_velocity is None) == (inlet_pressure is None):
            raise ValueError("give either inlet_velocity or inlet_pressure")
        fluid = np.asarray(fluid, dtype=bool)
        self.shape = fluid.shape
        self.h = float(h)
        self.mu = float(viscosity)
        self.side_walls = side_walls
        self.velocity_inlet = inlet_velocity is not None
        labels, _ = ndimage.label(fluid, structure=_FACE)
        at_outlet = np.unique(labels[:, :, -1])
        cell = np.isin(labels, at_outlet[at_outlet > 0])
        if not cell[:, :, 0].any():
            raise ClosedBedError("no gas path links the inlet to the outlet: the bed is "
                                 "closed")
        self.cell = cell
        n0, n1, n2 = self.shape
        if self.velocity_inlet:
            self.u_in_face = float(inlet_velocity) * n0 * n1 / int(cell[:, :, 0].sum())
            self.p_in_scaled = 0.0
        else:
            self.u_in_face = 0.0
            self.p_in_scaled = float(inlet_pressure) * self.h / self.mu
        self._number()

    # ------------------------------------------------------------------ numbering

    def _number(self) -> None:
        cell = self.cell
        n0, n1, n2 = self.shape
        self.face_shape = [(n0 + 1, n1, n2), (n0, n1 + 1, n2), (n0, n1, n2 + 1)]
        act = [np.zeros(s, dtype=bool) for s in self.face_shape]
        act[0][1:-1] = cell[:-1] & cell[1:]
        act[1][:, 1:-1] = cell[:, :-1] & cell[:, 1:]
        act[2][:, :, 1:-1] = cell[:, :, :-1] & cell[:, :, 1:]
        act[2][:, :, -1] = cell[:, :, -1]
        if not self.velocity_inlet:
            act[2][:, :, 0] = cell[:, :, 0]
        self.known_inlet = np.where(cell[:, :, 0], self.u_in_face, 0.0) \
            if self.velocity_inlet else np.zeros((n0, n1))
        self.act = act
        offset = 0
        self.num = []
        for a in act:
            num = np.full(a.shape, -1, dtype=np.int64)
            num[a] = offset + np.arange(int(a.sum()))
            offset += int(a.sum())
            self.num.append(num)
        self.n_velocity = offset
        self.pnum = np.full(self.shape, -1, dtype=np.int64)
        self.pnum[cell] = offset + np.arange(int(cell.sum()))
        self.n_unknowns = offset + int(cell.sum())

    # ------------------------------------------------------------------ assembly

    def _solid_face(self, c: int, idx: tuple[np.ndarray, ...]) -> np.ndarray:
        """For faces of component ``c`` interior along c: both voxels beside them solid."""
        lo = list(idx)
        lo[c] = idx[c] - 1
        return ~self.cell[tuple(lo)] & ~self.cell[idx]

    def viscous_blocks(self):
        """The scaled viscous operator ``A`` (-h^2 lap) and its right-hand side."""
        rows, cols, vals = [], [], []
        rhs = np.zeros(self.n_velocity)
        diag = np.zeros(self.n_velocity)
        n2 = self.shape[2]
        for c in range(3):
            F = np.nonzero(self.act[c])
            row = self.num[c][F]
            for d in range(3):
                for s in (-1, 1):
                    N = list(F)
                    N[d] = F[d] + s
                    inr = (N[d] >= 0) & (N[d] < self.face_shape[c][d])
                    Nin = tuple(n[inr] for n in N)
                    r_in = row[inr]
                    nb_act = self.act[c][Nin]
                    np.add.at(diag, r_in[nb_act], 1.0)
                    rows.append(r_in[nb_act])
                    cols.append(self.num[c][Nin][nb_act])
                    vals.append(-np.ones(int(nb_act.sum())))
                    rest = ~nb_act
                    if c == 2 and d == 2 and self.velocity_inlet:
                        at_inlet = rest & (Nin[2] == 0)
                        np.add.at(diag, r_in[at_inlet], 1.0)
                        np.add.at(rhs, r_in[at_inlet],
                                  self.known_inlet[Nin[0][at_inlet], Nin[1][at_inlet]])
                        rest &= ~at_inlet
                    if d == c:
                        np.add.at(diag, r_in[rest], 1.0)       # zero at h
                    else:
                        Nr = tuple(n[rest] for n in Nin)
                        if c == 2:
                            boundary = (Nr[2] == 0) | (Nr[2] == n2)
                            mirror = boundary.copy()
                            inner = ~boundary
                            mirror[inner] = self._solid_face(
                                2, tuple(n[inner] for n in Nr))
                        else:
                            mirror = self._solid_face(c, Nr)
                        np.add.at(diag, r_in[rest], np.where(mirror, 2.0, 1.0))
                    out = ~inr
                    r_out = row[out]
                    if d < 2:
                        if self.side_walls[d]:
                            np.add.at(diag, r_out, 2.0)        # no-slip wall at h/2
                    elif c != 2 and s == -1 and self.velocity_inlet:
                        np.add.at(diag, r_out, 2.0)            # no tangential inflow
        rows.append(np.arange(self.n_velocity))
        cols.append(np.arange(self.n_velocity))
        vals.append(diag)
        A = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows),
                                                   np.concatenate(cols))),
                          shape=(self.n_velocity, self.n_velocity))
        return A, rhs

    def pressure_blocks(self):
        """The scaled gradient ``G`` (velocity rows x pressure columns), divergence ``D``
        and their right-hand sides (momentum, continuity)."""
        n0, n1, n2 = self.shape
        g_rows, g_cols, g_vals = [], [], []
        rhs_m = np.zeros(self.n_velocity)
        for c in range(3):
            F = np.nonzero(self.act[c])
            row = self.num[c][F]
            lo = list(F)
            lo[c] = F[c] - 1
            has_lo = lo[c] >= 0
            has_hi = F[c] < self.shape[c]
            both = has_lo & has_hi
            g_rows += [row[both], row[both]]
            g_cols += [self.pnum[tuple(x[both] for x in F)],
                       self.pnum[tuple(x[both] for x in lo)]]
            g_vals += [np.ones(int(both.sum())), -np.ones(int(both.sum()))]
            inlet = ~has_lo            # pressure inlet faces: p_in half a voxel below
            g_rows.append(row[inlet])
            g_cols.append(self.pnum[tuple(x[inlet] for x in F)])
            g_vals.append(np.full(int(inlet.sum()), 2.0))
            rhs_m[row[inlet]] += 2.0 * self.p_in_scaled
            outlet = ~has_hi           # outlet faces: p = 0 half a voxel above
            lo_out = tuple(x[outlet] for x in lo)
            g_rows.append(row[outlet])
            g_cols.append(self.pnum[lo_out])
            g_vals.append(np.full(int(outlet.sum()), -2.0))
        G = sp.csr_matrix((np.concatenate(g_vals), (np.concatenate(g_rows),
                                                     np.concatenate(g_cols) - self.n_velocity)),
                          shape=(self.n_velocity, self.n_unknowns - self.n_velocity))
        # divergence: per voxel, high face minus low face of each component
        d_rows, d_cols, d_vals = [], [], []
        C = np.nonzero(self.cell)
        prow = self.pnum[C] - self.n_velocity
        rhs_c = np.zeros(len(prow))
        for c in range(3):
            hi = list(C)
            hi[c] = C[c] + 1
            for face, sign in ((tuple(C), -1.0), (tuple(hi), 1.0)):
                num = self.num[c][face]
                ok = num >= 0
                d_rows.append(prow[ok])
                d_cols.append(num[ok])
                d_vals.append(np.full(int(ok.sum()), sign))
            if c == 2 and self.velocity_inlet:
                first = C[2] == 0
                rhs_c[first] += self.known_inlet[C[0][first], C[1][first]]
        D = sp.csr_matrix((np.concatenate(d_vals), (np.concatenate(d_rows),
                                                     np.concatenate(d_cols))),
                          shape=(len(prow), self.n_velocity))
        return G, D, rhs_m, rhs_c

    def convection_block(self, faces: tuple[np.ndarray, np.ndarray, np.ndarray],
                         density: float, scheme: ConvectionScheme = "upwind"):
        """The scaled convective operator ``rho h^2 / mu div(u* u)`` about the face
        velocities ``faces`` (the last iterate): per face unknown, a control volume
        centred on the face, the fluxes through its six sides carried by ``u*``
        interpolated there (a side outside the flowing gas carries nothing).

        The matrix takes the transported velocity upwind (first order, an M-matrix
        contribution). With ``scheme`` ``central`` or ``quick`` the high-order side value
        minus the upwind one, both from ``faces``, goes to the right-hand side (deferred
        correction: at the converged Picard iterate the operator is the high-order one,
        the matrix stays the upwind one). The correction is made on the sides between two
        face unknowns; QUICK (Leonard 1979: 3/4 upwind + 3/8 downwind - 1/8 far upwind)
        falls back to central where the far-upwind face is not an unknown; sides at a
        solid, a wall, the inlet or the outlet stay upwind."""
        if scheme not in CONVECTION_SCHEMES:
            raise ValueError(f"convection scheme {scheme!r} is not one of "
                             f"{', '.join(CONVECTION_SCHEMES)}")
        scale = density * self.h / self.mu   # (rho h^2/mu) * (1/h) from the flux divergence
        rows, cols, vals = [], [], []
        diag = np.zeros(self.n_velocity)
        rhs = np.zeros(self.n_velocity)
        for c in range(3):
            F = np.nonzero(self.act[c])
            row = self.num[c][F]
            for d in range(3):
                for s in (-1, 1):
                    out = self._side_flux(faces, c, d, s, F) * s   # > 0: leaves
                    N = list(F)
                    N[d] = F[d] + s
                    inr = (N[d] >= 0) & (N[d] < self.face_shape[c][d])
                    nb = np.full(len(row), -1, dtype=np.int64)
                    Nin = tuple(n[inr] for n in N)
                    nb[inr] = self.num[c][Nin]
                    leaving = out > 0
                    np.add.at(diag, row[leaving], scale * out[leaving])
                    entering = ~leaving
                    known = entering & (nb >= 0)
                    rows.append(row[known])
                    cols.append(nb[known])
                    vals.append(scale * out[known])
                    if c == 2 and d == 2:
                        if s < 0 and self.velocity_inlet:
                            # the inlet face below carries the given inflow
                            at_in = entering & (N[2] == 0)
                            u_in = self.known_inlet[F[0][at_in], F[1][at_in]]
                            np.add.at(rhs, row[at_in], -scale * out[at_in] * u_in)
                        # beyond the outlet (or a pressure inlet): the same velocity
                        beyond = entering & ~inr
                        np.add.at(diag, row[beyond], scale * out[beyond])
                    if scheme != "upwind":
                        pair = nb >= 0
                        correction = self._high_order_correction(
                            faces[c], c, d, s, tuple(x[pair] for x in F), out[pair],
                            scheme)
                        np.add.at(rhs, row[pair], -scale * out[pair] * correction)
        rows.append(np.arange(self.n_velocity))
        cols.append(np.arange(self.n_velocity))
        vals.append(diag)
        C = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows),
                                                   np.concatenate(cols))),
                          shape=(self.n_velocity, self.n_velocity))
        return C, rhs

    def convection_jacobian_block(self, faces: tuple[np.ndarray, np.ndarray, np.ndarray],
                                  density: float, scheme: ConvectionScheme = "upwind"):
        """The part of the Jacobian of the scaled convection that the Picard matrix
        leaves out, so that with the Picard matrix ``C`` about the same faces ``C + W`` is
        the Jacobian of ``N(u) = C(u) u - rhs(u)`` (both from :meth:`convection_block`
        with ``scheme``), away from the sides whose flux changes sign:

        - ``rho h / mu sum_sides phi_side d out_side / d u_k``: the transported value
          ``phi`` of each side of face i's control volume (the scheme's: upwind plus its
          deferred correction) times the derivative of its outward advecting velocity
          with respect to the face unknowns it is interpolated from (weights 1/2);
        - with ``central`` or ``quick``, ``rho h / mu sum_sides out_side d (phi - phi_up)
          / d u_k``: the deferred correction differentiated (both schemes are linear in
          the face values, so its weights are constants: QUICK's 3/4, 3/8, -1/8 less the
          upwind 1).

        ``van_leer``'s limiter is left out of its Jacobian (the upwind part only: the
        limited correction stays deferred). The upwind value of a side: the face itself
        where the flux leaves, else the neighbour face (an unknown, the given inflow at a
        velocity inlet, the face itself beyond the outlet or a pressure inlet, 0 at a
        solid or wall)."""
        if scheme not in CONVECTION_SCHEMES:
            raise ValueError(f"convection scheme {scheme!r} is not one of "
                             f"{', '.join(CONVECTION_SCHEMES)}")
        differentiated = scheme in ("central", "quick")
        scale = density * self.h / self.mu
        rows, cols, vals = [], [], []
        for c in range(3):
            F = np.nonzero(self.act[c])
            row = self.num[c][F]
            here = faces[c][F]
            for d in range(3):
                for s in (-1, 1):
                    out = self._side_flux(faces, c, d, s, F) * s
                    N = list(F)
                    N[d] = F[d] + s
                    inr = (N[d] >= 0) & (N[d] < self.face_shape[c][d])
                    Nin = tuple(n[inr] for n in N)
                    entering = np.zeros(len(row))      # the value carried in
                    unknown = np.zeros(len(row), dtype=bool)
                    unknown[inr] = self.act[c][Nin]
                    entering[unknown] = faces[c][tuple(n[unknown] for n in N)]
                    if c == 2 and d == 2:
                        entering[~inr] = here[~inr]    # beyond the outlet / pressure inlet
                        if s < 0 and self.velocity_inlet:
                            at_in = inr & ~unknown & (N[2] == 0)
                            entering[at_in] = self.known_inlet[F[0][at_in], F[1][at_in]]
                    phi = np.where(out > 0, here, entering)
                    if differentiated and unknown.any():
                        pair = np.nonzero(unknown)[0]
                        for weight, number, value in self._correction_stencil(
                                faces[c], c, d, s, tuple(x[pair] for x in F),
                                out[pair] > 0, scheme):
                            phi[pair] += weight * value
                            rows.append(row[pair])
                            cols.append(number)
                            vals.append(scale * out[pair] * weight)
                    for weight, column in self._side_flux_stencil(c, d, s, F):
                        ok = column >= 0
                        rows.append(row[ok])
                        cols.append(column[ok])
                        vals.append(scale * s * weight[ok] * phi[ok])
        rows = np.concatenate(rows)
        cols = np.concatenate(cols)
        vals = np.concatenate(vals)
        keep = cols >= 0
        return sp.csr_matrix((vals[keep], (rows[keep], cols[keep])),
                             shape=(self.n_velocity, self.n_velocity))

    def _correction_stencil(self, field: np.ndarray, c: int, d: int, s: int,
                            F: tuple[np.ndarray, ...], leaving: np.ndarray,
                            scheme: ConvectionScheme):
        """The deferred correction of ``central`` and ``quick`` (high-order minus upwind
        side value; both are linear in the face values) as ``(weight, unknown number, face
        value)`` triples over the faces F whose neighbours ``F + s`` are unknowns: the face
        itself, its neighbour and (QUICK, where the far-upwind face is an unknown; number
        -1 and weight 0 elsewhere) the far upwind face. Their weighted sum is the
        correction (:meth:`_high_order_correction`), their weights its derivative
        (:meth:`convection_jacobian_block`)."""
        near = list(F)
        near[d] = F[d] + s
        own_number, near_number = self.num[c][F], self.num[c][tuple(near)]
        # central: 1/2 (here + next) less the upwind one of them
        w_here = np.where(leaving, -0.5, 0.5)
        w_near = -w_here
        w_far = np.zeros(len(own_number))
        far_number = np.full(len(own_number), -1, dtype=np.int64)
        far_value = np.zeros(len(own_number))
        if scheme == "quick":
            ok, at = self._far_upwind(c, d, s, F, leaving)
            far_number[ok] = self.num[c][at]
            far_value[ok] = field[at]
            # 3/4 upwind + 3/8 downwind - 1/8 far upwind, less the upwind value
            w_here = np.where(ok, np.where(leaving, -0.25, 0.375), w_here)
            w_near = np.where(ok, np.where(leaving, 0.375, -0.25), w_near)
            w_far = np.where(ok, -0.125, 0.0)
        return [(w_here, own_number, field[F]), (w_near, near_number, field[tuple(near)]),
                (w_far, far_number, far_value)]

    def _side_flux_stencil(self, c: int, d: int, s: int, F: tuple[np.ndarray, ...]):
        """The face unknowns that :meth:`_side_flux` interpolates the advecting velocity
        from, as ``(weight, unknown number)`` pairs of arrays over F (number -1: not an
        unknown, a given or zero value)."""
        n = [np.asarray(x) for x in F]
        if d == c:
            own = self.num[c][tuple(n)]
            b = list(n)
            b[c] = n[c] + s
            inb = (b[c] >= 0) & (b[c] < self.face_shape[c][c])
            other = np.full(len(own), -1, dtype=np.int64)
            other[inb] = self.num[c][tuple(x[inb] for x in b)]
            weight_own = np.full(len(own), 0.5)
            if c == 2:      # beyond the outlet / pressure inlet: the same velocity
                weight_own[~inb] = 1.0
            return [(weight_own, own), (np.full(len(own), 0.5), other)]
        pairs = []
        for shift in (-1, 0):
            e = list(n)
            e[c] = n[c] + shift
            if s > 0:
                e[d] = n[d] + 1
            ok = np.ones(len(n[0]), dtype=bool)
            for ax in range(3):
                ok &= (e[ax] >= 0) & (e[ax] < self.face_shape[d][ax])
            number = np.full(len(n[0]), -1, dtype=np.int64)
            number[ok] = self.num[d][tuple(x[ok] for x in e)]
            pairs.append((np.full(len(n[0]), 0.5), number))
        return pairs

    def _far_upwind(self, c: int, d: int, s: int, F: tuple[np.ndarray, ...],
                    leaving: np.ndarray):
        """Over the faces F (their neighbours ``F + s`` unknowns): where the far-upwind
        face (one behind F when the flux leaves, one beyond the neighbour when not) is an
        unknown, and its index there."""
        far = list(F)
        far[d] = np.where(leaving, F[d] - s, F[d] + 2 * s)
        ok = (far[d] >= 0) & (far[d] < self.face_shape[c][d])
        ok[ok] = self.act[c][tuple(x[ok] for x in far)]
        return ok, tuple(x[ok] for x in far)

    def _high_order_correction(self, field: np.ndarray, c: int, d: int, s: int,
                               F: tuple[np.ndarray, ...], out: np.ndarray,
                               scheme: ConvectionScheme) -> np.ndarray:
        """High-order minus upwind value of component ``c`` on side ``s`` (along d) of
        the control volumes around faces F, whose neighbours ``F + s`` are unknowns too;
        ``out`` > 0 where the flux leaves F's volume."""
        leaving = out > 0
        if scheme != "van_leer":
            return sum(weight * value for weight, _, value in
                       self._correction_stencil(field, c, d, s, F, leaving, scheme))
        near = list(F)
        near[d] = F[d] + s
        u_here = field[F]
        u_next = field[tuple(near)]
        upwind = np.where(leaving, u_here, u_next)
        downwind = np.where(leaving, u_next, u_here)
        ok, at = self._far_upwind(c, d, s, F, leaving)
        u_far = np.zeros(len(u_here))
        u_far[ok] = field[at]
        rise, step = upwind - u_far, downwind - upwind
        weight = np.abs(rise) + np.abs(step)
        limited = np.divide(rise * np.abs(step) + np.abs(rise) * step, weight,
                            out=np.zeros(len(weight)), where=weight > 0.0)
        return np.where(ok, 0.5 * limited, 0.0)

    def _side_flux(self, faces, c, d, s, F):
        """Advecting velocity (component d) through side ``s`` (along d) of the control
        volume around faces F of component c [m/s]."""
        n = [np.asarray(x) for x in F]
        if d == c:
            # sides at voxel centres: mean of the two faces of component c
            b = list(n)
            b[c] = n[c] + s
            fa = faces[c][tuple(n)]
            inb = (b[c] >= 0) & (b[c] < self.face_shape[c][c])
            fb = np.zeros(len(fa))
            fb[inb] = faces[c][tuple(x[inb] for x in b)]
            if c == 2:      # beyond the outlet / pressure inlet: the same velocity
                fb[~inb] = fa[~inb]
            return 0.5 * (fa + fb)
        # sides at edges: mean of the two d-faces beside, on both sides along c
        total = np.zeros(len(n[0]))
        for shift in (-1, 0):
            e = list(n)
            e[c] = n[c] + shift
            if s > 0:
                e[d] = n[d] + 1
            ok = np.ones(len(total), dtype=bool)
            for ax in range(3):
                ok &= (e[ax] >= 0) & (e[ax] < self.face_shape[d][ax])
            val = np.zeros(len(total))
            val[ok] = faces[d][tuple(x[ok] for x in e)]
            total += 0.5 * val
        return total

    # ------------------------------------------------------------------ solve

    def solve(self, density: float | None = None, picard_tolerance: float = 1e-6,
              max_picard: int = 60, convection: ConvectionScheme = "quick",
              relaxation: float = PICARD_RELAXATION, anderson_depth: int = ANDERSON_DEPTH,
              forcing: float | None = FORCING, newton: bool = True,
              progress: Callable[[int, float, int], None] | None = None
              ) -> PoreFlowResult:
        """The steady state (Stokes, or Navier-Stokes with ``density``).

        Navier-Stokes: from the Stokes solution, Picard (Oseen) steps, each the linear
        system with the convection about the current iterate ``x`` solved for ``y``; the
        relaxed Picard map is ``x + relaxation (y - x)`` (velocity and pressure together:
        an affine blend of divergence-free fields stays divergence-free), and the next
        iterate is its Anderson-accelerated combination with the last ``anderson_depth``
        steps (``0``: the plain relaxed Picard step). Each linear solve stops at
        ``forcing`` times the current nonlinear residual (an inexact solve; ``None``: at
        ``GMRES_TOLERANCE`` of ``|b|`` every time). The iteration stops when the relative
        residual of the full nonlinear equations at ``x`` (the system assembled about
        ``x`` itself, deferred correction included) is below ``picard_tolerance``, or
        after ``max_picard`` linear solves. ``progress(solves, residual, gmres)``, when
        given, is called at each nonlinear residual: the linear solves so far, the
        residual, the GMRES iterations so far (a solve on 1e5 voxels takes minutes)."""
        if not 0.0 < relaxation <= 1.0:
            raise ValueError(f"relaxation {relaxation!r} is not in (0, 1]")
        if convection not in CONVECTION_SCHEMES:
            raise ValueError(f"convection scheme {convection!r} is not one of "
                             f"{', '.join(CONVECTION_SCHEMES)}")
        if isinstance(anderson_depth, bool) or not isinstance(anderson_depth, int) \
                or anderson_depth < 0:
            raise ValueError(f"anderson_depth {anderson_depth!r} is not an integer >= 0")
        if not isinstance(newton, bool):
            raise ValueError(f"newton {newton!r} is not True or False")
        if forcing is not None and not 0.0 < forcing < 1.0:
            raise ValueError(f"forcing {forcing!r} is not in (0, 1) (or None: every linear "
                             "solve to GMRES_TOLERANCE)")
        clock = time.process_time()
        A, rhs_u = self.viscous_blocks()
        G, D, rhs_m, rhs_c = self.pressure_blocks()
        solver = _CoupledSolver()
        assembly = time.process_time() - clock

        def assemble(faces):
            Am, rhs_conv = A, 0.0
            if faces is not None:
                C, rhs_conv = self.convection_block(faces, density, convection)
                Am = A + C
            # the viscous operator alone is symmetric by construction (a test checks it)
            return _SaddleSystem(Am, G, D, symmetric=True if faces is None else None), \
                np.concatenate([rhs_u + rhs_m + rhs_conv, rhs_c])

        def state_at(v):
            # the faces of the iterate v, the system assembled about them with its
            # right-hand side, and the relative nonlinear residual at v
            faces_v = self.face_velocities(v)
            system_v, rhs_v = assemble(faces_v)
            return faces_v, system_v, rhs_v, system_v.relative_residual(v, rhs_v)

        system, b = assemble(None)
        x, iterations = solver.solve(system, b, None)
        picard, converged, last_change = 1, True, 0.0
        residuals: list[float] = []
        newton_steps, linear_failed, backtracks = 0, False, 0
        step_iterations: list[int] = []
        if density:
            mixing = AndersonMixing(anderson_depth, relaxation)
            clock = time.process_time()
            faces, system, b, residual = state_at(x)
            assembly += time.process_time() - clock
            # Newton steps are tried below this nonlinear residual (lowered after a
            # Newton step that did not reduce it)
            newton_start = NEWTON_START if newton else 0.0
            while True:
                residuals.append(residual)
                if progress is not None:
                    progress(picard, residual, iterations)
                converged = residual <= picard_tolerance
                if converged or picard >= max_picard:
                    break
                grew = len(residuals) > 1 and residual > residuals[-2]
                if grew:
                    # the last step made the nonlinear residual grow: start the history
                    # again from this iterate (a relaxed Picard step next), and solve
                    # this step fully (inexact steps of a Picard map that does not
                    # contract, at a limit cycle, let the iterate run away to overflow)
                    mixing.clear()
                tolerance = GMRES_TOLERANCE if forcing is None or grew \
                    else max(forcing * residual, GMRES_TOLERANCE)
                if residual < newton_start:
                    clock = time.process_time()
                    W = self.convection_jacobian_block(faces, density, convection)
                    jacobian = _SaddleSystem(system.A + W, G, D, amg_matrix=system.A)
                    shifted = b.copy()
                    shifted[:self.n_velocity] += W @ x[:self.n_velocity]
                    assembly += time.process_time() - clock
                    # (A + C + W) y = b + W x: the Newton step y - x on the residual at x
                    try:
                        # (the solve's tolerance is relative to its right-hand side;
                        # Newton solves to 0.1 of the residual took 6 steps and 600
                        # GMRES iterations where 0.01 took 4 and 900 on Natsui's bed of
                        # 1e5 voxels, no faster in CPU, and left the mass error 2.6e-8)
                        y, its = solver.solve(jacobian, shifted, x, tolerance
                                              * float(np.linalg.norm(b))
                                              / float(np.linalg.norm(shifted)),
                                              max_iterations=NEWTON_MAX_ITERATIONS)
                    except LinearSolveError as capped:
                        # GMRES minimises the linearised residual: the step so far is
                        # still tried for descent
                        y, its = capped.partial, capped.iterations
                    iterations += its
                    step_iterations.append(its)
                    picard += 1
                    if y is not None:
                        clock = time.process_time()
                        trial = state_at(y)
                        assembly += time.process_time() - clock
                        if trial[3] < residual:
                            mixing.clear()      # its history is of Picard steps
                            last_change = _relative_change(trial[0], faces)
                            x = y
                            faces, system, b, residual = trial
                            newton_steps += 1
                            continue
                    # not a descent (a capped solve's correction included): a Picard
                    # step from x instead, and Newton again only once the residual is
                    # well below this one
                    newton_start = 0.1 * residual
                    residuals.append(residual)
                    if picard >= max_picard:
                        break
                try:
                    y, its = solver.solve(system, b, x, tolerance)
                except LinearSolveError:
                    # the state is the last iterate, its residual the one recorded
                    linear_failed = True
                    break
                iterations += its
                step_iterations.append(its)
                picard += 1
                clock = time.process_time()
                step = mixing.next_iterate(x, y - x)
                trial = state_at(step)
                relax = relaxation
                for _ in range(BACKTRACKS):
                    if trial[3] <= RESIDUAL_GROWTH * residual:
                        break
                    # the step would raise the residual several times over (the relaxed
                    # Picard map does not contract from here): a shorter plain step
                    # along the same solve, and the history started again
                    mixing.clear()
                    relax *= 0.5
                    shorter = x + relax * (y - x)
                    shorter_trial = state_at(shorter)
                    if shorter_trial[3] < trial[3]:
                        step, trial = shorter, shorter_trial
                    backtracks += 1
                assembly += time.process_time() - clock
                last_change = _relative_change(trial[0], faces)
                x = step
                faces, system, b, residual = trial
        else:
            residual = system.relative_residual(x, b)
        result = self._result(x, residual, iterations, picard)
        result.converged, result.picard_change = converged, last_change
        result.convection = convection if density else "none"
        result.phase_cpu_seconds = {"assembly": assembly, **solver.phase_cpu_seconds}
        result.hierarchy_builds = solver.hierarchy_builds
        if density and solver.hierarchy_builds > 1:
            result.convective_multigrid = solver.advection
        result.picard_residuals = residuals
        result.newton_steps = newton_steps
        result.backtracks = backtracks
        result.step_iterations = step_iterations
        result.linear_solve_failed = linear_failed
        return result

    def face_velocities(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        out = []
        for c in range(3):
            f = np.zeros(self.face_shape[c])
            f[self.act[c]] = x[self.num[c][self.act[c]]]
            out.append(f)
        if self.velocity_inlet:
            out[2][:, :, 0] = self.known_inlet
        return tuple(out)

    def _result(self, x, residual, iterations, picard) -> PoreFlowResult:
        h, mu = self.h, self.mu
        ux, uy, uz = self.face_velocities(x)
        p = np.full(self.shape, np.nan)
        p[self.cell] = x[self.pnum[self.cell]] * mu / h
        div = (np.diff(ux, axis=0) + np.diff(uy, axis=1) + np.diff(uz, axis=2)) * h * h
        q_in = float(uz[:, :, 0].sum()) * h * h
        q_out = float(uz[:, :, -1].sum()) * h * h
        mass_error = float(np.abs(div[self.cell]).max() / abs(q_in)) if q_in else math.nan
        n0, n1, _ = self.shape
        if self.velocity_inlet:
            layer = layer_mean_pressure(p, self.cell)
            # extrapolate the first layers' mean pressure to the inlet face
            p_in = 1.5 * layer[0] - 0.5 * layer[1] if len(layer) > 1 else layer[0]
        else:
            p_in = self.p_in_scaled * mu / h
        return PoreFlowResult(
            velocity=(ux, uy, uz), pressure=p, active=self.cell, flow_rate=q_out,
            superficial_velocity=q_out / (n0 * n1 * h * h), pressure_drop=float(p_in),
            residual=residual, mass_error=mass_error, iterations=iterations,
            picard_iterations=picard, unknowns=self.n_unknowns)


def _relative_change(new_faces, faces) -> float:
    """The largest velocity change over the largest new velocity."""
    change = max(float(np.abs(nf - f).max()) for nf, f in zip(new_faces, faces, strict=True))
    top = max(float(np.abs(nf).max()) for nf in new_faces)
    return change / top if top > 0.0 else 0.0


class AndersonMixing:
    """Anderson acceleration of a relaxed fixed-point map (Walker & Ni 2011, SIAM J.
    Numer. Anal. 49, 1715, with mixing ``relaxation``): from the iterate ``x`` and the
    map's step ``f = y - x`` (``y`` the map's value, unrelaxed), the next iterate

        x + w f - (dX + w dF) gamma,   gamma = argmin |f - dF gamma|,

    with ``dX``, ``dF`` the differences of the last ``depth`` iterates and steps and ``w``
    the relaxation. With no history (``depth`` 0, or just cleared) it is the relaxed
    step ``x + w f``. The coefficients of the iterates it combines sum to one, so
    affine constraints every ``y`` meets (the discrete continuity equation) hold at the
    combination too."""

    def __init__(self, depth: int, relaxation: float) -> None:
        self.depth = depth
        self.relaxation = relaxation
        self._dx: list[np.ndarray] = []
        self._df: list[np.ndarray] = []
        self._last: tuple[np.ndarray, np.ndarray] | None = None

    def clear(self) -> None:
        """Forget the history (the next step is the relaxed one)."""
        self._dx.clear()
        self._df.clear()
        self._last = None

    def next_iterate(self, x: np.ndarray, f: np.ndarray) -> np.ndarray:
        w = self.relaxation
        if self.depth > 0 and self._last is not None:
            self._dx.append(x - self._last[0])
            self._df.append(f - self._last[1])
            if len(self._dx) > self.depth:
                self._dx.pop(0)
                self._df.pop(0)
        self._last = (x, f) if self.depth > 0 else None
        nxt = x + w * f
        if self._df:
            # least squares by its normal equations: m (m + 1) / 2 dot products of the
            # history (an SVD of the n x m matrix costs far more on 1e7 unknowns)
            m = len(self._df)
            gram = np.empty((m, m))
            projection = np.empty(m)
            for i in range(m):
                projection[i] = ddot(self._df[i], f)
                for j in range(i + 1):
                    gram[i, j] = gram[j, i] = ddot(self._df[i], self._df[j])
            gamma = np.linalg.lstsq(gram, projection, rcond=ANDERSON_RCOND)[0]
            for g, dx, df in zip(gamma, self._dx, self._df, strict=True):
                nxt = daxpy(dx, nxt, a=-g)
                nxt = daxpy(df, nxt, a=-w * g)
        return nxt


class _SaddleSystem:
    """The coupled matrix ``[[A, G], [D, 0]]`` kept as its blocks: its products with a
    vector from theirs (an assembled copy would hold every entry a second time: about
    1 GiB on 4e6 voxels)."""

    def __init__(self, A, G, D, symmetric: bool | None = None, amg_matrix=None) -> None:
        self.A, self.G, self.D = A, G, D
        #: the momentum matrix the preconditioner is built from (a Newton step's: the
        #: Picard matrix, an M-matrix; QUICK's Jacobian has negative diagonal entries,
        #: on which smoothed aggregation's set-up fails)
        self.amg_matrix = A if amg_matrix is None else amg_matrix
        #: A is symmetric (True), not (False), or to be found out (None)
        self.symmetric = symmetric
        self.n_velocity = A.shape[0]
        self.size = A.shape[0] + D.shape[0]

    def matvec(self, x: np.ndarray) -> np.ndarray:
        u, p = x[:self.n_velocity], x[self.n_velocity:]
        return np.concatenate([self.A @ u + self.G @ p, self.D @ u])

    def relative_residual(self, x: np.ndarray, b: np.ndarray) -> float:
        return float(np.linalg.norm(self.matvec(x) - b) / np.linalg.norm(b))

    def assembled(self):
        return sp.bmat([[self.A, self.G], [self.D, None]], format="csc")


def right_preconditioned_gmres(matvec, precondition, residual: np.ndarray, target: float,
                               restart: int, max_iterations: int):
    """The correction ``z`` with ``|residual - K z| <= target`` by restarted GMRES on
    ``K M``, ``z = M y`` (``matvec``: K, ``precondition``: M); returns ``(z, iterations,
    met)``. Right-preconditioned, so the stopping test is on the true residual (checked
    again, recomputed, at the end of each cycle).

    Orthogonalisation by modified Gram-Schmidt as scipy's GMRES does it, but with BLAS's
    in-place ``daxpy``: scipy's ``w -= h * v`` makes a temporary vector for every basis
    vector at every step (on 1e6 voxels 10 of the 39 s in GMRES). Measured on 42 steps of
    2.8e6 unknowns: 3.0-3.2 s CPU in place against 4.2-7.0 s with the temporaries (and
    4.6-5.0 s for classical Gram-Schmidt done twice with numpy's matrix products)."""
    size = len(residual)
    correction = np.zeros(size)
    total = 0
    r = residual
    while True:
        beta = float(np.linalg.norm(r))
        if beta <= target:
            return correction, total, True
        if total >= max_iterations:
            return correction, total, False
        basis = np.empty((restart + 1, size))
        hessenberg = np.zeros((restart + 1, restart))
        cosines, sines = np.zeros(restart), np.zeros(restart)
        rhs = np.zeros(restart + 1)
        rhs[0] = beta
        basis[0] = r / beta
        steps = 0
        for j in range(restart):
            w = matvec(precondition(basis[j]))
            for k in range(j + 1):      # modified Gram-Schmidt, w updated in place
                hessenberg[k, j] = ddot(basis[k], w)
                w = daxpy(basis[k], w, a=-hessenberg[k, j])
            norm_w = float(np.linalg.norm(w))
            hessenberg[j + 1, j] = norm_w
            for k in range(j):          # the earlier rotations on the new column
                a, b = hessenberg[k, j], hessenberg[k + 1, j]
                hessenberg[k, j] = cosines[k] * a + sines[k] * b
                hessenberg[k + 1, j] = -sines[k] * a + cosines[k] * b
            a, b = hessenberg[j, j], hessenberg[j + 1, j]
            radius = math.hypot(a, b)
            cosines[j], sines[j] = (a / radius, b / radius) if radius > 0.0 else (1.0, 0.0)
            hessenberg[j, j], hessenberg[j + 1, j] = radius, 0.0
            rhs[j + 1] = -sines[j] * rhs[j]
            rhs[j] = cosines[j] * rhs[j]
            steps, total = j + 1, total + 1
            if abs(rhs[j + 1]) <= target or norm_w == 0.0 or total >= max_iterations:
                break
            basis[j + 1] = w / norm_w
        y = solve_triangular(hessenberg[:steps, :steps], rhs[:steps])
        correction += precondition(y @ basis[:steps])
        del basis
        r = residual - matvec(correction)


def _decades(residual: np.ndarray, target: float) -> float:
    """Decades from ``|residual|`` down to ``target`` (at least 0.1: a solve that starts
    at its target still counts as a little work)."""
    norm = float(np.linalg.norm(residual))
    return max(math.log10(norm / target), 0.1) if norm > 0.0 and target > 0.0 else 0.1


class _CoupledSolver:
    """Direct below DIRECT_LIMIT unknowns, else GMRES with the block preconditioner.

    The least-squares commutator's weight ``Q = diag(A)`` and the AMG hierarchies of the
    momentum matrix and of the pressure Laplacian ``L`` follow the momentum matrix: with
    convection (a Picard step) they are built from a step's ``A + C`` and kept for the
    next steps while GMRES converges with them within ``REUSE_GROWTH`` times the
    iterations of the solve they were built for (the commutator's middle ``A`` is always
    the step's own). Kept at the Stokes diagonal for good, the preconditioner degraded as
    the iterate moved away from Stokes flow, and GMRES did not converge within 2000
    iterations at a particle Reynolds number of 20 (8 voxels a diameter, the dense bed of
    ``benchmarks/gas_frozen_bed.py --resolution``), where the rebuilt one takes 20-25.
    Rebuilt at every step, the set-ups were 68 % of the CPU time of a Picard solve at a
    particle Reynolds number of 150 (``--pore-voxels 2e4 --navier-stokes --reynolds
    150``: 46 of 67 s).

    The convective momentum matrix gets smoothed aggregation in its nonsymmetric mode:
    on Natsui's bed of 1e5 voxels (``--pore-voxels 1e5 --natsui --navier-stokes``) its
    set-up took 1.4 s against AIR's 7.4 s and a GMRES iteration 35 ms against 90-110 ms,
    in as many iterations (5 and 23 to 1e-2 and 1e-6 of the residual, AIR 4 and 22); AIR
    had been 100 of the solve's 155 s, and on 1e6 voxels one AIR set-up took about 180 s.
    A fresh smoothed-aggregation V-cycle whose GMRES does not converge within
    ``SA_STALL_ITERATIONS`` is replaced by AIR for the rest of the solve."""

    def __init__(self) -> None:
        #: the momentum matrix's and the pressure Laplacian's V-cycles and Q^-1, as built
        #: for the last matrix they were built from
        self._hierarchy: tuple | None = None
        #: GMRES iterations per decade of residual reduction of the first solve with them
        self._fresh_rate = 0.0
        self.hierarchy_builds = 0
        self.phase_cpu_seconds = {"setup": 0.0, "krylov": 0.0}
        #: the convective momentum matrix's multigrid: ``sa`` (smoothed aggregation in
        #: its nonsymmetric mode) until a fresh one stalls, then ``air`` for good
        self.advection: Literal["sa", "air"] = "sa"

    def solve(self, system: _SaddleSystem, b: np.ndarray, guess: np.ndarray | None,
              tolerance: float = GMRES_TOLERANCE, max_iterations: int | None = None):
        """``x`` with ``|b - K x| <= tolerance |b|`` (direct: exact), from ``guess``.
        ``max_iterations`` caps the solve (a Newton step): hierarchies built afresh from
        the system's ``amg_matrix``, no rebuild within the solve and no change of
        multigrid, and :class:`LinearSolveError` with the last iterate where GMRES has
        not converged within the cap."""
        if system.size <= DIRECT_LIMIT:
            clock = time.process_time()
            x = spla.spsolve(system.assembled(), b)
            self.phase_cpu_seconds["setup"] += time.process_time() - clock
            return x, 0
        capped = max_iterations is not None
        with threadpool_limits(limits=1):
            reuse = (not capped and self._hierarchy is not None
                     and system.symmetric is None and not self._hierarchy[3])
            if not reuse:
                self._build(system)
            clock = time.process_time()
            x0 = np.zeros(system.size) if guess is None else guess
            target = tolerance * float(np.linalg.norm(b))
            r0 = b - system.matvec(x0)
            self.phase_cpu_seconds["krylov"] += time.process_time() - clock
            if capped:
                x, iterations, met = self._iterative(system, x0, r0, target,
                                                     max_iterations)
                if not met:
                    raise LinearSolveError(f"the capped solve did not converge within "
                                           f"{max_iterations} GMRES iterations", x,
                                           iterations)
                return x, iterations
            decades = _decades(r0, target)
            limit = int(REUSE_GROWTH * self._fresh_rate * decades) + 1 if reuse \
                else self._fresh_limit()
            x, iterations, met = self._iterative(system, x0, r0, target, limit)
            if not reuse:
                self._fresh_rate = iterations / decades
            while not met and (reuse or self._fresh_limit() < GMRES_MAX_ITERATIONS):
                if not reuse:
                    # a fresh smoothed-aggregation V-cycle stalled on this convective
                    # matrix: AIR from here on
                    self.advection = "air"
                # the kept (or stalled) hierarchies no longer do: build anew, go on from
                # where it stopped
                self._build(system)
                r = b - system.matvec(x)      # (GMRES's last true residual: one product)
                x, more, met = self._iterative(system, x, r, target, self._fresh_limit())
                iterations, reuse = iterations + more, False
                self._fresh_rate = more / _decades(r, target)
            if not met:
                raise LinearSolveError(f"the pore-flow solve did not converge ({iterations} "
                                       "GMRES iterations)")
            return x, iterations

    def _fresh_limit(self) -> int:
        """GMRES iterations a solve with freshly built hierarchies may take: a stalled
        smoothed-aggregation V-cycle of a convective matrix is given up sooner."""
        convective = self._hierarchy is not None and not self._hierarchy[3]
        return SA_STALL_ITERATIONS if convective and self.advection == "sa" \
            else GMRES_MAX_ITERATIONS

    def _build(self, system: _SaddleSystem) -> None:
        """The V-cycles of ``A`` and of ``L = -D Q^-1 G`` (``Q = diag(A)``)."""
        clock = time.process_time()
        A, G, D = system.amg_matrix, system.G, system.D
        sym = system.symmetric
        if sym is None:
            # (on 4e6 voxels the test makes four temporary matrices of A's size)
            sym = (abs(A - A.T) > 1e-12 * abs(A).max()).nnz == 0
        if sym:
            a_amg = csr_levels(smoothed_aggregation(A, "symmetric"))
        elif self.advection == "sa":
            a_amg = csr_levels(smoothed_aggregation(A, "nonsymmetric"))
        else:
            a_amg = advection_amg(A)
        inv_diag = 1.0 / A.diagonal()
        laplacian = (-(D @ sp.diags(inv_diag) @ G)).tocsr()
        laplacian = 0.5 * (laplacian + laplacian.T)
        l_amg = csr_levels(smoothed_aggregation(laplacian, "symmetric"))
        self._hierarchy = (a_amg.aspreconditioner(), l_amg.aspreconditioner(), inv_diag,
                           sym)
        self.hierarchy_builds += 1
        self.phase_cpu_seconds["setup"] += time.process_time() - clock

    def _iterative(self, system: _SaddleSystem, x0: np.ndarray, r0: np.ndarray,
                   target: float, max_iterations: int):
        A, G, D = system.A, system.G, system.D
        nu = A.shape[0]
        a_pre, l_pre, inv_diag, _ = self._hierarchy

        def commutator(p):
            # D Q^-1 A Q^-1 G p, with this step's A (Navier-Stokes: A + C), as four
            # products: the assembled product holds more entries than A (and costs 0.6 s
            # to form on 2.6e5 voxels against 4 ms a product)
            return D @ (inv_diag * (A @ (inv_diag * (G @ p))))

        def apply(r):
            xp = -(l_pre @ commutator(l_pre @ r[nu:]))
            xu = a_pre @ (r[:nu] - G @ xp)
            return np.concatenate([xu, xp])

        clock = time.process_time()
        # right preconditioning for the correction from the last iterate: GMRES then
        # minimises the true residual, so its stopping test is the one asked for (left
        # preconditioned from a near-converged Picard iterate, scipy's GMRES met its
        # preconditioned test but not the true one and stalled until maxiter)
        correction, iterations, met = right_preconditioned_gmres(
            system.matvec, apply, r0, target, GMRES_RESTART, max_iterations)
        self.phase_cpu_seconds["krylov"] += time.process_time() - clock
        return x0 + correction, iterations, met
