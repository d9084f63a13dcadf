"""The example law's own tests: granflow's contract checks for a contact law.

A plugin author runs these against the installed package. Inside granflow's test suite
the package is not installed, so it is imported from the source tree beside this folder
(that makes it importable, not registered: granflow's registry only loads plugins from
installed distributions).
"""

from __future__ import annotations

import importlib
import math
import sys
from pathlib import Path

import pytest

from granflow import testing

#: normal stiffness [N/m]: with granflow.testing's 1 mm, 2500 kg/m^3 grains a pair contact
#: lasts pi sqrt(m*/k) = 7.2e-5 s and a 2 m/s impact compresses 4.6 % of the radius
CONFIG = {"type": "example_linear_elastic", "stiffness": 1.0e4}
#: the hysteretic law: e = sqrt(k1/k2) = 0.5
HYSTERETIC = {"type": "example_hysteretic_spring", "loading_stiffness": 1.0e4,
              "unloading_stiffness": 4.0e4, "tangential_stiffness": 3.0e3}


@pytest.fixture(scope="module")
def module():
    try:
        return importlib.import_module("granflow_example_law")
    except ImportError:
        source = str(Path(__file__).resolve().parents[1])
        sys.path.insert(0, source)
        try:
            return importlib.import_module("granflow_example_law")
        finally:
            sys.path.remove(source)


@pytest.fixture(scope="module")
def law_cls(module):
    return module.LinearElastic


@pytest.fixture(scope="module")
def hysteretic(module):
    return module.HystereticSpring


def test_restitution_is_one(law_cls):
    """Undamped by design: e = 1 is obtained at every speed, phase and geometry."""
    obtained = testing.check_restitution(law_cls, CONFIG, e_values=(1.0,), tol=1e-4)
    # 1e-4, not the default 1 %: measured within 1.3e-8 of 1 (dt = 0.2 % of the contact
    # time); a law that dissipates would be off by far more
    assert all(abs(e - 1.0) <= 1e-4 for e in obtained.values()), obtained


def test_restitution_ignores_the_material_table(law_cls):
    """The study's restitution is not used: with e = 0.3 asked the rebound is elastic."""
    law = testing.make_law(law_cls, CONFIG, testing.material_table(restitution=0.3))
    t_c = testing.contact_duration(law, "pair")
    res = testing.collide(law, geometry="pair", speed=1.0, dt=0.005 * t_c)
    assert res.restitution == pytest.approx(1.0, abs=1e-4)  # measured 1 - 6.6e-8
    # the contact lasts half a period of the spring on the reduced mass (measured within
    # 1e-5; 1e-3 leaves room for the interpolated touch and separation times)
    _radius, mass = testing.effective_radius_mass(law, "pair")
    assert res.contact_time == pytest.approx(math.pi * math.sqrt(mass / 1.0e4), rel=1e-3)


def test_energy_conservation(law_cls):
    ratios = testing.check_energy_conservation(law_cls, CONFIG)
    assert set(ratios) == {"pair", "wall"}


def test_newton_third_law(law_cls):
    testing.check_newton_third_law(law_cls, CONFIG)


def test_history_sign(law_cls):
    # no history at all (history_width 0): swapping the pair order changes nothing
    assert testing.check_history_sign(law_cls, CONFIG) == 0.0


# ---------------------------------------------------------------- the hysteretic law


def test_hysteretic_history_slots(hysteretic):
    """d_max is kept, the shear displacement negated, when the pair swaps sides."""
    assert hysteretic.history_width == 4
    assert [(s.name, s.transform) for s in hysteretic.check_history()] == [
        ("max_overlap", "keep"), ("shear_displacement_x", "negate"),
        ("shear_displacement_y", "negate"), ("shear_displacement_z", "negate")]
    assert hysteretic.history_swap_multipliers().tolist() == [1.0, -1.0, -1.0, -1.0]


@pytest.mark.parametrize("geometry", ["pair", "wall"])
@pytest.mark.parametrize("speed", [0.5, 2.0])
def test_hysteretic_restitution_is_sqrt_k1_over_k2(hysteretic, geometry, speed):
    """Walton-Braun: unloading along k2 from d_max gives e = sqrt(k1/k2) = 0.5 at any
    speed. Measured within 2e-6 at dt = 0.2 % of the contact time (the kink where the
    force turns from the loading to the unloading branch falls inside a step); 1e-4
    allowed, far below what a d_max lost or mis-carried would do (e -> 1)."""
    law = testing.make_law(hysteretic, HYSTERETIC, testing.material_table(friction=0.0))
    dt = 0.002 * testing.contact_duration(law, geometry, speed)
    for phase in (0.1, 0.5, 0.9):
        res = testing.collide(law, geometry=geometry, speed=speed, dt=dt, onset_phase=phase)
        assert res.restitution == pytest.approx(0.5, abs=1e-4)


def test_hysteretic_history_sign(hysteretic):
    """Swapping the pair order mid-contact with the declared transforms (d_max kept, xi
    negated) leaves the motion unchanged, bit for bit (the same operations on negated
    operands); negating every column, the convention for a law that declares only a
    width, changes it: a negated d_max puts the unloading contact back on the loading
    branch. Keeping every column is wrong too (xi is a vector of i relative to j)."""
    assert testing.check_history_sign(hysteretic, HYSTERETIC) == 0.0
    with pytest.raises(AssertionError, match="transformed by swap_history"):
        testing.check_history_sign(hysteretic, HYSTERETIC, swap_history=lambda h: -h)
    with pytest.raises(AssertionError, match="transformed by swap_history"):
        testing.check_history_sign(hysteretic, HYSTERETIC, swap_history=lambda h: h.copy())


def test_hysteretic_contract(hysteretic):
    testing.check_newton_third_law(hysteretic, HYSTERETIC)
    # k1 = k2: no hysteresis, and without friction the collision is elastic
    elastic = {**HYSTERETIC, "unloading_stiffness": HYSTERETIC["loading_stiffness"]}
    testing.check_energy_conservation(hysteretic, elastic)


def test_hysteretic_refuses_a_softer_unloading_spring(hysteretic):
    with pytest.raises(ValueError, match="unloading_stiffness 5000.0 N/m is below"):
        hysteretic.Config.model_validate({**HYSTERETIC, "unloading_stiffness": 5.0e3})
