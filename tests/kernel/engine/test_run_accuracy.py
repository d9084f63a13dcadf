"""The accuracy figures of a run (granflow.engine.accuracy) against known answers.

* Two-sphere impact (studies/two_sphere_impact.yaml, Hertz-Mindlin, e = 0.5): the energy
  balance closes. The ledger takes each force's power with the full-step velocities,
  which is the work velocity Verlet does, so what is left is the quadrature error of the
  elastic and damping work: second order in dt / t_c. At dt / t_c = 0.003 that is of order
  (dt / t_c)^2 ~ 1e-5 of the input; the test allows 1e-4 and checks the order (doubling
  dt multiplies the residual by 4 +- 1).
* Elastic impact (e = 1): the largest overlap against the Hertz closed form
  (15 m* v^2 / (16 E* sqrt(R*)))^(2/5), to 1e-4 (the peak falls between two steps: an
  error of order (dt / t_c)^2), and the mean overlap over the contact against its
  quadrature over the Hertz collision, to 5e-3 (a time average over ~330 contact steps
  whose first and last sample may each be a step off: of order dt / t_c = 0.003).
* A sphere launched sliding on a floor (mu = 0.3): the Coulomb share is 1 while it slides;
  the friction work until it rolls is m v0^2 / 7 (Coulomb sliding, the rigid-body
  solution), to 2e-3 (the step at which sliding ends, dt / t_slide = 3e-4, and the
  normal settling, both far below).
* A resting pyramid of five spheres: its contacts stick, the share is below 1.
* A resumed run reports the same figures as an uninterrupted one.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import xarray as xr
from scipy.integrate import quad
from typer.testing import CliRunner

from granflow.cli import app
from granflow.engine.accuracy import MECHANISMS, RunAccuracy
from granflow.engine.simulation import Simulation
from granflow.io.study import load_study
from granflow.testing import run_straight_and_resumed

GRAIN = {"density": 2500.0, "youngs_modulus": 1.0e8, "poissons_ratio": 0.25}
WALL = {"density": 7800.0, "youngs_modulus": 2.0e8, "poissons_ratio": 0.3}
LEDGER = [{"type": "frictional_work"}]


def run_study(write_study, data: dict) -> Simulation:
    sim = Simulation.from_study(load_study(write_study(data)))
    sim.run()
    return sim


def impact(two_sphere_data: dict, dt: float = 1e-7, restitution: float = 0.5,
           fused: bool = False) -> dict:
    """The impact with frictional_work: the separate pass, or with ``fused`` the ledger
    summed in the law's own pass (run.energy_ledger)."""
    data = copy.deepcopy(two_sphere_data)
    data.pop("output")
    data["analyses"] = LEDGER
    data["run"] = {"dt": dt, "duration": 1e-4, "energy_ledger": fused}
    for pair in data["interactions"]:
        pair["restitution"] = restitution
    return data


def e_star(a: dict, b: dict) -> float:
    """Effective Young's modulus (values as the study's YAML gives them: 4.8e10 is a
    string to PyYAML)."""
    return 1.0 / ((1 - float(a["poissons_ratio"]) ** 2) / float(a["youngs_modulus"])
                  + (1 - float(b["poissons_ratio"]) ** 2) / float(b["youngs_modulus"]))


# ----------------------------------------------------------------------- energy balance


@pytest.mark.parametrize("fused", [False, True], ids=["separate", "fused"])
def test_impact_energy_balance_closes_to_second_order(write_study, two_sphere_data, fused):
    residuals = []
    for dt in (1e-7, 2e-7):
        sim = run_study(write_study, impact(two_sphere_data, dt, fused=fused))
        assert sim.accuracy.fused == fused
        balance = sim.accuracy.energy_balance(sim)
        # nothing but the initial kinetic energy goes in; all of it is lost to damping
        assert balance["input"] == pytest.approx(balance["initial"], rel=1e-15)
        assert balance["initial"] > 1.0
        assert balance["kinetic"] == pytest.approx(0.25 * balance["initial"], rel=2e-3)
        assert balance["dissipated"] == pytest.approx(balance["dissipated_normal_damping"],
                                                      rel=1e-12)
        assert balance["elastic"] == 0.0  # apart again at the end
        residuals.append(balance["residual_relative"])
    assert abs(residuals[0]) < 1e-4
    assert 3.0 < residuals[1] / residuals[0] < 5.0


