"""Boundary (and bodies) operations resume bit for bit from a checkpoint.

Each test runs one small study straight through and once interrupted between frames
(``KeyboardInterrupt`` from the progress callback, as ``granflow run`` sees Ctrl-C), then
resumed from the restart file, and asserts that the two end in the same state: particles
(np.array_equal), removal log, walls, each operation's saved state, and its record
streams: the groups of the two output files and their CSV copies.

The runs happen in two folders (``whole/`` and ``cut/``), each writing ``out.nc`` and the
CSV copies beside it (``out_<stream>.csv``). ``checkpoint_interval`` 0 writes a restart
file at every frame; a long interval keeps only the first one, so that the interrupted
run wrote records after its restart file that the resumed run must replace (the
recorder cuts each stream back to the checkpoint's record count).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

from granflow.engine.checkpoint import _jsonable
from granflow.engine.simulation import Simulation
from granflow.io.study import load_study
from granflow.testing import run_straight_and_resumed

BEADS = {"density": 2500.0, "youngs_modulus": 5e6, "poissons_ratio": 0.25}
S = 0.02  # box side [m]
DT = 4e-5


def box_walls(side: float = S) -> list[dict]:
    return [
        {"type": "plane", "name": "xlo", "material": "steel", "point": [0, 0, 0],
         "normal": [1, 0, 0]},
        {"type": "plane", "name": "xhi", "material": "steel", "point": [side, 0, 0],
         "normal": [-1, 0, 0]},
        {"type": "plane", "name": "ylo", "material": "steel", "point": [0, 0, 0],
         "normal": [0, 1, 0]},
        {"type": "plane", "name": "yhi", "material": "steel", "point": [0, side, 0],
         "normal": [0, -1, 0]},
    ]


def floor() -> dict:
    return {"type": "plane", "name": "bottom", "material": "steel", "point": [0, 0, 0],
            "normal": [0, 0, 1]}


def fill(count: int, z0: float, z1: float, material: str = "beads",
         velocity: list[float] | None = None) -> dict:
    cfg = {"type": "random_fill", "material": material,
           "region": {"shape": "box", "lower": [0, 0, z0], "upper": [S, S, z1]},
           "size": {"kind": "uniform", "of": "diameter", "min": 0.0036, "max": 0.0044},
           "count": count}
    if velocity is not None:
        cfg["velocity"] = velocity
    return cfg


def study(particles: list[dict], walls: list[dict], operations: list[dict], steps: int,
          every: int = 100, checkpoint_interval: float = 0.0, **over) -> dict:
    data = {
        "name": "boundaries-resume", "seed": 11,
        "materials": {"beads": dict(BEADS), "ore": dict(BEADS, density=3500.0),
                      "steel": dict(BEADS, density=7800.0)},
        "interaction_defaults": {"restitution": 0.5, "friction": 0.4},
        "contact": {"type": "hertz_mindlin"},
        "particles": particles, "walls": walls, "operations": operations,
        "run": {"dt": DT, "steps": steps, "impact_speed": 1.0},
        "output": {"path": "out.nc", "every_steps": every,
                   "checkpoint_interval": checkpoint_interval},
    }
    data.update(over)
    return data


def run_whole_and_resumed(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, data: dict,
                          cut: int, resumed_at: int) -> tuple[Simulation, Simulation]:
    """The study run straight through, and interrupted after step ``cut`` then resumed
    (from the restart file of step ``resumed_at``) to the end."""
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return run_straight_and_resumed(load_study(path), tmp_path, cut, resumed_at)


def _arrays(obj) -> dict[str, np.ndarray]:
    return {k: v for k, v in vars(obj).items() if isinstance(v, np.ndarray)}


def assert_same_end(whole: Simulation, again: Simulation, tmp_path: Path,
                    streams: tuple[str, ...] = ()) -> None:
    """The two runs end alike; ``streams``: record streams with a CSV copy (``log:
    true``) whose groups and CSV files must be equal too."""
    assert again.step_count == whole.step_count == whole.total_steps
    a, b = whole.state, again.state
    assert a.n == b.n and a.next_id == b.next_id
    n = a.n
    for name in ("ids", "position", "velocity", "angular_velocity", "force", "torque",
                 "radius", "mass", "inertia", "flags"):
        assert np.array_equal(getattr(b, name)[:n], getattr(a, name)[:n]), name
    assert again.removed == whole.removed
    assert again.time == whole.time
    assert again.energy_injected == whole.energy_injected
    assert np.array_equal(again.wall_force, whole.wall_force)
    for wa, wb in zip(whole.walls, again.walls, strict=True):
        xa, xb = _arrays(wa), _arrays(wb)
        assert xa.keys() == xb.keys()
        for k in xa:  # bit for bit: -0.0 and 0.0 differ here
            assert xa[k].tobytes() == xb[k].tobytes(), f"wall {wa.name!r} {k}"
    for i, (oa, ob) in enumerate(zip(whole.operations, again.operations, strict=True)):
        sa = json.dumps(oa.state_dict(), default=_jsonable)
        sb = json.dumps(ob.state_dict(), default=_jsonable)
        assert sa == sb, f"operations[{i}] ({oa.config.type})"
        if hasattr(oa, "state_arrays"):
            xa, xb = oa.state_arrays(), ob.state_arrays()
            assert xa.keys() == xb.keys()
            for k in xa:
                assert np.array_equal(xa[k], xb[k]), f"operations[{i}] {k}"
    for name in streams:
        with (xr.open_dataset(tmp_path / "whole" / "out.nc", group=name) as a,
              xr.open_dataset(tmp_path / "cut" / "out.nc", group=name) as b):
            assert a.sizes["time"] > 2, f"{name} has too few records to test anything"
            xr.testing.assert_identical(b, a)  # values (NaN == NaN), sizes, attributes
        csv = f"out_{name}.csv"
        text = (tmp_path / "whole" / csv).read_text()
        assert text.count("\n") == a.sizes["time"] + 1, csv  # a header, a row per record
        assert (tmp_path / "cut" / csv).read_text() == text, csv


# ----------------------------------------------------------------------------- walls

def servo_resume_study(lid_height: float, **servo) -> dict:
    """A 16 mm box of 4 mm beads (hcp to 16 mm) under a lid at ``lid_height`` held at
    2 kPa by a servo_wall with ``servo``'s gains, 500 steps, one restart file a frame."""
    side = 0.016
    return study(
        particles=[{"type": "lattice", "material": "beads",
                    "region": {"shape": "box", "lower": [0, 0, 0], "upper": [side, side, 0.016]},
                    "size": {"kind": "constant", "diameter": 0.004}, "packing": "hcp",
                    "jitter": 0.0002}],
        walls=box_walls(side) + [floor(), {"type": "plane", "name": "lid",
                                           "material": "steel", "point": [0, 0, lid_height],
                                           "normal": [0, 0, -1]}],
        operations=[{"type": "servo_wall", "walls": ["lid"], "direction": [0, 0, -1],
                     "pressure": 2000.0, "area": side * side, "max_speed": 0.1,
                     "log": True, **servo}],
        steps=500, checkpoint_interval=3600.0)


