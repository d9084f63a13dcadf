"""Steady gas flow through a porous bed: the volume-averaged Darcy-Forchheimer pressure
equation with Ergun's coefficients, on a cell grid.

**Model.** With ``u`` the superficial gas velocity [m/s] (volume flow per bed area) and
``p`` the pressure [Pa], steady flow through a bed at rest obeys

    div u = 0,      -grad p = (alpha mu + beta rho |u|) u                          (1)

with Ergun's coefficients (Ergun 1952, Chem. Eng. Prog. 48, 89) of the void fraction
``eps`` and the particle (Sauter) diameter ``d``:

    alpha = k_v (1 - eps)^2 / (eps^3 d^2)    [m^-2],   beta = k_i (1 - eps) / (eps^3 d)  [m^-1]

(``k_v = 150``, ``k_i = 1.75``; Macdonald et al. 1979 give 180 and 1.8 for smooth
particles). For a uniform bed of length ``L`` (1) is Ergun's equation,

    dp = L (alpha mu u + beta rho u^2).                                            (2)

Gas density ``rho`` [kg/m^3] and viscosity ``mu`` [Pa s] are constant (the pressure drop
is small against the pressure; otherwise (2) is applied per layer with the local density).

**Discretisation.** Cell-centred finite volumes on ``nx x ny x nz`` box cells. The flux
through the face between cells ``i`` and ``j`` (distance ``h`` along the face normal) is
``q = -(p_j - p_i) / (h R_f)`` with the face resistance ``R_f = mean(alpha) mu + mean(beta)
rho |u|_f`` (arithmetic means of the two cells' coefficients and ``|u|`` of the two cells'
velocity magnitudes): two half cells in series, so a layered bed in one dimension gives
(2) summed over its layers exactly. The flow goes along one axis (``axis``, to +):
superficial velocity ``u0`` through the inlet face (the low end), ``p = 0`` at the outlet
face (the high end, half a cell from the last centres), no flux through the side faces.
A cell whose void fraction is 0 (or that only such cells link to the outlet) takes no part.

**Nonlinearity.** ``|u|`` in ``R_f`` makes (1) nonlinear. The iteration is on the cell
speed field ``s``: the map ``G(s) = |u|`` of the pressure solved with ``R_f(s)`` (the cell
velocity is the mean of its two face fluxes per axis) has the solution as its fixed point.
The first step takes the inlet velocity everywhere; the next ones are Anderson-accelerated
(Walker and Ni 2011, SIAM J. Numer. Anal. 49, 1715: the combination of the last
``ANDERSON_DEPTH`` steps' speeds that makes ``G(s) - s`` least, mixed with ``w =
relaxation``, 0.7; with no history that is the relaxed Picard step ``s <- (1 - w) s + w
G(s)``, which alone took 13 steps on 10^6 cells at particle Reynolds number 100 and
swings between channels without the relaxation). Speeds are kept >= 0, and the history is
dropped when a step makes ``|G(s) - s|`` grow. It stops when the relative residual of the
nonlinear equations with the new ``s`` is below ``tolerance``. In one dimension with a
given inlet velocity the first solve is exact.

**Linear solves.** Each step solves a symmetric positive definite system (a Dirichlet
outlet): directly (SuperLU) below ``DIRECT_LIMIT`` cells, otherwise by conjugate
gradients (the loop of :mod:`granflow_gas.pressure_solver`) preconditioned with one
V-cycle of a smoothed-aggregation hierarchy built from pyamg's parts
(:func:`porous_hierarchy` says where it differs from pyamg's defaults and why), started
from the last step's pressure. The matrix's pattern, its values and each cell's speed for
the next step are numba passes (:mod:`granflow_gas.porous_kernels`). The solves are
inexact while the speeds are far from converged: each ends at ``FORCING`` times the last
nonlinear residual (at most ``LOOSEST_INNER``, at least ``FORCING`` times ``tolerance``),
so the early steps take a few CG iterations and only the last ones solve tightly. The
grid's index arrays and the matrix's sparsity pattern are built once per grid shape, a
step only fills the matrix's values; the hierarchy of the first matrix preconditions all
later ones (they differ by ``s``, and a moved bed by its coefficients), and a
:class:`PorousSolver` keeps it, and its last solution as the next start (speed and
pressure), for the next solve, so a frozen or slowly moving bed pays the set-up once and
few steps. It is rebuilt when CG needs more than ``REBUILD_FACTOR`` times the iterations
per decade of residual it took with a fresh one. Each result carries the wall and CPU
seconds of its phases (``phase_seconds``, ``phase_cpu_seconds``: ``coefficients``,
``assembly``, ``setup``, ``solve``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy import ndimage
from threadpoolctl import threadpool_limits

from .pore_amg import AMG_SEED
from .porous_kernels import (
    anderson_combination,
    cell_speeds,
    fill_matrix,
    seven_point_pattern,
)
from .pressure_solver import conjugate_gradients

#: below this many cells the linear systems are solved directly
DIRECT_LIMIT = 4_000
#: rebuild the AMG hierarchy when CG needs more than this many times the iterations per
#: decade of residual that it took with a fresh one
REBUILD_FACTOR = 3.0
#: an inexact CG solve ends at this fraction of the last nonlinear residual ...
FORCING = 0.1
#: ... but at most at this relative residual
LOOSEST_INNER = 1e-2
#: CG iterations before a solve is given up
MAX_CG_ITERATIONS = 500
#: Anderson acceleration: how many earlier steps the next speed combines
ANDERSON_DEPTH = 5
#: ... and the singular values of its normal equations' matrix below this fraction of
#: the largest that it drops (directions the history does not tell apart)
ANDERSON_RCOND = 1e-10
#: the AMG hierarchy: at most this many levels, the coarsest at most this many unknowns,
#: the prolongator's Jacobi weight over the spectral radius (pyamg's defaults)
AMG_MAX_LEVELS = 10
AMG_MAX_COARSE = 10
AMG_JACOBI_WEIGHT = 4.0 / 3.0
#: the void fraction at and below which a cell is solid (no flow through it)
SOLID_VOID_FRACTION = 1e-12

#: Ergun's constants: the viscous (150) and the inertial (1.75) one
ERGUN_VISCOUS = 150.0
ERGUN_INERTIAL = 1.75

PHASES = ("coefficients", "assembly", "setup", "solve")


class ImpermeableBedError(ValueError):
    """No open cells link the inlet to the outlet."""


def ergun_coefficients(void_fraction: np.ndarray, diameter: np.ndarray,
                       k_viscous: float = ERGUN_VISCOUS,
                       k_inertial: float = ERGUN_INERTIAL) -> tuple[np.ndarray, np.ndarray]:
    """Ergun's ``alpha`` [m^-2] and ``beta`` [m^-1] of (1); 0 where the cell holds no
    solid (void fraction 1), infinite where it holds no void."""
    eps = np.asarray(void_fraction, dtype=np.float64)
    d = np.asarray(diameter, dtype=np.float64)
    solid = 1.0 - eps
    with np.errstate(divide="ignore", invalid="ignore"):
        alpha = np.where(solid > 0, k_viscous * solid**2 / (eps**3 * d**2), 0.0)
        beta = np.where(solid > 0, k_inertial * solid / (eps**3 * d), 0.0)
    alpha = np.where(eps <= SOLID_VOID_FRACTION, np.inf, alpha)
    beta = np.where(eps <= SOLID_VOID_FRACTION, np.inf, beta)
    return alpha, beta


def ergun_pressure_drop(length: float, void_fraction: float, diameter: float,
                        velocity: float, density: float, viscosity: float,
                        k_viscous: float = ERGUN_VISCOUS,
                        k_inertial: float = ERGUN_INERTIAL) -> float:
    """Ergun's pressure drop (2) [Pa] over a uniform bed of ``length`` [m]."""
    alpha, beta = ergun_coefficients(np.array(void_fraction), np.array(diameter),
                                     k_viscous, k_inertial)
    return float(length * (alpha * viscosity * velocity + beta * density * velocity**2))