def test_linear_law_balance_closes(write_study, two_sphere_data):
    data = impact(two_sphere_data)
    data["contact"] = {"type": "linear_spring_dashpot", "normal_stiffness": 1e7}
    sim = run_study(write_study, data)
    balance = sim.accuracy.energy_balance(sim)
    # e = 0.5 comes out low by the law's first-order time-step error (dt / t_c = 1.3e-3)
    assert balance["kinetic"] == pytest.approx(0.25 * balance["input"], rel=5e-3)
    assert abs(balance["residual_relative"]) < 1e-4


# ------------------------------------------------------------------------------ overlap


def hertz_mean_over_max() -> float:
    """Time-mean overlap over a Hertz collision / its largest: with x = d / d_max the
    approach speed is v sqrt(1 - x^(5/2)), so dt ~ dx / sqrt(1 - x^(5/2))."""
    time = quad(lambda x: 1.0 / math.sqrt(1.0 - x ** 2.5), 0.0, 1.0)[0]
    moment = quad(lambda x: x / math.sqrt(1.0 - x ** 2.5), 0.0, 1.0)[0]
    return moment / time


def test_impact_overlap_against_hertz(write_study, two_sphere_data):
    data = impact(two_sphere_data, restitution=1.0)
    sim = run_study(write_study, data)
    glass = data["materials"]["glass"]
    r = data["particles"][0]["radius"]
    m = float(glass["density"]) * 4 / 3 * math.pi * r ** 3
    m_eff, r_eff, speed = m / 2, r / 2, 20.0
    peak = (15 * m_eff * speed ** 2 / (16 * e_star(glass, glass) * math.sqrt(r_eff))) ** 0.4
    f = sim.accuracy.figures(sim)
    assert f["max_overlap_fraction"] == pytest.approx(peak / r, rel=1e-4)
    assert f["mean_overlap_fraction"] == pytest.approx(hertz_mean_over_max() * peak / r,
                                                       rel=5e-3)
    # e = 1: no damping; fe - fn is rounding (the law writes fe as 2/3 Sn d)
    assert abs(f["energy_dissipated"]) < 1e-12 * f["energy_input"]
    assert abs(f["energy_residual_relative"]) < 1e-4
    rep = sim.dt_report
    assert f["dt_rayleigh_fraction"] == pytest.approx(1e-7 / rep.rayleigh_time, rel=1e-12)
    assert f["dt_contact_time_fraction"] == pytest.approx(1e-7 / rep.contact_time, rel=1e-12)


# ---------------------------------------------------------------------- sliding, resting


def sliding_sphere(duration_of_slide: float, speed: float = 0.5, mu: float = 0.3,
                   **extra) -> tuple[dict, float, float]:
    """A sphere set sliding along a floor at its static overlap; (study, its mass, the
    time it slides before rolling, 2 v0 / (7 mu g))."""
    r, g = 0.005, 9.81
    m = GRAIN["density"] * 4 / 3 * math.pi * r ** 3
    static = (m * g / (4 / 3 * e_star(GRAIN, WALL) * math.sqrt(r))) ** (2 / 3)
    t_slide = 2 * speed / (7 * mu * g)
    data = {
        "name": "sliding-sphere", "seed": 1, "materials": {"glass": GRAIN, "steel": WALL},
        "interactions": [{"materials": ["glass", "steel"], "restitution": 0.5,
                          "friction": mu},
                         {"materials": ["glass", "glass"], "restitution": 0.5,
                          "friction": mu}],
        "contact": {"type": "hertz_mindlin"},
        "particles": [{"type": "explicit", "material": "glass", "radius": r,
                       "positions": [[0.0, 0.0, r - static]],
                       "velocities": [[speed, 0.0, 0.0]]}],
        "walls": [{"type": "plane", "name": "floor", "point": [0, 0, 0],
                   "normal": [0, 0, 1], "material": "steel"}],
        "gravity": [0.0, 0.0, -g],
        "run": {"dt_rayleigh_fraction": 0.1, "duration": duration_of_slide * t_slide},
        **extra}
    return data, m, t_slide


def test_sliding_sphere_is_at_the_coulomb_limit(write_study):
    data, _, _ = sliding_sphere(0.8, analyses=LEDGER)
    sim = run_study(write_study, data)
    f = sim.accuracy.figures(sim)
    assert f["sampled_states"] > 1000
    assert f["coulomb_share"] == 1.0
    assert f["coulomb_share_last"] == 1.0


