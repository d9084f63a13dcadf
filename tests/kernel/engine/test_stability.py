"""Stability at the edges users reach: stiffness and size contrast, heavy loads, fast
impacts, time steps at the stability bound.

Each test runs a short study and asserts either that the run stays stable *and* correct
(checked against Hertz theory, statics or conservation laws), or that it stops cleanly
with a diagnosis (:class:`StudyError` naming the field at start, or
:class:`InstabilityError` during the run).
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from conftest import material

from granflow.engine.simulation import InstabilityError, Simulation
from granflow.io.study import StudyError, load_study
from granflow.plugin.registry import load_registry

G = 9.81


def build(write_study, data: dict, overrides: list[str] | None = None) -> Simulation:
    return Simulation.from_study(load_study(write_study(data), overrides or []))


def max_pair_overlap(sim: Simulation) -> float:
    """Largest overlap / smaller radius over all particle pairs (brute force, small n)."""
    st = sim.state
    p, r = st.live("position"), st.live("radius")
    d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
    ov = (r[:, None] + r[None, :] - d) / np.minimum(r[:, None], r[None, :])
    np.fill_diagonal(ov, -np.inf)
    return float(ov.max())


def total_energy(sim: Simulation) -> float:
    """Kinetic + gravitational potential energy (z up, gravity -z)."""
    st = sim.state
    v, w, m = st.live("velocity"), st.live("angular_velocity"), st.live("mass")
    inertia = st.live("inertia")
    ke = 0.5 * float((m * (v**2).sum(axis=1)).sum() + (inertia * (w**2).sum(axis=1)).sum())
    return ke - float((m * (st.live("position") @ np.asarray(sim.gravity))).sum())


def box_study(name: str, materials: dict, interactions: dict, particles: list,
              side: float, wall_material: str, run: dict) -> dict:
    """Hertz-Mindlin ``particles`` in an open box ``side`` x ``side`` x 0.05 m under
    gravity; ``interactions`` the study keys of the pair properties."""
    return {
        "name": name, "seed": 1, "materials": materials, **interactions,
        "contact": {"type": "hertz_mindlin"},
        "particles": particles,
        "walls": [{"type": "box", "name": "box", "lower": [0.0, 0.0, 0.0],
                   "upper": [side, side, 0.05], "open_top": True,
                   "material": wall_material}],
        "gravity": [0.0, 0.0, -G],
        "run": run,
    }


# ----------------------------------------------------------------------------- stiffness

def ore_on_coke() -> dict:
    """Four ore spheres (E = 35 GPa) thrown onto a layer of nine coke spheres
    (E = 5.4 GPa): Natsui et al. (2019)'s material values."""
    rc, ro, a = 0.005, 0.004, 0.0101
    coke = [[a / 2 + i * a, a / 2 + j * a, rc * 1.002] for i in range(3) for j in range(3)]
    # ore above the four hollows of the coke layer, 0.2 mm above touching
    lateral = a / math.sqrt(2.0)
    z_touch = rc * 1.002 + math.sqrt((rc + ro) ** 2 - lateral**2)
    ore = [[a * (i + 1), a * (j + 1), z_touch + 2e-4] for i in range(2) for j in range(2)]
    return box_study(
        "ore-on-coke", {"coke": material(1050.0, 5.4e9, 0.22),
                        "ore": material(3950.0, 35.0e9, 0.24)},
        {"interaction_defaults": {"restitution": 0.5, "friction": 0.43}},
        [{"type": "explicit", "material": "coke", "radius": rc, "positions": coke},
         {"type": "explicit", "material": "ore", "radius": ro, "positions": ore,
          "velocities": [0.0, 0.0, -0.5]}],
        3 * a, "coke", {"dt_rayleigh_fraction": 0.1, "duration": 0.003})


