"""granflow plot and the trajectory reader behind it (granflow/viz/plot.py, trajectory.py).

The trajectory of conftest.SMALL has known particles, so every number a picture draws
is checked exactly (to float64 round-off, 1e-12): what the reader derives (speed, layer),
the circles a section cuts (radius sqrt(r^2 - d^2)), where the plane cuts the walls, the
lines of a series and the points of a profile.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner
from viz_helpers import KE, SMALL, TIMES

from granflow.cli import app
from granflow.tools.analyse import analyse_trajectory
from granflow.viz.plot import (
    PlotRequest,
    make_plots,
    plane_cut,
    profile_figure,
    section_figure,
    series_figure,
)
from granflow.viz.trajectory import Trajectory, VizError

TOL = 1e-12


def cli(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def test_reader_derives_speed_layer_and_components(small_trajectory: Path) -> None:
    with Trajectory(small_trajectory) as traj:
        assert traj.material_names == ["glass", "steel"]
        assert traj.wall_names == ["box", "floor"]
        names = traj.colour_names()
        for name in ("material", "layer", "speed", "velocity_z", "radius", "position_z"):
            assert name in names
        f = traj.frame(traj.frame_index(0.1), ["speed", "layer", "velocity_y", "material"])
        assert f.time == 0.1 and list(f.ids) == [0, 1, 2, 3, 4]
        speeds = [math.hypot(*SMALL[i][3]) for i in f.ids]
        np.testing.assert_allclose(f.values["speed"], speeds, rtol=TOL)
        assert list(f.values["layer"]) == [0, 0, 0, 0, 1]  # id 4 came with the 2nd frame
        assert list(f.values["velocity_y"]) == [SMALL[i][3][1] for i in f.ids]
        assert list(f.values["material"]) == [SMALL[i][0] for i in f.ids]
        last = traj.frame(traj.frame_index(None))
        assert list(last.ids) == [1, 2, 3, 4]  # id 0 was removed
        assert traj.frame_index(0.12) == 1  # the nearest frame


def test_bad_requests_name_the_value_and_what_is_valid(small_trajectory: Path) -> None:
    with Trajectory(small_trajectory) as traj:
        with pytest.raises(VizError, match=r"'colour' is not a per-particle quantity.*"
                                           r"valid: material, layer"):
            traj.check_quantity("colour")
        with pytest.raises(VizError, match=r"time 5\.0 s is outside the frames.*0 to 0\.2 s"):
            traj.frame_index(5.0)
        with pytest.raises(VizError, match=r"'energy' is not a variable.*series: .*"
                                           r"kinetic_energy"):
            series_figure(traj, "energy")
    with pytest.raises(VizError, match="axis 'z' is not valid"):
        PlotRequest(axis="z")
    result = cli("plot", small_trajectory, "--section", "colour")
    assert result.exit_code == 2
    assert "'colour' is not a per-particle quantity" in result.output
    result = cli("plot", small_trajectory.with_name("missing.nc"))
    assert result.exit_code == 2 and "no such file" in result.output


def test_series_draws_the_values_of_the_file(small_trajectory: Path) -> None:
    with Trajectory(small_trajectory) as traj:
        fig = series_figure(traj, "kinetic_energy")
        (line,) = fig.axes[0].lines
        np.testing.assert_array_equal(line.get_xdata(), TIMES)
        np.testing.assert_array_equal(line.get_ydata(), KE)
        assert fig.axes[0].get_ylabel() == "total kinetic energy [J]"
        fig = series_figure(traj, "wall_force")  # (time, wall, spatial): 6 lines
        labels = [ln.get_label() for ln in fig.axes[0].lines]
        assert labels == ["box x", "box y", "box z", "floor x", "floor y", "floor z"]
        # conftest writes wall_force[k] = arange(6).reshape(2, 3) * (k + 1)
        np.testing.assert_array_equal(fig.axes[0].lines[4].get_ydata(), [4.0, 8.0, 12.0])


def test_section_cuts_circles_and_walls(small_trajectory: Path) -> None:
    request = PlotRequest(time=0.1, axis="y", at=0.05)
    with Trajectory(small_trajectory) as traj:
        fig = section_figure(traj, "material", request)
        circles = fig.axes[0].collections[0]
        # ids 0, 1, 2, 4 are cut by y = 0.05 (id 1 at distance 0.005); id 3 lies 0.03 off
        expected = {(0.03, 0.011): 0.01, (0.07, 0.01): math.sqrt(0.01**2 - 0.005**2),
                    (0.05, 0.05): 0.02, (0.05, 0.15): 0.005}
        offsets = [tuple(np.round(o, 12)) for o in circles.get_offsets()]
        assert sorted(offsets) == sorted(expected)
        widths = circles._widths  # half widths in data units (units="xy")
        for (x, z), w in zip(offsets, widths, strict=True):
            assert w == pytest.approx(expected[(x, z)], rel=TOL)
        np.testing.assert_array_equal(circles.get_array(), [0, 0, 1, 0])
        walls = [s for s in traj.walls() if s.name == "box"]
        seg = plane_cut(walls[0], 1, 0.05)
        # the open box cut at y = 0.05: two sides 0.2 m tall and the 0.1 m bottom
        assert np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1).sum() == pytest.approx(0.5)
        assert np.abs(seg[:, :, 1] - 0.05).max() < TOL



@pytest.mark.parametrize("width", [0.0095, 0.01, 0.1], ids=["narrower", "narrow", "wide"])
def test_section_tick_labels_do_not_overlap(tmp_path: Path, width: float) -> None:
    """A tall narrow column drawn to scale (seed 003's 1 cm column) keeps its x tick
    labels apart (matplotlib's default ticks had printed them over each other)."""
    from viz_helpers import write_trajectory

    half = width / 2
    box = {"type": "box", "name": "box", "material": "steel",
           "lower": [-half, -half, -0.005], "upper": [half, half, 0.025], "open_top": True}
    grain = {0: (0, 0.00125, [(0.0, 0.0, 0.002)], (0.0, 0.0, 0.0))}
    path = write_trajectory(tmp_path / "column.nc", grain, [0.0], walls=[box])
    with Trajectory(path) as traj:
        fig = section_figure(traj, "material", PlotRequest(time=0.0, axis="y"))
        fig.canvas.draw()
        ax = fig.axes[0]
        lo, hi = ax.get_xlim()
        boxes = [label.get_window_extent() for tick, label in
                 zip(ax.get_xticks(), ax.get_xticklabels(), strict=True)
                 if lo <= tick <= hi and label.get_text()]
        assert len(boxes) >= 2
        for a, b in zip(boxes, boxes[1:], strict=False):
            assert a.x1 < b.x0, (a, b)


def test_profiles_of_a_particle_quantity_and_of_an_analysis(tmp_path: Path,
                                                          small_trajectory: Path) -> None:
    with Trajectory(small_trajectory) as traj:
        fig = profile_figure(traj, "velocity_z", PlotRequest(time=0.2, bins=2))
        (line,) = fig.axes[0].lines
        # at t = 0.2: z of ids 1..4 = 0.01, 0.05, 0.10, 0.14: bins [0.01, 0.075),
        # [0.075, 0.14]: velocity_z means (0 + 0) / 2 and (2 + 0) / 2
        np.testing.assert_allclose(line.get_xdata(), [0.0, 1.0], atol=TOL)
        np.testing.assert_allclose(line.get_ydata(), [0.0425, 0.1075], rtol=1e-9)
    spec = tmp_path / "analyses.yaml"
    spec.write_text("analyses:\n  - {type: void_fraction_profile, region: {lower: [0, 0, 0],"
                    " upper: [0.1, 0.1, 0.2]}, thickness: 0.05, name: vf, per_material: true}\n")
    analysed = analyse_trajectory(small_trajectory, spec, tmp_path / "analysed.nc")["path"]
    import xarray as xr

    with xr.open_dataset(analysed, group="vf") as vf:
        want = vf["solid_fraction"].values[1]
        mid = 0.5 * (vf["z_lower"].values + vf["z_upper"].values)
        by_material = vf["solid_fraction_by_material"].values[1]
    with Trajectory(analysed) as traj:
        fig = profile_figure(traj, "vf/solid_fraction", PlotRequest(time=0.1))
        (line,) = fig.axes[0].lines
        np.testing.assert_array_equal(line.get_xdata(), want)
        np.testing.assert_array_equal(line.get_ydata(), mid)
        fig = profile_figure(traj, "vf/solid_fraction_by_material", PlotRequest(time=0.1))
        assert [ln.get_label() for ln in fig.axes[0].lines] == ["glass", "steel"]
        np.testing.assert_array_equal(fig.axes[0].lines[1].get_xdata(), by_material[:, 1])


def test_a_series_of_too_many_slabs_points_to_the_profile(tmp_path: Path,
                                                         small_trajectory: Path) -> None:
    """A per-slab variable with more slabs than a picture's lines is refused as a series,
    and the error names the profile that draws it."""
    spec = tmp_path / "analyses.yaml"
    spec.write_text("analyses:\n  - {type: void_fraction_profile, region: {lower: [0, 0, 0],"
                    " upper: [0.1, 0.1, 0.2]}, thickness: 0.01, name: vf}\n")
    analysed = analyse_trajectory(small_trajectory, spec, tmp_path / "analysed.nc")["path"]
    with Trajectory(analysed) as traj, pytest.raises(
            VizError, match=r"'vf/solid_fraction' has 20 values per record \(slab\): more "
            r"than the 12 lines one picture draws; --profile vf/solid_fraction draws it "
            r"against height at one time"):
        series_figure(traj, "vf/solid_fraction")


def test_plot_command_writes_the_default_pictures(tmp_path: Path,
                                                  small_trajectory: Path) -> None:
    result = cli("plot", small_trajectory, "-o", tmp_path / "png")
    assert result.exit_code == 0, result.output
    written = sorted(p.name for p in (tmp_path / "png").iterdir())
    assert written == ["small_profile_velocity_z.png", "small_section_material.png",
                       "small_series_kinetic_energy.png"]
    for name in written:
        data = (tmp_path / "png" / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    paths, notes = make_plots(small_trajectory, PlotRequest(sections=["speed", "layer"]),
                              tmp_path / "more")
    assert [p.name for p in paths] == ["small_section_speed.png", "small_section_layer.png"]
    assert notes == []
