"""Physics through the full simulation: study file -> Simulation -> steps.

The contact-law kernels are tested on their own in test_contact_laws.py (with
granflow.testing's two-body driver); these tests check that the time loop, the material
table, the neighbour list, the wall geometry and the rolling law put together give the
analytic results: Hertz contact time and overlap, restitution, energy conservation,
rolling resistance, mesh walls that behave like planes, the stability guard and free fall.

Every study is built as a dict, written to YAML in ``tmp_path`` and loaded with
:func:`granflow.io.study.load_study`, exactly as ``granflow run`` would.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from granflow.engine.simulation import InstabilityError, Simulation
from granflow.io.study import load_study

# A soft glass-like grain (DEM-typical reduced modulus keeps the steps few) and a stiffer
# steel-like wall material, so that E* mixes two materials.
GRAIN = {"density": 2500.0, "youngs_modulus": 1.0e8, "poissons_ratio": 0.25}
WALL = {"density": 7800.0, "youngs_modulus": 2.0e8, "poissons_ratio": 0.3}
FLOOR = {"type": "plane", "name": "floor", "point": [0.0, 0.0, 0.0],
         "normal": [0.0, 0.0, 1.0], "material": "wall"}


def build(write_study, data: dict) -> Simulation:
    return Simulation.from_study(load_study(write_study(data)))


def sphere_mass(radius: float, density: float) -> float:
    return density * 4.0 / 3.0 * math.pi * radius**3


def e_star(a: dict, b: dict) -> float:
    """Effective Young's modulus of two materials (Hertz)."""
    return 1.0 / ((1.0 - a["poissons_ratio"] ** 2) / a["youngs_modulus"]
                  + (1.0 - b["poissons_ratio"] ** 2) / b["youngs_modulus"])


def hertz_contact_time(m: float, r: float, e: float, v: float) -> float:
    """Elastic Hertz contact duration t_c = 2.868 (m*^2 / (R* E*^2 v))^(1/5)."""
    return 2.868 * (m**2 / (r * e**2 * v)) ** 0.2


def hertz_max_overlap(m: float, r: float, e: float, v: float) -> float:
    """Elastic Hertz peak overlap (15 m* v^2 / (16 E* sqrt(R*)))^(2/5)."""
    return (15.0 * m * v**2 / (16.0 * e * math.sqrt(r))) ** 0.4


def base_study(name: str, materials: dict, interactions: list, contact: dict | None = None,
               **extra) -> dict:
    data = {"name": name, "seed": 1, "materials": materials, "interactions": interactions,
            "contact": contact or {"type": "hertz_mindlin"}, "gravity": [0.0, 0.0, 0.0],
            "run": {"dt": 1e-6, "steps": 1}}
    data.update(extra)
    return data


def kinetic_energy(sim: Simulation) -> float:
    st = sim.state
    n = st.n
    return 0.5 * float((st.mass[:n, None] * st.velocity[:n] ** 2).sum()
                       + (st.inertia[:n, None] * st.angular_velocity[:n] ** 2).sum())


# --------------------------------------------------------------------------- (a) Hertz