def test_servo_plate_resumes(tmp_path, monkeypatch):
    """The plate's place, integral and record stream survive a resume from the first
    frame, with records written after it by the interrupted run."""
    data = servo_resume_study(0.0165, gain=0.03, integral_gain=0.2)
    whole, again = run_whole_and_resumed(tmp_path, monkeypatch, data, cut=370,
                                         resumed_at=100)
    servo = whole.operations[0]
    assert servo.displacement > 1e-4 and servo.integral != 0.0  # it did move and integrate
    assert_same_end(whole, again, tmp_path, streams=("servo_lid",))


def test_servo_plate_resumes_during_its_approach(tmp_path, monkeypatch):
    """Resumed from a frame while the plate still approaches the bed (approach_speed), the
    run meets the bed at the same step and ends where the uninterrupted one does."""
    data = servo_resume_study(0.0175, gain=0.001, approach_speed=0.2)
    whole, again = run_whole_and_resumed(tmp_path, monkeypatch, data, cut=370,
                                         resumed_at=100)
    servo = whole.operations[0]
    # the approach ended after the frame resumed from (step 100) and before the end
    assert servo.in_contact and servo.displacement > 100 * DT * 0.2
    assert_same_end(whole, again, tmp_path, streams=("servo_lid",))


def test_free_plate_resumes_during_its_approach(tmp_path, monkeypatch):
    """The free plate (free_wall) resumed from a frame while it still approaches the bed
    meets the bed at the same step, moves free under its weight and ends where the
    uninterrupted run does (its velocity is a half-step one: saved, not recomputed)."""
    data = servo_resume_study(0.0175)
    data["operations"] = [{"type": "free_wall", "walls": ["lid"], "direction": [0, 0, -1],
                           "mass": 0.05, "area": 0.016**2, "approach_speed": 0.2,
                           "log": True}]
    whole, again = run_whole_and_resumed(tmp_path, monkeypatch, data, cut=370,
                                         resumed_at=100)
    plate = whole.operations[0]
    assert plate.released and plate.displacement > 100 * DT * 0.2
    assert_same_end(whole, again, tmp_path, streams=("free_lid",))


