"""The output hook (granflow.interfaces.OutputVariable): plugins add per-frame variables and
netCDF groups to the trajectory file; the bodies group, joint-spring statistics, radius per
frame after shrinking, wall torque, servo series; resume with groups; bond energy in the
energy balance of the stability guard."""

from __future__ import annotations

from pathlib import Path

import netCDF4
import numpy as np
import pytest
import xarray as xr
import yaml

from granflow.engine.checkpoint import resume
from granflow.engine.simulation import Simulation
from granflow.geometry.mass_properties import quats_to_matrices
from granflow.interfaces import OutputDeclaration, OutputDimension, OutputVariable, Rows
from granflow.io.output import TrajectoryWriter, describe
from granflow.io.study import load_study

MATERIALS = {
    "coke": {"density": 1050.0, "youngs_modulus": 1e7, "poissons_ratio": 0.22},
    "ore": {"density": 3950.0, "youngs_modulus": 1e6, "poissons_ratio": 0.24},
    "steel": {"density": 7800.0, "youngs_modulus": 1e7, "poissons_ratio": 0.3},
}


def study(particles: list, walls: list | None = None, *, dt: float = 4e-5, steps: int = 100,
          every: int = 25, gravity=(0.0, 0.0, -9.81), operations: list | None = None,
          bonds: list | None = None, checkpoint: bool = False, **extra) -> dict:
    data = {
        "name": "hooks", "seed": 11, "materials": MATERIALS,
        "interaction_defaults": {"restitution": 0.3, "friction": 0.43},
        "contact": {"type": "hertz_mindlin"}, "gravity": list(gravity),
        "particles": particles, "walls": walls or [], "operations": operations or [],
        "run": {"dt": dt, "steps": steps},
        "output": {"path": "out.nc", "every_steps": every, "checkpoint": checkpoint,
                   "checkpoint_interval": 0.0},
        **extra,
    }
    if bonds is not None:
        data["bonds"] = bonds
    ops = data["operations"]
    data["integration"] = [o for o in ops if o.get("type") == "rigid_bodies"]
    data["operations"] = [o for o in ops if o.get("type") != "rigid_bodies"]
    return data


def build(tmp_path: Path, data: dict, out: str = "out.nc") -> Simulation:
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return Simulation.from_study(load_study(path), output_path=tmp_path / out)


def floor() -> dict:
    return {"type": "plane", "name": "floor", "point": [0, 0, 0], "normal": [0, 0, 1],
            "material": "steel"}


def coke(count: int) -> dict:
    return {"type": "bodies", "material": "coke",
            "template": {"kind": "builtin", "name": "adema_coke7"}, "count": count,
            "angular_velocity": [0.0, 0.0, 5.0],
            "region": {"shape": "box", "lower": [-0.06, -0.06, 0.0],
                       "upper": [0.06, 0.06, 0.08]}}


def ore_block(**kw) -> dict:
    """A 3x3x3 softening block of spheres that never touch (r = 0.4 d_p), spinning."""
    a = 0.002
    g = [0.0, a, 2 * a]
    centres = [[x, y, z] for x in g for y in g for z in g]
    return {"type": "bodies", "material": "ore", "rigid": False, "count": 1,
            "template": {"kind": "spheres", "centres": centres, "radii": [0.4 * a] * 27},
            "orientation": "template", "angular_velocity": [0.0, 5.0, 20.0],
            "region": {"shape": "box", "lower": [-0.05, -0.05, -0.05],
                       "upper": [0.05, 0.05, 0.05]}, **kw}


def springs(**material) -> list:
    return [{"type": "joint_springs", "materials": {"ore": {"damping_ratio": 0.0,
                                                            **material}}}]


def run_recording(sim: Simulation, record) -> list:
    """Run to the end writing frames as ``run`` does; ``record(sim)`` at every frame."""
    sim.output.open(sim)
    seen = [record(sim)]
    while sim.step_count < sim.total_steps:
        sim.step()
        sim.output.after_step(sim)
        if sim.is_frame_step():
            seen.append(record(sim))
    sim.close()
    return seen


# --------------------------------------------------------------------------- bodies