def _head_on(geometry: str, dt_fraction: float, onset_phase: float, restitution: float = 1.0,
             speed: float = 1.0):
    """A head-on collision at closing speed ``speed``: two unequal glass spheres, or one
    sphere falling onto a steel plane (no gravity). Returns (study, R*, m*, E*, t_c);
    dt is ``dt_fraction`` of the elastic contact time and the first touch falls
    ``onset_phase`` of the way into a step."""
    r0, r1 = 0.005, 0.004
    if geometry == "pair":
        m0, m1 = sphere_mass(r0, GRAIN["density"]), sphere_mass(r1, GRAIN["density"])
        r_eff, m_eff, e_eff = r0 * r1 / (r0 + r1), m0 * m1 / (m0 + m1), e_star(GRAIN, GRAIN)
    else:
        r_eff, m_eff, e_eff = r0, sphere_mass(r0, GRAIN["density"]), e_star(GRAIN, WALL)
    t_c = hertz_contact_time(m_eff, r_eff, e_eff, speed)
    dt = dt_fraction * t_c
    gap = (3.0 + onset_phase) * speed * dt
    inter = [{"materials": ["glass", "glass"], "restitution": restitution, "friction": 0.0},
             {"materials": ["glass", "wall"], "restitution": restitution, "friction": 0.0}]
    data = base_study("head-on", {"glass": GRAIN, "wall": WALL}, inter,
                      walls=[FLOOR])
    if geometry == "pair":
        # centre-of-mass frame along x, well above the floor
        v0 = speed * m1 / (m0 + m1)
        v1 = -speed * m0 / (m0 + m1)
        data["particles"] = [{"type": "explicit", "material": "glass", "radii": [r0, r1],
                              "positions": [[0.0, 0.0, 0.1], [r0 + r1 + gap, 0.0, 0.1]],
                              "velocities": [[v0, 0.0, 0.0], [v1, 0.0, 0.0]]}]
    else:
        data["particles"] = [{"type": "explicit", "material": "glass", "radius": r0,
                              "positions": [[0.0, 0.0, r0 + gap]],
                              "velocities": [[0.0, 0.0, -speed]]}]
    data["run"] = {"dt": dt, "steps": 1}
    return data, r_eff, m_eff, e_eff, t_c


def _overlap(sim: Simulation, geometry: str) -> float:
    st = sim.state
    if geometry == "pair":
        return float(st.radius[0] + st.radius[1]
                     - np.linalg.norm(st.position[0] - st.position[1]))
    return float(st.radius[0] - st.position[0, 2])


def _normal_velocity(sim: Simulation, geometry: str) -> float:
    """Separating speed along the collision normal (> 0 when moving apart)."""
    st = sim.state
    if geometry == "pair":
        return float(st.velocity[1, 0] - st.velocity[0, 0])
    return float(st.velocity[0, 2])


def collide(sim: Simulation, geometry: str, max_steps: int = 100_000) -> dict:
    """Step ``sim`` through one collision, reading the state after every step.

    Touch and separation times are interpolated linearly between the steps where the
    overlap changes sign (the flight before and after is force-free, hence linear);
    the peak overlap is the largest sampled one. Two more steps after separation give
    the free-flight velocities."""
    overlaps = [_overlap(sim, geometry)]
    t_touch = math.nan
    for step in range(1, max_steps + 1):
        sim.step()
        delta = _overlap(sim, geometry)
        prev = overlaps[-1]
        overlaps.append(delta)
        if math.isnan(t_touch):
            if delta > 0.0:
                t_touch = (step - 1 + prev / (prev - delta)) * sim.dt
        elif delta <= 0.0:
            t_sep = (step - 1 + prev / (prev - delta)) * sim.dt
            break
    else:
        raise AssertionError(f"no separation within {max_steps} steps")
    sim.step()
    sim.step()
    return {"contact_time": t_sep - t_touch, "max_overlap": max(overlaps),
            "steps": step, "separation_speed": _normal_velocity(sim, geometry)}


@pytest.mark.parametrize("geometry", ["pair", "wall"])
@pytest.mark.parametrize("dt_fraction", [0.02, 0.01])
@pytest.mark.parametrize("onset_phase", [0.1, 0.5, 0.9])
def test_hertz_head_on_contact_time_and_overlap(write_study, geometry, dt_fraction,
                                                onset_phase):
    speed = 1.0
    data, r_eff, m_eff, e_eff, t_c = _head_on(geometry, dt_fraction, onset_phase,
                                              speed=speed)
    sim = build(write_study, data)
    got = collide(sim, geometry)
    d_max = hertz_max_overlap(m_eff, r_eff, e_eff, speed)
    # 1 %: the requested accuracy. Measured at dt = 2 % of t_c (worst of the three
    # phases): contact time 1.2e-4, peak overlap 3.7e-4 (sampling the peak at 2 % of t_c
    # can miss it by up to (pi * 0.02)^2 / 8 = 5e-4), so the bound has a wide margin yet
    # catches a wrong E*, R* or m* (each enters with a power >= 1/5: a 5 % error in one
    # moves t_c by >= 1 %).
    assert got["contact_time"] == pytest.approx(t_c, rel=0.01)
    assert got["max_overlap"] == pytest.approx(d_max, rel=0.01)
    # e = 1: the elastic collision gives the speed back (measured within 3.4e-5 at 2 %).
    assert got["separation_speed"] == pytest.approx(speed, rel=1e-3)


