"""The gas grid: geometry, cells cut by walls, fields, output declaration, restart arrays."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from granflow.fields.grid import CellGrid
from granflow_walls.axisymmetric import CylinderWall
from granflow_walls.planes import PlaneWall


def test_geometry():
    g = CellGrid((0.0, -0.1, 0.0), (0.3, 0.1, 0.05), (3, 4, 1))
    np.testing.assert_allclose(g.spacing, [0.1, 0.05, 0.05])
    assert g.cell_volume == pytest.approx(0.1 * 0.05 * 0.05)
    np.testing.assert_allclose(g.centres(1), [-0.075, -0.025, 0.025, 0.075])


@pytest.mark.parametrize(("lower", "upper", "shape", "match"), [
    ((0, 0, 0), (1, 0, 1), (1, 1, 1), "upper.y 0.0 must be above lower.y 0.0"),
    ((0, 0, 0), (1, 1, 1), (1, 0, 1), "cells.y 0 must be >= 1"),
])
def test_bad_grids_are_refused(lower, upper, shape, match):
    with pytest.raises(ValueError, match=match):
        CellGrid(lower, upper, shape)


def test_a_plane_cuts_cells():
    """A floor at z = 0.015 in 10 mm cells from z = 0: the first layer is closed, the
    second half open (the plane falls on a sample boundary with 4 samples a cell)."""
    g = CellGrid((0.0, 0.0, 0.0), (0.02, 0.02, 0.04), (2, 2, 4))
    floor = PlaneWall(PlaneWall.Config(name="floor", material="m", point=(0, 0, 0.015),
                                       normal=(0, 0, 1)), Path("."))
    g.cut_by_walls([floor])
    np.testing.assert_array_equal(g.open_fraction[:, :, 0], 0.0)
    np.testing.assert_array_equal(g.open_fraction[:, :, 1], 0.5)
    np.testing.assert_array_equal(g.open_fraction[:, :, 2:], 1.0)


def test_a_cylinder_cuts_cells_by_its_area():
    """A cylinder of radius 0.05 on a 0.1-wide grid of 40 x 40 cells: the open volume is
    the disc's area times the height within 0.5 % (the staircase of 4 x 4 samples a cell)."""
    g = CellGrid((-0.05, -0.05, 0.0), (0.05, 0.05, 0.01), (40, 40, 1))
    wall = CylinderWall(CylinderWall.Config(name="c", material="m", axis_point=(0, 0, 0),
                                            axis=(0, 0, 1), radius=0.05), Path("."))
    g.cut_by_walls([wall])
    open_volume = g.open_fraction.sum() * g.cell_volume
    assert open_volume == pytest.approx(np.pi * 0.05**2 * 0.01, rel=5e-3)


def test_periodic_axis_must_span_the_period():
    g = CellGrid((0.0, 0.0, 0.0), (0.1, 0.06, 0.2), (5, 3, 10))
    g.check_periodic({"y": (0.0, 0.06)})
    assert g.periodic.tolist() == [False, True, False]
    with pytest.raises(ValueError, match="lower.x, upper.x: the grid spans .* periodic"):
        g.check_periodic({"x": (0.0, 0.12)})


def test_fields_output_and_restart_arrays():
    g = CellGrid((0, 0, 0), (1, 1, 1), (2, 3, 4))
    eps = g.register_field("void_fraction", 0, "1", "void fraction", default=1.0)
    u = g.register_field("gas_velocity", 3, "m s-1", "gas velocity")
    g.register_field("work", 0)  # no units: not written
    assert eps.shape == (2, 3, 4) and u.shape == (2, 3, 4, 3) and (eps == 1.0).all()
    assert g.register_field("void_fraction", 0, "1", "void fraction", default=1.0) is eps
    with pytest.raises(ValueError, match="registered already"):
        g.register_field("void_fraction", 3)
    decl = g.output_declaration("gas")
    names = {v.name: v for v in decl.variables}
    assert names["gas/gas_velocity"].dims == ("time", "cell_x", "cell_y", "cell_z",
                                              "component")
    assert names["gas/void_fraction"].units == "1"
    assert "gas/work" not in names
    assert {d.name: d.size for d in decl.dimensions} == {
        "gas/cell_x": 2, "gas/cell_y": 3, "gas/cell_z": 4, "gas/component": 3}
    u[...] = 7.0
    saved = {k: v.copy() for k, v in g.state_arrays().items()}
    u[...] = 0.0
    g.load_state_arrays(saved)
    assert (g["gas_velocity"] == 7.0).all()
    with pytest.raises(ValueError, match="no cell field 'work'"):
        g.load_state_arrays({k: v for k, v in saved.items() if k != "cell_work"})