def test_bodies_group_equals_the_body_state_at_each_frame(tmp_path):
    sim = build(tmp_path, study([coke(4)], [floor()], steps=100, every=25,
                                operations=[{"type": "rigid_bodies"}]))
    ext = sim.extensions[0]

    def record(s):
        n = ext.n
        return {k: ext.live(k).copy() for k in ("ids", "position", "quaternion",
                                                "velocity", "omega")} | {"n": n}

    seen = run_recording(sim, record)
    path = tmp_path / "out.nc"
    root = xr.open_dataset(path)
    with xr.open_dataset(path, group="bodies") as b:
        assert b.sizes["time"] == len(seen) == 5
        np.testing.assert_array_equal(b["time"].values, root["time"].values)
        for t, state in enumerate(seen):
            ids = state["ids"]
            assert int(b["body_count"][t]) == state["n"] == 4
            # float64 round trip: exactly the values the simulation had
            np.testing.assert_array_equal(b["position"].values[t, ids], state["position"])
            np.testing.assert_array_equal(b["orientation"].values[t, ids], state["quaternion"])
            np.testing.assert_array_equal(b["velocity"].values[t, ids], state["velocity"])
            np.testing.assert_array_equal(b["angular_velocity"].values[t, ids],
                                          state["omega"])
        assert np.abs(b["angular_velocity"].values[:, :, 2]).max() > 1.0  # the spin moved
        # static body data
        np.testing.assert_array_equal(b["body_id"].values, np.arange(4))
        np.testing.assert_array_equal(b["template"].values, ext.live("template"))
        assert [str(v) for v in b["template_name"].values] == [ext.templates[0].name]
        assert int(b["template_member_count"][0]) == 7
        np.testing.assert_array_equal(b["mass"].values, ext.live("mass"))
        np.testing.assert_array_equal(b["principal_inertia"].values, ext.live("inertia"))
        np.testing.assert_array_equal(b["member_count"].values, [7, 7, 7, 7])
        first = b["first_particle"].values
        assert [str(c) for c in b["quaternion_component"].values] == ["w", "x", "y", "z"]
        assert b["position"].attrs["units"] == "m"
        assert b["angular_velocity"].attrs["units"] == "rad s-1"
        # the quaternion convention: member = centre + R(q) body-frame offset, checked
        # against the particle positions of the root group at the last frame
        R = quats_to_matrices(b["orientation"].values[-1])
        x = b["position"].values[-1]
        pos = root["position"].values[-1]
        for k in range(4):
            off = ext.offset[ext.offset_start[k]: ext.offset_start[k] + 7]
            members = pos[first[k]: first[k] + 7]
            np.testing.assert_allclose(members, x[k] + off @ R[k].T, rtol=0, atol=1e-12)
    # each particle's body id (static, root)
    pb = root["particle_body"].values
    np.testing.assert_array_equal(pb, sim.state.live("body"))
    np.testing.assert_array_equal(pb, np.repeat(np.arange(4), 7))
    root.close()


def test_removed_body_reads_nan_and_keeps_its_static_rows(tmp_path):
    sim = build(tmp_path, study([coke(3)], [floor()], steps=40, every=20,
                                operations=[{"type": "rigid_bodies"}]))
    ext = sim.extensions[0]
    sim.output.open(sim)
    for _ in range(20):
        sim.step()
    sim.write_frame()
    mask = np.zeros(sim.state.n, bool)
    mask[int(ext.member_start[1])] = True  # a member of body 1: the body goes whole
    sim.remove(mask, 3)
    sim.step()
    sim.write_frame()
    sim.close()
    with xr.open_dataset(tmp_path / "out.nc", group="bodies") as b:
        assert b["body_count"].values.tolist() == [3, 3, 2]
        assert np.isnan(b["position"].values[2, 1]).all()
        assert np.isfinite(b["position"].values[2, [0, 2]]).all()
        assert b["mass"].values[1] == pytest.approx(b["mass"].values[0], rel=0.5)  # kept
        assert b["body_id"].values.tolist() == [0, 1, 2]


# --------------------------------------------------------------------------- joint springs