# --------------------------------------------------------------------------- (b) restitution

RESTITUTIONS = (0.1, 0.3, 0.5, 0.7, 0.9)
#: dt as a fraction of the shortest (damped) contact time in the study. Velocity Verlet
#: with a dashpot has an O(dt) error in e, which depends on where in a step the touch
#: falls: at 2 % of t_c the full simulation gives up to -2.8 % (Hertz) and -2.1 %
#: (linear) for e = 0.1, too much for 1 %; at 0.2 % the worst measured is -0.28 %.
RESTITUTION_DT_FRACTION = 0.002


def _restitution_study(law: dict) -> tuple[dict, list]:
    """One simulation holding ten independent head-on collisions: for each e a pair of
    spheres of material ``g<k>`` (restitution e with itself) and a sphere falling on the
    floor (restitution e with the wall), far apart from each other, each touching at a
    different phase of a step. Returns the study (dt still to be set) and
    (geometry, e, indices, phase) per collision."""
    r, speed = 0.005, 1.0
    mats = {f"g{k}": dict(GRAIN) for k in range(len(RESTITUTIONS))}
    mats["wall"] = WALL
    inter = []
    for k, e in enumerate(RESTITUTIONS):
        inter.append({"materials": [f"g{k}", f"g{k}"], "restitution": e, "friction": 0.0})
        inter.append({"materials": [f"g{k}", "wall"], "restitution": e, "friction": 0.0})
    data = base_study("restitution", mats, inter, contact=law, walls=[FLOOR],
                      interaction_defaults={"restitution": 0.5, "friction": 0.0})
    data["particles"] = []
    collisions = []
    index = 0
    for k, e in enumerate(RESTITUTIONS):
        phase = 0.1 + 0.2 * k
        data["particles"].append(
            {"type": "explicit", "material": f"g{k}", "radius": r,
             "positions": [[0.0, 0.1 * k, 0.2], [2 * r, 0.1 * k, 0.2]],  # gap set later
             "velocities": [[0.5 * speed, 0.0, 0.0], [-0.5 * speed, 0.0, 0.0]]})
        collisions.append(("pair", e, (index, index + 1), phase))
        index += 2
        data["particles"].append(
            {"type": "explicit", "material": f"g{k}", "radius": r,
             "positions": [[0.5, 0.1 * k, r]], "velocities": [[0.0, 0.0, -speed]]})
        collisions.append(("wall", e, (index,), phase))
        index += 1
    return data, collisions


@pytest.mark.parametrize("law", [{"type": "hertz_mindlin"},
                                 {"type": "linear_spring_dashpot",
                                  "normal_stiffness": 2.0e4}],
                         ids=["hertz_mindlin", "linear_spring_dashpot"])
def test_restitution_obtained_equals_requested(write_study, law):
    data, collisions = _restitution_study(law)
    # the laws' own contact times (shorter than the elastic ones when damped) set dt
    probe = build(write_study, {**data, "run": {"dt": 1e-9, "steps": 1}})
    st = probe.state
    r, m = float(st.radius[0]), float(st.mass[0])
    times = []
    for k in range(len(RESTITUTIONS)):
        times.append(probe.contact_law.contact_time(k, k, r / 2, m / 2, 1.0))
        times.append(probe.contact_law.contact_time(k, len(RESTITUTIONS), r, m, 1.0))
    dt = float(RESTITUTION_DT_FRACTION * min(times))
    for (geometry, _e, _idx, phase), spec in zip(
            collisions, data["particles"], strict=True):
        gap = (3.0 + phase) * 1.0 * dt
        if geometry == "pair":
            spec["positions"][1][0] = 2 * r + gap
        else:
            spec["positions"][0][2] = r + gap
    data["run"] = {"dt": dt, "steps": 1}
    sim = build(write_study, data)
    steps = int(1.2 * max(times) / dt) + 10
    for _ in range(steps):
        sim.step()
    vel = sim.state.velocity
    assert sim.contact_count == 0 and sim.wall_contact_count == 0, "a collision is not over"
    report = []
    for geometry, e, idx, phase in collisions:
        if geometry == "pair":
            got = float(vel[idx[1], 0] - vel[idx[0], 0])
        else:
            got = float(vel[idx[0], 2])
        report.append((geometry, e, phase, got))
    bad = [f"{g} e={e}: {got:.5f} ({(got - e) / e:+.3%})" for g, e, _p, got in report
           if not abs(got - e) <= 0.01 * e]
    # 1 % (relative) at dt = 0.2 % of the contact time: the worst error measured here is
    # -0.22 % (Hertz, e = 0.1; linear: +0.04 %), so a calibration 1 % off fails.
    assert not bad, f"restitution off by more than 1 % at dt = {dt:.3g} s: {bad}"


