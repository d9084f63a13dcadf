"""The profile, occupancy and voxel analyses end to end: during a run each writes its group
(static bin coordinates, per-record profiles along their own dimensions, SI units), and
``granflow analyse`` on the written trajectory gives the very same records."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
import yaml
from typer.testing import CliRunner

from granflow.cli import app
from granflow.engine.simulation import Simulation
from granflow.io.study import load_study

S = 0.02  # box side [m]
CYLINDER = {"shape": "cylinder", "center": [S / 2, S / 2], "radius": S / 2, "z_min": 0.0,
            "z_max": 0.02}
ANALYSES = [
    {"type": "solid_fraction_profile", "name": "axial", "region": CYLINDER,
     "bin_width": 0.004, "per_material": True},
    {"type": "solid_fraction_profile", "name": "radial", "region": CYLINDER,
     "direction": "radial", "bin_width": 0.002, "when": {"kind": "every_steps", "steps": 20}},
    {"type": "radial_occupancy", "region": CYLINDER, "bin_width": 0.0025,
     "materials": ["ore"]},
    {"type": "voxel_phase_map", "region": {"lower": [0, 0, 0], "upper": [S, S, 0.03]},
     "divisions": [4, 4, 6]},
]
GROUPS = ["axial", "radial", "radial_occupancy", "voxel_phase_map"]


def study() -> dict:
    beads = {"density": 2500.0, "youngs_modulus": 5e6, "poissons_ratio": 0.25}
    planes = [("bottom", [0, 0, 0], [0, 0, 1]), ("xlo", [0, 0, 0], [1, 0, 0]),
              ("xhi", [S, 0, 0], [-1, 0, 0]), ("ylo", [0, 0, 0], [0, 1, 0]),
              ("yhi", [0, S, 0], [0, -1, 0])]
    return {
        "name": "profiles", "seed": 3,
        "materials": {"beads": beads, "ore": dict(beads, density=3500.0)},
        "interaction_defaults": {"restitution": 0.5, "friction": 0.4},
        "contact": {"type": "hertz_mindlin"},
        "particles": [
            {"type": "random_fill", "material": m, "count": 30,
             "region": {"shape": "box", "lower": [0, 0, z0], "upper": [S, S, z0 + 0.012]},
             "size": {"kind": "uniform", "of": "diameter", "min": 0.0036, "max": 0.0044}}
            for m, z0 in (("beads", 0.0), ("ore", 0.012))],
        "walls": [{"type": "plane", "name": n, "material": "beads", "point": p,
                   "normal": q} for n, p, q in planes],
        "analyses": ANALYSES,
        "run": {"dt": 4e-5, "steps": 60, "impact_speed": 1.0},
        "output": {"path": "out.nc", "every_steps": 20},
    }


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("profiles")
    path = tmp / "study.yaml"
    path.write_text(yaml.safe_dump(study(), sort_keys=False))
    Simulation.from_study(load_study(path), output_path=tmp / "out.nc").run()
    return tmp


def test_groups_have_their_bins_and_units(written):
    out = written / "out.nc"
    with xr.open_dataset(out, group="axial") as ds:
        assert ds["solid_fraction"].dims == ("time", "slab")
        assert ds["solid_fraction_by_material"].shape == (4, 5, 2)
        np.testing.assert_allclose(ds["z_upper"].values, [0.004, 0.008, 0.012, 0.016, 0.02])
        np.testing.assert_allclose(ds["solid_fraction_by_material"].sum("material"),
                                   ds["solid_fraction"], rtol=1e-14)
        assert ds["solid_fraction"].attrs["units"] == "1"
        # the bed's lower half holds solid
        assert (ds["solid_fraction"].values[:, 0] > 0.2).all()
    with xr.open_dataset(out, group="radial") as ds:
        assert ds["solid_fraction"].dims == ("time", "annulus")
        assert ds["wall_distance_lower"].attrs["units"] == "m"
        np.testing.assert_allclose(ds["wall_distance_upper"].values, np.arange(1, 6) * 0.002)
    with xr.open_dataset(out, group="radial_occupancy") as ds:
        count = ds["count"].values
        assert (count.sum(axis=1) == ds["particles"].values).all()
        assert ds["particles"].values.max() > 0
    with xr.open_dataset(out, group="voxel_phase_map") as ds:
        assert ds["phase"].dims == ("time", "voxel_x", "voxel_y", "voxel_z")
        assert ds["solid_fraction_by_material"].shape == (4, 4, 4, 6, 2)
        # the voxels hold every sphere's volume inside the box (all are inside it)
        with xr.open_dataset(out) as root:
            radius = root["radius"].values
        voxel = S / 4 * S / 4 * 0.005
        solid = ds["solid_fraction"].values.sum(axis=(1, 2, 3)) * voxel
        np.testing.assert_allclose(solid, (4 / 3 * np.pi * radius**3).sum(), rtol=1e-10)


def test_granflow_analyse_gives_the_same_records(written):
    spec = written / "again.yaml"
    # the same analyses under other names (the copy keeps the run's groups)
    again = [dict(a, name=f"{g}_after") for a, g in zip(ANALYSES, GROUPS, strict=True)]
    spec.write_text(yaml.safe_dump({"analyses": again}))
    new = written / "again.nc"
    res = CliRunner().invoke(app, ["analyse", str(written / "out.nc"), str(spec), "-o",
                                   str(new)])
    assert res.exit_code == 0, res.output
    for group in GROUPS:
        with xr.open_dataset(written / "out.nc", group=group) as during, \
                xr.open_dataset(new, group=f"{group}_after") as after:
            assert set(during.data_vars) == set(after.data_vars)
            for name in during.data_vars:
                np.testing.assert_array_equal(after[name].values, during[name].values,
                                              err_msg=f"{group}/{name}")


# ----------------------------------------------------------------------------- crossings

#: wall distances [m] of the falling fines in a column of radius 0.01 about (0, 0)
FALLING = [0.0005, 0.0012, 0.0033, 0.0051, 0.0077, 0.0095]
CROSSINGS = {"type": "radial_crossings", "height": 0.015, "bin_width": 0.002,
             "materials": ["fines"],
             "region": {"center": [0.0, 0.0], "radius": 0.01, "z_min": 0.0, "z_max": 0.03}}


def falling_study() -> dict:
    """Fines falling at 1 m/s without gravity or contacts through the plane z = 0.015,
    each at its own wall distance and start height, beside a packed sphere that rests."""
    soft = {"youngs_modulus": 5e6, "poissons_ratio": 0.25}
    angles = np.arange(len(FALLING)) * 2 * np.pi / len(FALLING)
    fines = [[(0.01 - s) * np.cos(a), (0.01 - s) * np.sin(a), 0.0165 + 0.0007 * k]
             for k, (s, a) in enumerate(zip(FALLING, angles, strict=True))]
    return {
        "name": "falling-fines", "seed": 1,
        "materials": {"fines": {"density": 2500.0, **soft},
                      "packed": {"density": 2500.0, **soft}},
        "interaction_defaults": {"restitution": 0.5, "friction": 0.3},
        "contact": {"type": "hertz_mindlin"},
        "particles": [
            {"type": "explicit", "material": "fines", "radius": 2e-4,
             "positions": [[float(c) for c in p] for p in fines],
             "velocities": [[0.0, 0.0, -1.0]]},
            {"type": "explicit", "material": "packed", "radius": 0.001,
             "positions": [[0.0, 0.0, 0.0155]], "velocities": [[0.0, 0.0, -1.0]]}],
        "gravity": [0.0, 0.0, 0.0],
        "analyses": [CROSSINGS],
        "run": {"dt": 1e-5, "steps": 1000},
        "output": {"path": "out.nc", "every_steps": 50, "checkpoint_interval": 0.0},
    }


def test_radial_crossings_of_falling_fines_during_and_after_the_run(tmp_path):
    # records every 0.5 mm of fall: each fine crosses once, in the annulus of its wall
    # distance; the packed sphere is not followed. A run interrupted and resumed gives the
    # same records (the previous positions ride in the restart file), and granflow
    # analyse on the frames too.
    from granflow.testing import run_straight_and_resumed

    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(falling_study(), sort_keys=False))
    run_straight_and_resumed(load_study(path), tmp_path, cut=420, resumed_at=400)
    whole, cut = tmp_path / "whole" / "out.nc", tmp_path / "cut" / "out.nc"
    with xr.open_dataset(whole, group="radial_crossings") as ds, \
            xr.open_dataset(cut, group="radial_crossings") as resumed:
        total = ds["count"].sum("time").values
        per_record = ds["crossings"].values
        xr.testing.assert_identical(ds.load(), resumed.load())
    np.testing.assert_array_equal(total, np.bincount(np.floor(np.array(FALLING) / 0.002)
                                                     .astype(int), minlength=5))
    assert per_record.max() == 1   # started 0.7 mm apart in height: one per record
    spec = tmp_path / "after.yaml"
    spec.write_text(yaml.safe_dump({"analyses": [dict(CROSSINGS, name="after")]}))
    res = CliRunner().invoke(app, ["analyse", str(whole), str(spec), "-o",
                                   str(tmp_path / "after.nc")])
    assert res.exit_code == 0, res.output
    with xr.open_dataset(tmp_path / "after.nc", group="after") as after, \
            xr.open_dataset(whole, group="radial_crossings") as during:
        np.testing.assert_array_equal(after["count"].values, during["count"].values)