def test_joint_spring_statistics_match_the_file_positions(tmp_path):
    sim = build(tmp_path, study([ore_block()], steps=250, every=50, gravity=(0, 0, 0),
                                bonds=springs(stiffness=1.0)))
    bond = sim.bonds[0]
    energies = run_recording(sim, lambda s: bond.energy)
    path = tmp_path / "out.nc"
    with xr.open_dataset(path) as root, xr.open_dataset(path, group="joint_springs") as js:
        pos = root["position"].values
        assert js.sizes["time"] == 6
        assert (js["bond_count"].values == 54).all() and (js["broken_count"].values == 0).all()
        assert [str(m) for m in js["material_name"].values] == ["ore"]
        np.testing.assert_array_equal(js["normal_stiffness"].values, np.ones((6, 1)))
        l0 = np.linalg.norm(bond.r0, axis=1)
        n0 = bond.r0 / l0[:, None]
        for t in range(6):
            d = pos[t, bond.id_i] - pos[t, bond.id_j]
            length = np.linalg.norm(d, axis=1)
            strain = (length - l0) / l0
            n = d / length[:, None]
            shear = np.linalg.norm(n - n0, axis=1)
            assert js["mean_normal_strain"][t] == pytest.approx(strain.mean(), rel=1e-9,
                                                                abs=1e-15)
            assert js["mean_abs_normal_strain"][t] == pytest.approx(np.abs(strain).mean(),
                                                                    rel=1e-9, abs=1e-15)
            assert js["max_normal_strain"][t] == pytest.approx(strain.max(), rel=1e-9,
                                                               abs=1e-15)
            assert js["min_normal_strain"][t] == pytest.approx(strain.min(), rel=1e-9,
                                                               abs=1e-15)
            assert js["mean_shear_strain"][t] == pytest.approx(shear.mean(), rel=1e-9,
                                                               abs=1e-15)
            assert js["max_shear_strain"][t] == pytest.approx(shear.max(), rel=1e-9,
                                                              abs=1e-15)
            # the energy the springs hold at these positions (k_n = k_s = 1 N/m)
            c = (n * n0).sum(axis=1)
            u = float((0.5 * (length - l0) ** 2 + l0**2 * (1 - c)).sum())
            assert js["elastic_energy"][t] == pytest.approx(u, rel=1e-9, abs=1e-20)
            assert js["elastic_energy"][t] == energies[t]
        assert float(js["max_shear_strain"][-1]) > 1e-3  # the block turned: shear grew
        assert js["elastic_energy"].attrs["units"] == "J"


def energy_balance(tmp_path, **material) -> tuple[np.ndarray, Simulation]:
    """``mechanical energy - energy put in - reference`` after every step (what the guard
    compares kinetic energy against), for the spinning undamped block."""
    sim = build(tmp_path, study([ore_block(**material.pop("block", {}))], steps=500,
                                gravity=(0, 0, 0), bonds=springs(**material)))
    sim.output.path = None
    gap = np.empty(sim.total_steps)
    for k in range(sim.total_steps):
        sim.step()
        gap[k] = sim.mechanical_energy - sim.energy_injected - sim.energy_reference
    return gap, sim


def test_joint_spring_energy_is_counted_in_the_energy_balance(tmp_path):
    """The joint springs resist the block's rotation (their reference directions are
    fixed in the world): the spin turns into spring energy and back, 95 % of the
    energy (measured). Counted as potential energy, the balance holds to 5e-5 of the
    reference (measured 4.5e-5; bound 1e-3); without it, the kinetic energy alone would
    look like a gain of up to 95 %."""
    gap, sim = energy_balance(tmp_path, stiffness=1.0)
    ref = sim.energy_reference
    ke = sim.last_stats[0] + sim.last_stats[1]
    assert np.abs(gap).max() < 1e-3 * ref
    assert sim.bonds[0].potential_energy() > 0.0
    assert abs(ke - ref) > 0.05 * ref or sim.bonds[0].energy > 0.05 * ref
    assert sim.energy_injected == 0.0