@dataclass
class PorousResult:
    """One steady solution on the grid (flow axis moved last: arrays ``(n_a, n_b, n_axis)``
    in the solver's order; :meth:`PorousSolver.solve` says how to read them)."""

    pressure: np.ndarray          # per cell [Pa]; NaN in cells taking no part
    velocity: np.ndarray          # (..., 3) cell superficial velocity [m/s], flow axis last
    pressure_drop: float          # mean inlet-face pressure minus outlet pressure [Pa]
    picard_iterations: int        # nonlinear (accelerated Picard) steps
    residual: float               # relative residual of the nonlinear equations
    mass_error: float             # max |net outflow of a cell| over the inlet flow [1]
    converged: bool
    linear_iterations: list[int] = field(default_factory=list)
    #: wall and CPU seconds per phase (``PHASES``)
    phase_seconds: dict[str, float] = field(default_factory=dict)
    phase_cpu_seconds: dict[str, float] = field(default_factory=dict)


class _PhaseClock:
    """Adds the wall and CPU time of ``with clock("phase"):`` blocks per phase."""

    def __init__(self) -> None:
        self.wall = dict.fromkeys(PHASES, 0.0)
        self.cpu = dict.fromkeys(PHASES, 0.0)
        self._phase = ""

    def __call__(self, phase: str) -> _PhaseClock:
        self._phase = phase
        return self

    def __enter__(self) -> None:
        self._t0 = (time.perf_counter(), time.process_time())

    def __exit__(self, *exc) -> None:
        self.wall[self._phase] += time.perf_counter() - self._t0[0]
        self.cpu[self._phase] += time.process_time() - self._t0[1]