@pytest.mark.parametrize("fused", [False, True], ids=["separate", "fused"])
def test_frictional_work_of_a_sliding_sphere(write_study, fused):
    data, m, _ = sliding_sphere(1.5, analyses=LEDGER)
    data["run"]["energy_ledger"] = fused
    sim = run_study(write_study, data)
    balance = sim.accuracy.energy_balance(sim)
    v0 = 0.5
    assert balance["dissipated_wall_sliding"] == pytest.approx(m * v0 ** 2 / 7, rel=2e-3)
    # rolling now: 5/7 v0, kinetic energy 1/2 m v^2 (1 + 2/5)
    assert balance["kinetic"] == pytest.approx(0.5 * m * (5 / 7 * v0) ** 2 * 1.4, rel=2e-3)
    assert abs(balance["residual_relative"]) < 1e-3
    assert sim.accuracy.figures(sim)["coulomb_share_last"] == 0.0  # rolls, sticks


def test_resting_pyramid_sticks(write_study):
    r, mu = 0.005, 0.5
    data, _, _ = sliding_sphere(1.0)
    data["run"] = {"dt_rayleigh_fraction": 0.1, "steps": 2000}
    base = [[x, y, r] for x in (-r, r) for y in (-r, r)]
    data["particles"] = [{"type": "explicit", "material": "glass", "radius": r,
                          "positions": base + [[0.0, 0.0, r + math.sqrt(2) * r]]}]
    for pair in data["interactions"]:
        pair["friction"] = mu
    sim = run_study(write_study, data)
    f = sim.accuracy.figures(sim)
    assert f["sampling"] == "output frames"
    assert 0.0 <= f["coulomb_share"] < 1.0
    assert 0.0 <= f["coulomb_share_last"] < 1.0
    # every run's balance: dissipated apart from the residual, not by mechanism
    assert f["energy_dissipated"] > 0.0
    assert abs(f["energy_residual"]) < 1e-3 * f["energy_dissipated"]
    assert "energy_dissipated_normal_damping" not in f  # no ledger asked for
    # run.energy_ledger: the law's ledger kernels sample and split every step
    data["run"]["energy_ledger"] = True
    sim = run_study(write_study, data)
    f = sim.accuracy.figures(sim)
    assert f["sampling"] == "every step"
    assert f["sampled_states"] == 2001
    assert 0.0 <= f["coulomb_share"] < 1.0
    assert "energy_dissipated_and_residual" not in f
    assert f["energy_dissipated"] > 0.0
    assert abs(f["energy_residual"]) < 1e-3 * f["energy_dissipated"]


# ----------------------------------------------------------------- resume, output, CLI


def test_resumed_run_reports_the_same_balance(tmp_path, write_study):
    """Every run's balance (no ledger) is kept in restart files like the ledger's."""
    data, _, _ = sliding_sphere(1.5)
    data["output"] = {"path": "out.nc", "every_steps": 500, "checkpoint_interval": 0.0}
    whole, again = run_straight_and_resumed(load_study(write_study(data)), tmp_path,
                                            cut=1700, resumed_at=1500)
    assert again.accuracy.balance
    expected, got = whole.accuracy.figures(whole), again.accuracy.figures(again)
    assert set(got) == set(expected) and "energy_residual" in got
    for key, value in expected.items():
        if isinstance(value, str):
            assert got[key] == value, key
        else:
            assert got[key] == pytest.approx(value, rel=1e-12, abs=1e-300), key


@pytest.mark.parametrize("fused", [False, True], ids=["separate", "fused"])
def test_resumed_run_reports_the_same_figures(tmp_path, write_study, fused):
    data, _, _ = sliding_sphere(1.5, analyses=LEDGER)
    data["run"]["energy_ledger"] = fused  # the law's ledger kernels, or the separate pass
    data["output"] = {"path": "out.nc", "every_steps": 500, "checkpoint_interval": 0.0}
    whole, again = run_straight_and_resumed(load_study(write_study(data)), tmp_path,
                                            cut=1700, resumed_at=1500)
    assert again.accuracy.fused is fused
    # the previous full-step velocities are not in the restart file: the first step after
    # the resume writes them before the ledger kernels read them
    np.testing.assert_array_equal(whole.state.live("position"),
                                  again.state.live("position"))
    expected, got = whole.accuracy.figures(whole), again.accuracy.figures(again)
    assert set(got) == set(expected)
    for key, value in expected.items():
        if isinstance(value, str):
            assert got[key] == value, key
        else:
            assert got[key] == pytest.approx(value, rel=1e-12, abs=1e-300), key
    with xr.open_dataset(tmp_path / "cut" / "out.nc") as ds:
        attrs = ds.attrs
        assert attrs["accuracy_energy_dissipated_wall_sliding"] == pytest.approx(
            expected["energy_dissipated_wall_sliding"], rel=1e-12)
        assert attrs["accuracy_coulomb_share_last"] == 0.0
        assert attrs["accuracy_sampling"] == "every step"
    with xr.open_dataset(tmp_path / "cut" / "out.nc", group="frictional_work") as rec:
        work = rec["frictional_work"].values
        assert rec["frictional_work"].attrs["units"] == "J"
        assert np.all(np.diff(work) >= 0.0) and work[-1] > 0.0
        assert work[-1] == pytest.approx(expected["energy_dissipated_wall_sliding"],
                                         rel=1e-12)


