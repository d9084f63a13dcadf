"""The flow analyses during a run, after it (``granflow analyse``) and across a resume.

Particles on prescribed paths: zero gravity, columns of particles on rings about the z
axis descending at ``v(rho) = V (1 - (rho / R)^2)``, every column at its own speed and
its particles 20 mm apart, so nothing ever touches and each centre moves exactly at its
initial velocity (velocity Verlet with zero force). A removal zone takes what reaches
z <= 0 (at the step after: the zone sees the state before the step), so a particle is
present at the frame of step S when ``z0 - v (S - 1) dt > 0``. The records are compared
with these known paths (counts exactly; positions to 1e-12 m, the rounding of summing
v dt over 500 steps), with ``granflow analyse`` on the written frames (bit for bit: the
file holds the states exactly) and with an interrupted and resumed run (bit for bit: the
memory of the entering / leaving analyses is in the restart file)."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml
from after_the_fact import (
    assert_analyse_gives_the_run_records,
    assert_analyse_refuses,
    run_study,
)

from granflow.io.study import load_study
from granflow.testing import run_straight_and_resumed

V, R = 2.0, 0.1            # descent speed on the axis [m/s], radius where it is zero [m]
RINGS = [0.01, 0.03, 0.05, 0.07, 0.09]
Z0 = [0.0125 + 0.02 * j for j in range(5)]
DT, STEPS, EVERY = 2e-5, 500, 50
BEADS = {"density": 2500.0, "youngs_modulus": 5e6, "poissons_ratio": 0.25}
WHOLE = {"shape": "half_space", "point": [0, 0, -1], "normal": [0, 0, 1]}

ANALYSES = [
    {"type": "region_count", "regions": {
        "low": {"shape": "box", "lower": [-0.1, -0.1, 0.0], "upper": [0.1, 0.1, 0.04]},
        "centre": {"shape": "cylinder", "center": [0, 0], "radius": 0.04, "z_min": 0.0,
                   "z_max": 0.04},
        "wall": {"shape": "cylinder", "center": [0, 0], "radius": 0.1, "inner_radius": 0.04,
                 "z_min": 0.0, "z_max": 0.04}}},
    {"type": "plane_crossing", "point": [0, 0, 0.05], "normal": [0, 0, -1]},
    {"type": "residence_time", "csv": True},
    {"type": "size_fraction", "classes": [0.003, 0.005, 0.007], "regions": {"all": WHOLE}},
    {"type": "band_velocity", "radius": R, "annuli": 5, "heights": [0.0, 0.05, 0.1]},
    {"type": "percolation_velocity", "materials": ["fine"]},
    {"type": "layer_heights", "materials": ["coarse"]},
    {"type": "tracer_timeline", "layers": [0.0, 0.04, 0.08, 0.12],
     "section": {"shape": "slab", "point": [0, 0, 0], "normal": [1, -1, 0],
                 "thickness": 0.004},
     "axis": [1, 1, 0], "bins": [-0.1, -0.08, -0.06, -0.04, -0.02, 0.0, 0.02, 0.04, 0.06,
                                 0.08, 0.1]},
]
GROUPS = ["region_count", "plane_crossing", "residence_time", "size_fraction",
          "band_velocity", "percolation_velocity", "layer_heights", "tracer_timeline"]


def paths() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Initial centres (k, 3), descent speeds (k,) and materials (0 fine, 1 coarse) of
    the particles in insertion (id) order: fines on rings 0, 2, 4, coarse on 1, 3."""
    pos, speed, material = [], [], []
    for m in (0, 1):
        for i, rho in enumerate(RINGS):
            if i % 2 != m:
                continue
            for angle in (45.0, 135.0, 225.0, 315.0):
                a = math.radians(angle)
                for z in Z0:
                    pos.append((rho * math.cos(a), rho * math.sin(a), z))
                    speed.append(V * (1.0 - (rho / R) ** 2))
                    material.append(m)
    return np.array(pos), np.array(speed), np.array(material)


def study() -> dict:
    pos, speed, material = paths()
    particles = []
    for m, name, radius in ((0, "fine", 0.002), (1, "coarse", 0.003)):
        sel = material == m
        particles.append({"type": "explicit", "material": name, "radius": radius,
                          "positions": pos[sel].tolist(),
                          "velocities": [[0.0, 0.0, -float(v)] for v in speed[sel]]})
    return {
        "name": "flow-analyses", "seed": 1,
        "materials": {"fine": dict(BEADS), "coarse": dict(BEADS, density=3000.0)},
        "interaction_defaults": {"restitution": 0.5, "friction": 0.4},
        "contact": {"type": "hertz_mindlin"},
        "particles": particles,
        "operations": [{"type": "remove_zone", "region": {
            "shape": "half_space", "point": [0, 0, 0], "normal": [0, 0, -1]}}],
        "gravity": [0.0, 0.0, 0.0],
        "analyses": copy.deepcopy(ANALYSES),
        "run": {"dt": DT, "steps": STEPS, "impact_speed": 2.0},
        "output": {"path": "out.nc", "every_steps": EVERY, "checkpoint_interval": 0.0},
    }