def test_moving_and_vibrated_walls_resume(tmp_path, monkeypatch):
    """Walls moved every step (translation + rotation, and a sine) are where the
    uninterrupted run left them to the bit, and the work sums continue."""
    data = study(
        particles=[fill(30, 0.0005, 0.02)],
        walls=box_walls() + [floor()],
        operations=[
            {"type": "vibrate_walls", "walls": ["bottom"], "amplitude": 0.0005,
             "frequency": 40.0, "phase": 0.3},
            {"type": "move_walls", "walls": ["xhi"], "velocity": [-0.01, 0, 0],
             "angular_velocity": {"kind": "ramp", "start": 0.0, "end": 0.01, "from": 0.0,
                                  "to": 0.5},
             "axis": [0, 0, 1], "origin": [S, 0, 0]}],
        steps=500)
    whole, again = run_whole_and_resumed(tmp_path, monkeypatch, data, cut=333,
                                         resumed_at=300)
    assert whole.operations[0].work != 0.0
    assert_same_end(whole, again, tmp_path)


# ----------------------------------------------------------------------------- charging

def test_layered_charging_resumes(tmp_path, monkeypatch):
    """Layers charged after the restart file (one before the interrupt, whose record the
    resumed run writes again, once): the next layer, the random draws and the stream."""
    data = study(
        particles=[fill(8, 0.0, 0.006)],
        walls=box_walls() + [floor()],
        operations=[
            {"type": "charge_layers", "footprint": {"shape": "box", "lower": [0, 0],
                                                    "upper": [S, S]},
             "base": 0.0, "repeat": 2,
             "when": {"kind": "every", "interval": 100 * DT, "start": 30 * DT},
             "layers": [{"material": "beads", "count": 10,
                         "size": {"kind": "uniform", "of": "diameter", "min": 0.0036,
                                  "max": 0.0044}},
                        {"material": "ore", "mass": 0.002,
                         "size": {"kind": "constant", "diameter": 0.004}}],
             "velocity": [0, 0, -0.3], "log": True, "tag_field": "layer"},
            {"type": "mass_balance", "log": True}],
        steps=450)
    whole, again = run_whole_and_resumed(tmp_path, monkeypatch, data, cut=240,
                                         resumed_at=200)
    charged = whole.operations[0].layers_charged
    assert len(charged) == 4 and charged[-1][0] > 200 * DT  # the last after the resume
    # the tag: the charge number of each charged particle, the same after the resume
    counts = [row[3] for row in charged]
    expected = np.concatenate([np.full(8, -1)] + [np.full(k, j) for j, k in
                                                  enumerate(counts)])
    for sim in (whole, again):
        assert sim.state.live("layer").tolist() == expected.tolist()
    assert_same_end(whole, again, tmp_path, streams=("layers_0", "mass_balance"))