def test_stiffness_schedule_work_and_broken_bonds_are_booked(tmp_path):
    """A stiffness that triples over the run puts energy into the stretched springs
    (measured 67 % of the reference): booked in energy_injected, the balance holds to
    1.5e-3 of the reference (velocity Verlet's step error with a changing stiffness;
    bound 1e-2). Bonds that break take their energy out: booked too, the balance
    misses by well under the energy they took (measured 8 %; bound 30 %)."""
    gap, sim = energy_balance(tmp_path, schedule=[[0.0, 1.0], [0.02, 3.0]])
    ref = sim.energy_reference
    assert sim.energy_injected > 0.3 * ref
    assert np.abs(gap).max() < 1e-2 * ref

    gap, sim = energy_balance(tmp_path, stiffness=1.0, break_strain=2e-4,
                              block={"angular_velocity": [0.0, 5.0, 40.0]})
    taken = -sim.energy_injected
    assert sim.bonds[0].broken > 10 and taken > 0.01 * sim.energy_reference
    assert np.abs(gap).max() < 0.3 * taken


# --------------------------------------------------------------------------- shrink


def test_radius_and_mass_per_frame_follow_a_shrink(tmp_path):
    r0 = 0.01
    data = study([{"type": "explicit", "material": "steel", "radius": r0,
                   "positions": [[0.02, 0.02, 0.5], [0.08, 0.02, 0.3]]}],
                 dt=2e-4, steps=1750, every=50,
                 operations=[{"type": "shrink", "materials": ["steel"], "lines": [
                     {"height": 0.45, "radius": 0.0075},
                     {"height": 0.35, "scale": 0.5, "keep": "mass"},
                     {"height": 0.2, "remove": True}]}])
    data["run"]["impact_speed"] = 5.0
    sim = build(tmp_path, data)
    st = sim.state
    seen = run_recording(sim, lambda s: {int(i): (float(r), float(m)) for i, r, m in
                                         zip(st.live("ids"), st.live("radius"),
                                             st.live("mass"), strict=True)})
    with xr.open_dataset(tmp_path / "out.nc") as ds:
        r, m = ds["radius_per_frame"].values, ds["mass_per_frame"].values
        assert r.shape == (len(seen), 2)
        for t, live in enumerate(seen):
            for pid in (0, 1):
                if pid in live:
                    assert (r[t, pid], m[t, pid]) == live[pid]
                else:
                    assert np.isnan(r[t, pid]) and np.isnan(m[t, pid])
        # the static radius is the one at insertion; the series shows each stage
        assert (ds["radius"].values == r0).all()
        got = set(np.round(r[np.isfinite(r)], 12).tolist())
        assert {0.01, 0.0075, 0.00375} <= got
        assert ds["radius_per_frame"].attrs["units"] == "m"
        assert ds["mass_per_frame"].attrs["units"] == "kg"
        assert np.isnan(r[-1]).all()  # both gone at the last line


# --------------------------------------------------------------------------- walls


def test_wall_torque_is_minus_the_moment_of_what_the_wall_gives_the_particle(tmp_path):
    """A sphere sliding and spinning on the floor of a box, with rolling resistance: the
    torque on the box about its centre is minus the moment about that point of the
    contact force and torque the sphere received (the sphere touches only the box)."""
    data = study([{"type": "explicit", "material": "steel", "radius": 0.01,
                   "positions": [[0.03, -0.02, 0.0099]], "velocities": [0.5, 0.2, 0.0],
                   "angular_velocities": [3.0, 0.0, 30.0]}],
                 [{"type": "box", "name": "box", "material": "steel",
                   "lower": [-0.1, -0.1, 0.0], "upper": [0.1, 0.1, 0.2]}],
                 dt=2e-6, steps=60, every=20, rolling={"type": "constant_torque"},
                 interaction_defaults={"restitution": 0.3, "friction": 0.43,
                                       "rolling_friction": 0.1})
    sim = build(tmp_path, data)
    st = sim.state
    box = sim.walls[0]
    np.testing.assert_array_equal(box.torque_reference(), [0.0, 0.0, 0.1])

    def record(s):
        o = np.array([0.0, 0.0, 0.1])
        f = st.force[0] - st.mass[0] * s.gravity  # the contact's force on the sphere
        return -(np.cross(st.position[0] - o, f) + st.torque[0]), s.wall_force[0].copy()

    seen = run_recording(sim, record)
    with xr.open_dataset(tmp_path / "out.nc") as ds:
        torque, point = ds["wall_torque"].values, ds["wall_torque_point"].values
        assert ds["wall_torque"].attrs["units"] == "N m"
        for t, (expected, force) in enumerate(seen):
            np.testing.assert_array_equal(ds["wall_force"].values[t, 0], force)
            np.testing.assert_array_equal(point[t, 0], [0.0, 0.0, 0.1])
            np.testing.assert_allclose(torque[t, 0], expected, rtol=1e-10,
                                       atol=1e-14 * np.abs(expected).max())
        # friction and rolling resistance make it more than the normal force's moment
        normal_only = np.cross(np.array([0.03, -0.02, -0.1]), seen[-1][1] * [0, 0, 1])
        assert np.abs(torque[-1, 0] - normal_only).max() > 1e-3 * np.abs(normal_only).max()
    assert "torque on box" in describe(tmp_path / "out.nc")