# --------------------------------------------------------------------------- (c) energy


def _oblique(geometry: str, law: dict, dt_fraction: float) -> dict:
    """e = 1, mu = 0: a 30 degree oblique impact of spinning spheres."""
    r, speed, angle = 0.005, 1.0, math.radians(30.0)
    vn, vt = speed * math.cos(angle), speed * math.sin(angle)
    m = sphere_mass(r, GRAIN["density"])
    r_eff, m_eff = (r / 2, m / 2) if geometry == "pair" else (r, m)
    e_eff = e_star(GRAIN, GRAIN if geometry == "pair" else WALL)
    if law["type"] == "hertz_mindlin":
        t_c = hertz_contact_time(m_eff, r_eff, e_eff, vn)
    else:
        t_c = math.pi * math.sqrt(m_eff / law["normal_stiffness"])
    dt = dt_fraction * t_c
    gap = 3.37 * vn * dt
    inter = [{"materials": ["glass", "glass"], "restitution": 1.0, "friction": 0.0},
             {"materials": ["glass", "wall"], "restitution": 1.0, "friction": 0.0}]
    data = base_study("energy", {"glass": GRAIN, "wall": WALL}, inter, contact=law,
                      walls=[FLOOR])
    spin = [0.0, 300.0, 100.0]
    if geometry == "pair":
        data["particles"] = [{
            "type": "explicit", "material": "glass", "radius": r,
            "positions": [[0.0, 0.0, 0.1], [0.0, 0.0, 0.1 + 2 * r + gap]],
            "velocities": [[0.5 * vt, 0.0, 0.5 * vn], [-0.5 * vt, 0.0, -0.5 * vn]],
            "angular_velocities": [spin, [-s for s in spin]]}]
    else:
        data["particles"] = [{
            "type": "explicit", "material": "glass", "radius": r,
            "positions": [[0.0, 0.0, r + gap]], "velocities": [[vt, 0.0, -vn]],
            "angular_velocities": [spin]}]
    data["run"] = {"dt": dt, "steps": int(1.2 * t_c / dt) + 8}
    return data


@pytest.mark.parametrize("geometry", ["pair", "wall"])
@pytest.mark.parametrize("law", [{"type": "hertz_mindlin"},
                                 {"type": "linear_spring_dashpot",
                                  "normal_stiffness": 1.0e4}],
                         ids=["hertz_mindlin", "linear_spring_dashpot"])
def test_elastic_frictionless_collision_keeps_energy(write_study, geometry, law):
    errors = {}
    for dt_fraction in (0.02, 0.01):
        sim = build(write_study, _oblique(geometry, law, dt_fraction))
        ke0 = kinetic_energy(sim)
        omega0 = sim.state.angular_velocity[: sim.state.n].copy()
        contact_steps = 0
        for _ in range(sim.total_steps):
            sim.step()
            contact_steps += sim.contact_count + sim.wall_contact_count
        assert contact_steps > 40, "the collision did not happen"
        assert sim.contact_count == 0 and sim.wall_contact_count == 0
        errors[dt_fraction] = abs(kinetic_energy(sim) / ke0 - 1.0)
        # mu = 0: no tangential force, so no torque: the spins are untouched (1e-12:
        # round-off only; a torque of a tangential force would change them by ~1).
        np.testing.assert_allclose(sim.state.angular_velocity[: sim.state.n], omega0,
                                   rtol=1e-12, atol=0)
    # 1e-4 at dt = 1 % of t_c: the worst measured is 1.8e-5 (linear, pair; Hertz 3e-6);
    # a law that dissipates 0.01 % with e = 1 fails.
    assert errors[0.01] <= 1e-4, errors
    # velocity Verlet is second order: halving dt should cut the error ~4x (measured
    # 4.4x to 8x); >= 3 leaves room for the O(dt^3) terms, a first-order error gives 2.
    assert errors[0.02] >= 3.0 * errors[0.01], errors