def beads_feed(rate: dict, every_steps: int) -> dict:
    """A feed of 4 mm beads (+-10 %) dropped at 0.3 m/s from 2-3 cm up at ``rate``."""
    return {"type": "feed", "material": "beads",
            "size": {"kind": "uniform", "of": "diameter", "min": 0.0036, "max": 0.0044},
            "rate": rate,
            "region": {"shape": "box", "lower": [0, 0, 0.02], "upper": [S, S, 0.03]},
            "velocity": [0, 0, -0.3], "when": {"kind": "every_steps", "steps": every_steps}}


def test_continuous_feed_resumes(tmp_path, monkeypatch):
    """The mass owed, the time it is accounted to and the sizes drawn in advance."""
    data = study(
        particles=[fill(8, 0.0, 0.006)],
        walls=box_walls() + [floor()],
        operations=[
            beads_feed({"kind": "ramp", "start": 0.0, "end": 0.016, "from": 0.05, "to": 0.2},
                       every_steps=30),
            {"type": "mass_balance"}],
        steps=400)
    whole, again = run_whole_and_resumed(tmp_path, monkeypatch, data, cut=250,
                                         resumed_at=200)
    assert whole.operations[0].inserted_count > 10
    assert_same_end(whole, again, tmp_path)


def test_feed_inserting_on_frame_steps_resumes(tmp_path, monkeypatch):
    """Insertion on the step right after a checkpoint: those particles carry the
    checkpoint's time as their insertion time, and the resumed run inserts them again
    (the file keeps particles by id, not by insertion time)."""
    data = study(
        particles=[fill(8, 0.0, 0.006)],
        walls=box_walls() + [floor()],
        operations=[
            beads_feed({"kind": "constant", "value": 0.05},  # ~2 spheres a trigger
                       every_steps=100)],
        steps=400, every=100)
    whole, again = run_whole_and_resumed(tmp_path, monkeypatch, data, cut=250,
                                         resumed_at=200)
    assert whole.operations[0].inserted_count > 0
    assert_same_end(whole, again, tmp_path)
    ds_whole = xr.open_dataset(tmp_path / "whole" / "out.nc")
    ds_again = xr.open_dataset(tmp_path / "cut" / "out.nc")
    assert ds_again.sizes == ds_whole.sizes
    np.testing.assert_array_equal(ds_again.inserted_at.values, ds_whole.inserted_at.values)
    np.testing.assert_array_equal(ds_again.position.values, ds_whole.position.values)


# ----------------------------------------------------------------------------- removal

def test_outlet_with_schedule_resumes(tmp_path, monkeypatch):
    """An opening that opened before the restart file and closes after it: its state, the
    outflow counters, events and stream, and the ledger the balance checks."""
    data = study(
        particles=[fill(40, 0.002, 0.02, velocity=[0, 0, -0.5])],
        walls=box_walls() + [
            {"type": "outlet_plane", "name": "floor", "material": "steel",
             "point": [0, 0, 0], "normal": [0, 0, 1],
             "openings": [{"name": "hole", "shape": "circle", "center": [0.01, 0.01],
                           "radius": 0.007}]}],
        operations=[
            {"type": "outlet", "wall": "floor",
             "open": {"kind": "between", "start": 50 * DT, "end": 350 * DT},
             "log": True},
            {"type": "mass_balance", "log": True}],
        steps=500)
    whole, again = run_whole_and_resumed(tmp_path, monkeypatch, data, cut=333,
                                         resumed_at=300)
    outlet = whole.operations[0]
    assert outlet.count > 0 and any(t > 300 * DT for t, _ in outlet.events)
    assert_same_end(whole, again, tmp_path, streams=("outflow_floor", "mass_balance"))


def test_removal_zone_at_mass_rate_resumes(tmp_path, monkeypatch):
    """The removal budget and the random order of who goes first."""
    data = study(
        particles=[fill(60, 0.0, 0.03)],
        walls=box_walls() + [floor()],
        operations=[
            {"type": "remove_zone", "region": {"shape": "box", "lower": [0, 0, -1],
                                               "upper": [S, S, 0.012]},
             "mode": "mass_rate", "rate": 0.1, "order": "random",
             "when": {"kind": "after", "time": 20 * DT}},
            {"type": "mass_balance"}],
        steps=400)
    whole, again = run_whole_and_resumed(tmp_path, monkeypatch, data, cut=250,
                                         resumed_at=200)
    zone = whole.operations[0]
    assert zone.count > 5 and zone.budget != 0.0
    assert_same_end(whole, again, tmp_path)