def test_writing_frames_changes_no_result(tmp_path):
    """The torque pass (and every frame_output) only reads the simulation: a run that
    writes a frame every step ends bit for bit where one without output does. Spheres
    sliding and rolling on the floor of a box keep tangential spring history."""
    rng = np.random.default_rng(3)
    xy = rng.uniform(-0.08, 0.08, (6, 2))
    data = study([{"type": "explicit", "material": "steel", "radius": 0.01,
                   "positions": [[float(x), float(y), 0.00999] for x, y in xy],
                   "velocities": (rng.uniform(-0.05, 0.05, (6, 3)) * [1, 1, 0]).round(4)
                   .tolist(),
                   "angular_velocities": rng.uniform(-5, 5, (6, 3)).round(3).tolist()}],
                 [{"type": "box", "name": "box", "material": "steel",
                   "lower": [-0.1, -0.1, 0.0], "upper": [0.1, 0.1, 0.2]}],
                 dt=1e-5, steps=200, every=1, rolling={"type": "epsd"},
                 interaction_defaults={"restitution": 0.3, "friction": 0.43,
                                       "rolling_friction": 0.1})
    quiet = build(tmp_path, data, "quiet.nc")
    quiet.output.path = None
    quiet.run()
    loud = build(tmp_path, data, "loud.nc")
    loud.run()
    assert loud.output.frames_written == 201 and loud.wall_contact_count >= 5
    for name in ("position", "velocity", "angular_velocity"):
        np.testing.assert_array_equal(quiet.state.live(name), loud.state.live(name))
    with xr.open_dataset(tmp_path / "loud.nc") as ds:
        assert np.isfinite(ds["wall_torque"].values).all()


def test_servo_plate_series(tmp_path):
    L = 0.04
    data = study([{"type": "random_fill", "material": "steel",
                   "region": {"shape": "box", "lower": [0, 0, 0], "upper": [L, L, 0.03]},
                   "size": {"kind": "uniform", "of": "diameter", "min": 0.0045,
                            "max": 0.0055}, "count": 30}],
                 [{"type": "box", "name": "cell", "material": "steel", "lower": [0, 0, 0],
                   "upper": [L, L, 0.2], "open_top": True},
                  {"type": "plane", "name": "lid", "material": "steel",
                   "point": [0, 0, 0.04], "normal": [0, 0, -1]}],
                 dt=2e-5, steps=200, every=50,
                 operations=[{"type": "servo_wall", "walls": ["lid"], "direction": [0, 0, -1],
                              "pressure": 500.0, "area": L * L, "gain": 0.02,
                              "max_speed": 0.1}])
    sim = build(tmp_path, data)
    servo = sim.operations[0]
    seen = run_recording(sim, lambda s: (servo.measured(s), servo.velocity,
                                         servo.displacement))
    with xr.open_dataset(tmp_path / "out.nc", group="servo_lid") as g:
        assert g.attrs["walls"] == "lid"
        assert (g["target_pressure"].values == 500.0).all()
        np.testing.assert_allclose(g["target_force"].values, 500.0 * L * L, rtol=1e-12)
        f, v, x = map(np.array, zip(*seen, strict=True))
        np.testing.assert_array_equal(g["force"].values, f)
        np.testing.assert_array_equal(g["pressure"].values, f / (L * L))
        np.testing.assert_array_equal(g["velocity"].values, v)
        np.testing.assert_array_equal(g["displacement"].values, x)
        assert x[-1] > 0.0  # the lid advanced towards the bed
        assert g["pressure"].attrs["units"] == "Pa"


# --------------------------------------------------------------------------- what is not there


