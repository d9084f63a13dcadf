"""The unresolved gas solver: still gas is hydrostatic; a fixed packed bed has Ergun's
pressure gradient; the gas loses in a CFD step exactly what the particles are given over
it; the boundaries' checks."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr
import yaml

from granflow.engine.simulation import Simulation
from granflow.io.study import StudyError, load_study

RHO_G, MU, G = 1.2, 1.8e-5, 9.81


def _sim(tmp_path, particles, gas, walls=None, gravity=(0.0, 0.0, -G), periodic=None,
         steps=10, dt=1e-4, drag="ergun_wen_yu", extra=None,
         output=None) -> Simulation:
    data = {
        "name": "column",
        "materials": {"glass": {"density": 2500.0, "youngs_modulus": 1e5,
                                "poissons_ratio": 0.2}},
        "interaction_defaults": {"restitution": 0.5, "friction": 0.3},
        "contact": {"type": "hertz_mindlin"},
        "particles": particles,
        "walls": walls or [],
        "gravity": list(gravity),
        "run": {"dt": dt, "steps": steps},
        "drag": {"type": drag},
        "gas": gas,
    }
    if periodic:
        data["periodic"] = periodic
    data.update(extra or {})
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(data))
    return Simulation.from_study(load_study(path), output_path=output)


COLUMN_WALL = [{"type": "box", "name": "column", "material": "glass",
                "lower": [0.0, 0.0, 0.0], "upper": [0.02, 0.02, 0.1]}]


def _column_gas(model="A", inlet=None, **extra):
    gas = {"type": "unresolved", "density": RHO_G, "viscosity": MU, "model": model,
           "coupling_interval": 10,
           "grid": {"lower": [0.0, 0.0, 0.0], "upper": [0.02, 0.02, 0.1],
                    "cells": [1, 1, 10]},
           "boundaries": {"z_max": {"kind": "outlet", "pressure": 0.0}}}
    if inlet is not None:
        gas["boundaries"]["z_min"] = {"kind": "inlet", "superficial_velocity": inlet}
    gas.update(extra)
    return gas


def _lattice_bed(layers: int, diameter: float = 4.9e-3) -> list:
    """4 x 4 spheres a layer, 5 mm apart, two layers a 10 mm cell: every sphere wholly
    inside one cell, so the divided mapping's void fraction is exact."""
    positions = [[0.0025 + 0.005 * i, 0.0025 + 0.005 * j, 0.0025 + 0.005 * k]
                 for k in range(layers) for i in range(4) for j in range(4)]
    return [{"type": "explicit", "material": "glass", "radius": diameter / 2,
             "positions": positions}]


@pytest.mark.parametrize("model", ["A", "B"])
def test_still_gas_is_hydrostatic(tmp_path, model):
    """No inlet: the gas stays at rest and p = rho g (H - z) at every cell centre (to
    rounding), through the bed as above it, in either model."""
    sim = _sim(tmp_path, _lattice_bed(4), _column_gas(model), walls=COLUMN_WALL, steps=20)
    sim.state.set_fixed(np.ones(sim.state.n, bool))
    sim.run()
    grid = sim.fluid_solver.grid
    z = grid.centres(2)
    np.testing.assert_allclose(grid["pressure"][0, 0], RHO_G * G * (0.1 - z), rtol=1e-10)
    assert np.abs(grid["gas_velocity"]).max() < 1e-12


