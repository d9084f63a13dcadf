"""The profile, occupancy and voxel analyses end to end: during a run each writes its group
(static bin coordinates, per-record profiles along their own dimensions, SI units), and
``granflow analyse`` on the written trajectory gives the very same records."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
import yaml
from conftest import open_box_walls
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
        "walls": open_box_walls(S, "beads"),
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