def test_interrupted_run_writes_what_is_known(tmp_path, write_study):
    data, _, _ = sliding_sphere(1.5)
    data["output"] = {"path": str(tmp_path / "cut.nc"), "every_steps": 500}
    sim = Simulation.from_study(load_study(write_study(data)))

    def interrupt(sim):
        if sim.step_count == 1200:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sim.run(progress=interrupt, progress_every=0.0)
    sim.close()  # what `granflow run` does on Ctrl-C
    with xr.open_dataset(tmp_path / "cut.nc") as ds:
        attrs = ds.attrs
    assert attrs["accuracy_sampling"] == "output frames"
    assert attrs["accuracy_sampled_states"] == 3  # the start and frames 500, 1000
    assert attrs["accuracy_coulomb_share"] == 1.0  # still sliding
    assert attrs["accuracy_max_overlap_fraction"] > 0.0
    assert attrs["accuracy_energy_input"] == pytest.approx(
        sim.accuracy.energy_balance(sim)["input"], rel=1e-12)


def test_cli_summary_and_attributes(tmp_path, two_sphere_data, write_study):
    data = impact(two_sphere_data)
    data["output"] = {"path": str(tmp_path / "impact.nc"), "every_steps": 100}
    result = CliRunner().invoke(app, ["run", str(write_study(data)), "-q"])
    assert result.exit_code == 0, result.output
    out = result.stdout
    assert "overlap / radius: largest" in out
    assert "Coulomb limit" in out
    assert "residual" in out and "of the input" in out
    with xr.open_dataset(tmp_path / "impact.nc") as ds:
        for name in ("max_overlap_fraction", "dt_rayleigh_fraction", "energy_input",
                     "energy_residual_relative", "energy_dissipated_normal_damping"):
            assert f"accuracy_{name}" in ds.attrs, name


def test_summary_without_contacts_says_so(write_study, two_sphere_data):
    """Spheres that never touch (the impact stopped before the spheres meet): the summary
    says there were no contacts instead of printing NaN for the mean overlap and the
    Coulomb share."""
    data = impact(two_sphere_data)
    data["run"] = {"dt": 1e-7, "steps": 5}
    sim = run_study(write_study, data)
    assert sim.accuracy.touching_sampled == 0
    text = "\n".join(sim.accuracy.summary_lines(sim))
    assert "nan" not in text.lower()
    assert "mean n/a (no contacts)" in text
    assert "n/a (no loaded contacts)" in text


def test_ledger_refused_for_a_law_without_its_form():
    class Law:
        def type_name(self):
            return "example_linear_elastic"

    class Materials:
        count = 1

    class Sim:
        contact_law = Law()
        materials = Materials()

    with pytest.raises(ValueError, match="frictional_work.*example_linear_elastic"):
        RunAccuracy().enable_ledger(Sim(), "analyses: frictional_work")
    assert len(MECHANISMS) == 7


# --------------------------------------------------------- the fused ledger, in a bed


def falling_bed(dt_fraction: float, duration: float = 0.02, **extra) -> dict:
    """180 spheres (r = 2 mm; layers 2.04 r apart, in each a 6 x 6 lattice 2.4 r apart,
    jittered by up to 0.3 r) dropped 1 mm into a box, friction 0.5 and e = 0.5: a bed
    forming, spheres rolling off each other, contacts loading, sliding and sticking."""
    r = 0.002
    rng = np.random.default_rng(7)
    spacing = 2.4 * r
    positions = [[1.2 * r + spacing * ix + rng.uniform(0, 0.3 * r),
                  1.2 * r + spacing * iy + rng.uniform(0, 0.3 * r),
                  r + 0.001 + 2.04 * r * iz]
                 for ix in range(6) for iy in range(6) for iz in range(5)]
    return {
        "name": "falling-bed", "seed": 1, "materials": {"glass": GRAIN},
        "interactions": [{"materials": ["glass", "glass"], "restitution": 0.5,
                          "friction": 0.5}],
        "contact": {"type": "hertz_mindlin"},
        "particles": [{"type": "explicit", "material": "glass", "radius": r,
                       "positions": positions}],
        "walls": [{"type": "box", "name": "box", "lower": [0.0, 0.0, 0.0],
                   "upper": [6 * spacing + 0.6 * r, 6 * spacing + 0.6 * r, 0.1],
                   "open_top": True, "material": "glass"}],
        "gravity": [0.0, 0.0, -9.81],
        "run": {"dt_rayleigh_fraction": dt_fraction, "duration": duration,
                "energy_ledger": True},
        **extra}