def test_a_study_without_bodies_or_shrinking_adds_nothing(tmp_path):
    data = study([{"type": "explicit", "material": "steel", "radius": 0.01,
                   "positions": [[0.0, 0.0, 0.02]]}], [floor()], steps=20, every=10)
    sim = build(tmp_path, data)
    sim.run()
    assert sim.output.hook_sources == []
    path = tmp_path / "out.nc"
    with netCDF4.Dataset(path) as nc:
        assert dict(nc.groups) == {}
        assert "particle_body" not in nc.variables
        assert "radius_per_frame" not in nc.variables
        assert "wall_torque" in nc.variables  # a kernel variable: every study with walls
    with pytest.raises(OSError):
        xr.open_dataset(path, group="bodies")
    assert "groups" not in describe(path)


# --------------------------------------------------------------------------- resume


def test_resume_truncates_and_continues_the_groups(tmp_path):
    """Bodies, joint springs: a run interrupted two frames after its last checkpoint and
    resumed gives the same file as one run straight through (the checkpoint continues bit
    for bit; the truncation copies every group)."""
    data = study([coke(3), ore_block(region={"shape": "box", "lower": [0.1, 0.1, 0.01],
                                             "upper": [0.14, 0.14, 0.05]})],
                 [floor()], steps=300, every=50, checkpoint=True,
                 operations=[{"type": "rigid_bodies"}], bonds=springs(stiffness=1.0))
    straight = build(tmp_path, data, "straight.nc")
    straight.run()

    cut = build(tmp_path, data, "cut.nc")
    cut.output.open(cut)
    while cut.step_count < 250:
        cut.step()
        if cut.step_count == 200:
            cut.output.checkpoint_enabled = False  # the last checkpoint was at step 150
        cut.output.after_step(cut)
    cut.output.writer.close()  # "killed" with frames 200 and 250 past its checkpoint
    with xr.open_dataset(tmp_path / "cut.nc", group="bodies") as b:
        assert b.sizes["time"] == 6

    again = build(tmp_path, data, "cut.nc")
    assert resume(again) and again.step_count == 150
    with xr.open_dataset(tmp_path / "cut.nc", group="bodies") as b:
        assert b.sizes["time"] == 4  # frames 0, 50, 100, 150
    again.run()

    a, b = tmp_path / "straight.nc", tmp_path / "cut.nc"
    for group in (None, "bodies", "joint_springs"):
        with xr.open_dataset(a, group=group) as x, xr.open_dataset(b, group=group) as y:
            assert set(x.variables) == set(y.variables)
            assert x.sizes["time"] == y.sizes["time"] == 7
            for name in x.variables:
                if x[name].dtype.kind in "fiu":
                    np.testing.assert_array_equal(x[name].values, y[name].values,
                                                  err_msg=f"{group}/{name}")
    tree = xr.open_datatree(b)
    assert {"bodies", "joint_springs"} <= set(tree.children)
    tree.close()
    text = describe(b)
    assert "bodies (body: 3" in text and "joint_springs" in text


# --------------------------------------------------------------------------- the hook itself


def writer(path: Path, outputs, **kw) -> TrajectoryWriter:
    return TrajectoryWriter(path, study_text="name: t\n", study_name="t", seed=1,
                            plugins="", material_names=["m"], wall_names=[],
                            outputs=outputs, **kw)


def frame(w: TrajectoryWriter, t: float, ids, extra: dict) -> None:
    ids = np.asarray(ids, dtype=np.int64)
    z = np.zeros((len(ids), 3))
    w.write_frame(time=t, step=int(10 * t), ids=ids, position=z + t, velocity=z,
                  angular_velocity=z, ke_translational=0.0, ke_rotational=0.0,
                  contact_count=0, wall_contact_count=0, wall_force=np.zeros((0, 3)),
                  extra=extra)


DECL = OutputDeclaration(
    dimensions=[OutputDimension("things/thing"), OutputDimension("things/pair", 2)],
    variables=[
        OutputVariable("tag", ("particle",), "1", "a static per-particle tag", "i8"),
        OutputVariable("size_now", ("time", "particle"), "m", "size per frame"),
        OutputVariable("things/count", ("time",), "1", "things present", "i8"),
        OutputVariable("things/where", ("time", "thing", "pair"), "m", "a pair per thing"),
        OutputVariable("things/name", ("pair",), "1", "pair names", "str"),
    ],
    static={"things/name": ["a", "b"]},
    group_attrs={"things": {"note": "test"}},
)


