"""The drag force stage with a prescribed gas: a single sphere settling in a still fluid
reaches the terminal velocity its drag law predicts; the Model A / Model B terms; the
study checks; a study without gas pays nothing; grid output and restart files."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr
import yaml
from scipy.optimize import brentq

from granflow.engine.drag import drag_stage, fluid_forces
from granflow.engine.simulation import Simulation
from granflow.interfaces import GasAtParticles
from granflow.io.study import StudyError, load_study
from granflow_gas.drag_laws import DiFelice, ErgunWenYu, SchillerNaumann

RHO_P, RHO_F, D, G = 2500.0, 1000.0, 0.01, 9.81


def _study(tmp_path, gas: dict | None, drag: dict | None, steps: int, dt: float = 8e-4,
           particles: list | None = None, extra: dict | None = None) -> Simulation:
    data = {
        "name": "settling",
        "materials": {"glass": {"density": RHO_P, "youngs_modulus": 1e5,
                                "poissons_ratio": 0.2}},
        "interaction_defaults": {"restitution": 0.5, "friction": 0.3},
        "contact": {"type": "hertz_mindlin"},
        "particles": particles or [{"type": "explicit", "material": "glass",
                                    "radius": D / 2, "positions": [[0.0, 0.0, 0.0]]}],
        "gravity": [0.0, 0.0, -G],
        # a wide skin: the lone sphere falls far, and nothing is near it
        "run": {"dt": dt, "steps": steps, "skin": 0.5},
    }
    if gas is not None:
        data["gas"] = gas
    if drag is not None:
        data["drag"] = drag
    data.update(extra or {})
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(data))
    return Simulation.from_study(load_study(path))


def _terminal_velocity(law, mu: float) -> float:
    """Weight minus buoyancy = drag of an isolated sphere (eps = 1)."""
    volume = math.pi / 6 * D**3
    weight = (RHO_P - RHO_F) * volume * G

    def excess(v):
        re = RHO_F * v * D / mu
        return 3 * math.pi * mu * D * v * float(law.coefficient(re, 1.0)) - weight

    return brentq(excess, 1e-9, 100.0, xtol=1e-14, rtol=1e-14)


@pytest.mark.parametrize(("law", "mu", "model"), [
    (SchillerNaumann, 0.5, "A"),      # Re ~ 3
    (SchillerNaumann, 0.12, "B"),     # Re ~ 25
    (SchillerNaumann, 0.05, "A"),     # Re ~ 90
    (DiFelice, 0.12, "A"),            # Dallavalle's sphere: not Schiller-Naumann's
])
def test_single_sphere_reaches_its_laws_terminal_velocity(tmp_path, law, mu, model):
    """Relative 1e-5: the terminal state is a fixed point of the step (no time-step
    error there), and the run lasts 15 relaxation times v_t / g' (the drag grows at least
    linearly with speed, so what is left of the start is below e^-15)."""
    expected = _terminal_velocity(law(law.Config()), mu)
    re = RHO_F * expected * D / mu
    assert 1.0 <= re <= 100.0
    relax = expected / ((1 - RHO_F / RHO_P) * G)
    dt = 8e-4  # 19 % of the Rayleigh time of this soft sphere, which touches nothing
    sim = _study(tmp_path, {"type": "prescribed", "density": RHO_F, "viscosity": mu,
                            "model": model}, {"type": law.type_name()},
                 steps=int(15 * relax / dt))
    sim.run()
    v = sim.state.velocity[0]
    assert v[2] == pytest.approx(-expected, rel=1e-5)
    assert v[0] == 0.0 and v[1] == 0.0
    # the force written per particle is what balanced the weight
    np.testing.assert_allclose(sim.state.fluid_force[0, 2], RHO_P * math.pi / 6 * D**3 * G,
                               rtol=1e-5)


def test_schiller_naumann_and_di_felice_settle_differently(tmp_path):
    sn = _terminal_velocity(SchillerNaumann(SchillerNaumann.Config()), 0.12)
    df = _terminal_velocity(DiFelice(DiFelice.Config()), 0.12)
    assert abs(df / sn - 1) > 0.02


def test_model_a_and_b_forces():
    """In a bed (eps = 0.5) with a pressure gradient: Model A gives F_d - V grad p,
    Model B F_d / eps - rho V g; F_d = 3 pi mu d eps F (u - v) with F from the law."""
    law = ErgunWenYu(ErgunWenYu.Config())
    rho, mu = 1.2, 1.8e-5
    velocity = np.array([[0.0, 0.0, 0.1], [0.0, 0.2, 0.0]])
    radius = np.array([0.001, 0.002])
    eps = np.array([0.5, 0.5])
    u = np.array([[0.0, 0.0, 2.0], [0.0, 0.0, 2.0]])
    grad_p = np.array([[0.0, 0.0, -3000.0]] * 2)
    gravity = np.array([0.0, 0.0, -9.81])
    for model in ("A", "B"):
        gas = GasAtParticles(eps, u, grad_p, rho, mu, model)
        got, exchange = fluid_forces(law, gas, velocity, radius, gravity)
        for i in range(2):
            d = 2 * radius[i]
            slip = u[i] - velocity[i]
            re = rho * eps[i] * np.linalg.norm(slip) * d / mu
            f_coef = (150 * (1 - eps[i]) + 1.75 * re) / (18 * eps[i] ** 2)
            drag = 3 * math.pi * mu * d * eps[i] * f_coef * slip
            vol = math.pi / 6 * d**3
            expected = (drag - vol * grad_p[i] if model == "A"
                        else drag / eps[i] - rho * vol * gravity)
            np.testing.assert_allclose(got[i], expected, rtol=1e-13)
            np.testing.assert_allclose(exchange[i], drag if model == "A" else expected,
                                       rtol=1e-13)


def test_drag_kernels_against_the_numpy_form():
    """The slip speed and the model forces of one numba pass each against the numpy
    expressions they replace (``sqrt(((u - v)**2).sum(1))``, ``K (u - v) - V grad p``,
    ``K (u - v) - rho V g``), bit for bit, on random particles with a strided gas
    velocity (a column slice, as the solvers hand it over)."""
    from granflow.engine.drag_kernels import model_forces, slip_speeds

    rng = np.random.default_rng(8)
    n = 57
    u = rng.normal(size=(n, 7))[:, 2:5]
    v = rng.normal(size=(n, 3))
    k = rng.random(n)
    volume = rng.random(n) * 1e-6
    grad_p = rng.normal(size=(n, 3)) * 1e3
    gravity = np.array([0.0, 0.0, -9.81])
    slip = np.empty(n)
    slip_speeds(n, u, v, slip)
    np.testing.assert_array_equal(slip, np.sqrt(((u - v) ** 2).sum(axis=1)))
    drag, force = np.empty((n, 3)), np.empty((n, 3))
    model_forces(n, k, u, v, volume, grad_p, True, drag, force)
    np.testing.assert_array_equal(drag, k[:, None] * (u - v))
    np.testing.assert_array_equal(force, k[:, None] * (u - v) - volume[:, None] * grad_p)
    model_forces(n, k, u, v, 1.2 * volume, gravity.reshape(1, 3), False, drag, force)
    np.testing.assert_array_equal(force, k[:, None] * (u - v)
                                  - (1.2 * volume)[:, None] * gravity)


def test_study_without_gas_pays_nothing(tmp_path):
    sim = _study(tmp_path, None, None, steps=3)
    assert sim.fluid_solver is None and sim.drag_law is None
    assert "fluid_force" not in sim.state.fields
    before = sim.state.force.copy()
    drag_stage(sim, True)
    np.testing.assert_array_equal(sim.state.force, before)


@pytest.mark.parametrize(("gas", "drag", "match"), [
    (None, {"type": "beetstra"}, "gas: a drag law needs the gas it acts in"),
    ({"type": "prescribed", "density": 1.2, "viscosity": 1.8e-5}, None,
     "drag: a study with gas needs a drag law"),
    ({"type": "prescribed", "density": 1.2, "viscosity": 1.8e-5, "void_fraction": 0.4,
      "grid": {"lower": [-0.05, -0.05, -0.05], "upper": [0.05, 0.05, 0.05],
               "cells": [5, 5, 5]}}, {"type": "beetstra"},
     "void_fraction: give a void fraction or a grid"),
    ({"type": "prescribed", "density": 1.2, "viscosity": 1.8e-5,
      "grid": {"lower": [-0.05, -0.05, -0.05], "upper": [0.05, 0.05, 0.05],
               "cells": [5, 5, 5], "mapping": "centroid"}}, {"type": "beetstra"},
     "gas: mapping: centroid needs cells at least 3 particle diameters wide"),
    ({"type": "prescribed", "density": 1.2, "viscosity": 0.5, "coupling_interval": 500},
     {"type": "beetstra"}, "coupling_interval: 500 steps hold the drag"),
    ({"type": "prescribed", "density": -1.2, "viscosity": 1.8e-5}, {"type": "beetstra"},
     "gas.density"),
])
def test_gas_study_errors(tmp_path, gas, drag, match):
    with pytest.raises(StudyError, match=match):
        _study(tmp_path, gas, drag, steps=3)


def test_grid_fields_are_written_and_restored(tmp_path):
    """A lattice bed mapped on a 4 x 4 x 4 grid (divided): the void fraction and the
    momentum exchange are written in group ``gas`` along its own dimensions; the solid
    volume they hold is the particles'; the gas gets minus the particles' drag;
    a restart file brings the cell fields back."""
    from granflow.engine.checkpoint import load_checkpoint, save_checkpoint

    positions = [[x, y, z] for x in (-0.015, 0.0, 0.015) for y in (-0.015, 0.0, 0.015)
                 for z in (-0.015, 0.0, 0.015)]
    gas = {"type": "prescribed", "density": 1.2, "viscosity": 1.8e-5,
           "velocity": [0.0, 0.0, 1.0], "coupling_interval": 1,
           "grid": {"lower": [-0.03, -0.03, -0.03], "upper": [0.03, 0.03, 0.03],
                    "cells": [4, 4, 4]}}
    particles = [{"type": "explicit", "material": "glass", "radius": 0.005,
                  "positions": positions}]
    sim = _study(tmp_path, gas, {"type": "beetstra"}, steps=4, particles=particles,
                 extra={"output": {"path": str(tmp_path / "out.nc"), "every_steps": 2,
                                   "checkpoint_interval": 0.0}})
    sim.run()
    with xr.open_dataset(tmp_path / "out.nc", group="gas") as ds:
        eps = ds["void_fraction"]
        assert eps.dims == ("time", "cell_x", "cell_y", "cell_z")
        assert eps.attrs["units"] == "1"
        solid = float(((1 - eps.isel(time=-1)) * 0.015**3).sum())
        assert solid == pytest.approx(27 * 4 / 3 * math.pi * 0.005**3, rel=1e-12)
        exchange = ds["momentum_exchange"].isel(time=-1).values
    n = sim.state.n
    total = exchange.reshape(-1, 3).sum(axis=0) * 0.015**3
    # Model A: the gas gets minus the drag, the fluid force less its -V grad p part
    volume = 4 / 3 * math.pi * sim.state.radius[:n] ** 3
    drag = sim.state.fluid_force[:n] + volume[:, None] * sim.fluid_solver.pressure_gradient
    np.testing.assert_allclose(total, -drag.sum(axis=0), rtol=1e-12)
    with xr.open_dataset(tmp_path / "out.nc") as ds:
        assert ds["fluid_force"].dims == ("time", "particle", "spatial")
    save_checkpoint(sim, tmp_path / "r.npz")
    again = _study(tmp_path, gas, {"type": "beetstra"}, steps=4, particles=particles,
                   extra={"output": {"path": str(tmp_path / "out.nc"), "every_steps": 2,
                                     "checkpoint_interval": 0.0}})
    again.fluid_solver.grid["void_fraction"][...] = 0.0
    load_checkpoint(again, tmp_path / "r.npz")
    np.testing.assert_array_equal(again.fluid_solver.grid["void_fraction"],
                                  sim.fluid_solver.grid["void_fraction"])


def test_held_force_kernel_matches_numpy():
    """The drag stage's kernel adds the held force and returns its power as numpy does."""
    from granflow.engine.drag_kernels import add_held_force

    rng = np.random.default_rng(4)
    fluid, force, velocity = (rng.normal(size=(50, 3)) for _ in range(3))
    expected_force = force.copy()
    expected_force[:40] += fluid[:40]
    power = add_held_force(40, fluid, force, velocity)
    np.testing.assert_allclose(force, expected_force, rtol=0, atol=1e-15)
    assert power == pytest.approx(float((fluid[:40] * velocity[:40]).sum()), rel=1e-13)