def test_ore_on_coke_stiffness_contrast(write_study):
    """A 6.5x stiffness contrast: dt from the stiffer ore; the impacts stay within Hertz's
    overlap, the ore rebounds slower than it came, energy only decreases."""
    sim = build(write_study, ore_on_coke())
    mats = sim.materials
    ore, coke = mats.index("ore"), mats.index("coke")
    assert "ore" in sim.dt_report.rayleigh_material  # the stiffer, denser material sets dt
    st = sim.state
    is_ore = st.live("material") == ore
    r_o, r_c = 0.004, 0.005
    m_o = st.live("mass")[is_ore][0]
    m_c = st.live("mass")[~is_ore][0]
    # an upper bound: the whole impact speed on one contact (four share it at an angle)
    bound = sim.contact_law.max_overlap(ore, coke, r_o * r_c / (r_o + r_c),
                                        m_o * m_c / (m_o + m_c), 0.5) / r_o
    e0 = total_energy(sim)
    deepest, vz_max = 0.0, -np.inf
    for _ in range(sim.total_steps):
        sim.step()
        deepest = max(deepest, max_pair_overlap(sim))
        vz_max = max(vz_max, float(st.live("velocity")[is_ore, 2].max()))
    assert 0.0 < deepest <= 1.05 * bound, (deepest, bound)
    assert deepest < 0.01  # well inside the guard's 20 %
    assert 0.0 < vz_max < 0.5  # bounced up, slower than the 0.5 m/s it came in with
    assert total_energy(sim) < e0


# ----------------------------------------------------------------------------- size ratio

def fines_in_packing() -> dict:
    """Fines of 1/25 the diameter poured onto a 3 x 3 x 2 simple-cubic packing."""
    D, a = 0.010, 0.01001
    d = D / 25.0
    coarse = [[a / 2 + i * a, a / 2 + j * a, D / 2 * 1.0002 + k * a]
              for i in range(3) for j in range(3) for k in range(2)]
    # 3 x 3 x 2 fines over each of the four windows between columns (the channels of a
    # simple-cubic packing are straight, 4.2 mm wide); the outer ones graze the spheres
    spread = [-0.0012, 0.0, 0.0012]
    fines = [[a * i + dx, a * j + dy, 2 * a + d + 0.001 * (1 + k)]
             for i in (1, 2) for j in (1, 2) for dx in spread for dy in spread
             for k in range(2)]
    return box_study(
        "fines-percolate", {"beads": material(2500.0, 5.0e6, 0.25)},
        {"interactions": [{"materials": ["beads", "beads"], "restitution": 0.5,
                           "friction": 0.5}]},
        [{"type": "explicit", "material": "beads", "radius": D / 2, "positions": coarse},
         {"type": "explicit", "material": "beads", "radius": d / 2, "positions": fines,
          "velocities": [0.0, 0.0, -1.0]}],
        3 * a, "beads", {"dt_rayleigh_fraction": 0.1, "duration": 0.03})


def test_fines_1_to_25_percolate_without_exploding(write_study):
    sim = build(write_study, fines_in_packing())
    st = sim.state
    r = st.live("radius")
    fine = r < r.max()
    coarse_start = st.live("position")[~fine].copy()
    e0 = total_energy(sim)
    # fastest a fine could be: its start speed plus free fall over the bed height
    v_cap = math.sqrt(1.0 + 2 * G * 0.03)
    v_max = 0.0
    for _ in range(sim.total_steps):
        sim.step()
        v_max = max(v_max, float(np.linalg.norm(st.live("velocity")[fine], axis=1).max()))
    assert v_max < v_cap, (v_max, v_cap)
    assert total_energy(sim) < e0
    z = st.live("position")[fine, 2]
    # down the channels through both layers, onto the floor
    assert np.mean(z < 0.005) > 0.9, np.sort(z)
    assert np.all(z > 0.0)  # none through the floor
    moved = np.linalg.norm(st.live("position")[~fine] - coarse_start, axis=1)
    assert moved.max() < 1e-4  # the packing holds
    assert max_pair_overlap(sim) < 0.05


# ----------------------------------------------------------------------------- heavy load