def groups_of(path: Path, prefix: str = "") -> dict[str, xr.Dataset]:
    out = {}
    for g in GROUPS:
        with xr.open_dataset(path, group=prefix + g) as ds:
            out[g] = ds.load()
    return out


@pytest.fixture(scope="module")
def written(tmp_path_factory) -> Path:
    return run_study(study(), tmp_path_factory.mktemp("flow"))


def known_state(step: int) -> tuple[np.ndarray, np.ndarray]:
    """Centres at ``step`` and which particles are present (see the module docstring)."""
    pos, speed, _ = paths()
    z = pos[:, 2] - speed * step * DT
    present = pos[:, 2] - speed * max(step - 1, 0) * DT > 0.0
    return np.column_stack([pos[:, :2], z]), present


def test_records_follow_the_prescribed_paths(written):
    g = groups_of(written)
    steps = g["region_count"]["step"].values
    np.testing.assert_array_equal(steps, np.arange(0, STEPS + 1, EVERY))
    _, speed, material = paths()
    rho = np.hypot(*paths()[0][:, :2].T)
    previous = None
    crossed = np.zeros(len(speed), bool)
    for k, step in enumerate(steps):
        pos, here = known_state(int(step))
        # the file holds these paths
        with xr.open_dataset(written) as root:
            live = np.isfinite(root["position"].values[k, :, 0])
            np.testing.assert_array_equal(live, here)
            np.testing.assert_allclose(root["position"].values[k][here], pos[here],
                                       rtol=0, atol=1e-12)
        low = here & (pos[:, 2] <= 0.04) & (pos[:, 2] >= 0.0)
        centre = low & (rho <= 0.04)
        rc = g["region_count"].isel(time=k)
        assert rc["count"].values[0].tolist() == np.bincount(material[low], minlength=2
                                                             ).tolist()
        assert rc["count"].values[1].sum() == centre.sum()
        assert rc["count"].values[2].sum() == (low & ~centre).sum()
        if previous is not None:
            entered = low & ~previous
            left = previous & ~low
            assert rc["entered"].values[0].sum() == entered.sum()
            assert rc["left"].values[0].sum() == left.sum()
        previous = low
        # below the plane z = 0.05: crossed (the ones removed since count too: they
        # crossed first, the plane being 50 mm above the removal zone)
        crossed |= here & (pos[:, 2] <= 0.05) & (paths()[0][:, 2] > 0.05)
        assert int(g["plane_crossing"]["crossed_total"].values[k].sum()) == crossed.sum()
        # mean descent speed per band and ring: the ring's speed wherever it has particles
        bv = g["band_velocity"].isel(time=k)
        mean, count = bv["mean_velocity"].values, bv["count"].values
        ring_speed = V * (1.0 - (np.array(RINGS) / R) ** 2)
        for b, (lo, hi) in enumerate(((0.0, 0.05), (0.05, 0.1))):
            in_band = here & (pos[:, 2] >= lo) & (pos[:, 2] < hi)
            assert count[b].sum() == in_band.sum()
            filled = count[b] > 0
            np.testing.assert_allclose(mean[b][filled], ring_speed[filled], rtol=1e-12)
            v = speed[in_band]
            assert bv["u_ws"].values[b] == pytest.approx(1.0 - v.std() / v.mean(),
                                                          rel=1e-12)
        fines = here & (material == 0)
        assert g["percolation_velocity"]["vertical_velocity"].values[k] == pytest.approx(
            -speed[fines].mean(), rel=1e-12)
        coarse = here & (material == 1)
        assert g["layer_heights"]["h_min"].values[k] == pytest.approx(
            (pos[coarse, 2] - 0.003).min(), abs=1e-12)
    # residence time by removal: first seen at t = 0, gone by the record after their
    # removal step; every removed particle counted once
    gone = ~known_state(STEPS)[1]
    rt = g["residence_time"]
    assert int(rt["count_total"].values[-1].sum()) == gone.sum() > 0
    assert np.nanmax(rt["max"].values) <= STEPS * DT
    # size fraction: the mass out so far is the mass of the removed particles
    with xr.open_dataset(written) as root:
        mass = root["mass"].values
    np.testing.assert_allclose(g["size_fraction"]["outflow_mass_total"].values[-1].sum(),
                               mass[gone].sum(), rtol=1e-12)
    # the tracer layer z0 in [0, 0.04) at bin of the column at s = +0.01 (45 degrees,
    # ring 0.01): its mean height follows z0 - v t
    tt = g["tracer_timeline"]
    ring0 = V * (1.0 - (0.01 / R) ** 2)
    t = tt["time"].values
    mean_z0 = np.mean(Z0[:2])
    expected = np.where(Z0[0] - ring0 * np.maximum(steps - 1, 0) * DT > 0,
                        mean_z0 - ring0 * t, Z0[1] - ring0 * t)
    np.testing.assert_allclose(tt["height"].values[:, 0, 5], expected, atol=1e-12)