def test_hook_writer_pads_keeps_static_rows_and_truncates_groups(tmp_path):
    path = tmp_path / "h.nc"
    with writer(path, [DECL, DECL]) as w:  # the same declaration twice is one
        w.add_particles([0, 1], 1.0, 1.0, 0, inserted_at=0.0)
        frame(w, 0.0, [0, 1], {"tag": Rows(np.array([0, 1]), np.array([5, 6])),
                               "size_now": Rows(np.array([1, 0]), np.array([0.2, 0.1])),
                               "things/count": 1,
                               "things/where": Rows(np.array([0]), np.array([[1.0, 2.0]]))})
        w.add_particles([2, 3], 1.0, 1.0, 0, inserted_at=0.1)
        frame(w, 0.1, [2, 3], {"tag": Rows(np.array([2, 3]), np.array([7, 8])),
                               "size_now": Rows(np.array([3, 2]), np.array([0.4, 0.3])),
                               "things/count": 2,
                               "things/where": Rows(np.array([2, 0]),
                                                    np.array([[5.0, 6.0], [3.0, 4.0]]))})
        frame(w, 0.2, [3], {"size_now": Rows(np.array([3]), np.array([0.5])),
                            "things/count": 1})  # "where" missing: written as fill
    with xr.open_dataset(path) as ds:
        assert ds["tag"].values.tolist() == [5, 6, 7, 8]  # rows of gone ids kept
        s = ds["size_now"].values
        np.testing.assert_array_equal(s[0], [0.1, 0.2, np.nan, np.nan])
        np.testing.assert_array_equal(s[1], [np.nan, np.nan, 0.3, 0.4])
        np.testing.assert_array_equal(s[2], [np.nan, np.nan, np.nan, 0.5])
    with xr.open_dataset(path, group="things") as g:
        assert g.attrs["note"] == "test"
        assert g["time"].values.tolist() == [0.0, 0.1, 0.2]
        assert g["count"].values.tolist() == [1, 2, 1]
        assert [str(v) for v in g["name"].values] == ["a", "b"]
        wh = g["where"].values
        assert wh.shape == (3, 3, 2)
        np.testing.assert_array_equal(wh[0], [[1, 2], [np.nan] * 2, [np.nan] * 2])
        np.testing.assert_array_equal(wh[1], [[3, 4], [np.nan] * 2, [5, 6]])
        assert np.isnan(wh[2]).all()

    # resume after frame 1 (checkpoint at t = 0.05): frame 2 and the particles inserted
    # after the checkpoint go, the groups stay readable, and appending continues
    with writer(path, [DECL], mode="a", keep_frames=1, checkpoint_time=0.05) as w:
        assert w.frames_written == 1 and w.particles_in_file == 2
        frame(w, 0.1, [0], {"size_now": Rows(np.array([0]), np.array([0.9])),
                            "things/count": 3})
    with xr.open_dataset(path) as ds:
        np.testing.assert_array_equal(ds["size_now"].values,
                                      [[0.1, 0.2], [0.9, np.nan]])
        assert ds["tag"].values.tolist() == [5, 6]
    with xr.open_dataset(path, group="things") as g:
        assert g["count"].values.tolist() == [1, 3]
        assert g["time"].values.tolist() == [0.0, 0.1]
        assert g.sizes["thing"] == 3  # a group's own dimension keeps its length
        np.testing.assert_array_equal(g["where"].values[0, 0], [1, 2])
    assert "things (thing: 3, pair: 2)" in describe(path)


def test_particle_rows_added_between_frames_read_as_fill(tmp_path):
    """The netCDF-C extent problem of two unlimited dimensions (see _extend_vectors) for
    a plugin's (time, particle) variable: particles added after a frame read as NaN in
    that frame, also from a file whose next frame was never written."""
    path = tmp_path / "h.nc"
    w = writer(path, [DECL])
    w.add_particles([0], 1.0, 1.0, 0, inserted_at=0.0)
    frame(w, 0.0, [0], {"size_now": Rows(np.array([0]), np.array([0.1])),
                        "things/count": 0})
    w.add_particles(np.arange(1, 40), 1.0, 1.0, 0, inserted_at=0.1)
    w.sync()
    with xr.open_dataset(path) as ds:
        s = ds["size_now"].values
        assert s.shape == (1, 40) and s[0, 0] == 0.1 and np.isnan(s[0, 1:]).all()
    w.close()


