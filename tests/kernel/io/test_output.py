"""Tests for granflow.io.output: trajectory writer (netCDF4) and reader summary (xarray)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import netCDF4
import numpy as np
import pytest
import xarray as xr

import granflow
from granflow.io.output import SCHEMA, RemovalReason, TrajectoryWriter, describe

REPO_ROOT = next(p for p in Path(__file__).resolve().parents if (p / "pyproject.toml").is_file())
MATERIALS = ["glass beads", "steel"]
WALLS = ["floor", "left wall"]


def open_writer(path: Path, **kw) -> TrajectoryWriter:
    args = dict(
        study_text="name: demo\nseed: 7\n",
        study_name="demo",
        seed=7,
        plugins="linear_spring  contact_law  granflow  0.1.0",
        material_names=MATERIALS,
        wall_names=WALLS,
    )
    args.update(kw)
    return TrajectoryWriter(path, **args)


def vec(ids, frame: int, scale: float = 1.0) -> np.ndarray:
    """Deterministic (k, 3) values identifying particle id and frame."""
    ids = np.asarray(ids, dtype=float)
    return scale * (np.stack([ids, ids + 0.1, ids + 0.2], axis=1) + 100.0 * frame)


def frame_kwargs(ids, frame_no: int, n_walls: int = 2) -> dict:
    """write_frame arguments whose values encode particle id and frame number."""
    return dict(
        step=10 * frame_no,
        ids=np.asarray(ids, dtype=np.int64),
        position=vec(ids, frame_no),
        velocity=vec(ids, frame_no, 2.0),
        angular_velocity=vec(ids, frame_no, 3.0),
        ke_translational=1.0 + frame_no,
        ke_rotational=0.5 * frame_no,
        contact_count=5 + frame_no,
        wall_contact_count=frame_no,
        wall_force=np.arange(3.0 * n_walls).reshape(n_walls, 3) + frame_no,
    )


def frame(w: TrajectoryWriter, t: float, ids, frame_no: int, **overrides) -> None:
    w.write_frame(time=t, **{**frame_kwargs(ids, frame_no, len(w.wall_names)), **overrides})


def write_scenario(path: Path) -> None:
    """Three frames: particles 0-2 from t=0, 3-4 inserted at t=0.05, 1 removed at t=0.15."""
    with open_writer(path) as w:
        w.add_particles([0, 1, 2], radius=1e-3, mass=[1e-5, 2e-5, 3e-5], material=0, inserted_at=0)
        frame(w, 0.0, [0, 1, 2], 0)
        w.add_particles([3, 4], radius=2e-3, mass=4e-5, material=[1, 1], inserted_at=0.05)
        frame(w, 0.1, [4, 2, 0, 1, 3], 1)  # unsorted ids must land in the right rows
        w.mark_removed([1], time=0.15, reason=RemovalReason.OUTLET)
        frame(w, 0.2, [0, 2, 3, 4], 2)  # gappy ids
        assert w.frames_written == 3
        assert w.particles_in_file == 5


@pytest.fixture
def scenario(tmp_path: Path) -> Path:
    path = tmp_path / "traj.nc"
    write_scenario(path)
    return path


def test_values_round_trip_through_xarray(scenario: Path) -> None:
    with xr.open_dataset(scenario) as ds:
        assert ds.sizes == {"time": 3, "particle": 5, "spatial": 3, "wall": 2}
        assert ds["time"].dtype == np.float64
        np.testing.assert_array_equal(ds["time"], [0.0, 0.1, 0.2])
        np.testing.assert_array_equal(ds["step"], [0, 10, 20])
        np.testing.assert_array_equal(ds["particle_id"], np.arange(5))
        np.testing.assert_array_equal(ds["radius"], [1e-3] * 3 + [2e-3] * 2)
        np.testing.assert_array_equal(ds["mass"], [1e-5, 2e-5, 3e-5, 4e-5, 4e-5])
        np.testing.assert_array_equal(ds["material"], [0, 0, 0, 1, 1])
        np.testing.assert_array_equal(ds["inserted_at"], [0, 0, 0, 0.05, 0.05])
        np.testing.assert_array_equal(ds["removed_at"], [np.nan, 0.15, np.nan, np.nan, np.nan])
        np.testing.assert_array_equal(ds["removal_reason"], [0, RemovalReason.OUTLET, 0, 0, 0])
        assert list(ds["spatial"].values) == ["x", "y", "z"]
        assert list(ds["wall_name"].values) == WALLS

        live = {0: [0, 1, 2], 1: [0, 1, 2, 3, 4], 2: [0, 2, 3, 4]}
        for t, ids in live.items():
            for name, scale in [("position", 1.0), ("velocity", 2.0), ("angular_velocity", 3.0)]:
                got = ds[name].isel(time=t).values
                np.testing.assert_array_equal(got[ids], vec(ids, t, scale))
                absent = sorted(set(range(5)) - set(ids))
                assert np.isnan(got[absent]).all(), (name, t, absent)

        np.testing.assert_array_equal(ds["particle_count"], [3, 5, 4])
        np.testing.assert_allclose(ds["kinetic_energy"], [1.0, 2.5, 4.0])
        np.testing.assert_array_equal(ds["kinetic_energy_translational"], [1.0, 2.0, 3.0])
        np.testing.assert_array_equal(ds["kinetic_energy_rotational"], [0.0, 0.5, 1.0])
        np.testing.assert_array_equal(ds["contact_count"], [5, 6, 7])
        np.testing.assert_array_equal(ds["wall_contact_count"], [0, 1, 2])
        np.testing.assert_array_equal(ds["wall_force"][2], np.arange(6.0).reshape(2, 3) + 2)


def test_every_variable_has_units_and_long_name(scenario: Path) -> None:
    with xr.open_dataset(scenario) as ds:
        assert set(ds.variables) == set(SCHEMA)
        for name, var in ds.variables.items():
            assert var.attrs.get("units"), name
            assert var.attrs.get("long_name"), name
        assert ds["time"].attrs["units"] == "s"
        assert ds["position"].attrs["units"] == "m"
        assert ds["velocity"].attrs["units"] == "m s-1"
        assert ds["angular_velocity"].attrs["units"] == "rad s-1"
        assert ds["wall_force"].attrs["units"] == "N"
        assert ds["kinetic_energy"].attrs["units"] == "J"
        assert ds["particle_id"].attrs["cf_role"] == "trajectory_id"
        mat = ds["material"].attrs
        np.testing.assert_array_equal(mat["flag_values"], [0, 1])
        assert mat["flag_meanings"] == "glass_beads steel"
        assert list(mat["material_names"]) == MATERIALS
        assert "outlet" in ds["removal_reason"].attrs["flag_meanings"].split()
    with netCDF4.Dataset(scenario) as nc:
        assert nc.data_model == "NETCDF4"
        assert nc.dimensions["time"].isunlimited()
        assert nc.dimensions["particle"].isunlimited()
        assert nc["position"].chunking()[0] == 1  # one frame per chunk
        assert nc["position"].filters()["zlib"]
        assert np.isnan(nc["position"].getncattr("_FillValue"))


def test_global_attributes(tmp_path: Path) -> None:
    path = tmp_path / "attrs.nc"
    extra = {"domain": "hopper", "gravity": [0.0, 0.0, -9.81], "use_cfd": True}
    with open_writer(path, extra_attrs=extra):
        pass
    with xr.open_dataset(path) as ds:
        a = ds.attrs
        assert a["featureType"] == "trajectory"
        assert a["Conventions"] == "CF-1.10"
        assert a["source"] == "granflow"
        assert a["study"] == "name: demo\nseed: 7\n"
        assert a["study_name"] == "demo"
        assert a["seed"] == 7
        assert a["granflow_version"] == granflow.__version__
        assert "contact_law" in a["plugins"]
        assert a["created"].startswith("20")
        assert "demo" in a["title"]
        assert a["domain"] == "hopper"
        np.testing.assert_array_equal(a["gravity"], [0.0, 0.0, -9.81])
        assert a["use_cfd"] == 1


def test_extra_attrs_cannot_override_reserved(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="seed"):
        open_writer(tmp_path / "x.nc", extra_attrs={"seed": 3})


def test_readable_after_each_frame_while_writer_open(tmp_path: Path) -> None:
    path = tmp_path / "live.nc"
    w = open_writer(path)
    try:
        w.add_particles([0, 1], 1e-3, 1e-5, 0, 0.0)
        for n in range(3):
            frame(w, 0.1 * n, [0, 1], n)
            with xr.open_dataset(path) as ds:
                assert ds.sizes["time"] == n + 1
                np.testing.assert_array_equal(ds["position"].values[n], vec([0, 1], n))
    finally:
        w.close()


def test_interrupted_run_leaves_valid_file(tmp_path: Path) -> None:
    path = tmp_path / "crash.nc"
    script = textwrap.dedent(
        f"""
        import os
        import numpy as np
        from granflow.io.output import TrajectoryWriter

        w = TrajectoryWriter({str(path)!r}, study_text="s", study_name="demo", seed=7,
                             plugins="", material_names={MATERIALS!r}, wall_names={WALLS!r})
        w.add_particles([0, 1, 2], 1e-3, 1e-5, 0, 0.0)
        for n in range(3):
            ids = np.arange(3)
            x = np.stack([ids, ids + 0.1, ids + 0.2], axis=1) + 100.0 * n
            w.write_frame(time=0.1 * n, step=n, ids=ids, position=x, velocity=x,
                          angular_velocity=x, ke_translational=1.0, ke_rotational=0.0,
                          contact_count=0, wall_contact_count=0, wall_force=np.zeros((2, 3)))
        os._exit(1)  # die without closing the file
        """
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO_ROOT), *sys.path])}
    proc = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, env=env, check=False
    )
    assert proc.returncode == 1, proc.stderr
    with xr.open_dataset(path) as ds:
        assert ds.sizes["time"] == 3
        np.testing.assert_array_equal(ds["time"], [0.0, 0.1, 0.2])
        np.testing.assert_array_equal(ds["position"].values[2], vec([0, 1, 2], 2))
    # ... and the run can be resumed from it.
    with open_writer(path, mode="a", study_text="s") as w:
        assert w.frames_written == 3
        frame(w, 0.3, [0, 1, 2], 3)
    with xr.open_dataset(path) as ds:
        np.testing.assert_array_equal(ds["time"], [0.0, 0.1, 0.2, 0.3])


def test_resume_keeps_first_frames_then_appends(tmp_path: Path) -> None:
    """Checkpoint after frame 2 (t=0.1); the crashed run went on to t=0.3 with an insertion
    and a removal. Resuming must drop all of that and let the rerun write it again."""
    path = tmp_path / "resume.nc"
    with open_writer(path) as w:
        w.add_particles([0, 1], 1e-3, 1e-5, 0, 0.0)
        frame(w, 0.0, [0, 1], 0)
        frame(w, 0.1, [0, 1], 1)
        w.add_particles([2], 2e-3, 2e-5, 1, 0.15)
        w.mark_removed([0], time=0.18, reason=RemovalReason.LEFT_DOMAIN)
        frame(w, 0.2, [1, 2], 2)
        frame(w, 0.3, [1, 2], 3)

    with open_writer(path, mode="a", keep_frames=2) as w:
        assert w.frames_written == 2
        assert w.particles_in_file == 2  # particle 2 was inserted after the checkpoint
        with xr.open_dataset(path) as ds:
            assert np.isnan(ds["removed_at"][0])
            assert int(ds["removal_reason"][0]) == RemovalReason.NOT_REMOVED
        # the rerun (slightly different physics) re-inserts id 2 and writes new frames
        w.add_particles([2], 2e-3, 2e-5, 1, 0.16)
        w.mark_removed([0], time=0.19, reason=RemovalReason.LEFT_DOMAIN)
        frame(w, 0.2, [1, 2], 5, step=20)
        assert w.frames_written == 3

    with xr.open_dataset(path) as ds:
        np.testing.assert_array_equal(ds["time"], [0.0, 0.1, 0.2])
        np.testing.assert_array_equal(ds["step"], [0, 10, 20])
        np.testing.assert_array_equal(ds["position"].values[1, :2], vec([0, 1], 1))
        assert np.isnan(ds["position"].values[:2, 2]).all()
        np.testing.assert_array_equal(ds["position"].values[2, 1:], vec([1, 2], 5))
        assert np.isnan(ds["position"].values[2, 0]).all()
        np.testing.assert_array_equal(ds["inserted_at"], [0.0, 0.0, 0.16])
        np.testing.assert_array_equal(ds["removed_at"], [0.19, np.nan, np.nan])
        assert ds.attrs["study_name"] == "demo"
        assert "truncated to 2 frames" in ds.attrs["history"]
        assert "resumed at frame 2" in ds.attrs["history"]
    with netCDF4.Dataset(path) as nc:  # the rewrite keeps chunking and compression
        assert nc["position"].chunking()[0] == 1
        assert nc["position"].filters()["zlib"]
    assert not list(tmp_path.glob("*.resume-tmp"))


def test_resume_with_checkpoint_time_keeps_particles_inserted_before_it(tmp_path: Path) -> None:
    path = tmp_path / "ckpt.nc"
    with open_writer(path) as w:
        w.add_particles([0], 1e-3, 1e-5, 0, 0.0)
        frame(w, 0.0, [0], 0)
        w.add_particles([1], 1e-3, 1e-5, 0, 0.05)  # before the checkpoint at t=0.06
        w.add_particles([2], 1e-3, 1e-5, 0, 0.08)  # after it
        frame(w, 0.1, [0, 1, 2], 1)
    with open_writer(path, mode="a", keep_frames=1, checkpoint_time=0.06) as w:
        assert (w.frames_written, w.particles_in_file) == (1, 2)


def test_resume_blanks_late_particles_with_low_ids(tmp_path: Path) -> None:
    path = tmp_path / "order.nc"
    with open_writer(path) as w:
        w.add_particles([1], 1e-3, 1e-5, 1, 0.0)
        frame(w, 0.0, [1], 0)
        w.add_particles([0], 2e-3, 2e-5, 0, 0.5)  # id handed out late
        frame(w, 1.0, [0, 1], 1)
    with open_writer(path, mode="a", keep_frames=1) as w:
        assert w.particles_in_file == 2
        w.add_particles([0], 3e-3, 3e-5, 0, 0.6)  # not "already added"
    with xr.open_dataset(path) as ds:
        np.testing.assert_array_equal(ds["radius"], [3e-3, 1e-3])
        np.testing.assert_array_equal(ds["inserted_at"], [0.6, 0.0])


def test_resume_drops_incomplete_trailing_frame(tmp_path: Path) -> None:
    path = tmp_path / "partial.nc"
    with open_writer(path) as w:
        w.add_particles([0], 1e-3, 1e-5, 0, 0.0)
        frame(w, 0.0, [0], 0)
        frame(w, 0.1, [0], 1)
    with netCDF4.Dataset(path, "a") as nc:  # a crash after position but before time
        nc["position"][2, 0, :] = [1.0, 2.0, 3.0]
        assert len(nc.dimensions["time"]) == 3
    with open_writer(path, mode="a") as w:
        assert w.frames_written == 2
    with pytest.raises(ValueError, match="cannot keep 3 frames"):
        open_writer(path, mode="a", keep_frames=3)


def test_resume_refuses_a_different_study(scenario: Path) -> None:
    with pytest.raises(ValueError, match="cannot resume"):
        open_writer(scenario, mode="a", seed=8)
    with pytest.raises(ValueError, match="walls"):
        open_writer(scenario, mode="a", wall_names=["floor"])
    with pytest.raises(ValueError, match="does not exist"):
        open_writer(scenario.with_name("nope.nc"), mode="a")


def test_invalid_input_is_rejected(tmp_path: Path) -> None:
    with open_writer(tmp_path / "bad.nc") as w:
        w.add_particles([0, 1], 1e-3, 1e-5, 0, 0.0)
        with pytest.raises(ValueError, match="already added"):
            w.add_particles([1, 2], 1e-3, 1e-5, 0, 0.1)
        with pytest.raises(ValueError, match="material indices"):
            w.add_particles([5], 1e-3, 1e-5, 2, 0.1)
        with pytest.raises(ValueError, match="must be in"):
            frame(w, 0.0, [0, 7], 0)
        with pytest.raises(ValueError, match="duplicate"):
            frame(w, 0.0, [0, 0], 0)
        with pytest.raises(ValueError, match="removal reason"):
            w.mark_removed([0], 0.1, RemovalReason.NOT_REMOVED)
        with pytest.raises(ValueError):
            w.mark_removed([0], 0.1, 99)
        with pytest.raises(ValueError, match="wall_force"):
            frame(w, 0.0, [0], 0, wall_force=np.zeros((3, 3)))
        with pytest.raises(ValueError, match="position"):
            frame(w, 0.0, [0], 0, position=np.zeros((2, 3)))
        assert w.frames_written == 0


def test_skipped_ids_read_as_absent(tmp_path: Path) -> None:
    path = tmp_path / "skip.nc"
    with open_writer(path, wall_names=[], compression=False) as w:
        w.add_particles([0, 3], 1e-3, 1e-5, 0, 0.0)
        frame(w, 0.0, [3, 0], 0)
        frame(w, 0.1, [], 1)  # nobody present
    with xr.open_dataset(path) as ds:
        assert ds.sizes["wall"] == 0
        np.testing.assert_array_equal(ds["particle_id"], [0, 1, 2, 3])
        np.testing.assert_array_equal(ds["material"], [0, -1, -1, 0])
        assert np.isnan(ds["radius"][1:3]).all()
        pos = ds["position"].values
        np.testing.assert_array_equal(pos[0, [3, 0]], vec([3, 0], 0))
        assert np.isnan(pos[0, 1:3]).all() and np.isnan(pos[1]).all()
        np.testing.assert_array_equal(ds["particle_count"], [2, 0])
    with netCDF4.Dataset(path) as nc:
        assert not nc["position"].filters()["zlib"]


def test_large_gappy_frame(tmp_path: Path) -> None:
    """20,000 live ids out of 25,000, unsorted: one padded write per variable."""
    rng = np.random.default_rng(0)
    ids = rng.permutation(25_000)[:20_000]
    path = tmp_path / "big.nc"
    with open_writer(path, expected_particles=25_000) as w:
        w.add_particles(np.arange(25_000), 1e-3, 1e-5, 0, 0.0)
        frame(w, 0.0, ids, 0)
    with xr.open_dataset(path) as ds:
        pos = ds["position"].values[0]
    np.testing.assert_array_equal(pos[ids], vec(ids, 0))
    absent = np.setdiff1d(np.arange(25_000), ids)
    assert np.isnan(pos[absent]).all()


def test_describe_reports_key_facts(scenario: Path) -> None:
    text = describe(scenario)
    for fact in [
        str(scenario),
        "demo",
        "seed:             7",
        granflow.__version__,
        "frames:           3",
        "0.2",
        "max live 5, total inserted 5, removed 1",
        "0=glass beads, 1=steel",
        "floor, left wall",
        "kinetic energy 4 J",
        "contacts 7 particle-particle, 2 particle-wall",
        "contact_law",
    ]:
        assert fact in text, fact
    rows = {line.split()[0]: line for line in text.splitlines() if "(" in line.split()[0]}
    assert "[m]" in rows["position(time,"]
    assert "[N]" in rows["wall_force(time,"]
    assert "[m s-1]" in rows["velocity(time,"]


def test_describe_rejects_missing_and_foreign_files(tmp_path: Path) -> None:
    missing = tmp_path / "missing.nc"
    with pytest.raises(ValueError, match="missing.nc: no such file"):
        describe(missing)
    junk = tmp_path / "junk.nc"
    junk.write_text("not netcdf")
    with pytest.raises(ValueError, match="junk.nc: cannot be read"):
        describe(junk)
    foreign = tmp_path / "foreign.nc"
    xr.Dataset({"a": ("x", [1.0, 2.0])}).to_netcdf(foreign)
    with pytest.raises(ValueError, match="foreign.nc: not a granflow trajectory"):
        describe(foreign)


@pytest.mark.parametrize("compression", [True, False])
def test_random_schedule_matches_dense_reference(tmp_path: Path, compression: bool) -> None:
    """Insertions and removals at random frames (including after the last frame) against a
    dense NumPy reference: every absent cell must read as NaN, never as stale data."""
    rng = np.random.default_rng(42)
    n_frames, max_n = 12, 60
    ref = np.full((n_frames, max_n, 3), np.nan)
    path = tmp_path / f"random_{compression}.nc"
    live: list[int] = []
    next_id = 0
    with open_writer(path, compression=compression, expected_particles=16) as w:
        for t in range(n_frames):
            n_new = int(rng.integers(0, 8))
            new = list(range(next_id, next_id + n_new))
            next_id += n_new
            w.add_particles(new, 1e-3, 1e-5, 0, inserted_at=float(t))
            live += new
            gone = [i for i in live if rng.random() < 0.2]
            w.mark_removed(gone, time=t + 0.5, reason=RemovalReason.LEFT_DOMAIN)
            live = [i for i in live if i not in gone]
            ids = rng.permutation(np.array(live, dtype=np.int64))
            frame(w, float(t), ids, t)
            ref[t, ids] = vec(ids, t)
        w.add_particles([next_id], 1e-3, 1e-5, 0, inserted_at=99.0)  # after the last frame
        n_total = next_id + 1
    with xr.open_dataset(path) as ds:
        assert ds.sizes["particle"] == n_total
        np.testing.assert_array_equal(ds["position"].values, ref[:, :n_total])
    with netCDF4.Dataset(path) as nc:  # raw values too, without any masking
        nc.set_auto_mask(False)
        np.testing.assert_array_equal(nc["position"][:], ref[:, :n_total])
