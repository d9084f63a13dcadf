"""Contact statistics and kinetic energy against known answers: four columns of three
spheres resting on a floor (known contacts by material pair and kind; normal forces
from statics: each contact carries the weight of the spheres above it), kinetic energies
from set velocities, and the run's own kinetic energy split by material."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

from granflow.engine.simulation import Simulation
from granflow.interfaces import ContactList
from granflow.io.study import StudyError, load_study
from granflow.tools.analyse import analyse_trajectory, load_analyses
from granflow_analyses.contacts import (
    compressive_forces,
    contact_statistics,
    kinetic_energies,
)

R = 0.005                       # sphere radius [m]
G = 9.81                        # gravity [m/s^2]
DENSITY = {"base": 2500.0, "top": 7800.0}
MASS = {m: d * 4.0 / 3.0 * math.pi * R**3 for m, d in DENSITY.items()}
COLUMNS = [(0.0, 0.0), (3 * R, 0.0), (0.0, 3 * R), (3 * R, 3 * R)]  # a gap of R between
GAP = 1e-4                      # between the spheres of a column at the start [m]


def stack_study() -> dict:
    """Four columns of three spheres on a floor: a ``base`` sphere under two ``top``
    ones, started a little apart, settled by strong damping (a linear spring, so that the
    damping ratio does not fall with the amplitude as Hertz's does)."""
    soft = {"youngs_modulus": 5e6, "poissons_ratio": 0.25}
    return {
        "name": "column-stacks", "seed": 1,
        "materials": {m: {"density": d, **soft} for m, d in DENSITY.items()},
        "interaction_defaults": {"restitution": 0.05, "friction": 0.3},
        "contact": {"type": "linear_spring_dashpot", "normal_stiffness": 2e4},
        "particles": [
            {"type": "explicit", "material": "base", "radius": R,
             "positions": [[x, y, R + GAP] for x, y in COLUMNS]},
            {"type": "explicit", "material": "top", "radius": R,
             "positions": [[x, y, k * (2 * R + GAP) + R + GAP] for x, y in COLUMNS
                           for k in (1, 2)]}],
        "walls": [{"type": "plane", "name": "floor", "point": [0, 0, 0],
                   "normal": [0, 0, 1], "material": "base"}],
        "gravity": [0.0, 0.0, -G],
        "analyses": [{"type": "contact_statistics", "per_particle": True},
                     {"type": "kinetic_energy"}],
        "run": {"dt": 2e-5, "duration": 0.08},
        "output": {"path": "out.nc", "every_steps": 400},
    }


@pytest.fixture(scope="module")
def settled(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("stacks")
    path = tmp / "study.yaml"
    path.write_text(yaml.safe_dump(stack_study(), sort_keys=False))
    sim = Simulation.from_study(load_study(path), output_path=tmp / "out.nc")
    sim.run()
    return tmp / "out.nc"


def test_contact_counts_of_the_stacks_by_pair_and_kind(settled):
    with xr.open_dataset(settled, group="contact_statistics") as ds:
        last = ds.isel(time=-1).load()
        names = list(ds["material_name"].values)
    base, top = names.index("base"), names.index("top")
    counts = last["pair_count"].values
    expect = np.zeros((2, 2), int)
    expect[base, top] = expect[top, base] = 4     # base under top, in each column
    expect[top, top] = 4                          # top on top
    np.testing.assert_array_equal(counts, expect)
    assert int(last["particle_contacts"]) == 8
    np.testing.assert_array_equal(last["wall_count"].values[:, 0],
                                  [4 if m == "base" else 0 for m in names])
    assert int(last["wall_contacts"]) == 4
    np.testing.assert_array_equal(last["particles"].values,
                                  [4 if m == "base" else 8 for m in names])


def test_normal_forces_of_the_stacks_are_the_weights_above(settled):
    # settled (restitution 0.05 over ~40 periods of the slowest mode: what motion is left
    # is at the rounding of the forces), each contact carries the weight of what is
    # above it; 1e-9 leaves room for a slower decay on another platform
    w_base, w_top = MASS["base"] * G, MASS["top"] * G
    floor, base_top, top_top = w_base + 2 * w_top, 2 * w_top, w_top
    with xr.open_dataset(settled, group="contact_statistics") as ds:
        last = ds.isel(time=-1).load()
    rel = 1e-9
    assert float(last["mean_wall_normal_force"]) == pytest.approx(floor, rel=rel)
    assert float(last["max_wall_normal_force"]) == pytest.approx(floor, rel=rel)
    assert float(last["mean_pair_normal_force"]) == pytest.approx(
        (base_top + top_top) / 2, rel=rel)
    assert float(last["max_pair_normal_force"]) == pytest.approx(base_top, rel=rel)
    assert float(last["mean_normal_force"]) == pytest.approx(
        (floor + base_top + top_top) / 3, rel=rel)
    assert float(last["max_normal_force"]) == pytest.approx(floor, rel=rel)
    # the force network, per particle at every frame: the sum of its contacts' forces
    with xr.open_dataset(settled) as root:
        force = root["compressive_force"].isel(time=-1).values
        z = root["position"].isel(time=-1).values[:, 2]
        assert root["compressive_force"].attrs["units"] == "N"
    bottom, middle, upper = z < 2 * R, (z > 2 * R) & (z < 4 * R), z > 4 * R
    np.testing.assert_allclose(force[bottom], floor + base_top, rtol=rel)
    np.testing.assert_allclose(force[middle], base_top + top_top, rtol=rel)
    np.testing.assert_allclose(force[upper], top_top, rtol=rel)


def test_the_first_state_touches_nothing(settled):
    # started apart, nothing touches at first
    with xr.open_dataset(settled, group="contact_statistics") as ds:
        first = ds.isel(time=0).load()
    assert int(first["particle_contacts"]) == 0 and int(first["wall_contacts"]) == 0
    assert np.isnan(float(first["mean_normal_force"]))


def test_kinetic_energy_by_material_sums_to_the_runs_own(settled):
    # free spheres: the analysis' (2/5 m r^2 for the rotation) is the run's own energy
    # (the integrator's inertia), split by material; the columns fall straight, so the
    # top spheres carry their own share and nothing spins
    with xr.open_dataset(settled, group="kinetic_energies") as ds, \
            xr.open_dataset(settled) as root:
        total = ds["kinetic_energy"].values
        np.testing.assert_allclose(total, root["kinetic_energy"].values, rtol=1e-10,
                                   atol=1e-18)
        assert ds["translational"].attrs["units"] == "J"
        assert (ds["particles"].values == [[4, 8]]).all()
        assert total.max() > 1e-6   # the columns did move


def test_granflow_analyse_refuses_contact_statistics_and_runs_kinetic_energy(settled,
                                                                             tmp_path):
    path = tmp_path / "analyses.yaml"
    path.write_text(yaml.safe_dump({"analyses": [{"type": "contact_statistics"}]}))
    with pytest.raises(StudyError, match=r"analyses\[0\]: 'contact_statistics' needs the "
                       r"contact law's forces.*runs only during a run"):
        load_analyses(path)
    path.write_text(yaml.safe_dump({"analyses": [{"type": "kinetic_energy",
                                                  "name": "energy_after"}]}))
    out = analyse_trajectory(settled, path, tmp_path / "after.nc")["path"]
    with xr.open_dataset(out, group="energy_after") as after, \
            xr.open_dataset(settled, group="kinetic_energies") as during:
        np.testing.assert_array_equal(after["translational"].values,
                                      during["translational"].values)
        np.testing.assert_array_equal(after["rotational"].values,
                                      during["rotational"].values)


def test_kinetic_energies_of_set_velocities():
    # E_t = 1/2 m v^2, E_r = 1/2 (2/5 m r^2) w^2, by material; mean speed |v|
    v = np.array([[3.0, 4.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
    w = np.array([[0.0, 0.0, 10.0], [0.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    m = np.array([2.0, 1.0, 4.0])
    r = np.array([0.1, 0.2, 0.5])
    e = kinetic_energies(v, w, m, r, np.array([0, 1, 0]), 3)
    np.testing.assert_allclose(e["translational"], [25.0, 0.5, 0.0])
    np.testing.assert_allclose(e["rotational"], [0.5 * 0.4 * 2 * 0.01 * 100
                                                 + 0.5 * 0.4 * 4 * 0.25 * 4, 0.0, 0.0])
    np.testing.assert_array_equal(e["particles"], [2, 1, 0])
    np.testing.assert_allclose(e["mean_speed"][:2], [2.5, 1.0])
    assert np.isnan(e["mean_speed"][2])


def hand_made_contacts() -> ContactList:
    return ContactList(
        pair_first=np.array([0, 1, 2]), pair_second=np.array([1, 2, 0]),
        pair_overlap=np.full(3, 1e-5),
        pair_point=np.array([[0.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0]]),
        pair_normal_force=np.array([1.0, 2.0, 4.0]),
        wall_particle=np.array([0, 0]), wall_index=np.array([1, 0]),
        wall_overlap=np.full(2, 1e-5), wall_point=np.array([[0.0, 0, 0], [3.0, 0, 0]]),
        wall_normal_force=np.array([8.0, 16.0]))


def test_statistics_of_a_hand_made_contact_list():
    from granflow.geometry.regions import BoxRegion

    c = hand_made_contacts()
    material = np.array([0, 1, 1])
    out = contact_statistics(c, material, 2, 2)
    np.testing.assert_array_equal(out["pair_count"], [[0, 2], [2, 1]])
    np.testing.assert_array_equal(out["wall_count"], [[1, 1], [0, 0]])
    assert out["mean_pair_normal_force"] == pytest.approx(7 / 3)
    assert out["max_normal_force"] == 16.0
    np.testing.assert_allclose(compressive_forces(c, 3), [1 + 4 + 8 + 16, 1 + 2, 2 + 4])
    # a region keeps the contacts whose point lies in it
    box = BoxRegion(lower=[-0.5, -1, -1], upper=[1.5, 1, 1])
    np.testing.assert_array_equal(out["particles"], [1, 2])
    centres = np.array([[0.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0]])
    inside = contact_statistics(c, material, 2, 2, box, centres)
    assert inside["particle_contacts"] == 2 and inside["wall_contacts"] == 1
    np.testing.assert_array_equal(inside["particles"], [1, 1])
    assert inside["mean_wall_normal_force"] == 8.0


def test_live_contacts_across_a_periodic_face(write_study):
    # two spheres closing head-on across the face x = 0 of a periodic x: the one contact
    # is between the two originals (not a ghost), its point next to the first at the
    # face, its normal force the force each sphere feels (nothing else acts)
    from granflow.contact.contact_list import live_contacts

    r = 0.005
    data = {
        "name": "periodic-contact",
        "materials": {"glass": {"density": 2500.0, "youngs_modulus": 1e7,
                                "poissons_ratio": 0.25}},
        "interaction_defaults": {"restitution": 0.6, "friction": 0.5},
        "contact": {"type": "hertz_mindlin"},
        "particles": [{"type": "explicit", "material": "glass", "radius": r,
                       "positions": [[0.0052, 0.03, 0.03], [0.0548, 0.03, 0.03]],
                       "velocities": [[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]}],
        "gravity": [0.0, 0.0, 0.0],
        "periodic": {"x": [0.0, 0.06]},
        "run": {"dt": 2e-6, "steps": 400, "skin": 0.001},
    }
    sim = Simulation.from_study(load_study(write_study(data)))
    for _ in range(150):   # they touch after 100 steps
        sim.step()
    c = live_contacts(sim)
    assert len(c.pair_first) == 1 and len(c.wall_particle) == 0
    assert {int(c.pair_first[0]), int(c.pair_second[0])} == {0, 1}
    st = sim.state
    gap = 2 * r - (st.position[0, 0] + 0.06 - st.position[1, 0])
    assert c.pair_overlap[0] == pytest.approx(gap, rel=1e-9)
    x = float(c.pair_point[0, 0]) % 0.06
    assert min(x, 0.06 - x) < 1e-9   # symmetric: on the face itself
    assert c.pair_normal_force[0] > 0
    for row in (0, 1):
        assert c.pair_normal_force[0] == pytest.approx(
            float(np.linalg.norm(st.force[row])), rel=1e-12)


def test_live_contacts_after_an_operation_changed_things_after_the_step(write_study):
    # a list marked for rebuild after the step (a release, a wall changed) keeps the
    # force pass' pairs: the contacts are still those of the state; particles removed
    # after it re-index the list, and the contacts say so instead of mismatching
    from granflow.contact.contact_list import live_contacts

    data = stack_study()
    del data["analyses"], data["output"]
    sim = Simulation.from_study(load_study(write_study(data)))
    for _ in range(400):
        sim.step()
    before = live_contacts(sim)
    assert len(before.pair_first) == 8 and len(before.wall_particle) == 4
    sim.neighbours.needs_build = True
    again = live_contacts(sim)
    np.testing.assert_array_equal(again.pair_normal_force, before.pair_normal_force)
    top = sim.state.position[: sim.state.n, 2] > 4 * R
    sim.remove(top, 0)
    with pytest.raises(RuntimeError, match="particles were removed after the force pass"):
        live_contacts(sim)
    sim.step()
    assert len(live_contacts(sim).pair_first) == 4   # the next pass: base-top only


def test_a_resumed_run_records_the_same_contacts(tmp_path):
    # the contact statistics and the force network of a run interrupted and resumed from
    # its restart file are those of an uninterrupted run, bit for bit
    from granflow.testing import run_straight_and_resumed

    data = stack_study()
    data["run"]["duration"] = 0.02            # 1000 steps, frames every 400
    data["output"]["checkpoint_interval"] = 0.0
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    run_straight_and_resumed(load_study(path), tmp_path, cut=500, resumed_at=400)
    whole, cut = tmp_path / "whole" / "out.nc", tmp_path / "cut" / "out.nc"
    with xr.open_dataset(whole, group="contact_statistics") as a, \
            xr.open_dataset(cut, group="contact_statistics") as b:
        xr.testing.assert_identical(a.load(), b.load())
    with xr.open_dataset(whole) as a, xr.open_dataset(cut) as b:
        xr.testing.assert_identical(a["compressive_force"].load(),
                                    b["compressive_force"].load())
        assert np.isfinite(a["compressive_force"].values).all()