@pytest.mark.parametrize("model", ["A", "B"])
def test_fixed_bed_has_erguns_pressure_gradient(tmp_path, model):
    """A fixed simple-cubic bed (eps = 1 - 32 pi d^3 / 6 / V_cell = 0.5072 in every bed
    cell), air at 0.3 m/s superficial: between the bed's cells the pressure gradient less
    the hydrostatic one is Ergun's 150 mu (1-eps)^2 U / (eps^3 d^2) + 1.75 rho (1-eps) U^2
    / (eps^3 d) (the law is ergun_wen_yu, eps < 0.8), to the solver's convergence (1e-6
    after 50 CFD steps). Model B's F_d / eps carries the whole gradient, so it gives the
    same steady pressure."""
    u_s, d = 0.3, 4.9e-3
    sim = _sim(tmp_path, _lattice_bed(8), _column_gas(model, inlet=u_s), walls=COLUMN_WALL,
               steps=500)
    sim.state.set_fixed(np.ones(sim.state.n, bool))
    sim.run()
    grid = sim.fluid_solver.grid
    eps = grid["void_fraction"][0, 0]
    expected_eps = 1 - 32 * math.pi / 6 * d**3 / grid.cell_volume
    np.testing.assert_allclose(eps[:4], expected_eps, rtol=1e-12)
    np.testing.assert_allclose(eps[4:], 1.0, rtol=0, atol=1e-15)
    p = grid["pressure"][0, 0]
    h = grid.spacing[2]
    gradient = -(np.diff(p[:3]) / h) - RHO_G * G  # faces 1 and 2, inside the bed
    phi = 1 - expected_eps
    ergun = (150 * MU * phi**2 * u_s / (expected_eps**3 * d**2)
             + 1.75 * RHO_G * phi * u_s**2 / (expected_eps**3 * d))
    np.testing.assert_allclose(gradient, ergun, rtol=1e-6)
    # continuity: the superficial velocity is the inlet's everywhere
    w = sim.fluid_solver.gas.face_velocity[2][0, 0]
    faces_eps = np.concatenate([[eps[0]], 0.5 * (eps[1:] + eps[:-1]), [eps[-1]]])
    np.testing.assert_allclose(w * faces_eps, u_s, rtol=1e-10)


@pytest.mark.parametrize("momentum", [
    {}, {"convection": "upwind"},
    {"convection": "van_leer", "viscous_stress": True}])
def test_two_way_coupling_conserves_momentum(tmp_path, momentum):
    """A fully periodic box without gravity, the gas blowing through free particles
    (Model B: -grad p sums to zero over a periodic grid): over each CFD step the gas
    loses exactly the impulse the particles get from the drag held over that step,
    coupling_interval x dt x their summed force, to rounding (1e-12 of it). With the
    convection and the viscous stress on as well: their fluxes between control volumes
    cancel in the sum (each side's flux computed once for both), so they move no
    momentum in or out."""
    rng = np.random.default_rng(7)
    lattice = np.array([[x, y, z] for x in range(5) for y in range(5) for z in range(5)])
    positions = (0.006 + 0.012 * lattice + rng.uniform(-0.002, 0.002, lattice.shape))
    particles = [{"type": "explicit", "material": "glass", "radius": 0.002,
                  "positions": positions.tolist()}]
    box = [0.0, 0.06]
    gas = {"type": "unresolved", "density": RHO_G, "viscosity": MU, "model": "B",
           "coupling_interval": 5, "initial_velocity": [1.0, 0.5, -0.2],
           "grid": {"lower": [0.0, 0.0, 0.0], "upper": [0.06, 0.06, 0.06],
                    "cells": [5, 5, 5], "mapping": "smoothed", "smoothing_length": 0.01},
           **momentum}
    sim = _sim(tmp_path, particles, gas, gravity=(0.0, 0.0, 0.0),
               periodic={"x": box, "y": box, "z": box}, steps=40, drag="beetstra")
    solver = sim.fluid_solver
    n_checked = 0
    for _ in range(40):
        coupling = (sim.step_count + 1) % solver.coupling_interval == 0
        before = solver.gas_momentum()
        sim.step()
        if not coupling:
            continue
        after = solver.gas_momentum()
        impulse = (solver.coupling_interval * sim.dt
                   * sim.state.fluid_force[: sim.state.n].sum(axis=0))
        scale = np.abs(impulse).max()
        assert scale > 0
        np.testing.assert_allclose(after - before, -impulse, rtol=0, atol=1e-12 * scale)
        n_checked += 1
    assert n_checked == 8