# --------------------------------------------------------------------------- (d) rolling


def test_constant_torque_rolling_resistance_deceleration(write_study):
    """A sphere rolling without slip on a plane with constant rolling torque
    M = mu_r R Fn decelerates at a = (5/7) mu_r g:
    m a = f, I a / R = -f R - mu_r R m g, I = 2/5 m R^2."""
    g, mu_r, v0 = 9.81, 0.1, 0.5
    soft = {"density": 2500.0, "youngs_modulus": 1.0e7, "poissons_ratio": 0.25}
    r = 0.005
    m = sphere_mass(r, soft["density"])
    kn = 4.0 / 3.0 * e_star(soft, soft) * math.sqrt(r)
    overlap = (m * g / kn) ** (2.0 / 3.0)  # static Hertz overlap: start at rest on it
    data = base_study(
        "rolling", {"grain": soft},
        [{"materials": ["grain", "grain"], "restitution": 0.5, "friction": 0.5,
          "rolling_friction": mu_r}],
        rolling={"type": "constant_torque"},
        walls=[{**FLOOR, "material": "grain"}])
    data["particles"] = [{"type": "explicit", "material": "grain", "radius": r,
                          "positions": [[0.0, 0.0, r - overlap]],
                          "velocities": [[v0, 0.0, 0.0]],
                          "angular_velocities": [[0.0, v0 / r, 0.0]]}]
    data["gravity"] = [0.0, 0.0, -g]
    data["run"] = {"dt_rayleigh_fraction": 0.1, "duration": 0.1}
    sim = build(write_study, data)
    st = sim.state
    t, v, w = [], [], []
    for _ in range(sim.total_steps):
        sim.step()
        t.append(sim.time)
        v.append(st.velocity[0, 0])
        w.append(st.angular_velocity[0, 1])
    t, v, w = np.array(t), np.array(v), np.array(w)
    assert sim.wall_contact_count == 1, "the sphere left the floor"
    late = t > 0.01  # past the first tangential-spring transient
    a = np.polyfit(t[late], v[late], 1)[0]
    expected = -5.0 / 7.0 * mu_r * g
    # 2 %: the requested accuracy; measured +0.04 %. The static overlap is 0.17 % of R,
    # so lever-arm differences (R vs R - overlap) stay far below it.
    assert a == pytest.approx(expected, rel=0.02)
    # still rolling, not sliding: contact-point slip below 0.5 % of the speed
    assert abs(v[-1] - w[-1] * r) <= 5e-3 * v[-1]


# --------------------------------------------------------------------------- (e) STL mesh


def _write_floor_stl(path: Path, half: float) -> None:
    """The square [-half, half]^2 at z = 0 as 2 x 2 cells, each cut along its diagonal
    from (x0, y0) to (x1, y1): 8 triangles, with shared edges on x = 0, y = 0 and the
    diagonals, and the vertex (0, 0) shared by six triangles."""
    xs = (-half, 0.0, half)
    lines = ["solid floor"]
    for i in range(2):
        for j in range(2):
            a = (xs[i], xs[j], 0.0)
            b = (xs[i + 1], xs[j], 0.0)
            c = (xs[i + 1], xs[j + 1], 0.0)
            d = (xs[i], xs[j + 1], 0.0)
            for tri in ((a, b, c), (a, c, d)):
                lines += ["  facet normal 0 0 1", "    outer loop"]
                lines += [f"      vertex {p[0]!r} {p[1]!r} {p[2]!r}" for p in tri]
                lines += ["    endloop", "  endfacet"]
    lines.append("endsolid floor")
    path.write_text("\n".join(lines) + "\n")


