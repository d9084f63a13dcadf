"""Particles <-> grid: void fraction, gas values at the particles, the momentum sink.

Three mappings (``method``):

* ``centroid`` — a particle's whole volume goes to the cell holding its centre. Cheap,
  but a cell then jumps by a whole particle as one crosses a face: it needs cells at least
  ``CENTROID_MIN_CELLS`` (3) largest diameters wide;
* ``divided`` — each cell gets the part of the sphere inside it (from equal-volume sample
  points of the sphere, :func:`granflow.fields.mapping_kernels.unit_ball_points`: 600
  points; a sphere cut by one cell face is split to within 1.2 % of its volume,
  ``tests/kernel/fields/test_mapping.py``). A sphere meets at most 2 x 2 x 2
  cells, so cells must be at least one largest diameter wide, and at least
  ``MIN_CELL_PARTICLE_VOLUMES`` (3) largest particle volumes, below which a cell's void
  fraction means little;
* ``smoothed`` — ``divided``, then a diffusion of the deposited solid volume (and of the
  momentum sink) over the grid (Sun and Xiao 2015, Int. J. Multiphase Flow 72, 233): for
  cells only 1.5-3 diameters wide, as in Adema's slot. The diffusion runs in explicit
  steps of a conservative flux form (zero flux through walls, across non-periodic grid
  faces and into closed cells), equivalent on an open grid to a Gaussian kernel of standard
  deviation ``smoothing_length`` along each axis (the discrete walk's variance grows by
  exactly 2 dtau per step).

Gas values at a particle are the weighted mean of its cells, with the weights of its
deposit, and the fluid force's reaction is deposited with the same weights (and smoothed
with the same operator, which keeps sums): the gas loses what the particles receive, to
rounding (``tests/kernel/fields/test_mapping.py``).
"""

from __future__ import annotations

import math

import numpy as np

from granflow.fields import mapping_kernels as mk
from granflow.fields.grid import CellGrid

METHODS = ("centroid", "divided", "smoothed")
CENTROID_MIN_CELLS = 3.0
MIN_CELL_PARTICLE_VOLUMES = 3.0