def loaded_columns(plate: bool = False) -> dict:
    """3 x 3 columns of four P1 beads (d = 4 mm) on a floor, walls frictionless. Loaded by
    a layer of nine heavy spheres weighing 10x the bed (``plate=False``; their density is
    40x), or left for a servo-controlled lid (``plate=True``)."""
    r, a = 0.002, 0.004001
    beds = [[a / 2 + i * a, a / 2 + j * a, r + 1e-6 + k * (2 * r + 1e-6)]
            for i in range(3) for j in range(3) for k in range(4)]
    heavy = [[a / 2 + i * a, a / 2 + j * a, r + 1e-6 + 4 * (2 * r + 1e-6)]
             for i in range(3) for j in range(3)]
    data = box_study(
        "loaded-columns", {"beads": material(2500.0, 5.0e6, 0.25),
                           "heavy": material(2500.0 * 40.0, 5.0e6, 0.25),
                           "slick": material(2500.0, 5.0e6, 0.25)},
        {"interaction_defaults": {"restitution": 0.5, "friction": 0.5},
         "interactions": [{"materials": ["beads", "slick"], "friction": 0.0},
                          {"materials": ["heavy", "slick"], "friction": 0.0}]},
        [{"type": "explicit", "material": "beads", "radius": r, "positions": beds}],
        3 * a, "slick", {"dt": 2.0e-5, "duration": 0.03})
    if not plate:
        data["particles"].append({"type": "explicit", "material": "heavy", "radius": r,
                                  "positions": heavy})
    return data


def hertz_overlap(force: float, e_eff: float, r_eff: float) -> float:
    """Static Hertz overlap under ``force``: F = 4/3 E* sqrt(R*) d^(3/2)."""
    return (force / (4.0 / 3.0 * e_eff * math.sqrt(r_eff))) ** (2.0 / 3.0)