@pytest.mark.parametrize(("boundaries", "match"), [
    ({"z_min": {"kind": "inlet"}}, "an inlet needs one of superficial_velocity"),
    ({"z_min": {"kind": "wall", "mass_flow": 1.0}}, "belong to an inlet, not a wall"),
    ({"z_min": {"kind": "inlet", "superficial_velocity": 1.0,
                "patch": {"lower": [0.5, 0.5], "upper": [0.6, 0.6]}}},
     "boundaries.z_min: the inlet has no open cell"),
])
def test_boundary_errors(tmp_path, boundaries, match):
    gas = _column_gas()
    gas["boundaries"].update(boundaries)
    with pytest.raises(StudyError, match=match):
        _sim(tmp_path, _lattice_bed(1), gas, walls=COLUMN_WALL)


def test_time_step_is_reported(tmp_path):
    sim = _sim(tmp_path, _lattice_bed(1), _column_gas(inlet=2.0, coupling_interval=200),
               walls=COLUMN_WALL)
    text = "\n".join(sim.messages)
    assert "gas: CFD step 200 x dt = 0.02 s; Yang and Ding's bound 0.001 s" in text
    assert "warning: the CFD step 0.02 s is above that bound" in text


def test_pressure_drop_and_layer_velocity_analyses(tmp_path):
    """On the fixed bed: planes at cell centres read those cells' pressure; every layer
    carries the inlet's superficial velocity, and its void fraction is the cells'."""
    analyses = [{"type": "gas_pressure_drop", "positions": [0.005, 0.015, 0.055]},
                {"type": "gas_layer_velocity"}]
    out = tmp_path / "out.nc"
    sim = _sim(tmp_path, _lattice_bed(8), _column_gas("A", inlet=0.3), walls=COLUMN_WALL,
               steps=100, extra={"analyses": analyses,
                                 "output": {"path": "x.nc", "every_steps": 50}},
               output=out)
    sim.state.set_fixed(np.ones(sim.state.n, bool))
    sim.run()
    grid = sim.fluid_solver.grid
    p = grid["pressure"][0, 0]
    with xr.open_dataset(out, group="gas_pressure_drop") as ds:
        np.testing.assert_allclose(ds["pressure"].values[-1], p[[0, 1, 5]], rtol=1e-12)
        np.testing.assert_allclose(ds["pressure_drop"].values[-1],
                                   [p[0] - p[1], p[1] - p[5]], rtol=1e-12)
    with xr.open_dataset(out, group="gas_layer_velocity") as ds:
        w = ds["superficial_velocity"].values[-1, :, 2]
        np.testing.assert_allclose(w, 0.3, rtol=1e-9)
        np.testing.assert_allclose(ds["void_fraction"].values[-1],
                                   grid["void_fraction"][0, 0], rtol=1e-12)


def test_gas_analyses_need_the_unresolved_gas(tmp_path):
    gas = {"type": "prescribed", "density": RHO_G, "viscosity": MU}
    with pytest.raises(StudyError, match="analyses.0.: gas_pressure_drop needs a gas "
                                         "solver with a grid"):
        _sim(tmp_path, _lattice_bed(1), gas, walls=COLUMN_WALL,
             extra={"analyses": [{"type": "gas_pressure_drop", "positions": [0.0, 0.1]}]})


@pytest.mark.parametrize("momentum", [{}, {"convection": "van_leer",
                                           "viscous_stress": True}])
