"""Moved walls in pictures: the built-in walls record their rigid pose at every frame
when an operation moves them (plugins/granflow_walls/_common.py, RecordedPose), and the
readers put the walls there (granflow/viz/trajectory.py).

A plane is turned about z at omega while its rotation origin translates at v (a
``move_walls``): the recorded pose must be the closed form R = Rz(omega t),
translation = o + v t - R o (o: the configured origin). The walls move by one rounded
step per time step, so the pose carries the rounding of ~1000 compositions: 1e-12 for
O(1) values leaves room for that and catches any formula error (a wrong sign or order
is O(0.01) off).
"""

from __future__ import annotations

import base64
import math
from pathlib import Path

import meshio
import numpy as np
import yaml

from granflow.engine.simulation import Simulation
from granflow.io.study import load_study
from granflow.viz.trajectory import Trajectory
from granflow.viz.viewer import viewer_data
from granflow.viz.vtk_export import export_trajectory

OMEGA, V, ORIGIN = 2.0, [0.0, 0.05, 0.0], [0.3, 0.0, 0.0]


def rz(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def run_study(tmp_path: Path) -> tuple[Path, Simulation]:
    study = {
        "name": "turning-paddle", "seed": 1,
        "materials": {"glass": {"density": 2500.0, "youngs_modulus": 1.0e7,
                                "poissons_ratio": 0.25},
                      "steel": {"density": 7800.0, "youngs_modulus": 2.0e11,
                                "poissons_ratio": 0.3}},
        "interaction_defaults": {"restitution": 0.5, "friction": 0.3},
        "contact": {"type": "hertz_mindlin"},
        "particles": [{"type": "explicit", "material": "glass", "radius": 0.01,
                       "positions": [[0.0, 0.0, 0.01]]}],
        "walls": [{"type": "plane", "name": "floor", "material": "steel",
                   "point": [0.0, 0.0, 0.0], "normal": [0.0, 0.0, 1.0]},
                  {"type": "plane", "name": "paddle", "material": "steel",
                   "point": [0.3, 0.0, 0.0], "normal": [-1.0, 0.0, 0.0]}],
        "operations": [{"type": "move_walls", "walls": ["paddle"], "velocity": V,
                        "angular_velocity": OMEGA, "axis": [0.0, 0.0, 1.0],
                        "origin": ORIGIN}],
        "gravity": [0.0, 0.0, -9.81],
        "run": {"dt": 1.0e-4, "steps": 1000},
        "output": {"path": "paddle.nc", "every_steps": 250},
    }
    path = tmp_path / "paddle.yaml"
    path.write_text(yaml.safe_dump(study))
    sim = Simulation.from_study(load_study(path), output_path=tmp_path / "paddle.nc")
    sim.run()
    sim.close()
    return tmp_path / "paddle.nc", sim


def test_a_moved_wall_is_drawn_where_the_run_put_it(tmp_path: Path) -> None:
    out, sim = run_study(tmp_path)
    paddle = sim.walls[1]
    with Trajectory(out) as traj:
        assert traj.walls_move() and traj.moved_walls() == []  # the pose is recorded
        assert traj.wall_pose(0, 0) is None  # the floor does not move: nothing written
        o = np.array(ORIGIN)
        for t in traj.frames:
            time = traj.times[t]
            rotation, translation = traj.wall_pose(1, int(t))
            want = rz(OMEGA * time)
            np.testing.assert_allclose(rotation, want, atol=1e-12)
            np.testing.assert_allclose(translation, o + np.array(V) * time - want @ o,
                                       atol=1e-12)
        last = int(traj.frames[-1])
        moved = {s.name: s for s in traj.walls(last)}["paddle"]
        start = {s.name: s for s in traj.walls(0)}["paddle"]
        # the drawn patch lies in the plane where the run left it, facing the same way
        assert np.abs(paddle.signed_distance(moved.vertices)).max() < 1e-12
        assert np.abs(paddle.signed_distance(start.vertices)).max() > 1e-3  # it did move
        tri = moved.vertices[moved.triangles[0]]
        normal = np.cross(tri[1] - tri[0], tri[2] - tri[0])
        np.testing.assert_allclose(normal / np.linalg.norm(normal), paddle._normals[0],
                                   atol=1e-12)
    result = export_trajectory(out, tmp_path / "vtk")
    assert result.frames == 5
    first = meshio.read(tmp_path / "vtk" / "paddle_walls_00000.vtu")
    final = meshio.read(tmp_path / "vtk" / "paddle_walls_00004.vtu")
    cells = final.cells_dict["triangle"][final.cell_data["wall"][0] == 1]
    assert np.abs(paddle.signed_distance(final.points[np.unique(cells)])).max() < 1e-12
    floor = first.cells_dict["triangle"][first.cell_data["wall"][0] == 0]
    np.testing.assert_array_equal(first.points[np.unique(floor)],
                                  final.points[np.unique(floor)])
    # the viewer page: each frame carries the walls' vertices of that frame (float32)
    with Trajectory(out) as traj:
        data = viewer_data(traj)
    paddle_now = data["frames"][-1]["walls"][1]
    xyz = np.column_stack([np.frombuffer(base64.b64decode(paddle_now[c]), dtype="<f4")
                           for c in "xyz"])
    assert np.abs(paddle.signed_distance(xyz.astype(np.float64))).max() < 1e-6


def test_wall_moving_operations_are_registered_operations() -> None:
    """The operation types whose walls the pictures treat as moved are real operation
    types (one was misspelt 'servo', so a servo-moved wall was never listed)."""
    from granflow.plugin.registry import load_registry
    from granflow.viz.trajectory import WALL_MOVING_OPERATIONS

    names = {p.name for p in load_registry().all() if p.kind == "operation"}
    assert set(WALL_MOVING_OPERATIONS) <= names