def test_bed_residual_small_and_second_order_in_dt(write_study):
    """run.energy_ledger: the built-in law's ledger kernels split dissipated from residual.
    The residual is the quadrature error of the elastic and damping work over hundreds of
    contacts opening and closing, with the full-step velocities the ledger kernels
    estimate from the step before (an O(dt^2) error of each step's power): second order
    in dt, so halving dt divides it by 4 +- 1 (measured 4.2 from dt = 0.2 to 0.1 and from
    0.1 to 0.05 Rayleigh times: 7.1e-3, 1.7e-3, 4.0e-4 of the input); at 0.2 Rayleigh
    times it is below 1e-2 of the input and of what was dissipated."""
    residuals = []
    for fraction in (0.2, 0.1):
        sim = run_study(write_study, falling_bed(fraction))
        balance = sim.accuracy.energy_balance(sim)
        assert balance["dissipated"] > 0.9 * balance["input"]  # the bed formed
        assert balance["dissipated_wall_normal_damping"] > 0.0
        assert balance["dissipated_tangential_damping"] > 0.0
        residuals.append(balance["residual_relative"])
    assert abs(residuals[0]) < 1e-2
    assert 3.0 < residuals[0] / residuals[1] < 5.0


def _bed_balance(write_study, fused: bool, rolling: str | None = None) -> dict:
    data = falling_bed(0.2)
    if rolling is not None:
        data["interactions"][0]["rolling_friction"] = 0.3
        data["rolling"] = {"type": rolling}
    data["run"]["energy_ledger"] = fused
    if not fused:
        data["analyses"] = LEDGER
    sim = run_study(write_study, data)
    assert sim.accuracy.ledger and sim.accuracy.fused == fused
    return sim.accuracy.energy_balance(sim)


@pytest.mark.parametrize(("law", "fused"), [("constant_torque", False), ("epsd", False),
                                            ("epsd", True)],
                         ids=["constant_torque-separate", "epsd-separate", "epsd-fused"])
def test_bed_balance_counts_rolling_resistance_between_particles(write_study, law, fused):
    """The falling bed with rolling resistance (mu_r = 0.3): the rolling torques' power at
    the particle contacts, as at the walls, is booked as rolling dissipation, so the
    residual is what it is without rolling resistance, to 2e-3 of the input (measured:
    +3.0e-3 with and +2.9e-3 without for the separate pass, -7.2e-3 and -7.1e-3 for the fused
    ledger). The pair torques do most of the rolling work here (1.1 to 1.7 % of the
    input): with only the wall torques booked, the residual grew by 0.9 % of the input.
    Not the fused ledger with constant_torque: its spin jitter at rest flips each
    particle's half kick from step to step, which the fused ledger's extrapolated
    full-step velocities cannot follow (see granflow.engine.accuracy)."""
    plain = _bed_balance(write_study, fused)
    balance = _bed_balance(write_study, fused, law)
    assert balance["dissipated_rolling"] > 5e-3 * balance["input"]
    assert balance["residual_relative"] == pytest.approx(plain["residual_relative"],
                                                         abs=2e-3)

def _with_clumps(data: dict, count: int, z_low: float) -> dict:
    """``data`` (the falling bed) with ``count`` rigid coke clumps (coke_d, 6 mm) placed
    between ``z_low`` and 9 cm over the box, friction 0.5 and e = 0.5 for every pair."""
    coke = {"density": 1050.0, "youngs_modulus": 1e7, "poissons_ratio": 0.22}
    data["materials"] = {"glass": GRAIN, "coke": coke}
    data["interactions"] = [{"materials": [a, b], "restitution": 0.5, "friction": 0.5}
                            for a, b in (("glass", "glass"), ("glass", "coke"),
                                         ("coke", "coke"))]
    data["particles"].append(
        {"type": "bodies", "material": "coke",
         "template": {"kind": "builtin", "name": "coke_d"}, "count": count,
         "region": {"shape": "box", "lower": [0.005, 0.005, z_low],
                    "upper": [0.025, 0.025, 0.09]},
         "size": {"kind": "constant", "diameter": 0.006}})
    data["integration"] = [{"type": "rigid_bodies"}]
    return data