def test_a_resumed_run_continues_bit_for_bit(tmp_path, momentum):
    """A free bed in an up-flow: 60 steps straight, or 35 steps, a restart file, and 25
    more in a new simulation: the same particles and gas, bit for bit (the cut falls
    inside a CFD step's held interval). The explicit convection and viscous stress keep
    no state of their own beyond the face velocities: the same with them on."""
    from granflow.engine.checkpoint import load_checkpoint, save_checkpoint

    gas = _column_gas("A", inlet=0.5, **momentum)
    straight = _sim(tmp_path, _lattice_bed(4), gas, walls=COLUMN_WALL, steps=60)
    for _ in range(60):
        straight.step()
    first = _sim(tmp_path, _lattice_bed(4), gas, walls=COLUMN_WALL, steps=60)
    for _ in range(35):
        first.step()
    save_checkpoint(first, tmp_path / "r.npz")
    again = _sim(tmp_path, _lattice_bed(4), gas, walls=COLUMN_WALL, steps=60)
    load_checkpoint(again, tmp_path / "r.npz")
    for _ in range(25):
        again.step()
    n = straight.state.n
    np.testing.assert_array_equal(again.state.position[:n], straight.state.position[:n])
    np.testing.assert_array_equal(again.state.fluid_force[:n],
                                  straight.state.fluid_force[:n])
    for name in ("pressure", "gas_velocity", "void_fraction"):
        np.testing.assert_array_equal(again.fluid_solver.grid[name],
                                      straight.fluid_solver.grid[name])


def test_an_inlet_behind_a_curved_wall_feeds_the_first_open_cells(tmp_path):
    """A tuyere on the x_min face of a grid wider than a cylindrical wall: where the
    wall closes the cells next to the face, the gas enters each row at its first open
    cell. All of it leaves through the outlet (the given superficial velocity times the
    inflow rows' face area, to 1e-10), and the face the gas enters by carries it."""
    cylinder = [{"type": "cylinder", "name": "pipe", "material": "glass",
                 "axis_point": [0.01, 0.01, 0.0], "axis": [0.0, 0.0, 1.0], "radius": 0.006,
                 "length_min": 0.0, "length_max": 0.04, "bottom": True}]
    u_in = 0.3
    gas = {"type": "unresolved", "density": RHO_G, "viscosity": MU, "model": "B",
           "coupling_interval": 1,
           "grid": {"lower": [0.0, 0.0, 0.0], "upper": [0.02, 0.02, 0.04],
                    "cells": [4, 4, 8]},
           "boundaries": {"x_min": {"kind": "inlet", "superficial_velocity": u_in,
                                    "patch": {"lower": [0.0, 0.0], "upper": [0.02, 0.015]}},
                          "z_max": {"kind": "outlet", "pressure": 0.0}}}
    particles = [{"type": "explicit", "material": "glass", "radius": 0.001,
                  "positions": [[0.01, 0.01, 0.03]]}]
    sim = _sim(tmp_path, particles, gas, walls=cylinder, steps=3)
    sim.state.set_fixed(np.ones(sim.state.n, bool))
    sim.run()
    solver = sim.fluid_solver
    grid = solver.grid
    is_open = grid.open_fraction > 0
    assert not is_open[0, 0, 0] and is_open[1, 0, 0] and is_open[0, 1, 0]  # rows differ
    rows = is_open.any(axis=0) & (grid.centres(2)[None, :] <= 0.015)
    face_area = grid.spacing[1] * grid.spacing[2]
    inflow = u_in * face_area * rows.sum()
    eps_top = grid["void_fraction"][:, :, -1]
    outflow = (solver.gas.face_velocity[2][:, :, -1] * eps_top).sum() \
        * grid.spacing[0] * grid.spacing[1]
    assert outflow == pytest.approx(inflow, rel=1e-10)
    u_x = solver.gas.face_velocity[0]
    eps = grid["void_fraction"]
    assert u_x[1, 0, 0] * eps[1, 0, 0] == pytest.approx(u_in, rel=1e-12)  # behind the wall
    assert u_x[0, 1, 0] * eps[0, 1, 0] == pytest.approx(u_in, rel=1e-12)  # at the face
    assert u_x[0, 0, 0] == 0.0  # the closed cell's face takes nothing
