"""The force stage ``drag``: the gas's force on every particle, from the study's fluid
solver (``gas:``) and drag law (``drag:``).

A study without ``gas:`` pays one ``is None`` test a step. With gas, on every coupling
step (every ``coupling_interval`` force passes, the first at t = 0) the stage asks the
solver for the gas at the particles (void fraction ``eps``, interstitial velocity ``u``,
pressure gradient, density ``rho``, viscosity ``mu``, Model A or B), evaluates the law's
``F(Re, eps)`` at ``Re = rho eps |u - v| d / mu`` and forms the drag of Model A,
``F_d = 3 pi mu d eps F (u - v)`` (:class:`granflow.interfaces.DragLaw`), then adds the
terms of the model here, in one place for every law:

* Model A (``-eps grad p`` in the gas): ``f = F_d - V_p grad p``;
* Model B (``-grad p`` in the gas): ``f = F_d / eps - rho V_p g`` (the pressure gradient
  the drag balances is folded into ``F_d / eps``; the hydrostatic part is buoyancy).

(Zhou, Kuang, Chu and Yu 2010, J. Fluid Mech. 661, 482, Table 1: Set I and Set II.) In
still gas, ``grad p = rho g``, both give the same force. The force ``f`` is kept in the
per-particle field ``fluid_force`` [N] (written at every frame, saved in restart files)
and *held* between coupling steps: each DEM step adds the force of the last coupling step
(particles inserted since then feel none until the next). It is handed to the solver
(``take_particle_forces``) on the coupling step, for two-way coupling. The work it does
on the particles is booked in the energy ledger as ``gas`` (a gas blowing through a bed
puts energy in; the guard must not take that for an instability).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from granflow.engine.drag_kernels import add_held_force, model_forces, slip_speeds
from granflow.interfaces import DragLaw, GasAtParticles

#: the explicit, held drag must resolve the particles' relaxation: a coupling time above
#: this fraction of the Stokes relaxation time warns, above it refuses
RELAXATION_WARN_FRACTION = 0.1


def drag_stage(sim: Any, reset_done: bool) -> None:
    solver = sim.fluid_solver
    if solver is None:
        return
    st = sim.state
    n = st.n
    if sim.force_step % solver.coupling_interval == 0:
        gas = solver.gas_at_particles(sim)
        force, exchange = fluid_forces(sim.drag_law, gas, st.velocity[:n], st.radius[:n],
                                       sim.gravity)
        st.fluid_force[:n] = force
        solver.take_particle_forces(sim, exchange)
    work = add_held_force(n, st.fluid_force, st.force, st.velocity) * sim.dt
    if work != 0.0:
        sim.book_energy(work, "gas")


def drag_coefficients(law: DragLaw, eps: np.ndarray, slip_speed: np.ndarray,
                      radius: np.ndarray, density: float, viscosity: float,
                      model: str) -> np.ndarray:
    """``K`` [kg/s] of each particle, the drag the particle feels being ``K (u - v)``:
    ``3 pi mu d eps F`` in Model A (``F_d``), ``3 pi mu d F`` in Model B (``F_d / eps``),
    with the law's ``F`` at ``Re = rho eps |u - v| d / mu``. A fluid solver that treats the
    drag implicitly takes its coefficients from here and hands them back in
    :class:`GasAtParticles`, so that the gas loses what the particles receive."""
    if model not in ("A", "B"):
        raise ValueError(f"gas model {model!r} is not 'A' or 'B'")
    diameter = 2.0 * radius
    re = density * eps * slip_speed * diameter / viscosity
    k = 3.0 * math.pi * viscosity * diameter * law.coefficient(re, eps)
    return k * eps if model == "A" else k


def fluid_forces(law: DragLaw, gas: GasAtParticles, velocity: np.ndarray,
                 radius: np.ndarray, gravity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The gas's force on each particle (n, 3) [N] (see the module docstring), and the
    part of it the particles exchange with the gas (n, 3) [N]: the drag ``F_d`` in Model
    A (the ``-V_p grad p`` part is the gas's own pressure acting on the particles, which
    ``-eps grad p`` in the gas already leaves out), the whole force in Model B (its gas
    has ``-grad p`` and ``eps rho g``)."""
    eps = np.asarray(gas.void_fraction, np.float64)
    n = len(eps)
    u = np.asarray(gas.velocity, np.float64)
    k = gas.drag_coefficient
    if k is None:
        slip = np.empty(n)
        slip_speeds(n, u, velocity, slip)
        k = drag_coefficients(law, eps, slip, radius, gas.density, gas.viscosity,
                              gas.model)
    volume = (4.0 / 3.0 * math.pi) * radius**3
    drag = np.empty((n, 3))
    force = np.empty((n, 3))
    # one pass (the numpy form's operations, in its order) instead of five temporaries
    if gas.model == "A":
        model_forces(n, np.asarray(k, np.float64), u, velocity, volume,
                     np.asarray(gas.pressure_gradient, np.float64), True, drag, force)
        return force, drag
    model_forces(n, np.asarray(k, np.float64), u, velocity, gas.density * volume,
                 np.asarray(gravity, np.float64).reshape(1, 3), False, drag, force)
    return force, force


def attach_gas(sim: Any) -> None:
    """Set-up of a study with gas: the ``fluid_force`` field, the solver's ``attach``,
    and the report of the coupling time against the particles' relaxation time."""
    sim.register_field("fluid_force", 3, np.float64, 0.0, True, "N",
                       "force of the gas on the particle (drag with the pressure-gradient "
                       "or buoyancy term of the model), held between coupling steps")
    sim.fluid_solver.attach(sim)
    report_coupling_time(sim)


def report_coupling_time(sim: Any) -> None:
    """The drag is explicit and held for ``coupling_interval`` steps: that time must be
    well below the particles' Stokes relaxation time ``rho_p d^2 / (18 mu)`` (in a bed
    the drag is larger still and the relaxation faster). Reported; above
    ``RELAXATION_WARN_FRACTION`` of it a warning, above the relaxation time an error."""
    st = sim.state
    solver = sim.fluid_solver
    radii = list(st.radius[: st.n])
    materials = list(st.material[: st.n])
    for p in sim.planned:
        radii.append(p.min_radius)
        materials.append(p.material)
    if not radii:
        return
    radius = np.asarray(radii)
    density = sim.materials.density[np.asarray(materials, np.int64)]
    tau = float((density * (2.0 * radius) ** 2 / (18.0 * solver.viscosity)).min())
    held = solver.coupling_interval * sim.dt
    text = (f"gas: drag held for {solver.coupling_interval} step(s) = {held:.3g} s; the "
            f"smallest particle relaxation time (Stokes) is {tau:.3g} s")
    sim.messages.append(text)
    if held > tau:
        raise ValueError(f"coupling_interval: {solver.coupling_interval} steps hold the "
                         f"drag for {held:.3g} s, above the particles' relaxation time "
                         f"{tau:.3g} s: the explicit drag would be unstable; use a "
                         f"coupling_interval <= {max(1, int(0.1 * tau / sim.dt))}")
    if held > RELAXATION_WARN_FRACTION * tau:
        sim.messages.append(f"warning: the drag is held for {100 * held / tau:.3g} % of "
                            f"the particles' relaxation time (above 10 %); their velocity "
                            f"lags the gas by the coupling")