#: (start position, velocity, spin) so that the contact point stays in one place
#: of the mesh while the sphere slides, bounces and spins under friction
MESH_CASES = {
    "face": ([0.03, 0.012, 0.0056], [0.05, 0.02, -0.3], [1.0, -2.0, 3.0]),
    "edge": ([0.0, 0.025, 0.0056], [0.0, 0.1, -0.3], [2.0, 0.0, 1.0]),
    "diagonal_edge": ([0.025, 0.025, 0.0056], [0.05, 0.05, -0.3], [0.0, 0.0, 5.0]),
    "vertex": ([0.0, 0.0, 0.0056], [0.0, 0.0, -0.3], [0.0, 0.0, 5.0]),
}


def _one_sphere_run(sim: Simulation, counted=lambda st: True) -> tuple[np.ndarray, int]:
    """Step ``sim`` to its end: particle 0's position, velocity and spin after each step
    (rows of 9), and its wall contacts summed over the steps where ``counted(state)``."""
    rows, touching = [], 0
    for _ in range(sim.total_steps):
        sim.step()
        st = sim.state
        touching += sim.wall_contact_count if counted(st) else 0
        rows.append(np.concatenate([st.position[0], st.velocity[0],
                                    st.angular_velocity[0]]))
    return np.array(rows), touching


@pytest.mark.parametrize("case", list(MESH_CASES))
def test_flat_mesh_floor_matches_plane(write_study, tmp_path, case):
    _write_floor_stl(tmp_path / "floor.stl", 0.05)
    pos, vel, spin = MESH_CASES[case]
    soft = {"density": 2500.0, "youngs_modulus": 1.0e7, "poissons_ratio": 0.25}
    trajectories = {}
    for kind, wall in (("plane", {**FLOOR, "material": "grain"}),
                       ("mesh", {"type": "mesh", "name": "floor", "path": "floor.stl",
                                 "material": "grain"})):
        data = base_study("mesh-floor", {"grain": soft},
                          [{"materials": ["grain", "grain"], "restitution": 0.6,
                            "friction": 0.4}], walls=[wall])
        data["particles"] = [{"type": "explicit", "material": "grain", "radius": 0.005,
                              "positions": [pos], "velocities": [vel],
                              "angular_velocities": [spin]}]
        data["gravity"] = [0.0, 0.0, -9.81]
        data["run"] = {"dt": 2e-5, "steps": 300}
        trajectories[kind] = _one_sphere_run(build(write_study, data))
    plane, n_plane = trajectories["plane"]
    mesh, n_mesh = trajectories["mesh"]
    assert n_plane > 40, "the sphere never bounced"
    assert n_mesh == n_plane  # one contact per step, never a doubled edge/vertex one
    # positions to 1e-12 m (about 1e-10 of the 5 mm radius): only round-off of the
    # closest point on a triangle differs from the plane's (measured <= 1e-19 m)
    np.testing.assert_allclose(mesh[:, :3], plane[:, :3], rtol=0, atol=1e-12)
    # velocities and spins to round-off of the contact normal (measured 2e-16 m/s and
    # 3e-14 rad/s; speeds are ~0.3 m/s and spins up to ~25 rad/s after the bounce)
    np.testing.assert_allclose(mesh[:, 3:6], plane[:, 3:6], rtol=0, atol=1e-12)
    np.testing.assert_allclose(mesh[:, 6:], plane[:, 6:], rtol=0, atol=1e-10)