def test_granflow_analyse_gives_what_the_run_recorded(written, tmp_path):
    assert_analyse_gives_the_run_records(written, ANALYSES, GROUPS, tmp_path)


def test_resume_ends_with_the_records_of_an_uninterrupted_run(tmp_path):
    """Interrupted after step 275, resumed from the restart file of the frame at step
    250: the entering / leaving / crossing / outflow records after it need the memory of
    the record at 250, which the restart file holds."""
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(study(), sort_keys=False))
    run_straight_and_resumed(load_study(path), tmp_path, cut=275, resumed_at=250)
    whole = groups_of(tmp_path / "whole" / "out.nc")
    cut = groups_of(tmp_path / "cut" / "out.nc")
    for g in GROUPS:
        xr.testing.assert_identical(cut[g], whole[g])
    assert ((tmp_path / "cut" / "out_residence_time.csv").read_text()
            == (tmp_path / "whole" / "out_residence_time.csv").read_text())


@pytest.mark.parametrize(("analysis", "message"), [
    ({"type": "region_count", "name": "rc", "materials": ["ore"], "regions": {"all": WHOLE}},
     "region_count.materials: no material named 'ore'; the materials are ['fine', "
     "'coarse']"),
    ({"type": "band_velocity", "radius": 0.1, "annuli": 2, "heights": [0.1, 0.0]},
     "heights[1] = 0.0 m is not > heights[0] = 0.1 m"),
    ({"type": "region_count", "regions": {"a": {"shape": "slab", "point": [0, 0, 0],
                                                "normal": [0, 0, 1], "thickness": -1}}},
     "thickness"),
])
def test_granflow_analyse_names_bad_input(written, tmp_path, analysis, message):
    assert_analyse_refuses(written, analysis, message, tmp_path)


def test_insertion_times_are_the_same_during_the_run_and_after_it(tmp_path):
    """Particles fed during the run (zero gravity, falling at 1 m/s out of a feed region,
    removed below z = 0): residence times from insertion and tracers by insertion window
    use ``inserted_at``, from the state during the run and from the file afterwards; the
    records agree bit for bit, and every residence time is at least the fall time from
    the feed region's lowest centre and at most the run's duration."""
    feed_region = {"shape": "box", "lower": [-0.02, -0.02, 0.03], "upper": [0.02, 0.02, 0.05]}
    analyses = [
        {"type": "residence_time"},
        {"type": "tracer_timeline", "inserted": [0.0, 0.004, 0.008],
         "section": {"shape": "slab", "point": [0, 0, 0], "normal": [0, 1, 0],
                     "thickness": 0.04}, "bins": [-0.02, 0.0, 0.02]},
    ]
    data = {
        "name": "fed", "seed": 3,
        "materials": {"fine": dict(BEADS)},
        "interaction_defaults": {"restitution": 0.5, "friction": 0.4},
        "contact": {"type": "hertz_mindlin"},
        "particles": [{"type": "explicit", "material": "fine", "radius": 0.002,
                       "positions": [[0.1, 0.1, 0.01]]}],       # at rest, out of the way
        "operations": [
            {"type": "feed", "material": "fine", "size": {"kind": "constant",
                                                          "diameter": 0.004},
             "rate": 0.05, "region": feed_region, "velocity": [0.0, 0.0, -1.0],
             "when": {"kind": "every_steps", "steps": 50}},
            {"type": "remove_zone", "region": {"shape": "half_space", "point": [0, 0, 0],
                                               "normal": [0, 0, -1]}}],
        "gravity": [0.0, 0.0, 0.0],
        "analyses": copy.deepcopy(analyses),
        "run": {"dt": DT, "steps": 3000, "impact_speed": 1.0},
        "output": {"path": "out.nc", "every_steps": EVERY},
    }
    run_study(data, tmp_path)
    assert_analyse_gives_the_run_records(tmp_path / "out.nc", analyses,
                                         ["residence_time", "tracer_timeline"], tmp_path)
    with xr.open_dataset(tmp_path / "out.nc") as root:
        inserted = root["inserted_at"].values
    assert len(np.unique(inserted)) > 3                   # fed at several times
    with xr.open_dataset(tmp_path / "out.nc", group="residence_time") as rt:
        assert int(rt["count_total"].values[-1, 0]) > 5
        # a fed sphere starts at z >= 0.032 and falls at 1 m/s; its exit is seen at the
        # record after its removal
        assert np.nanmin(rt["min"].values) >= 0.032
        assert np.nanmax(rt["max"].values) <= 3000 * DT
    with xr.open_dataset(tmp_path / "out.nc", group="tracer_timeline") as tt:
        assert tt["count"].values.sum() > 0