@dataclass
class _GridPattern:
    """What depends on the grid's shape only: per axis the slices of the low and the
    high cell of each interior face, and the 7-point matrix's CSR pattern
    (:func:`~granflow_gas.porous_kernels.seven_point_pattern`)."""

    shape: tuple[int, int, int]
    lo: list[tuple[slice, ...]]
    hi: list[tuple[slice, ...]]
    indices: np.ndarray
    indptr: np.ndarray

    @classmethod
    def build(cls, shape: tuple[int, int, int]) -> _GridPattern:
        lo_sl, hi_sl = [], []
        for ax in range(3):
            lo_sl.append(tuple(slice(0, -1) if a == ax else slice(None) for a in range(3)))
            hi_sl.append(tuple(slice(1, None) if a == ax else slice(None) for a in range(3)))
        indptr, indices = seven_point_pattern(*shape)
        return cls(shape, lo_sl, hi_sl, indices, indptr)


@dataclass
class _Bed:
    """One bed's fixed part of the equations (flow axis last): which cells take part,
    the face coefficients of ``R_f = a_f + b_f (s_lo + s_hi)`` per axis, the outlet's and
    the inlet's cells."""

    active: np.ndarray            # (shape) bool
    both: list[np.ndarray]        # per axis, flat: both cells of the face take part
    face_a: list[np.ndarray]      # per axis, flat: mean(alpha) mu [Pa s m^-2]
    face_b: list[np.ndarray]      # per axis, flat: mean(beta) rho / 2 [kg m^-4]
    alpha_mu: np.ndarray          # alpha mu per cell (0 where not active)
    beta_rho: np.ndarray          # beta rho per cell (0 where not active)
    inlet_open: np.ndarray        # (n_a, n_b) bool: the active inlet cells
    outlet_open: np.ndarray       # (n_a, n_b) bool: the active outlet cells
    inlet_face_velocity: float    # through the open inlet cells [m/s]
    # the same, flat (C order), for the kernels
    active_flat: np.ndarray = field(init=False)
    alpha_mu_flat: np.ndarray = field(init=False)
    beta_rho_flat: np.ndarray = field(init=False)
    inlet_open_flat: np.ndarray = field(init=False)
    outlet_open_flat: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.active_flat = np.ascontiguousarray(self.active).reshape(-1)
        self.alpha_mu_flat = np.ascontiguousarray(self.alpha_mu).reshape(-1)
        self.beta_rho_flat = np.ascontiguousarray(self.beta_rho).reshape(-1)
        self.inlet_open_flat = np.ascontiguousarray(self.inlet_open).reshape(-1)
        self.outlet_open_flat = np.ascontiguousarray(self.outlet_open).reshape(-1)


