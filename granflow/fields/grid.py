"""A uniform Cartesian grid of cells holding Eulerian fields (the gas).

The grid spans a box ``[lower, upper]`` in ``shape`` cells. The walls cut it: each cell
knows the fraction of its volume inside every wall (``open_fraction``, from the walls'
signed distances at sample points in the cell), so a void fraction is taken over the part
of a cell the gas can be in and a cell wholly behind a wall holds no gas. Along a periodic
axis of the study the grid spans exactly the period, so its two end faces are the same
face (the mapping wraps positions, the solvers wrap neighbours).

Cell fields are registered by name, like per-particle fields
(:meth:`granflow.engine.state.ParticleState.register_field`): an array of shape
``(nx, ny, nz[, width])``. A field with ``units`` is written at every output frame in the
group the grid's owner names (``gas``), along the group's own dimensions ``cell_x``,
``cell_y``, ``cell_z`` (and ``component`` for vectors), with the cell centres as
coordinates; a field with ``checkpoint`` is saved in restart files and restored on resume.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from granflow.interfaces import OutputDeclaration, OutputDimension, OutputVariable

AXES = "xyz"


@dataclass(frozen=True)
class CellField:
    """A field of the grid: ``width`` columns per cell (0: a scalar)."""

    name: str
    width: int = 0
    units: str | None = None
    long_name: str = ""
    checkpoint: bool = True
    default: float = 0.0

    @property
    def shape_tail(self) -> tuple[int, ...]:
        return (self.width,) if self.width else ()


class CellGrid:
    """Cells of a box, the fields they hold and the fraction of each open to the gas."""

    def __init__(self, lower: Sequence[float], upper: Sequence[float],
                 shape: Sequence[int], periodic: Sequence[bool] = (False, False, False)):
        self.lower = np.asarray(lower, np.float64)
        self.upper = np.asarray(upper, np.float64)
        self.shape = tuple(int(s) for s in shape)
        if len(self.lower) != 3 or len(self.upper) != 3 or len(self.shape) != 3:
            raise ValueError("a grid needs three lower, upper and cell counts")
        for a in range(3):
            if not self.upper[a] > self.lower[a]:
                raise ValueError(f"upper.{AXES[a]} {float(self.upper[a])!r} must be above "
                                 f"lower.{AXES[a]} {float(self.lower[a])!r}")
            if self.shape[a] < 1:
                raise ValueError(f"cells.{AXES[a]} {self.shape[a]!r} must be >= 1")
        self.periodic = np.array([bool(p) for p in periodic])
        self.spacing = (self.upper - self.lower) / np.array(self.shape)
        self.cell_volume = float(np.prod(self.spacing))
        self.n_cells = int(np.prod(self.shape))
        #: fraction of each cell's volume inside every wall [1]
        self.open_fraction = np.ones(self.shape)
        self.fields: dict[str, CellField] = {}
        self.arrays: dict[str, np.ndarray] = {}

    # ---------------------------------------------------------------- geometry
    def centres(self, axis: int) -> np.ndarray:
        """Cell centres along ``axis`` [m]."""
        return self.lower[axis] + (np.arange(self.shape[axis]) + 0.5) * self.spacing[axis]

    def cut_by_walls(self, walls: Sequence[Any], samples: int = 4) -> None:
        """``open_fraction`` from the walls: the share of ``samples**3`` points on a
        regular lattice in each cell that lie inside every wall (signed distance >= 0).
        Walls that give no signed distance (open meshes) cut nothing."""
        offsets = (np.arange(samples) + 0.5) / samples
        grids = [self.lower[a] + (np.arange(self.shape[a])[:, None] + offsets[None, :]).ravel()
                 * self.spacing[a] for a in range(3)]
        x, y, z = np.meshgrid(*grids, indexing="ij")
        points = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
        inside = np.ones(len(points), bool)
        for wall in walls:
            d = wall.signed_distance(points)
            if d is not None:
                inside &= np.asarray(d) >= 0.0
        fine = inside.reshape(self.shape[0], samples, self.shape[1], samples,
                              self.shape[2], samples)
        self.open_fraction = fine.mean(axis=(1, 3, 5))

    def check_periodic(self, periodic: dict[str, tuple[float, float]] | None) -> None:
        """Along each periodic axis the grid must span exactly the period."""
        for axis, (lo, hi) in (periodic or {}).items():
            a = AXES.index(axis)
            if not (np.isclose(self.lower[a], lo, rtol=0, atol=1e-12 * (hi - lo))
                    and np.isclose(self.upper[a], hi, rtol=0, atol=1e-12 * (hi - lo))):
                raise ValueError(
                    f"lower.{axis}, upper.{axis}: the grid spans [{float(self.lower[a])}, "
                    f"{float(self.upper[a])}] but {axis} is periodic over [{lo}, {hi}]; along a "
                    f"periodic axis the grid must span exactly the period")
            self.periodic[a] = True

    # ---------------------------------------------------------------- fields
    def register_field(self, name: str, width: int = 0, units: str | None = None,
                       long_name: str = "", checkpoint: bool = True,
                       default: float = 0.0) -> np.ndarray:
        """Add a cell field (``(nx, ny, nz[, width])``); the same again returns it."""
        field = CellField(name, int(width), units, long_name, checkpoint, float(default))
        old = self.fields.get(name)
        if old is not None:
            if old != field:
                raise ValueError(f"cell field {name!r} is registered already as {old}")
            return self.arrays[name]
        if not name.isidentifier():
            raise ValueError(f"cell field name {name!r} must be an identifier")
        self.fields[name] = field
        self.arrays[name] = np.full((*self.shape, *field.shape_tail), field.default)
        return self.arrays[name]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.arrays[name]

    def flat(self, name: str) -> np.ndarray:
        """A field as (n_cells, width or 1), sharing its memory (for the kernels)."""
        a = self.arrays[name]
        return a.reshape(self.n_cells, -1)

    # ---------------------------------------------------------------- output
    def output_declaration(self, group: str) -> OutputDeclaration:
        """The group's dimensions, the cell centres, the open fraction and every field
        with units, per frame."""
        dims = [OutputDimension(f"{group}/cell_{c}", self.shape[a])
                for a, c in enumerate(AXES)]
        dims.append(OutputDimension(f"{group}/component", 3))
        cell_dims = ("cell_x", "cell_y", "cell_z")
        variables = [OutputVariable(f"{group}/cell_{c}", (f"cell_{c}",), "m",
                                    f"{c} of the cell centres") for c in AXES]
        variables.append(OutputVariable(f"{group}/open_fraction", cell_dims, "1",
                                        "fraction of each cell's volume inside the walls"))
        static = {f"{group}/cell_{c}": self.centres(a) for a, c in enumerate(AXES)}
        static[f"{group}/open_fraction"] = self.open_fraction
        for f in self.fields.values():
            if f.units is None:
                continue
            tail = ("component",) if f.width == 3 else ()
            if f.width not in (0, 3):
                raise ValueError(f"cell field {f.name!r}: only scalar and 3-vector fields "
                                 f"are written")
            variables.append(OutputVariable(f"{group}/{f.name}", ("time", *cell_dims, *tail),
                                            f.units, f.long_name or f.name))
        return OutputDeclaration(variables=variables, dimensions=dims, static=static)

    def frame_values(self, group: str) -> dict[str, np.ndarray]:
        return {f"{group}/{name}": self.arrays[name].copy()
                for name, f in self.fields.items() if f.units is not None}

    # ---------------------------------------------------------------- restart files
    def state_arrays(self) -> dict[str, np.ndarray]:
        return {f"cell_{name}": self.arrays[name] for name, f in self.fields.items()
                if f.checkpoint}

    def load_state_arrays(self, data: dict[str, np.ndarray]) -> None:
        for name, f in self.fields.items():
            if not f.checkpoint:
                continue
            key = f"cell_{name}"
            if key not in data:
                raise ValueError(f"the restart file has no cell field {name!r}")
            if data[key].shape != self.arrays[name].shape:
                raise ValueError(f"cell field {name!r} in the restart file has shape "
                                 f"{data[key].shape}, the grid {self.arrays[name].shape}")
            self.arrays[name][...] = data[key]
