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


@pytest.fixture(scope="module")
def law_cls():
    try:
        module = importlib.import_module("granflow_example_law")
    except ImportError:
        source = str(Path(__file__).resolve().parents[1])
        sys.path.insert(0, source)
        try:
            module = importlib.import_module("granflow_example_law")
        finally:
            sys.path.remove(source)
    return module.LinearElastic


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
