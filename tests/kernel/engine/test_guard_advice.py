"""The stability guard's advice, branch by branch: it names the right remedy and never
contradicts itself (an overlap the time step resolves is not blamed on the time step)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from granflow.engine import guard
from granflow.engine.guard import InstabilityError


class _Law:
    """A contact whose stability bound is ``bound`` whatever the overlap."""

    def __init__(self, bound: float) -> None:
        self.bound = bound

    def critical_time_step(self, mi, mj, r_eff, m_eff, overlap):
        return self.bound


def fake_sim(dt: float, bound: float, *, overlap: float = 0.0, ke: float = 0.0,
             nan: bool = False) -> SimpleNamespace:
    st = SimpleNamespace(
        n=2, ids=np.array([7, 9]), radius=np.array([1e-3, 1e-3]),
        mass=np.array([1e-5, 1e-5]), material=np.array([0, 0]),
        position=np.array([[0.0, 0, 0], [np.nan if nan else 1.9e-3, 0, 0]]),
        velocity=np.zeros((2, 3)), angular_velocity=np.zeros((2, 3)))
    stats = np.array([ke, 0.0, 0.0, 1.0, 0.0, 1.0 if nan else 0.0])
    return SimpleNamespace(
        state=st, last_stats=stats, dt=dt, step_count=12, time=12 * dt,
        study=SimpleNamespace(guard=SimpleNamespace(max_overlap_fraction=0.2,
                                                    energy_factor=2.0)),
        pair_stats=np.array([1.0, overlap, 0, 1]), wall_stats=np.zeros(4), walls=[],
        contact_law=_Law(bound), dt_report=SimpleNamespace(rayleigh_time=1e-5),
        energy_reference=1e-9, energy_injected=0.0, bond_energy=lambda: 0.0,
        energy_by_source={})


def diagnosis(sim) -> str:
    with pytest.raises(InstabilityError) as info:
        guard.check(sim)
    return str(info.value)


def test_overlap_the_time_step_resolves_blames_the_contact_not_the_time_step():
    # dt is 1 % of the contact's bound: a smaller dt changes nothing
    text = diagnosis(fake_sim(dt=1e-8, bound=1e-6, overlap=0.35))
    assert "overlaps by 35 %" in text and "particle 7" in text and "particle 9" in text
    assert "not the cause" in text and "Young's modulus" in text
    assert "gentler" in text and "max_overlap_fraction" in text
    # no time-step advice next to it (it used to say "try dt <= ... or a smaller stiffness")
    assert "try dt" not in text and "softer" not in text and "smaller stiffness" not in text


def test_overlap_the_time_step_does_not_resolve_asks_for_a_smaller_dt():
    text = diagnosis(fake_sim(dt=5e-7, bound=1e-6, overlap=0.35))
    assert "does not resolve" in text and "a dt below 1e-07 s" in text
    assert "not the cause" not in text and "Young's modulus" not in text


def _with_form(sim, approach_speed: float):
    """The fake sim with a Hertz-like spring-dashpot form (a_n R*^0.5 d^1.5) and particle
    7 moving towards particle 9 at ``approach_speed``."""
    form = np.zeros((1, 1, 8))
    form[0, 0, :3] = (4.0 / 3.0 * 1e9, 0.5, 1.5)
    sim.accuracy = SimpleNamespace(form_of=lambda sim: (True, form))
    sim.state.contact_mass = sim.state.mass
    sim.state.velocity[0, 0] = approach_speed
    return sim


def test_overlap_of_a_loaded_contact_is_not_blamed_on_the_time_step():
    """dt is half the contact's bound (so by the bound alone a smaller dt would be asked
    for), but the contact is at rest: an overlap a load holds does not shrink with dt
    (seed 004's servo lid: 20 % at dt = 2e-5 s, and again at the 1.1e-5 s asked for)."""
    text = diagnosis(_with_form(fake_sim(dt=5e-7, bound=1e-6, overlap=0.35), 0.0))
    assert "not the cause" in text and "loaded, not struck" in text
    # the elastic force at 35 % of the smaller radius: a_n sqrt(R*) d^1.5
    force = 4.0 / 3.0 * 1e9 * math.sqrt(5e-4) * 3.5e-4 ** 1.5
    assert f"{force:.3g} N" in text and "lower the load" in text
    assert "does not resolve" not in text and "a dt below" not in text


def test_overlap_of_a_struck_contact_still_asks_for_a_smaller_dt():
    # 200 m/s: 1/2 m* v^2 = 0.1 J against 0.027 J held at that overlap
    text = diagnosis(_with_form(fake_sim(dt=5e-7, bound=1e-6, overlap=0.35), 200.0))
    assert "does not resolve" in text and "a dt below 1e-07 s" in text
    assert "loaded, not struck" not in text


def _behind_a_wall(speed: float) -> SimpleNamespace:
    """Particle 7 140 % into wall 'floor' (its centre behind the surface), at ``speed``;
    dt 5e-7 s is half the contact's bound (1e-6 s)."""
    sim = fake_sim(dt=5e-7, bound=1e-6)
    wall = SimpleNamespace(name="floor", material_index=0,
                           describe_head=lambda: "wall 'floor' (plane, material steel)")
    sim.walls = [wall]
    sim.wall_stats = np.array([1.0, 1.4, 0, -1])
    sim.state.velocity[0, 2] = -speed
    return sim


def test_a_slow_particle_behind_a_wall_is_not_blamed_on_the_time_step():
    # 0.1 m/s moves it 5e-5 of its 1 mm radius a step: it went round the wall, not through
    # (the particles that passed an open-ended hopper's outlet and came back against its
    # outside stopped so, told to take a dt ten times smaller)
    text = diagnosis(_behind_a_wall(0.1))
    assert "wall 'floor'" in text and "behind the surface" in text
    assert "not the cause" in text and "one side only" in text and "mesh" in text
    assert "a dt below" not in text and "does not resolve" not in text


def test_a_fast_particle_behind_a_wall_asks_for_a_smaller_dt():
    # 1000 m/s: half its radius a step
    text = diagnosis(_behind_a_wall(1000.0))
    assert "behind the surface" in text and "0.5 radii a step" in text
    assert "a dt below 1e-07 s" in text and "not the cause" not in text


def test_non_finite_values_ask_for_a_smaller_time_step():
    text = diagnosis(fake_sim(dt=2e-6, bound=1e-6, nan=True))
    assert "non-finite" in text and "first particle 9" in text
    # 20 % of the Rayleigh time failed: advise half of it, 10 %
    assert "try dt <= 1e-06 s (10 %)" in text


def test_energy_growth_names_what_put_energy_in():
    sim = fake_sim(dt=1e-7, bound=1e-6, ke=1e-3)
    sim.energy_by_source = {"operations[0] (vibrate)": 2e-6}
    text = diagnosis(sim)
    assert "exceeds" in text and "operations[0] (vibrate) 2e-06 J" in text
    assert "try dt <=" in text


def test_a_stable_step_passes():
    guard.check(fake_sim(dt=1e-7, bound=1e-6, overlap=0.05, ke=1e-10))