def _clumps_dropped(dt_fraction: float) -> dict:
    """Six rigid clumps dropped 3 to 9 cm into the falling bed's box (no loose spheres),
    0.15 s: impacts at about 1 m/s, the clumps tumbling, sliding and coming to rest on
    the floor and on each other."""
    data = falling_bed(dt_fraction, duration=0.15)
    data["particles"] = []
    data = _with_clumps(data, 6, 0.03)
    data["run"]["energy_ledger"] = False
    data["analyses"] = LEDGER
    return data


def test_clump_bed_residual_second_order_in_dt(write_study):
    """Rigid clumps with friction and damping (the separate pass, exact full-step
    velocities): the residual is the quadrature error, second order in dt (measured
    1.14e-3, 2.94e-4 and 7.0e-5 of the input at 0.2, 0.1 and 0.05 Rayleigh times). It was
    7e-3 to 9e-3 at every dt while sticking contacts whose dashpot opposed their spring
    (kt |xi| above mu fn, the law's total force within it) were taken as sliding and
    their dashpot's work dropped."""
    residuals = []
    for fraction in (0.2, 0.1):
        sim = run_study(write_study, _clumps_dropped(fraction))
        balance = sim.accuracy.energy_balance(sim)
        assert balance["dissipated_wall_sliding"] > 0.05 * balance["input"]
        residuals.append(balance["residual_relative"])
    assert abs(residuals[0]) < 2e-3
    assert 3.0 < residuals[0] / residuals[1] < 5.0

def test_fused_ledger_matches_the_separate_pass(write_study):
    """The same bed with the dissipation summed in the law's pass (run.energy_ledger:
    full-step velocities extrapolated from the step before) and by the separate pass of
    frictional_work alone (exact full-step velocities): by mechanism the same to O(dt^2)
    of each figure."""
    data = falling_bed(0.1, duration=0.01, analyses=LEDGER)
    fused = run_study(write_study, data).accuracy
    data["run"]["energy_ledger"] = False
    sim = run_study(write_study, data)
    separate = sim.accuracy
    assert fused.fused and not separate.fused and separate.ledger
    assert separate.samples == fused.samples
    a = fused.energy_balance(sim)  # the same final state: the forces are the same
    b = separate.energy_balance(sim)
    for mechanism in MECHANISMS:
        key = f"dissipated_{mechanism}"
        assert a[key] == pytest.approx(b[key], rel=1e-3, abs=1e-6 * b["input"]), key
    assert fused.max_overlap == separate.max_overlap
    assert fused.overlap_sum == pytest.approx(separate.overlap_sum, rel=1e-12)
    assert fused.at_limit_sampled == separate.at_limit_sampled


def test_every_run_draws_up_the_balance_unless_told_not_to(write_study):
    """Without run.energy_ledger or frictional_work: the law's balance kernels, the
    frames' sample, dissipated apart from the residual but not by mechanism; with
    run.energy_balance: false the plain kernels and the two as one figure (the same);
    frictional_work alone brings the separate pass."""
    data, _, _ = sliding_sphere(0.5)
    sim = run_study(write_study, data)
    f = sim.accuracy.figures(sim)
    assert sim.accuracy.balance and not sim.accuracy.fused and not sim.accuracy.ledger
    assert f["sampling"] == "output frames"
    assert f["energy_dissipated"] > 0.0 and "energy_dissipated_sliding" not in f
    assert abs(f["energy_residual_relative"]) < 1e-3
    data["run"]["energy_balance"] = False
    plain = run_study(write_study, data)
    g = plain.accuracy.figures(plain)
    assert not plain.accuracy.balance and plain.pair_stats.shape == (4,)
    assert "energy_residual" not in g
    assert g["energy_dissipated_and_residual"] == pytest.approx(
        f["energy_dissipated"] + f["energy_residual"], rel=1e-12)
    del data["run"]["energy_balance"]
    data["analyses"] = LEDGER
    sim = run_study(write_study, data)
    assert sim.accuracy.ledger and not sim.accuracy.fused and not sim.accuracy.balance
    assert "energy_dissipated_sliding" in sim.accuracy.figures(sim)


def _balance_and_separate(write_study, data: dict) -> tuple[dict, dict]:
    """The energy balance of ``data`` run as every run is, and with frictional_work's
    separate pass (exact full-step velocities, dissipation by mechanism)."""
    data = copy.deepcopy(data)
    data["run"]["energy_ledger"] = False
    data.pop("analyses", None)
    sim = run_study(write_study, data)
    assert sim.accuracy.balance
    balance = sim.accuracy.energy_balance(sim)
    data["analyses"] = LEDGER
    sim = run_study(write_study, data)
    assert sim.accuracy.ledger and not sim.accuracy.balance
    return balance, sim.accuracy.energy_balance(sim)