class PorousSolver:
    """Solves (1) on one grid; keeps the AMG hierarchy between solves (see the module
    docstring). ``spacing``: cell sides (hx, hy, hz) [m]; ``axis``: 0, 1 or 2 (flow to +)."""

    def __init__(self, spacing, axis: int = 2, tolerance: float = 1e-8,
                 max_iterations: int = 100, relaxation: float = 0.7) -> None:
        if axis not in (0, 1, 2):
            raise ValueError(f"axis must be 0, 1 or 2, got {axis!r}")
        self.axis = axis
        order = [a for a in range(3) if a != axis] + [axis]
        self.order = order
        self.h = np.asarray(spacing, dtype=np.float64)[order]
        h = self.h
        self.area = np.array([h[1] * h[2], h[0] * h[2], h[0] * h[1]])
        self.tolerance = tolerance
        self.max_iterations = max_iterations
        self.relaxation = relaxation
        self._pattern: _GridPattern | None = None
        self._values: np.ndarray | None = None
        self._hierarchy = None
        self._hierarchy_size = -1
        self._fresh_per_decade: float | None = None
        self.hierarchy_builds = 0
        self._last: tuple[np.ndarray, np.ndarray] | None = None

    # ------------------------------------------------------------------ the solve

    def solve(self, void_fraction: np.ndarray, diameter: np.ndarray, velocity: float,
              density: float, viscosity: float, k_viscous: float = ERGUN_VISCOUS,
              k_inertial: float = ERGUN_INERTIAL) -> PorousResult:
        """Steady flow with superficial inlet velocity ``velocity`` [m/s] through cells
        of ``void_fraction`` and particle diameter ``diameter`` [m] (arrays (nx, ny, nz)
        in x, y, z order). The result's arrays are in x, y, z order again (``velocity``
        components x, y, z)."""
        clock = _PhaseClock()
        with clock("coefficients"):
            eps = np.transpose(np.asarray(void_fraction, dtype=np.float64), self.order)
            d = np.transpose(np.asarray(diameter, dtype=np.float64), self.order)
            shape = eps.shape
            if self._pattern is None or self._pattern.shape != shape:
                self._pattern = _GridPattern.build(shape)
            bed = self._bed(eps, d, velocity, density, viscosity, k_viscous, k_inertial)
        n = eps.size
        rhs = np.zeros(shape)
        rhs[:, :, 0][bed.inlet_open] = bed.inlet_face_velocity * self.area[2]
        rhs = rhs.ravel()
        rhs_norm = float(np.linalg.norm(rhs))

        speed = np.full(n, float(velocity))     # the first step: the inlet's everywhere
        p = np.zeros(n)
        if self._last is not None and self._last[0].shape == (n,):
            # the last solution of this solver (a bed that moved a little) starts the next
            speed, p = self._last[0].copy(), self._last[1].copy()
        speed[~bed.active.ravel()] = 0.0
        history_s: list[np.ndarray] = []
        history_f: list[np.ndarray] = []
        # row i: history_f[i] @ history_f[j] for j <= i, each product computed once
        history_gram: list[list[float]] = []
        last_s = last_f = None
        last_f_norm = math.inf
        linear_iterations: list[int] = []
        with clock("assembly"):
            A, g = self._matrix(bed, speed)
            excess = A @ p - rhs
            residual = float(np.linalg.norm(excess)) / rhs_norm
        converged = False
        it = 0
        while it < self.max_iterations:
            it += 1
            inner = min(LOOSEST_INNER, max(FORCING * residual, FORCING * self.tolerance))
            # CG's first residual rhs - A p is the step's nonlinear one, -excess (exactly)
            p, lin_it = self._linear_solve(A, rhs, p, inner, clock, -excess)
            linear_iterations.append(lin_it)
            with clock("assembly"):
                new_speed = self._speeds(p, bed, g, speed)
                f = new_speed - speed
                f_norm = float(np.linalg.norm(f))
                if f_norm > last_f_norm:        # a step that made things worse
                    history_s.clear()
                    history_f.clear()
                    history_gram.clear()
                elif last_f is not None:
                    history_s.append(speed - last_s)
                    history_f.append(f - last_f)
                    history_gram.append([history_f[-1] @ old for old in history_f])
                    if len(history_s) > ANDERSON_DEPTH:
                        history_s.pop(0)
                        history_f.pop(0)
                        history_gram.pop(0)
                        for row in history_gram:
                            row.pop(0)
                last_s, last_f, last_f_norm = speed, f, f_norm
                speed = self._anderson(speed, f, history_s, history_f, history_gram)
                A, g = self._matrix(bed, speed)
                excess = A @ p - rhs
                residual = float(np.linalg.norm(excess)) / rhs_norm
            if residual < self.tolerance:
                converged = True
                break
        self._last = (speed.copy(), p.copy())
        with clock("assembly"):
            result = self._result(p, speed, bed, g, velocity, it, residual, converged,
                                  linear_iterations)
        result.phase_seconds = clock.wall
        result.phase_cpu_seconds = clock.cpu
        return result

    def _anderson(self, speed, f, history_s, history_f, history_gram):
        """The next speed field: ``s + w f`` corrected by the history's least-squares
        combination (Walker and Ni's form of Anderson mixing), kept >= 0."""
        w = self.relaxation
        step = w * f
        if history_f:
            # least squares min |f - dF gamma| by its normal equations: a few dot products
            # of the history (an SVD of the n x m matrix cost 7 times more at 1e6 cells),
            # its Gram matrix kept from step to step (one new row a step); nearly
            # dependent directions are cut by ANDERSON_RCOND
            m = len(history_f)
            gram = np.empty((m, m))
            projection = np.empty(m)
            for i in range(m):
                projection[i] = history_f[i] @ f
                for j in range(i + 1):
                    gram[i, j] = gram[j, i] = history_gram[i][j]
            gamma = np.linalg.lstsq(gram, projection, rcond=ANDERSON_RCOND)[0]
            out = np.empty_like(speed)
            anderson_combination(speed, f, w, gamma, tuple(history_s), tuple(history_f), out)
            return out
        return np.maximum(speed + step, 0.0)

    # ------------------------------------------------------------------ pieces

    def _bed(self, eps, d, velocity, density, viscosity, k_viscous, k_inertial) -> _Bed:
        alpha, beta = ergun_coefficients(eps, d, k_viscous, k_inertial)
        open_cells = np.isfinite(alpha)
        # only cells linked to the outlet through open cells carry flow
        labels, _ = ndimage.label(open_cells)
        outlet_labels = np.unique(labels[:, :, -1][labels[:, :, -1] > 0])
        active = np.isin(labels, outlet_labels) & open_cells
        inlet_open = active[:, :, 0]
        if not inlet_open.any():
            raise ImpermeableBedError("the bed is impermeable: no open cells link the inlet "
                                      "to the outlet")
        alpha_mu = np.where(active, alpha, 0.0) * viscosity
        beta_rho = np.where(active, beta, 0.0) * density
        pat = self._pattern
        both = [active[lo] & active[hi] for lo, hi in zip(pat.lo, pat.hi, strict=True)]
        face_a = [0.5 * (alpha_mu[lo] + alpha_mu[hi]) for lo, hi in zip(pat.lo, pat.hi,
                                                                         strict=True)]
        face_b = [0.25 * (beta_rho[lo] + beta_rho[hi]) for lo, hi in zip(pat.lo, pat.hi,
                                                                          strict=True)]
        both = [np.ascontiguousarray(b.ravel()) for b in both]
        face_a = [np.ascontiguousarray(a.ravel()) for a in face_a]
        face_b = [np.ascontiguousarray(b.ravel()) for b in face_b]
        return _Bed(active, both, face_a, face_b, alpha_mu, beta_rho, inlet_open,
                    active[:, :, -1].copy(),
                    float(velocity * inlet_open.size / inlet_open.sum()))

    def _outlet_conductance(self, bed: _Bed, speed: np.ndarray) -> np.ndarray:
        """area / (h/2 R) of each outlet cell's outlet face (0 where it takes no part)."""
        s = speed.reshape(bed.active.shape)[:, :, -1]
        r = bed.alpha_mu[:, :, -1] + bed.beta_rho[:, :, -1] * s
        with np.errstate(divide="ignore"):
            return np.where(bed.outlet_open, self.area[2] / (0.5 * self.h[2] * r), 0.0)

    def _matrix(self, bed: _Bed, speed: np.ndarray):
        """The system's matrix with the face resistances of ``speed``, filled into the
        grid's fixed pattern (one matrix a grid, its values overwritten), and the faces'
        conductances per axis (flat)."""
        pat = self._pattern
        n = speed.size
        if self._values is None or self._values.shape[0] != pat.indices.size:
            self._values = np.empty(pat.indices.size)
        g = [np.empty(a.size) for a in bed.face_a]
        fill_matrix(bed.face_a[0], bed.face_b[0], bed.both[0], bed.face_a[1], bed.face_b[1],
                    bed.both[1], bed.face_a[2], bed.face_b[2], bed.both[2], speed,
                    self.area / self.h, float(self.area[2]), float(0.5 * self.h[2]),
                    bed.alpha_mu_flat, bed.beta_rho_flat, bed.outlet_open_flat,
                    bed.active_flat, *pat.shape, self._values, *g)
        A = sp.csr_matrix((self._values, pat.indices, pat.indptr), shape=(n, n))
        return A, g

    def _speeds(self, p, bed: _Bed, g, speed) -> np.ndarray:
        """Each cell's speed ``|u|`` of :meth:`_cell_velocity` (one numba pass)."""
        out = np.empty(p.size)
        cell_speeds(p, g[0], g[1], g[2], self.area, float(0.5 * self.h[2]),
                    bed.alpha_mu_flat, bed.beta_rho_flat, speed, bed.outlet_open_flat,
                    bed.inlet_open_flat, bed.inlet_face_velocity, bed.active_flat,
                    *bed.active.shape, out)
        return out

    def _fluxes(self, p, bed: _Bed, g):
        """Per axis, the volume flow [m^3/s] through each interior face, low to high
        (arrays of the axis's face shape)."""
        pc = p.reshape(bed.active.shape)
        return [gf.reshape(pc[lo].shape) * (pc[lo] - pc[hi])
                for gf, lo, hi in zip(g, self._pattern.lo, self._pattern.hi, strict=True)]

    def _cell_velocity(self, p, bed: _Bed, g, speed):
        """Cell superficial velocity (n, 3): per axis the mean of its two face fluxes over
        the face area (inlet, outlet and side faces included)."""
        shape = bed.active.shape
        u = np.zeros(shape + (3,))
        for ax, q in enumerate(self._fluxes(p, bed, g)):
            half = 0.5 * q / self.area[ax]
            u[self._pattern.lo[ax] + (ax,)] += half
            u[self._pattern.hi[ax] + (ax,)] += half
        outlet_flux = self._outlet_conductance(bed, speed) * p.reshape(shape)[:, :, -1]
        u[:, :, -1, 2] += 0.5 * outlet_flux / self.area[2]
        u[:, :, 0, 2] += np.where(bed.inlet_open, 0.5 * bed.inlet_face_velocity, 0.0)
        u[~bed.active] = 0.0
        return u.reshape(-1, 3)

    def _result(self, p, speed, bed: _Bed, g, velocity, iterations, residual, converged,
                linear_iterations) -> PorousResult:
        """The reported state: fluxes with the final speed (``g`` is of it), each cell's
        net outflow, the inlet face pressure."""
        shape = bed.active.shape
        area, h = self.area, self.h
        net = np.zeros(shape)
        for ax, q in enumerate(self._fluxes(p, bed, g)):
            net[self._pattern.lo[ax]] += q
            net[self._pattern.hi[ax]] -= q
        pc = p.reshape(shape)
        net[:, :, -1] += self._outlet_conductance(bed, speed) * pc[:, :, -1]
        net[:, :, 0] -= np.where(bed.inlet_open, bed.inlet_face_velocity * area[2], 0.0)
        q_in = velocity * bed.inlet_open.size * area[2]
        mass_error = float(np.abs(net[bed.active]).max() / q_in)
        # inlet face pressure: the first cells' pressure plus the half-cell drop below them
        s_in = speed.reshape(shape)[:, :, 0][bed.inlet_open]
        r_in = bed.alpha_mu[:, :, 0][bed.inlet_open] + bed.beta_rho[:, :, 0][bed.inlet_open] \
            * s_in
        p_face = pc[:, :, 0][bed.inlet_open] + 0.5 * h[2] * r_in * bed.inlet_face_velocity
        pressure = np.where(bed.active, pc, np.nan)
        cell_u = self._cell_velocity(p, bed, g, speed).reshape(shape + (3,))
        back = np.argsort(self.order)
        return PorousResult(
            pressure=np.transpose(pressure, back),
            velocity=np.transpose(cell_u[..., back], tuple(back) + (3,)),
            pressure_drop=float(p_face.mean()), picard_iterations=iterations,
            residual=residual, mass_error=mass_error, converged=converged,
            linear_iterations=linear_iterations)

    # ------------------------------------------------------------------ linear solves

    def _linear_solve(self, A, b, guess, rtol: float, clock: _PhaseClock,
                      start_residual: np.ndarray | None = None):
        """``A x = b`` to ``rtol |b|`` from ``guess`` (whose residual ``b - A guess`` is
        ``start_residual`` where given): (x, CG iterations)."""
        if A.shape[0] <= DIRECT_LIMIT:
            with clock("solve"):
                return spla.spsolve(A.tocsc(), b), 0
        with threadpool_limits(limits=1):
            if self._hierarchy is None or self._hierarchy_size != A.shape[0]:
                with clock("setup"):
                    self._build(A)
            with clock("solve"):
                x, its, per_decade, ok = self._cg(A, b, guess, rtol, start_residual)
            if ok and not self._fresh_per_decade:  # the first measurable solve since a build
                self._fresh_per_decade = per_decade
            elif not ok or per_decade > REBUILD_FACTOR * self._fresh_per_decade:
                # the kept hierarchy no longer fits the coefficients: a fresh one
                with clock("setup"):
                    self._build(A)
                with clock("solve"):
                    x, more, per_decade, ok = self._cg(A, b, x, rtol)
                its += more
                self._fresh_per_decade = per_decade
            if not ok:
                raise RuntimeError(f"the pressure solve did not converge in "
                                   f"{MAX_CG_ITERATIONS} CG iterations")
        return x, its

    def _cg(self, A, b, guess, rtol: float, start_residual: np.ndarray | None = None):
        """CG with the kept hierarchy from ``guess`` to ``rtol |b|``: (x, iterations,
        iterations per decade of residual reduction, converged)."""
        norms: list[float] = []
        levels, coarse = self._hierarchy.levels, self._hierarchy.coarse_solver
        x, ok, its = conjugate_gradients(A, b, guess, lambda r: v_cycle(levels, coarse, r),
                                         rtol * float(np.linalg.norm(b)),
                                         MAX_CG_ITERATIONS, norms, start_residual)
        r0, r1 = norms
        decades = math.log10(r0 / r1) if r0 > 0 and r1 > 0 else 0.0
        # 0: too little reduction to measure (a start already close to the answer)
        per_decade = its / decades if decades > 0.5 else 0.0
        return x, its, per_decade, ok

    def _build(self, A):
        matrix = A.copy()
        matrix.eliminate_zeros()
        self._hierarchy = porous_hierarchy(matrix)
        self._hierarchy_size = A.shape[0]
        self._fresh_per_decade = None
        self.hierarchy_builds += 1


