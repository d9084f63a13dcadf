"""granflow export vtk (granflow/viz/vtk_export.py): the files are read back with meshio,
the library that wrote them, and compared with the trajectory's values (exactly: the
.vtu files hold float64 / int arrays) and the walls' analytic areas (1e-12 relative)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import meshio
import numpy as np
import pytest
import yaml
from typer.testing import CliRunner
from viz_helpers import SMALL, TIMES

from granflow.cli import app
from granflow.viz.vtk_export import export_trajectory

ROOT = Path(__file__).resolve().parents[2]


def cli(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def triangle_area(mesh: meshio.Mesh) -> np.ndarray:
    t = mesh.points[mesh.cells_dict["triangle"]]
    return 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1)


def read_pvd(path: Path) -> list[tuple[float, int, str]]:
    root = ET.parse(path).getroot()
    assert root.get("type") == "Collection"
    return [(float(d.get("timestep")), int(d.get("part")), d.get("file"))
            for d in root.iter("DataSet")]


def test_frames_and_walls_read_back(tmp_path: Path, small_trajectory: Path) -> None:
    result = export_trajectory(small_trajectory, tmp_path / "vtk")
    assert result.frames == 3
    entries = read_pvd(result.pvd)
    assert [e[0] for e in entries if e[1] == 0] == TIMES
    assert {e[2] for e in entries if e[1] == 1} == {"small_walls.vtu"}
    for k, t in enumerate(TIMES):
        mesh = meshio.read(tmp_path / "vtk" / f"small_particles_{k:05d}.vtu")
        ids = [i for i, p in SMALL.items() if p[2][k] is not None]
        np.testing.assert_array_equal(mesh.point_data["id"], ids)
        np.testing.assert_array_equal(mesh.points, [SMALL[i][2][k] for i in ids])
        np.testing.assert_array_equal(mesh.point_data["radius"], [SMALL[i][1] for i in ids])
        np.testing.assert_array_equal(mesh.point_data["material"], [SMALL[i][0] for i in ids])
        np.testing.assert_array_equal(mesh.point_data["velocity"], [SMALL[i][3] for i in ids])
        assert mesh.point_data["angular_velocity"].shape == (len(ids), 3)
        np.testing.assert_array_equal(mesh.point_data["layer"], [int(i == 4) for i in ids])
        assert mesh.cells_dict["vertex"].shape == (len(ids), 1)
        assert t == TIMES[k]
    walls = meshio.read(tmp_path / "vtk" / "small_walls.vtu")
    wall = walls.cell_data["wall"][0]
    area = triangle_area(walls)
    # box 0.1 x 0.1 x 0.2 open at the top: 0.01 + 4 * 0.02; all cells steel (1)
    assert area[wall == 0].sum() == pytest.approx(0.09, rel=1e-12)
    assert (walls.cell_data["material"][0] == 1).all()
    # the floor: a square patch in z = 0 as wide as the domain's diagonal
    floor = walls.points[walls.cells_dict["triangle"][wall == 1]]
    assert np.abs(floor[..., 2]).max() == 0.0
    assert area[wall == 1].sum() > 0.2 * 0.2


def test_every_keeps_the_last_frame_and_refuses_zero(tmp_path: Path,
                                                     small_trajectory: Path) -> None:
    result = export_trajectory(small_trajectory, tmp_path / "vtk", every=2)
    assert [e[0] for e in read_pvd(result.pvd) if e[1] == 0] == [0.0, 0.2]
    out = cli("export", "vtk", small_trajectory, "--every", "0", "-o", tmp_path / "x")
    assert out.exit_code == 2 and "every 0 is not valid" in out.output


def test_a_study_gives_its_walls_and_initial_particles(tmp_path: Path) -> None:
    data = yaml.safe_load((ROOT / "studies" / "two_sphere_impact.yaml").read_text())
    data["walls"].append({"type": "cylinder", "name": "tube", "material": "steel",
                          "axis_point": [0.0, 0.0, 0.0], "axis": [0.0, 0.0, 1.0],
                          "radius": 0.1, "length_min": 0.0, "length_max": 0.2})
    study = tmp_path / "impact.yaml"
    study.write_text(yaml.safe_dump(data))
    out = cli("export", "vtk", study, "-o", tmp_path / "geometry")
    assert out.exit_code == 0, out.output
    entries = read_pvd(tmp_path / "geometry" / "impact.pvd")
    assert [(e[0], e[1]) for e in entries] == [(0.0, 0), (0.0, 1)]
    particles = meshio.read(tmp_path / "geometry" / "impact_particles_00000.vtu")
    np.testing.assert_array_equal(particles.points, data["particles"][0]["positions"])
    np.testing.assert_array_equal(particles.point_data["velocity"],
                                  data["particles"][0]["velocities"])
    np.testing.assert_array_equal(particles.point_data["radius"], [0.01, 0.01])
    walls = meshio.read(tmp_path / "geometry" / "impact_walls.vtu")
    wall = walls.cell_data["wall"][0]
    assert set(wall) == {0, 1}
    radial = np.hypot(walls.points[:, 0], walls.points[:, 1])
    tube = np.unique(walls.cells_dict["triangle"][wall == 1])
    np.testing.assert_allclose(radial[tube], 0.1, rtol=1e-12)
    # a study in error is reported as `granflow validate` reports it
    data["materials"]["glass"]["density"] = -1.0
    study.write_text(yaml.safe_dump(data))
    out = cli("export", "vtk", study, "-o", tmp_path / "bad")
    assert out.exit_code == 2 and "density" in out.output


def test_a_frame_without_particles_is_an_empty_grid(tmp_path: Path) -> None:
    """meshio 5.3 cannot read an empty grid back, so the file is checked as XML: one
    piece of 0 points and 0 cells, which ParaView shows as nothing at that time."""
    from viz_helpers import write_trajectory

    particles = {0: (0, 0.01, [(0.05, 0.05, 0.05), None], (0.0, 0.0, 0.0))}
    traj = write_trajectory(tmp_path / "gone.nc", particles, [0.0, 0.1])
    result = export_trajectory(traj, tmp_path / "vtk")
    assert meshio.read(result.particle_files[0]).points.shape == (1, 3)
    pieces = [p.attrib for p in ET.parse(result.particle_files[1]).getroot().iter("Piece")]
    assert pieces == [{"NumberOfPoints": "0", "NumberOfCells": "0"}]


def test_fields_and_bodies_of_the_file_are_exported(tmp_path: Path,
                                                    small_trajectory: Path) -> None:
    """A plugin's per-particle variables (a per-frame field, each particle's body) reach
    the .vtu and the colour menu without the exporter knowing them."""
    import netCDF4

    from granflow.viz.trajectory import Trajectory

    n = len(SMALL)
    temperature = np.arange(3 * n, dtype=float).reshape(3, n) + 300.0
    body = np.array([-1, 0, 0, 1, -1])
    with netCDF4.Dataset(small_trajectory, "a") as ds:
        var = ds.createVariable("temperature", "f8", ("time", "particle"), fill_value=np.nan)
        var.setncatts({"units": "K", "long_name": "particle temperature"})
        var[:] = temperature
        ds.createVariable("particle_body", "i8", ("particle",))[:] = body
    with Trajectory(small_trajectory) as traj:
        assert {"temperature", "body"} <= set(traj.colour_names())
        assert traj.describe_quantity("temperature") == ("K", "particle temperature")
    export_trajectory(small_trajectory, tmp_path / "vtk")
    mesh = meshio.read(tmp_path / "vtk" / "small_particles_00002.vtu")  # ids 1..4
    np.testing.assert_array_equal(mesh.point_data["temperature"], temperature[2, 1:])
    np.testing.assert_array_equal(mesh.point_data["body"], body[1:])
