"""Per-particle fields plugins register (``sim.register_field``): carried through
insertion, removal and compaction, kept by restart files, written to the frames."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from conftest import glass_spheres_study

from granflow.engine.state import ParticleState
from granflow.interfaces import ParticleBatch


def batch(k: int, x0: float = 0.0) -> ParticleBatch:
    pos = np.column_stack([x0 + 0.01 * np.arange(k), np.zeros(k), np.zeros(k)])
    return ParticleBatch(pos, np.full(k, 1e-3), np.zeros(k, np.int32))


def test_a_field_follows_its_particles_through_insertion_growth_and_removal():
    st = ParticleState(16)
    st.add(batch(10), np.array([2500.0]), 0.0)
    drag = st.register_field("drag", 3, default=0.0)
    assert drag.shape == (16, 3)
    st.drag[:10] = np.arange(30.0).reshape(10, 3)  # row k holds 3k, 3k+1, 3k+2
    st.register_field("tag", 0, np.int64, default=-7)
    st.tag[:10] = st.ids[:10] * 100
    st.add(batch(20, 1.0), np.array([2500.0]), 0.0)  # grows past the capacity
    assert st.capacity >= 30
    np.testing.assert_array_equal(st.drag[:10], np.arange(30.0).reshape(10, 3))
    np.testing.assert_array_equal(st.drag[10:30], 0.0)  # the default for new particles
    np.testing.assert_array_equal(st.tag[10:30], -7)
    mask = np.zeros(30, bool)
    mask[[0, 3, 4, 12]] = True
    st.remove(mask)
    kept = np.delete(np.arange(30), [0, 3, 4, 12])
    np.testing.assert_array_equal(st.ids[: st.n], kept)
    old = kept[kept < 10]
    np.testing.assert_array_equal(st.drag[: len(old)], np.arange(30.0).reshape(10, 3)[old])
    np.testing.assert_array_equal(st.tag[: len(old)], old * 100)


def test_registering_twice_returns_the_field_and_a_clash_is_an_error():
    st = ParticleState(16)
    a = st.register_field("gas_velocity", 3)
    assert st.register_field("gas_velocity", 3) is a
    with pytest.raises(ValueError, match="registered already"):
        st.register_field("gas_velocity", 1)
    with pytest.raises(ValueError, match="new identifier"):
        st.register_field("position", 3)


def _study(tmp_path, steps=40):
    import yaml

    data = glass_spheres_study(
        "fields", 3, [[0.0, 0.0, 0.002 * k] for k in range(1, 6)],
        walls=[{"type": "plane", "name": "floor", "point": [0, 0, 0],
                "normal": [0, 0, 1], "material": "glass"}],
        run={"dt": 1e-6, "steps": steps},
        output={"path": str(tmp_path / "out.nc"), "every_steps": 10,
                "checkpoint_interval": 0.0})
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_a_field_with_units_is_written_and_kept_by_the_restart_file(tmp_path):
    from granflow.engine.checkpoint import load_checkpoint, save_checkpoint
    from granflow.engine.simulation import Simulation
    from granflow.io.study import load_study

    loaded = load_study(_study(tmp_path))
    sim = Simulation.from_study(loaded)
    sim.register_field("heat", 0, units="J", long_name="heat received")
    sim.state.heat[: sim.state.n] = 1.5 * np.arange(sim.state.n)
    sim.run()
    with xr.open_dataset(tmp_path / "out.nc") as ds:
        heat = ds["heat"]
        assert heat.dims == ("time", "particle") and heat.attrs["units"] == "J"
        np.testing.assert_array_equal(heat.values[-1], 1.5 * np.arange(5))
    save_checkpoint(sim, tmp_path / "r.npz")
    again = Simulation.from_study(loaded)
    again.register_field("heat", 0, units="J", long_name="heat received")
    load_checkpoint(again, tmp_path / "r.npz")
    np.testing.assert_array_equal(again.state.heat[:5], 1.5 * np.arange(5))
    # a restart file of a simulation without the field cannot restore it: refused
    bare = Simulation.from_study(loaded)
    save_checkpoint(bare, tmp_path / "bare.npz")
    with pytest.raises(ValueError, match="no particle field 'heat'"):
        load_checkpoint(again, tmp_path / "bare.npz")