@pytest.mark.parametrize("shape", ["cylinder", "cone", "box"])
def test_sphere_outside_an_open_wall_bounces_off_its_outside(write_study, shape):
    # a sphere that passed around the open end of a bin (or came up against a hopper from
    # the pile below it, or fell over the rim of an open box) meets the wall's outside:
    # the contact must be the one a plane there gives. Before, the centre outside counted
    # as crossed (overlap > radius) and the guard stopped the run, blaming dt (the box
    # refused a sphere above its rim beside it, its faces being infinite). Radial motion
    # in the x-z meridian keeps the closest point on the generator, so the outside of the
    # cylinder and of the box is the plane x = R and the cone's its tangent plane along
    # the generator.
    radius, big = 0.005, 0.05
    soft = {"density": 2500.0, "youngs_modulus": 1.0e7, "poissons_ratio": 0.25}
    if shape == "cylinder":
        wall = {"type": "cylinder", "name": "bin", "material": "grain", "radius": big,
                "axis_point": [0.0, 0.0, 0.0], "axis": [0.0, 0.0, 1.0],
                "length_min": 0.0, "length_max": 0.1}
        normal = np.array([1.0, 0.0, 0.0])
        start, velocity = [big + radius + 0.006, 0.0, 0.12], [-0.5, 0.0, -2.0]
    elif shape == "box":  # open at the top: its +x face is the plane x = 0.05 m
        wall = {"type": "box", "name": "bin", "material": "grain", "open_top": True,
                "lower": [-big, -big, 0.0], "upper": [big, big, 0.1]}
        normal = np.array([1.0, 0.0, 0.0])
        start, velocity = [big + radius + 0.006, 0.0, 0.12], [-0.5, 0.0, -2.0]
    else:  # a hopper widening upwards, 0.02 m at z = 0 to 0.05 m at z = 0.1
        wall = {"type": "cone", "name": "hopper", "material": "grain", "radius_min": 0.02,
                "radius_max": big, "axis_point": [0.0, 0.0, 0.0], "axis": [0.0, 0.0, 1.0],
                "length_min": 0.0, "length_max": 0.1}
        normal = np.array([0.1, 0.0, -0.03]) / math.hypot(0.1, 0.03)
        # (the surface recedes 0.6 m/s as the sphere falls: it touches at z = 0.05 m)
        start, velocity = [big + 0.02, 0.0, 0.11], [-1.0, 0.0, -2.0]
    # (each starts beyond the top end, free space, outside the rim, moving down and in)
    point_on = [big, 0.0, 0.1]  # the rim's meridian point: on the outside's plane
    trajectories = {}
    for kind, w in (("open wall", wall),
                    ("plane", {"type": "plane", "name": "outside", "material": "grain",
                               "point": point_on, "normal": normal.tolist()})):
        data = base_study("outside", {"grain": soft},
                          [{"materials": ["grain", "grain"], "restitution": 0.6,
                            "friction": 0.4}], walls=[w])
        data["particles"] = [{"type": "explicit", "material": "grain", "radius": radius,
                              "positions": [start], "velocities": [velocity]}]
        data["run"] = {"dt": 2e-5, "steps": 2500}
        trajectories[kind] = _one_sphere_run(
            build(write_study, data), counted=lambda st: st.position[0, 2] < 0.1 - radius)
    got, n_wall = trajectories["open wall"]
    want, n_plane = trajectories["plane"]
    assert n_plane > 20, "the sphere never touched the outside"
    assert n_wall == n_plane
    # while it meets the plane's part below the rim, and while free, the same to round-off
    # of the closest point (1e-12 m of a 5 mm sphere); after the bounce it flies off
    # outwards, away from the plane's continuation beyond the rim
    np.testing.assert_allclose(got[:, :6], want[:, :6], rtol=0, atol=1e-12)
    assert got[-1, 3:6] @ normal > 0.1, "it did not bounce off outwards"


# --------------------------------------------------------------------------- (f) guard


def _glass_pair(speed: float, gap: float, **run) -> dict:
    glass = {"density": 2500.0, "youngs_modulus": 6.0e10, "poissons_ratio": 0.23}
    r = 0.005
    data = base_study("guard", {"glass": glass},
                      [{"materials": ["glass", "glass"], "restitution": 0.5,
                        "friction": 0.3}])
    data["particles"] = [{"type": "explicit", "material": "glass", "radius": r,
                          "positions": [[0.0, 0.0, 0.0], [2 * r + gap, 0.0, 0.0]],
                          "velocities": [[speed, 0.0, 0.0], [-speed, 0.0, 0.0]]}]
    data["run"] = {"dt_rayleigh_fraction": 0.1, "steps": 2000, **run}
    return data


