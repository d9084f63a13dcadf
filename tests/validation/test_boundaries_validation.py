"""Validation (deselected by default; run with ``pytest -m validation``): silo discharge
through a circular orifice follows Beverloo's law,

    W = C rho_b sqrt(g) (D - k d)^(5/2)

(Beverloo, Leniger and van de Velde 1961; C ~ 0.58, k ~ 1.3-2.9 for spheres), measured
with the ``outlet_plane`` wall and the ``outlet`` operation.

Set-up: a flat-bottomed cylindrical silo 0.15 m wide filled ~0.11 m high with ~34,000
spheres (d = 4 mm, uniform 3.6-4.4 mm, 2500 kg/m^3, E = 5 MPa, restitution 0.5,
friction 0.5 with each other and the walls), four orifices D = 20, 26, 32, 40 mm (D/d =
5, 6.5, 8, 10; the silo is >= 3.75 D wide). Each run fills the silo with the orifice
closed, opens it at 0.35 s and measures the mean outflow rate from 0.5 s to 0.9 s (the
flow is steady after ~0.1 s, a few sqrt(D/g)). The bulk density rho_b is measured in the
filled bed (a slice 2-8 cm above the floor). Fitting W^(2/5) linearly in D gives C and
k.

Pass: C in 0.5-0.7 (the range the literature reports for this form with the measured
bulk density), k in 1-3, and the points on a line (R^2 > 0.99). About 24 min on 2
cores (4 x 30,000 steps x 34,000 spheres).

Measured (2026-12, 2 cores): W = 0.0594, 0.1339, 0.2663, 0.5244 kg/s, rho_b = 1488
kg/m^3 -> C = 0.520, k = 1.48, R^2 = 0.9994. The design matters, and C and k are
strongly correlated over a narrow range of D: the first version of this test (a 0.10 m
silo, 15,000 spheres, only the three smaller orifices) gave C = 0.474, k = 1.29 and
failed; widening the silo alone (same three orifices) raised the largest orifice's rate
by 2.8 % (it was 3.1 D from the wall) and gave C = 0.496, k = 1.39; the fourth orifice
widens the fitted range of D/d and gives the values above. C sits near the low end of
the window, as DEM studies with friction 0.5 and no rolling resistance tend to.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import material

from granflow.engine.simulation import Simulation
from granflow.io.study import load_study

D_PARTICLE = 0.004
R_SILO = 0.075
T_OPEN, T0, T1 = 0.35, 0.5, 0.9


def silo(D: float) -> dict:
    d = D_PARTICLE
    return {
        "name": f"beverloo-{D}", "seed": 11,
        "materials": {"beads": material(2500.0, 5e6, 0.25),
                      "steel": material(7800.0, 5e6, 0.25)},
        "interaction_defaults": {"restitution": 0.5, "friction": 0.5},
        "contact": {"type": "hertz_mindlin"},
        "particles": [{"type": "random_fill", "material": "beads",
                       "region": {"shape": "cylinder", "center": [0, 0], "radius": R_SILO,
                                  "z_min": 0.0, "z_max": 0.3},
                       "size": {"kind": "uniform", "of": "diameter", "min": 0.9 * d,
                                "max": 1.1 * d}, "count": 33750}],
        "walls": [{"type": "cylinder", "name": "silo", "material": "steel",
                   "axis_point": [0, 0, 0], "axis": [0, 0, 1], "radius": R_SILO},
                  {"type": "outlet_plane", "name": "floor", "material": "steel",
                   "point": [0, 0, 0], "normal": [0, 0, 1],
                   "openings": [{"name": "orifice", "shape": "circle", "center": [0, 0],
                                 "radius": D / 2}]}],
        "run": {"dt": 3e-5, "duration": T1, "impact_speed": 2.0},
        "operations": [{"type": "outlet", "wall": "floor",
                        "open": {"kind": "after", "time": T_OPEN}}],
    }


def discharge(write_study, D: float) -> tuple[float, float]:
    """(mean outflow rate [kg/s] in [T0, T1), bulk density of the filled bed [kg/m^3])."""
    sim = Simulation.from_study(load_study(write_study(silo(D), f"silo_{D}.yaml")))
    outlet = sim.operations[0]
    rho_b = None
    while sim.step_count < sim.total_steps:
        sim.step()
        if rho_b is None and sim.time >= T_OPEN - 1e-9:
            st = sim.state
            z = st.position[: st.n, 2]
            band = (z > 0.02) & (z < 0.08)
            rho_b = float(st.mass[: st.n][band].sum()) / (math.pi * R_SILO**2 * 0.06)
    return outlet.mass_rate(T0, T1), rho_b


@pytest.mark.validation
def test_beverloo_silo_discharge(write_study):
    sizes = np.array([0.020, 0.026, 0.032, 0.040])
    results = [discharge(write_study, float(D)) for D in sizes]
    W = np.array([w for w, _ in results])
    rho_b = float(np.mean([r for _, r in results]))
    y = W ** 0.4
    slope, intercept = np.polyfit(sizes, y, 1)
    fit = slope * sizes + intercept
    r2 = 1.0 - ((y - fit) ** 2).sum() / ((y - y.mean()) ** 2).sum()
    C = slope**2.5 / (rho_b * math.sqrt(9.81))
    k = -intercept / slope / D_PARTICLE
    print(f"\nBeverloo: D = {sizes.tolist()} m, W = {W.tolist()} kg/s, rho_b = {rho_b:.1f} "
          f"kg/m^3 -> C = {C:.3f}, k = {k:.2f}, R^2 = {r2:.4f}")
    assert r2 > 0.99
    assert 1.0 <= k <= 3.0
    assert 0.5 <= C <= 0.7
