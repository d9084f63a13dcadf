"""Fluidisation of a free bed by the unresolved gas (validation, about 2-3 minutes).

392 spheres of 4 mm (1000 kg/m^3) rain into a 30 x 30 mm column of air blown in at the
bottom at a superficial velocity U. The pressure drop across the bed (at the distributor,
extrapolated from the two lowest cells, less the gas's hydrostatic head) must rise with U
while the bed is packed and level at the bed's weight per area, W / A = N (m - rho_g V)
g / A, once U is above the minimum fluidisation velocity; Wen and Yu's correlation (Chem.
Eng. Prog. Symp. Ser. 62, 100, 1966), Re_mf = sqrt(33.7^2 + 0.0408 Ar) - 33.7, puts that
at 1.03 m/s for these spheres. The grid's cells are 5 mm (1.25 diameters, divided
mapping): a coarser grid smears the bed's top over a cell of mean void fraction and
under-predicts the packed bed's drag (Ergun's (1-eps)^2 / eps^3 is far from linear;
with 10 mm cells the drop at 0.7 U_mf came out at half of Ergun's).

Tolerances: the plateau within 8 % of W / A at 1.5 U_mf and 4 % at 2 U_mf (averaged over
the last 0.1 s; in a column only 7.5 diameters wide the bed slugs, and near the onset the
walls carry a few per cent of it by friction); the packed bed below 90 % of W / A at
0.7 U_mf and rising with U; the packed bed's own void fraction (its mapped cells) puts
Ergun's U_mf within 10 % of Wen and Yu's.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from granflow.engine.simulation import Simulation
from granflow.io.study import load_study

RHO_G, MU, G = 1.2, 1.8e-5, 9.81
D, RHO_P = 0.004, 1000.0
WIDTH, HEIGHT = 0.03, 0.2


def wen_yu_minimum_fluidisation_velocity() -> float:
    archimedes = RHO_G * (RHO_P - RHO_G) * G * D**3 / MU**2
    re_mf = math.sqrt(33.7**2 + 0.0408 * archimedes) - 33.7
    return re_mf * MU / (RHO_G * D)


def bed_pressure_drop(tmp_path, superficial_velocity: float, duration: float = 0.6,
                      average_over: float = 0.1) -> tuple[float, float, Simulation]:
    """(time-averaged pressure drop across the bed [Pa], W / A [Pa], the simulation)."""
    dt = 1e-4
    data = {
        "name": "fluidisation",
        "seed": 3,
        "materials": {"beads": {"density": RHO_P, "youngs_modulus": 3e5,
                                "poissons_ratio": 0.25}},
        # little friction and damping: the rained bed packs densely (eps about 0.42) and
        # comes to rest soon
        "interaction_defaults": {"restitution": 0.3, "friction": 0.1},
        "contact": {"type": "hertz_mindlin"},
        "particles": [{"type": "random_fill", "material": "beads", "count": 392,
                       "size": {"kind": "constant", "diameter": D},
                       "region": {"shape": "box", "lower": [0.0, 0.0, 0.0],
                                  "upper": [WIDTH, WIDTH, 0.07]}}],
        "walls": [{"type": "box", "name": "column", "material": "beads",
                   "lower": [0.0, 0.0, 0.0], "upper": [WIDTH, WIDTH, HEIGHT]}],
        "run": {"dt": dt, "duration": duration},
        "drag": {"type": "ergun_wen_yu"},
        "gas": {"type": "unresolved", "density": RHO_G, "viscosity": MU, "model": "A",
                "coupling_interval": 10,
                "grid": {"lower": [0.0, 0.0, 0.0], "upper": [WIDTH, WIDTH, HEIGHT],
                         "cells": [1, 1, 40]},
                "boundaries": {"z_min": {"kind": "inlet",
                                         "superficial_velocity": superficial_velocity},
                               "z_max": {"kind": "outlet", "pressure": 0.0}}},
    }
    path = tmp_path / f"fluidisation_{superficial_velocity:.3f}.yaml"
    path.write_text(yaml.safe_dump(data))
    sim = Simulation.from_study(load_study(path))
    grid = sim.fluid_solver.grid
    samples = []
    while sim.step_count < sim.total_steps:
        sim.step()
        if sim.time > duration - average_over and sim.step_count % 10 == 0:
            # at the distributor: extrapolated from the two lowest cell centres, less the
            # gas's own hydrostatic head
            p = grid["pressure"][0, 0]
            samples.append(1.5 * p[0] - 0.5 * p[1] - RHO_G * G * HEIGHT)
    n = sim.state.n
    weight = n * (RHO_P - RHO_G) * math.pi / 6 * D**3 * G / WIDTH**2
    return float(np.mean(samples)), weight, sim


@pytest.mark.validation
def test_pressure_drop_rises_then_levels_at_the_bed_weight(tmp_path):
    u_mf = wen_yu_minimum_fluidisation_velocity()
    assert u_mf == pytest.approx(1.03, rel=0.01)
    drops = {}
    for factor in (0.35, 0.7, 1.5, 2.0):
        drops[factor], weight, sim = bed_pressure_drop(tmp_path, factor * u_mf)
        if factor == 0.35:
            eps = sim.fluid_solver.grid["void_fraction"][0, 0]
            packed = eps[1:][eps[1:] < 0.45]  # above the floor's layer, below the top
            assert len(packed) >= 3
            assert ergun_minimum_fluidisation_velocity(float(packed.mean())) \
                == pytest.approx(u_mf, rel=0.10)
    assert drops[0.35] < drops[0.7] < 0.9 * weight
    assert drops[1.5] == pytest.approx(weight, rel=0.08)
    assert drops[2.0] == pytest.approx(weight, rel=0.04)


def ergun_minimum_fluidisation_velocity(eps: float) -> float:
    """Ergun's pressure gradient at U equal to the bed's buoyant weight per volume:
    1.75 / eps^3 Re^2 + 150 (1 - eps) / eps^3 Re = Ar."""
    archimedes = RHO_G * (RHO_P - RHO_G) * G * D**3 / MU**2
    a, b = 1.75 / eps**3, 150.0 * (1.0 - eps) / eps**3
    re = (-b + math.sqrt(b * b + 4.0 * a * archimedes)) / (2.0 * a)
    return re * MU / (RHO_G * D)