class ParticleMapping:
    """The (cell, weight) lists of the particles on ``grid`` by ``method``."""

    def __init__(self, grid: CellGrid, method: str, smoothing_length: float = 0.0,
                 min_void_fraction: float = 0.05) -> None:
        if method not in METHODS:
            raise ValueError(f"mapping: {method!r} is not one of {', '.join(METHODS)}")
        self.grid = grid
        self.method = method
        self.smoothing_length = float(smoothing_length)
        self.min_void_fraction = float(min_void_fraction)
        self.unit_points = mk.unit_ball_points()
        self.sorted_coords, self.pair_counts = mk.sample_point_tables(self.unit_points)
        self.lower = np.ascontiguousarray(grid.lower)
        self.inv_h = np.ascontiguousarray(1.0 / grid.spacing)
        self.shape = np.array(grid.shape, np.int64)
        self.periodic = np.ascontiguousarray(grid.periodic)
        # cell numbers in 32 bits where they fit: half the memory the CFD step reads cold
        self._cell_dtype = np.int32 if grid.n_cells < 2**31 else np.int64
        self.cells = np.zeros((0, 1), self._cell_dtype)
        self.weights = np.zeros((0, 1))
        #: cells whose void fraction was raised to min_void_fraction at the last update
        self.clipped_cells = 0
        self._work: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._kappa: tuple[float, int, np.ndarray] | None = None  # (length, steps, kappa)
        self._no_kappa = np.zeros(3)

    # ---------------------------------------------------------------- checks
    def check_cell_size(self, max_diameter: float) -> None:
        """ValueError naming the mapping, the cell width and the diameter when the cells
        are too small for the method."""
        h = float(self.grid.spacing.min())
        volume_ratio = self.grid.cell_volume / (math.pi / 6.0 * max_diameter**3)
        if self.method == "centroid" and h < CENTROID_MIN_CELLS * max_diameter:
            raise ValueError(
                f"mapping: centroid needs cells at least {CENTROID_MIN_CELLS:g} particle "
                f"diameters wide, but the narrowest cell is {h:.4g} m for a largest "
                f"diameter of {max_diameter:.4g} m ({h / max_diameter:.3g} diameters); use "
                f"mapping: divided or smoothed, or fewer cells")
        if self.method != "centroid" and h < max_diameter:
            raise ValueError(
                f"mapping: {self.method} needs cells at least one particle diameter wide, "
                f"but the narrowest cell is {h:.4g} m for a largest diameter of "
                f"{max_diameter:.4g} m; use fewer cells")
        if self.method != "centroid" and volume_ratio < MIN_CELL_PARTICLE_VOLUMES:
            raise ValueError(
                f"mapping: a cell holds only {volume_ratio:.3g} volumes of the largest "
                f"particle (at least {MIN_CELL_PARTICLE_VOLUMES:g} are needed for a "
                f"meaningful void fraction); use fewer cells")
        if self.method == "smoothed" and not self.smoothing_length > 0.0:
            raise ValueError("smoothing_length: the smoothed mapping needs a smoothing "
                             "length > 0 [m] (e.g. 3 particle diameters)")

    # ---------------------------------------------------------------- weights
    def update(self, n: int, position: np.ndarray, radius: np.ndarray) -> None:
        """The cells and weights of the first ``n`` particles at these positions."""
        if self.method == "centroid":
            if self.cells.shape[0] < n or self.cells.shape[1] != 1:
                self.cells = np.zeros((max(n, 16), 1), self._cell_dtype)
                self.weights = np.ones((max(n, 16), 1))
            outside = mk.centroid_cells(n, position, self.lower, self.inv_h, self.shape,
                                        self.periodic, self.cells[:, 0])
            self.weights[:n, 0] = np.where(self.cells[:n, 0] >= 0, 1.0, 0.0)
        else:
            if self.cells.shape[0] < n or self.cells.shape[1] != mk.MAX_CELLS:
                self.cells = np.zeros((max(n, 16), mk.MAX_CELLS), self._cell_dtype)
                self.weights = np.zeros((max(n, 16), mk.MAX_CELLS))
            outside = mk.divided_cells(n, position, radius, self.unit_points, self.sorted_coords,
                                       self.pair_counts, self.lower,
                                       self.inv_h, self.shape, self.periodic, self.cells,
                                       self.weights)
        if outside:
            rows = np.flatnonzero(self.cells[:n, 0] < 0)
            k = int(rows[0])
            raise ValueError(
                f"gas grid: {outside} particle centre(s) lie outside the grid "
                f"[{self.grid.lower.tolist()}, {self.grid.upper.tolist()}], e.g. particle "
                f"{k} at {position[k].tolist()} with radius {radius[k]:.4g} m; the grid "
                f"must hold every particle")

    # ---------------------------------------------------------------- transfers
    def deposit(self, n: int, values: np.ndarray, out: np.ndarray) -> None:
        """Add particle values (n, w) to cells ``out`` (n_cells, w) with the weights,
        smoothed when the method is ``smoothed`` (one kernel call, work arrays kept)."""
        added, change, open_cell = self._work_arrays(out.shape[1])
        steps, kappa = self._smoothing()
        mk.deposit_smoothed(n, self.cells, self.weights, np.ascontiguousarray(values), added,
                            change, open_cell, self._open_fraction(), kappa, self.periodic,
                            steps, out)

    def gather(self, n: int, cell_values: np.ndarray) -> np.ndarray:
        """Cell values (n_cells, w) at the first ``n`` particles (n, w)."""
        out = np.empty((n, cell_values.shape[1]))  # the kernel sets every entry
        mk.gather(n, self.cells, self.weights, np.ascontiguousarray(cell_values), out)
        return out

    def void_fraction(self, n: int, radius: np.ndarray) -> np.ndarray:
        """The void fraction of every cell (nx, ny, nz): one minus the particles' volume
        in it over its open volume; cells closed by the walls read 1 (no gas, no solid).
        A cell packed beyond ``1 - min_void_fraction`` (possible with centroid mapping or
        overlapping spheres) is raised to ``min_void_fraction`` and counted in
        ``clipped_cells``. The deposit, its smoothing and the division are one kernel
        call (:func:`granflow.fields.mapping_kernels.mapped_void_fraction`)."""
        g = self.grid
        volume = (4.0 / 3.0 * math.pi) * radius[:n] ** 3
        added, change, open_cell = self._work_arrays(1)
        steps, kappa = self._smoothing()
        eps = np.empty(g.n_cells)  # a new array: callers keep it as the step's eps
        self.clipped_cells = int(mk.mapped_void_fraction(
            n, self.cells, self.weights, volume[:, None], added, change, open_cell,
            self._open_fraction(), kappa, self.periodic, steps, g.cell_volume,
            self.min_void_fraction, eps))
        return eps.reshape(g.shape)

    def _work_arrays(self, width: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The kernels' work arrays for ``width`` columns (nx, ny, nz, width) twice and
        the open cells (nx, ny, nz), made once per width and kept."""
        work = self._work.get(width)
        if work is None:
            shape = (*self.grid.shape, width)
            work = (np.zeros(shape), np.zeros(shape), np.zeros(self.grid.shape, np.bool_))
            self._work[width] = work
        return work

    def _smoothing(self) -> tuple[int, np.ndarray]:
        """(steps, kappa per axis) of the smoothing; no steps unless ``smoothed``."""
        if self.method != "smoothed":
            return 0, self._no_kappa
        if self._kappa is None or self._kappa[0] != self.smoothing_length:
            steps, dtau = self.smoothing_steps()
            kappa = np.ascontiguousarray(dtau / self.grid.spacing**2)
            self._kappa = (self.smoothing_length, steps, kappa)
        return self._kappa[1], self._kappa[2]

    def _open_fraction(self) -> np.ndarray:
        """The grid's open fraction as the kernels take it (read at every call: the walls
        may cut the grid after the mapping is made)."""
        return np.ascontiguousarray(self.grid.open_fraction, dtype=np.float64)

    # ---------------------------------------------------------------- smoothing
    def smoothing_steps(self) -> tuple[int, float]:
        """(steps, dtau): explicit diffusion steps whose variance adds up to
        smoothing_length^2 along each axis, each stable (dtau sum 2/h^2 <= 1/2)."""
        h = self.grid.spacing
        dtau_max = 0.5 / float((2.0 / h**2).sum())
        total = 0.5 * self.smoothing_length**2  # variance 2 tau
        steps = max(1, math.ceil(total / dtau_max))
        return steps, total / steps

    def smooth(self, values: np.ndarray) -> np.ndarray:
        """Diffuse cell values (n_cells, w), keeping their sum over the grid
        (:func:`granflow.fields.mapping_kernels.diffuse`)."""
        g = self.grid
        steps, dtau = self.smoothing_steps()
        f = np.ascontiguousarray(values.reshape(*g.shape, -1), dtype=np.float64).copy()
        kappa = np.ascontiguousarray(dtau / g.spacing**2)
        mk.diffuse(f, np.ascontiguousarray(g.open_fraction > 0.0), kappa,
                   np.ascontiguousarray(g.periodic), steps)
        return f.reshape(values.shape)