def test_balance_residual_small_and_second_order_in_dt(write_study):
    """Every run's balance on the falling bed: what the contacts took at the full-step
    velocities less the trapezoidal work into the normal springs and the tangential
    springs' energy is the dissipated energy, and the residual is velocity Verlet's
    quadrature error of the elastic forces: second order in dt (measured 2.29e-3,
    6.14e-4 and 1.63e-4 of the input at 0.2, 0.1 and 0.05 Rayleigh times, ratios 3.7 and
    3.8). Beside the separate pass of frictional_work (2.92e-3, 7.06e-4, 1.78e-4) the two
    differ by the half step at either end of each contact that their sums of the same
    work leave out or take in (see granflow.engine.contact_energy_kernels), a difference
    of higher order: 6.3e-4, 9.2e-5, 1.5e-5 of the input; the dissipated energies agree to
    1e-4 of themselves at 0.1 Rayleigh times (allowed 5e-4)."""
    residuals = []
    for fraction in (0.2, 0.1):
        balance, separate = _balance_and_separate(write_study, falling_bed(fraction))
        assert balance["dissipated"] > 0.9 * balance["input"]  # the bed formed
        residuals.append(balance["residual_relative"])
    assert abs(residuals[0]) < 5e-3
    assert 3.0 < residuals[0] / residuals[1] < 5.0
    assert balance["dissipated"] == pytest.approx(separate["dissipated"], rel=5e-4)
    assert abs(balance["residual_relative"] - separate["residual_relative"]) < 2e-4


@pytest.mark.parametrize("make", [lambda: _clumps_dropped(0.1), lambda: _periodic_bed()],
                         ids=["rigid-clumps", "periodic"])
def test_balance_matches_the_separate_pass_with_clumps_and_ghosts(write_study, make):
    """Rigid clumps (their members' velocities set by the bodies' kick) and periodic ghosts
    (their forces folded into their originals): the balance's dissipated energy and
    residual as the separate pass's (measured: clumps 1.22e-4 against 2.94e-4 of the
    input, the dissipated energies 1.8e-4 apart; periodic 2.19e-3 against 2.78e-3 at 0.2
    Rayleigh times, 6.5e-4 apart)."""
    balance, separate = _balance_and_separate(write_study, make())
    assert balance["dissipated"] == pytest.approx(separate["dissipated"], rel=1e-3)
    assert abs(balance["residual_relative"] - separate["residual_relative"]) < 1e-3
    assert abs(balance["residual_relative"]) < 3e-3


@pytest.mark.parametrize("law", ["constant_torque", "epsd"])
def test_balance_takes_rolling_resistance_and_its_spin_jitter(write_study, law):
    """The falling bed with rolling resistance at mu_r = 1.0: the balance takes the
    rolling torques' work at the full-step velocities with the contacts', so its residual
    is what it is without rolling resistance, to 5e-4 of the input (measured 2.41e-3
    with constant_torque against 2.29e-3 without), and reports the rolling part. The
    fused ledger, whose full-step velocities are extrapolated from the step before, read
    -6.3e-2 here: constant_torque's spin jitter at rest flips each particle's kick."""
    data = falling_bed(0.2)
    data["run"]["energy_ledger"] = False
    plain = run_study(write_study, copy.deepcopy(data))
    data["interactions"][0]["rolling_friction"] = 1.0
    data["rolling"] = {"type": law}
    sim = run_study(write_study, data)
    balance = sim.accuracy.energy_balance(sim)
    without = plain.accuracy.energy_balance(plain)
    assert balance["dissipated_rolling"] > 5e-3 * balance["input"]
    assert balance["residual_relative"] == pytest.approx(without["residual_relative"],
                                                         abs=5e-4)
    text = "\n".join(sim.accuracy.summary_lines(sim))
    assert "rolling resistance" in text and "of the input" in text


@pytest.mark.parametrize("make", [lambda: falling_bed(0.2, duration=0.025),
                                  lambda: _periodic_bed(), lambda: _bodies_bed()],
                         ids=["bed", "periodic", "rigid-bodies"])