def column_overlaps(sim: Simulation) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Static Hertz overlaps of the loaded columns: floor, lowest pair, top pair (the one
    under the heavy sphere)."""
    st, mats = sim.state, sim.materials
    heavy = st.live("material") == mats.index("heavy")
    m1 = float(st.live("mass")[~heavy][0])
    m_h = float(st.live("mass")[heavy][0])
    r = 0.002
    floor = hertz_overlap((4 * m1 + m_h) * G, mats.effective_youngs_modulus(0, 2), r)
    pairs = [hertz_overlap(((3 - k) * m1 + m_h) * G, mats.effective_youngs_modulus(0, 0),
                           r / 2) for k in range(3)]
    pairs.append(hertz_overlap(m_h * G, mats.effective_youngs_modulus(0, 1), r / 2))
    return floor, np.array(pairs), m1, m_h


def columns(sim: Simulation) -> list[np.ndarray]:
    """Particle indices of each column, bottom first."""
    pos = sim.state.live("position")
    out: dict[tuple[float, float], list[int]] = {}
    for k in np.argsort(pos[:, 2]):
        out.setdefault((round(pos[k, 0], 4), round(pos[k, 1], 4)), []).append(int(k))
    return [np.array(v) for v in out.values()]


def test_bed_under_ten_times_its_weight_static(write_study):
    """No plate is moved here (honestly: a plate mover is tested below when one is
    installed): the load is a layer of spheres 40x as dense as the bed, weighing 10x it,
    on aligned frictionless-walled columns, so each contact's load is known. Started at
    Hertz's static overlaps, the columns must stay there: the force law, the integrator
    and the wall agree with statics under the heavy load."""
    sim = build(write_study, loaded_columns(), ["run.duration=0.02"])
    st = sim.state
    heavy = st.live("material") == sim.materials.index("heavy")
    m_bed = float(st.live("mass")[~heavy].sum())
    m_top = float(st.live("mass")[heavy].sum())
    assert m_top == pytest.approx(10.0 * m_bed)
    floor, pairs, _, _ = column_overlaps(sim)
    r = 0.002
    pos = st.position  # place the columns at the static solution (overlaps are what no
    for col in columns(sim):  # insertion plugin makes)
        z = r - floor
        for k, i in enumerate(col):
            pos[i, 2] = z
            if k < len(pairs):
                z += 2 * r - pairs[k]
    sim.neighbours.needs_build = True
    sim.run()
    assert sum(sim.kinetic_energy) < 1e-9
    weight = (m_bed + m_top) * G
    assert -sim.wall_force[0, 2] == pytest.approx(weight, rel=5e-3)  # frictionless walls
    for col in columns(sim):
        z = st.live("position")[col, 2]
        assert r - z[0] == pytest.approx(floor, rel=0.01)
        np.testing.assert_allclose(2 * r - np.diff(z), pairs, rtol=0.01)


def test_bed_under_ten_times_its_weight_dropped(write_study):
    """The heavy layer put on at once (a step load of 10x the bed weight): the columns
    ring for long (the light beads' dashpots barely damp the heavy spheres), but stay
    stable and within the energy bound of a step load, (5/2)^(2/3) = 1.84 x the static
    overlap at the floor."""
    sim = build(write_study, loaded_columns(), ["run.duration=0.03"])
    floor, _, _, _ = column_overlaps(sim)
    st = sim.state
    deepest = 0.0
    for _ in range(sim.total_steps):
        sim.step()
        deepest = max(deepest, float((st.live("radius") - st.live("position")[:, 2]).max()))
    assert 1.0 * floor < deepest < 1.84 * 1.05 * floor, (deepest, floor)
    assert max_pair_overlap(sim) < 0.05


@pytest.mark.skipif("servo_wall" not in {p.name for p in load_registry().all()},
                    reason="no servo_wall operation plugin installed")
def test_bed_under_plate_at_ten_times_its_weight(write_study):
    """The same columns pressed by a force-controlled lid holding 10x the bed weight: the
    plate force settles at the target and the floor carries weight + plate force."""
    data = loaded_columns(plate=True)
    r = 0.002
    top = r + 1e-6 + 3 * (2 * r + 1e-6) + r
    data["walls"].append({"type": "plane", "name": "lid", "point": [0.0, 0.0, top + 2e-5],
                          "normal": [0.0, 0.0, -1.0], "material": "slick"})
    bed_weight = 36 * 2500.0 * 4.0 / 3.0 * math.pi * r**3 * G
    target = 10.0 * bed_weight
    # the columns' stiffness under that load is about 2e3 N/m: tau = 1/(gain K) ~ 5 ms
    data["operations"] = [{"type": "servo_wall", "walls": ["lid"],
                           "direction": [0.0, 0.0, -1.0], "force": target, "gain": 0.1,
                           "max_speed": 0.01}]
    data["run"]["duration"] = 0.08
    sim = build(write_study, data)
    sim.run()
    lid = next(w for w in sim.walls if w.name == "lid")
    plate = float(sim.wall_force[lid.index, 2])
    assert plate == pytest.approx(target, rel=0.03)
    box = next(w for w in sim.walls if w.name == "box")
    assert -float(sim.wall_force[box.index, 2]) == pytest.approx(bed_weight + plate,
                                                                  rel=0.03)
    assert max_pair_overlap(sim) < 0.05


# ----------------------------------------------------------------------------- fast impact

def impact_peaks(sim: Simulation) -> tuple[float, float, float]:
    """Largest overlap, duration with a nonzero force, and normal speed ratio."""
    st = sim.state

    def vn() -> float:
        p, v = st.live("position"), st.live("velocity")
        n = (p[0] - p[1]) / np.linalg.norm(p[0] - p[1])
        return float((v[0] - v[1]) @ n)

    v0 = vn()
    deepest, touching = 0.0, 0
    for _ in range(sim.total_steps):
        sim.step()
        p, r = st.live("position"), st.live("radius")
        deepest = max(deepest, float(r[0] + r[1] - np.linalg.norm(p[0] - p[1])))
        touching += int(sim.pair_fn.size > 0 and sim.pair_fn.max() > 0.0)
    return deepest, touching * sim.dt, -vn() / v0


def test_head_on_impact_20_m_per_s_matches_hertz(write_study, two_sphere_data):
    """Two glass spheres meet at 20 m/s. Elastic (e = 1): the largest overlap and the
    contact time are Hertz's closed forms; damped (e = 0.5): the calibrated ones."""
    data = copy.deepcopy(two_sphere_data)
    data.pop("output", None)
    data["interactions"][0]["restitution"] = 1.0
    sim = build(write_study, data)
    E, nu, rho, r = 4.8e10, 0.2, 2800.0, 0.01
    m = rho * 4.0 / 3.0 * math.pi * r**3
    m_eff, r_eff, e_eff = m / 2, r / 2, 1.0 / (2 * (1 - nu**2) / E)
    v = 20.0
    d_max = (15.0 * m_eff * v**2 / (16.0 * e_eff * math.sqrt(r_eff))) ** 0.4
    t_c = 2.868 * (m_eff**2 / (r_eff * e_eff**2 * v)) ** 0.2
    deepest, duration, e = impact_peaks(sim)
    assert deepest == pytest.approx(d_max, rel=2e-3)
    assert duration == pytest.approx(t_c, abs=2 * sim.dt, rel=5e-3)
    assert e == pytest.approx(1.0, abs=2e-3)

    data["interactions"][0]["restitution"] = 0.5
    sim = build(write_study, data)
    law = sim.contact_law
    deepest, duration, e = impact_peaks(sim)
    assert deepest == pytest.approx(law.max_overlap(0, 0, r_eff, m_eff, v), rel=5e-3)
    assert duration == pytest.approx(law.contact_time(0, 0, r_eff, m_eff, v),
                                     abs=2 * sim.dt, rel=5e-3)
    assert e == pytest.approx(0.5, abs=5e-3)


# ----------------------------------------------------------------------------- dt bound

def test_dt_just_below_stability_bound_is_stable(write_study, two_sphere_data):
    """At 98 % of the bound (three steps per contact) the impact is coarse but stable:
    momentum kept, energy not gained, restitution within 15 %."""
    data = copy.deepcopy(two_sphere_data)
    data.pop("output", None)
    bound = build(write_study, data).dt_report.stability_bound
    sim = build(write_study, data, [f"run.dt={0.98 * bound!r}"])
    st = sim.state
    p0 = (st.live("mass")[:, None] * st.live("velocity")).sum(axis=0)
    e0 = total_energy(sim)
    _, _, e = impact_peaks(sim)
    p1 = (st.live("mass")[:, None] * st.live("velocity")).sum(axis=0)
    np.testing.assert_allclose(p1, p0, atol=1e-9)
    assert total_energy(sim) < e0
    assert e == pytest.approx(0.5, rel=0.15)


def test_dt_just_above_stability_bound_is_refused(write_study, two_sphere_data):
    data = copy.deepcopy(two_sphere_data)
    data.pop("output", None)
    bound = build(write_study, data).dt_report.stability_bound
    with pytest.raises(StudyError, match=r"run\.dt") as info:
        build(write_study, data, [f"run.dt={1.02 * bound!r}"])
    assert "stability bound" in str(info.value)


def oblique_on_steel(impact_speed_hint: float) -> dict:
    """A glass sphere hitting a steel floor at 45 degrees and 20 m/s with a sticking
    friction (mu = 10): the stiff tangential spring sets the stability bound."""
    return {
        "name": "oblique", "seed": 1,
        "materials": {"glass": material(2800.0, 4.8e10, 0.2),
                      "steel": material(7800.0, 2.1e11, 0.3)},
        "interaction_defaults": {"restitution": 0.5, "friction": 10.0},
        "contact": {"type": "hertz_mindlin"},
        "particles": [{"type": "explicit", "material": "glass", "radius": 0.01,
                       "positions": [[0.0, 0.0, 0.0101]],
                       "velocities": [14.142, 0.0, -14.142]}],
        "walls": [{"type": "plane", "name": "floor", "point": [0.0, 0.0, 0.0],
                   "normal": [0.0, 0.0, 1.0], "material": "steel"}],
        "gravity": [0.0, 0.0, 0.0],
        "run": {"dt_rayleigh_fraction": 0.98, "duration": 2.0e-4,
                "impact_speed": impact_speed_hint},
    }


def test_dt_above_the_real_bound_stops_cleanly(write_study):
    """Told the impacts are slow (run.impact_speed 0.01 m/s), the start check accepts 98 %
    of the Rayleigh time, above the bound of the real 20 m/s impact: the run must then
    stop with a diagnosis, not return garbage. Told the truth, dt is refused at start."""
    sim = build(write_study, oblique_on_steel(0.01))
    with pytest.raises(InstabilityError, match="unstable") as info:
        sim.run()
    assert "Rayleigh time" in str(info.value)  # the advice names the time-step criterion
    with pytest.raises(StudyError, match=r"run\.dt"):
        build(write_study, oblique_on_steel(20.0))