@pytest.mark.parametrize("bad, message", [
    ([OutputVariable("x", ("time",), "m", "x"), OutputVariable("x", ("time",), "s", "x")],
     "declared twice"),
    ([OutputVariable("position", ("time",), "m", "x")], "variable of the writer"),
    ([OutputVariable("g/x", ("time", "nope"), "m", "x")], "not declared"),
    ([OutputVariable("g/x", ("particle", "time"), "m", "x")], "time must be the first"),
    ([OutputVariable("x", ("time",), "", "x")], "no units"),
    ([OutputVariable("x", ("time",), "1", "x", "str")], "must be static"),
])
def test_hook_declarations_are_checked(tmp_path, bad, message):
    with pytest.raises(ValueError, match=message):
        writer(tmp_path / "bad.nc", [OutputDeclaration(variables=bad)])
    assert not (tmp_path / "bad.nc").exists()


def test_undeclared_frame_values_are_refused(tmp_path):
    with writer(tmp_path / "h.nc", [DECL]) as w:
        w.add_particles([0], 1.0, 1.0, 0, inserted_at=0.0)
        with pytest.raises(ValueError, match="undeclared"):
            frame(w, 0.0, [0], {"things/nothing": 1.0})


def test_resuming_a_file_without_the_plugins_variables_adds_them(tmp_path):
    """A file written before a plugin declared its variables (an older granflow): on
    resume they are added, earlier frames reading as fill."""
    path = tmp_path / "old.nc"
    with writer(path, []) as w:
        w.add_particles([0, 1], 1.0, 1.0, 0, inserted_at=0.0)
        frame(w, 0.0, [0, 1], {})
        frame(w, 0.1, [0, 1], {})
    with writer(path, [DECL], mode="a") as w:
        frame(w, 0.2, [1], {"size_now": Rows(np.array([1]), np.array([0.7])),
                            "things/count": 4})
    with xr.open_dataset(path) as ds:
        np.testing.assert_array_equal(ds["size_now"].values,
                                      [[np.nan, np.nan], [np.nan, np.nan], [np.nan, 0.7]])
    with xr.open_dataset(path, group="things") as g:
        assert g["count"].values[-1] == 4 and g["time"].values[-1] == 0.2
        assert np.isnan(g["time"].values[:2]).all()


# --------------------------------------------------------------------------- first frame


def test_first_frame_energy_of_a_spinning_clump_is_its_rotational_energy(tmp_path):
    """A clump that only spins (adema_coke7, omega = 10 rad/s about z, no gravity, no
    contact): frame 0 must report 1/2 omega . L of the body, all rotational. It used to
    count each member as a free sphere of its own mass (6.21e-5 J, of which 4.29e-5 J
    "translational", against 5.85e-5 J); frames after the first were right."""
    one = dict(coke(1), angular_velocity=[0.0, 0.0, 10.0], orientation="template",
               region={"shape": "box", "lower": [-0.2, -0.2, -0.2], "upper": [0.2, 0.2, 0.2]})
    sim = build(tmp_path, study([one], steps=10, every=5, gravity=(0.0, 0.0, 0.0),
                                operations=[{"type": "rigid_bodies"}]))
    sim.run()
    ext = sim.extensions[0]
    w = np.array([0.0, 0.0, 10.0])
    R = quats_to_matrices(ext.quaternion[:1])[0]
    expected = 0.5 * w @ (R @ np.diag(ext.inertia[0]) @ R.T) @ w
    with xr.open_dataset(tmp_path / "out.nc") as ds:
        ke_t = ds["kinetic_energy_translational"].values
        ke_r = ds["kinetic_energy_rotational"].values
    # free rotation about a principal axis conserves the energy to round-off
    assert ke_t[0] == pytest.approx(0.0, abs=1e-15)
    assert ke_r[0] == pytest.approx(expected, rel=1e-12)
    np.testing.assert_allclose(ke_r, expected, rtol=1e-9)