def test_balance_of_kept_forces_as_of_the_forces_after_the_kick(write_study, make,
                                                                monkeypatch):
    """Where a later force stage adds to the forces (gas drag, bonds, operations) the
    balance keeps the contacts' forces after the contact stages and sums their power
    after the kick (periodic ghosts' rows with their originals' velocities); otherwise it
    takes the forces after the kick as they are. Both must give the same books, to the
    rounding of two orders of summation."""
    from granflow.engine import forces

    data = make()
    data["run"]["energy_ledger"] = False
    direct = run_study(write_study, copy.deepcopy(data)).accuracy
    monkeypatch.setattr(forces, "forces_after_contacts", lambda sim: True)
    kept_sim = run_study(write_study, data)
    kept = kept_sim.accuracy
    assert kept._kept_rows is not None and direct._kept_rows is None
    assert kept.contact_absorbed == pytest.approx(direct.contact_absorbed, rel=1e-10)
    assert kept.elastic_work == direct.elastic_work
    assert kept.contact_absorbed > 0.5 * kept_sim.accuracy.energy_balance(kept_sim)["input"]


def _trajectory(write_study, data: dict, ledger: bool) -> tuple[Simulation, np.ndarray]:
    data = copy.deepcopy(data)
    data["run"]["energy_ledger"] = ledger
    sim = run_study(write_study, data)
    st = sim.state
    return sim, np.hstack([st.live("position"), st.live("velocity"),
                           st.live("angular_velocity")])


def _bodies_bed() -> dict:
    """Three rigid clumps (the rigid_bodies extension sets its members' velocities after
    the kick-drift pass) dropped with loose spheres onto a floor."""
    return _with_clumps(falling_bed(0.2, duration=0.025), 3, 0.06)


def _periodic_bed() -> dict:
    """The falling bed, periodic along x (ghost rows take the packed rows of their
    originals)."""
    data = falling_bed(0.2, duration=0.025)
    data["periodic"] = {"x": [0.0, 6 * 2.4 * 0.002]}
    return data


@pytest.mark.parametrize("make", [lambda: falling_bed(0.2, duration=0.025), _periodic_bed,
                                  _bodies_bed], ids=["bed", "periodic", "rigid-bodies"])
def test_ledger_leaves_the_trajectory_bit_identical(write_study, make):
    """The fused ledger's kernels read the velocities from the packed rows the kick-drift
    pass writes (granflow.engine.accuracy._PACKED) instead of the state's arrays, and the
    balance's kernels sum the normal springs' work beside the law's loop: the forces,
    hence every position and velocity, must be the plain kernels' exactly, also where
    something sets velocities after that pass (rigid bodies) and for periodic ghosts."""
    data = make()
    data["run"]["energy_balance"] = False
    plain, a = _trajectory(write_study, data, ledger=False)
    fused, b = _trajectory(write_study, data, ledger=True)
    del data["run"]["energy_balance"]
    balance, c = _trajectory(write_study, data, ledger=False)
    assert fused.accuracy.fused and not plain.accuracy.ledger and balance.accuracy.balance
    assert not plain.accuracy.balance
    assert fused.contact_count > 20  # the contacts were exercised
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a, c)
    np.testing.assert_array_equal(plain.pair_fn, fused.pair_fn)
    np.testing.assert_array_equal(plain.pair_fn, balance.pair_fn)


def test_fused_ledger_takes_the_half_kick_after_an_extensions_drift(write_study):
    """With an extension (rigid bodies move their members after the kick-drift pass) that
    pass keeps v(t), and the contacts stage takes each particle's half kick as v(t+dt/2) -
    v(t) after the extension's drift; without one the pass writes the half kick itself.
    With an extension that moves nothing both must give the same dissipation by
    mechanism: to rounding, since the kept rows are single precision (a kick taken as a
    difference of rounded speeds is off by 2^-24 = 6e-8 of the speeds, a small part of
    each step's power; measured 3e-11 of what was dissipated, allowed 1e-8)."""

    class Still:
        def drift(self, sim: Simulation) -> None:
            pass

        def kick(self, sim: Simulation) -> None:
            pass

    runs = []
    for extension in (False, True):
        sim = Simulation.from_study(load_study(write_study(falling_bed(0.2,
                                                                       duration=0.025))))
        if extension:
            sim.extensions.append(Still())
        sim.run()
        assert sim.accuracy.fused
        runs.append(sim.accuracy.dissipated_by_mechanism())
    total = runs[0].sum()
    assert total > 1e-4  # the bed formed
    np.testing.assert_allclose(runs[1], runs[0], rtol=0, atol=1e-8 * total)


def test_restart_from_another_version_is_refused_clearly():
    """A restart file whose accuracy figures hold another count of numbers (written by a
    version that kept fewer books) is refused with what to do, not half loaded."""
    acc = RunAccuracy()
    good = acc.state_vector()
    RunAccuracy().load_state_vector(good)
    with pytest.raises(ValueError, match="another version.*without --resume"):
        RunAccuracy().load_state_vector(good[:-2])