def test_shrink_lines_resume(tmp_path, monkeypatch):
    """A particle below a line when the run resumes is not shrunk again."""
    data = study(
        particles=[fill(30, 0.004, 0.03, velocity=[0, 0, -0.5])],
        walls=box_walls() + [floor()],
        operations=[
            {"type": "shrink", "materials": ["beads"], "lines": [
                {"height": 0.022, "scale": 0.9},
                {"height": 0.012, "scale": 0.9, "keep": "mass"},
                {"height": 0.004, "remove": True}]},
            {"type": "mass_balance"}],
        steps=400)
    whole, again = run_whole_and_resumed(tmp_path, monkeypatch, data, cut=250,
                                         resumed_at=200)
    shrink = whole.operations[0]
    assert shrink.changed[0] > 5 and shrink.changed[1] > 0
    assert_same_end(whole, again, tmp_path)


# ----------------------------------------------------------------------------- bodies

def test_freeze_and_release_resume(tmp_path, monkeypatch):
    """A charge frozen in the air at t = 0 and released before the restart file is not
    frozen again by the resumed run."""
    data = study(
        particles=[fill(20, 0.0, 0.01), fill(15, 0.015, 0.025, material="ore")],
        walls=box_walls() + [floor()],
        operations=[{"type": "freeze", "time": 0.0, "materials": ["ore"]},
                    {"type": "release", "time": 150 * DT, "materials": ["ore"]}],
        steps=400)
    whole, again = run_whole_and_resumed(tmp_path, monkeypatch, data, cut=250,
                                         resumed_at=200)
    assert whole.operations[1].done
    assert_same_end(whole, again, tmp_path)


def test_feed_particles_reach_the_file_once_a_frame_with_their_own_times(tmp_path,
                                                                       monkeypatch):
    """A feed inserting every 10 steps between frames 100 steps apart: the file receives
    the new particles' static data in one write before each frame (not one an insertion,
    3.7 ms each under cProfile in studies/boundaries/silo_cycles.yaml), each particle with
    the time it was inserted at; run straight and interrupted between frames, the files
    are the same."""
    from granflow.io.output import TrajectoryWriter

    calls = []
    original = TrajectoryWriter.add_particles

    def counting(self, ids, *args, **kwargs):
        calls.append(len(ids))
        return original(self, ids, *args, **kwargs)

    monkeypatch.setattr(TrajectoryWriter, "add_particles", counting)
    data = study(
        particles=[fill(8, 0.0, 0.006)],
        walls=box_walls() + [floor()],
        operations=[beads_feed({"kind": "constant", "value": 0.2}, every_steps=10)],
        steps=400, every=100)
    whole, again = run_whole_and_resumed(tmp_path, monkeypatch, data, cut=250,
                                         resumed_at=200)
    inserted = whole.operations[0].inserted_count
    assert inserted > 20
    ds = xr.open_dataset(tmp_path / "whole" / "out.nc")
    times = ds.inserted_at.values[8:]
    steps = np.round(times / DT).astype(int)
    np.testing.assert_allclose(times, steps * DT, rtol=1e-12)
    assert (steps % 10 == 0).all() and len(np.unique(steps)) > 8  # their own times
    # each of the three runs (straight, cut, resumed): the first particles, then one
    # write a frame at most (measured 11 in all; one an insertion made 65)
    frames = 400 // 100 + 1
    assert len(calls) <= 3 * (1 + frames)
    ds_again = xr.open_dataset(tmp_path / "cut" / "out.nc")
    np.testing.assert_array_equal(ds_again.inserted_at.values, ds.inserted_at.values)
    np.testing.assert_array_equal(ds_again.radius.values, ds.radius.values)
