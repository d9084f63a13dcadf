"""A run on two threads gives the one-thread result to rounding, and the same result on
every repetition (the pair chunks and the wall contacts beside them are cut by counts,
never by timings)."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from granflow.engine.simulation import Simulation
from granflow.io.study import load_study

pytestmark = pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2,
                                reason="needs two numba threads")

SIDE = 0.07


def bed() -> dict:
    # ~8,700 spheres in touching columns, thrown against the floor and a side wall: more
    # pairs than parallel.SERIAL_BELOW_PAIRS, so the pair list is really split, and
    # contacts with the walls
    return {
        "name": "threads", "seed": 3,
        "materials": {"beads": {"density": 2500.0, "youngs_modulus": 5e6,
                                "poissons_ratio": 0.25}},
        "interaction_defaults": {"restitution": 0.5, "friction": 0.5},
        "contact": {"type": "hertz_mindlin"},
        "particles": [{"type": "lattice", "material": "beads",
                       "region": {"shape": "box", "lower": [0, 0, 0],
                                  "upper": [SIDE, SIDE, 0.12]},
                       "size": {"kind": "constant", "diameter": 0.004},
                       "packing": "simple_cubic", "spacing": 0.004,
                       "velocity": [0.05, 0.02, -0.2]}],
        "walls": [{"type": "box", "name": "box", "lower": [0, 0, 0],
                   "upper": [SIDE, SIDE, 0.2], "open_top": True, "material": "beads"}],
        "run": {"dt": 2e-5, "steps": 60, "impact_speed": 1.0},
    }


def run(write_study, threads: int) -> Simulation:
    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        sim = Simulation.from_study(load_study(write_study(bed(), f"bed{threads}.yaml")))
        while sim.step_count < sim.total_steps:
            sim.step()
    finally:
        numba.set_num_threads(before)
    return sim


def test_two_threads_match_one_and_repeat_exactly(write_study):
    one = run(write_study, 1)
    two = run(write_study, 2)
    again = run(write_study, 2)
    assert two.chunks.threads == 2
    assert one.neighbours.n_pairs > 20000 and one.wall_contacts.count > 250
    n = one.state.n
    for name in ("position", "velocity", "angular_velocity", "force"):
        a = getattr(one.state, name)[:n]
        b = getattr(two.state, name)[:n]
        # only the order of summation differs: a few ulps of the largest value
        scale = np.abs(a).max()
        assert np.abs(a - b).max() <= 1e-12 * scale, name
        assert np.array_equal(b, getattr(again.state, name)[:n]), name
    np.testing.assert_allclose(two.wall_force, one.wall_force, rtol=1e-10)