def v_cycle(levels, coarse_solver, b: np.ndarray) -> np.ndarray:
    """One V-cycle of a pyamg hierarchy (its ``levels`` and ``coarse_solver``) from
    ``x = 0``: the preconditioner's ``M^-1 b``. It is what pyamg's ``aspreconditioner``
    does, less the norms of the residual before and after the cycle that its ``solve``
    computes (two products with the finest matrix, a quarter of a cycle)."""
    if len(levels) == 1:
        return coarse_solver(levels[0].A, b)
    x = np.zeros_like(b)
    _cycle(levels, coarse_solver, 0, x, b)
    return x


def _cycle(levels, coarse_solver, lvl: int, x: np.ndarray, b: np.ndarray) -> None:
    level = levels[lvl]
    level.presmoother(level.A, x, b)
    coarse_b = level.R @ (b - level.A @ x)
    if lvl == len(levels) - 2:
        coarse_x = coarse_solver(levels[-1].A, coarse_b)
    else:
        coarse_x = np.zeros_like(coarse_b)
        _cycle(levels, coarse_solver, lvl + 1, coarse_x, coarse_b)
    x += level.P @ coarse_x
    level.postsmoother(level.A, x, b)


def porous_hierarchy(matrix: sp.csr_matrix):
    """The smoothed-aggregation hierarchy (Vanek, Mandel and Brezina 1996) that
    preconditions CG, built here from pyamg's parts with pyamg's default choices
    (symmetric strength with threshold 0, standard aggregation, the constant as the
    near-null space, the tentative prolongator smoothed by one Jacobi step weighted
    ``4/3 / rho(D^-1 A)``, Galerkin coarse operators ``P^T A P`` down to 10 unknowns, a
    pseudo-inverse on the coarsest), except where that was measured to cost without
    helping, on the first matrix of 10^6 cells (``benchmarks/gas_frozen_bed.py
    --porous-cells 1e6 --porous-random-field``):

    * ``rho(D^-1 A)`` of the finest matrix is its Gershgorin bound (the largest row sum
      of ``|A| / a_ii``: 2 for this weakly diagonally dominant M-matrix, where pyamg's
      Arnoldi estimate gave 1.994; a bound, so the Jacobi step stays a smoother), the
      coarser ones pyamg's estimate (there the bound is loose: 2.12 against 1.31);
    * no candidate improvement (the constant is the near-null space of a pressure
      Laplacian as it is);
    * all operators CSR (pyamg keeps the coarse ones as BSR with 1 x 1 blocks, whose
      Gauss-Seidel sweeps and products are about twice as slow);
    * one forward Gauss-Seidel sweep before the coarse correction and one backward after
      (a symmetric V-cycle, as CG needs), where pyamg sweeps both ways twice: 18 CG
      iterations to 1e-8 instead of 14, at half the smoothing.

    Set-up 1.9 s against 2.8-4.7 s for pyamg's with the same choices, 18 CG iterations
    either way (CPU seconds, loaded 2-core machine). Reproducible: numpy's global
    generator, which pyamg's estimate draws its start vector from, is seeded meanwhile
    (as :mod:`granflow_gas.pore_amg` explains)."""
    from pyamg.aggregation.aggregate import standard_aggregation
    from pyamg.aggregation.tentative import fit_candidates
    from pyamg.multilevel import MultilevelSolver
    from pyamg.relaxation.smoothing import change_smoothers
    from pyamg.strength import symmetric_strength_of_connection
    from pyamg.util.linalg import approximate_spectral_radius

    levels = []
    A = sp.csr_matrix(matrix)
    candidates = np.ones((A.shape[0], 1))
    # the legacy global generator on purpose: pyamg's estimate draws from it
    saved = np.random.get_state()  # noqa: NPY002
    try:
        np.random.seed(AMG_SEED)  # noqa: NPY002
        while len(levels) < AMG_MAX_LEVELS - 1 and A.shape[0] > AMG_MAX_COARSE:
            strength = symmetric_strength_of_connection(A, theta=0.0)
            aggregates, _ = standard_aggregation(strength)
            if aggregates.shape[1] in (0, A.shape[0]):   # nothing left to coarsen
                break
            tentative, candidates = fit_candidates(aggregates, candidates)
            jacobi = sp.diags(1.0 / A.diagonal()) @ A
            radius = (float(abs(jacobi).sum(axis=1).max()) if not levels
                      else approximate_spectral_radius(jacobi))
            tentative = sp.csr_matrix(tentative)
            P = sp.csr_matrix(tentative - (AMG_JACOBI_WEIGHT / radius) * (jacobi @ tentative))
            level = MultilevelSolver.Level()
            level.A, level.P, level.R = A, P, sp.csr_matrix(P.T)
            levels.append(level)
            A = sp.csr_matrix(level.R @ A @ P)
    finally:
        np.random.set_state(saved)  # noqa: NPY002
    coarsest = MultilevelSolver.Level()
    coarsest.A = A
    levels.append(coarsest)
    hierarchy = MultilevelSolver(levels, coarse_solver="pinv")
    change_smoothers(hierarchy, ("gauss_seidel", {"sweep": "forward"}),
                     ("gauss_seidel", {"sweep": "backward"}))
    return hierarchy