def test_guard_stops_a_collision_too_fast_for_the_time_step(write_study):
    """dt is checked against a declared 1 m/s impact but the spheres meet at 1000 m/s:
    the overlap guard stops the run and says where, who and what dt would do."""
    data = _glass_pair(500.0, 0.01, impact_speed=1.0)
    data["guard"] = {"max_overlap_fraction": 0.05}
    sim = build(write_study, data)
    with pytest.raises(InstabilityError) as info:
        for _ in range(sim.total_steps):
            sim.step()
    text = str(info.value)
    assert sim.step_count > 5, "the run should start fine and fail at the impact"
    assert f"step {sim.step_count}" in text
    assert re.search(r"particle 0\b", text) and re.search(r"particle 1\b", text), text
    assert "overlap" in text and "max_overlap_fraction" in text
    suggested = [float(x) for x in re.findall(r"dt (?:below|<=) ([0-9.e+-]+) s", text)]
    assert suggested, f"no time step suggested: {text}"
    assert min(suggested) < sim.dt, f"the smallest dt suggested is not below dt: {text}"


def test_guard_names_the_particle_with_a_nan_velocity(write_study):
    """A NaN injected into an isolated particle's velocity is caught at the next step."""
    data = _glass_pair(0.1, 0.01)
    data["particles"].append({"type": "explicit", "material": "glass", "radius": 0.005,
                              "positions": [[0.0, 0.5, 0.0]]})
    sim = build(write_study, data)
    sim.step()
    sim.state.velocity[2, 1] = np.nan
    with pytest.raises(InstabilityError) as info:
        sim.step()
    text = str(info.value)
    assert "step 2" in text and "non-finite" in text
    assert re.search(r"particle 2\b", text), text
    assert not re.search(r"particle [01]\b", text), text


def test_guard_names_the_nan_particle_not_its_neighbour(write_study):
    """Particle 1 gets the NaN; particle 0 is its neighbour (in the skin) and catches NaN
    forces during the same step. The diagnosis should still point at particle 1."""
    data = _glass_pair(0.1, 0.0002)
    sim = build(write_study, data)
    sim.state.velocity[1, 0] = np.nan
    with pytest.raises(InstabilityError) as info:
        sim.step()
    assert re.search(r"particle 1\b", str(info.value)), str(info.value)


# --------------------------------------------------------------------------- (g) gravity


def test_free_fall_is_exact_for_velocity_verlet(write_study):
    """Constant force: velocity Verlet integrates z = z0 + vz0 t - g t^2 / 2 exactly, so
    only round-off separates the simulation from the closed form."""
    g, z0, vx0, vz0 = 9.81, 2.0, 0.3, 1.5
    # soft, so that the long step is within the Rayleigh-time bound (no contact occurs)
    soft = {"density": 2500.0, "youngs_modulus": 1.0e6, "poissons_ratio": 0.25}
    data = base_study("free-fall", {"glass": soft},
                      [{"materials": ["glass", "glass"], "restitution": 0.5,
                        "friction": 0.3}])
    data["particles"] = [{"type": "explicit", "material": "glass", "radius": 0.005,
                          "positions": [[0.1, -0.2, z0]], "velocities": [[vx0, 0.0, vz0]],
                          "angular_velocities": [[1.0, 2.0, 3.0]]}]
    data["gravity"] = [0.0, 0.0, -g]
    data["run"] = {"dt": 2e-4, "steps": 1000}
    sim = build(write_study, data)
    dt = sim.dt
    st = sim.state
    worst = np.zeros(2)
    for k in range(1, sim.total_steps + 1):
        sim.step()
        t = k * dt
        z = z0 + vz0 * t - 0.5 * g * t * t
        worst = np.maximum(worst, [abs(st.position[0, 2] - z),
                                   abs(st.velocity[0, 2] - (vz0 - g * t))])
    t = sim.total_steps * dt
    # Round-off model: each step rounds x and v (a few ulp of values <= ~20), so after
    # N = 1000 steps the error is <= N * 4 * eps * 20 ~ 4e-12; 1e-11 allows that and
    # nothing else (a first-order integrator would be off by g t dt / 2 ~ 2e-4 m).
    assert worst[0] <= 1e-11 and worst[1] <= 1e-11, worst
    assert st.position[0, 0] == pytest.approx(0.1 + vx0 * t, rel=0, abs=1e-12)
    assert st.position[0, 1] == -0.2 and st.velocity[0, 1] == 0.0
    assert st.velocity[0, 0] == vx0  # no horizontal force at all: exact
    np.testing.assert_array_equal(st.angular_velocity[0], [1.0, 2.0, 3.0])
    assert sim.time == pytest.approx(t, rel=1e-12)
