"""The speed-against-error sweep (:mod:`granflow.tools.accuracy`, ``granflow accuracy``): bed
metrics on known packings, a tiny sweep of each case, the command line."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from granflow.cli import app
from granflow.io.study import StudyError
from granflow.tools import accuracy as acc

ROOT = next(p for p in Path(__file__).resolve().parents if (p / "pyproject.toml").is_file())
TWO_SPHERE = ROOT / "studies" / "two_sphere_impact.yaml"


def simple_cubic(n: int, r: float = 0.001, touch: float = 1.0) -> np.ndarray:
    a = 2 * r * touch
    g = (np.arange(n) + 0.5) * a
    return np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)


# ----------------------------------------------------------------------------- metrics

def test_metrics_of_a_simple_cubic_packing():
    r = 0.001
    pos = simple_cubic(12, r, touch=0.999)  # neighbours overlap slightly: 6 contacts
    rad = np.full(len(pos), r)
    m = acc.bed_metrics(pos, rad, floor=0.0)
    a = 2 * r * 0.999
    # the top of the highest layer, everywhere
    assert m["bed_height"] == pytest.approx(11.5 * a + r)
    # pi/6 of the cube (a little more: the spacing is 0.999 d); the region is not a whole
    # number of spacings wide, so its faces cut layers unevenly: within 1 %
    assert m["solid_fraction"] == pytest.approx(math.pi / 6 / 0.999**3, rel=0.01)
    assert m["coordination"] == 6.0
    assert m["particles_in_region"] > 0


def test_solid_fraction_counts_cut_spheres_by_volume():
    r = 0.001
    pos = np.array([[0.0, 0.0, 0.0]])
    # a box of side r holding exactly one octant of the sphere: (pi r^3 / 6) / r^3; the
    # cut sphere's volume is exact to the kernel's quadrature (3e-13 of a sphere)
    phi = acc.solid_fraction(pos, np.array([r]), [0, 0, 0], [r, r, r])
    assert phi == pytest.approx(math.pi / 6, rel=1e-12)
    # and a sphere wholly inside counts whole
    phi = acc.solid_fraction(np.array([[2 * r] * 3]), np.array([r]), [0] * 3, [4 * r] * 3)
    assert phi == pytest.approx(math.pi / 48)


def test_contact_counts_with_a_wide_size_ratio():
    rng = np.random.default_rng(3)
    pos = rng.uniform(0, 0.01, (400, 3))
    rad = rng.choice([0.0002, 0.0011, 0.004], 400)
    d = np.linalg.norm(pos[:, None] - pos[None], axis=2)
    touching = d < rad[:, None] + rad[None]
    np.fill_diagonal(touching, False)
    np.testing.assert_array_equal(acc.contact_counts(pos, rad), touching.sum(axis=1))


# ----------------------------------------------------------------------------- sweeps

def test_impact_sweep_returns_sane_numbers(tmp_path):
    report = acc.sweep(TWO_SPHERE, [], dt_fractions=(0.05, 0.3, 1.5), moduli=(1.0, 0.1),
                       skins=(0.1,), reference_fraction=0.02)
    assert report.case == "impact"
    a = report.analytic
    assert a["restitution"] == 0.5 and a["impact_speed"] == pytest.approx(20.0)
    ref = report.reference
    assert ref.status == "ok"
    assert ref.metrics["contact_duration"] == pytest.approx(a["contact_duration"], rel=0.01)
    assert ref.metrics["max_overlap"] == pytest.approx(a["max_overlap"], rel=0.01)
    assert ref.metrics["restitution"] == pytest.approx(0.5, abs=0.01)
    by = {r.setting.label: r for r in report.results}
    assert by["dt 150 % E x1"].status == "refused"
    assert "run.dt" in by["dt 150 % E x1"].message
    fine, coarse = by["dt 5 % E x1"], by["dt 30 % E x1"]
    assert fine.status == coarse.status == "ok"
    assert fine.error < coarse.error < 0.1           # error grows with dt
    assert fine.steps == pytest.approx(6 * coarse.steps, rel=0.01)  # and the cost falls
    assert fine.wall_seconds > 0 and coarse.wall_seconds > 0  # (times: not compared, the
    # machine may be busy)
    soft = by["dt 5 % E x0.1"]
    assert soft.status == "ok"
    # a tenth of the stiffness: the contact lasts 10^0.4 = 2.5 x longer, restitution kept
    assert soft.metrics["contact_duration"] == pytest.approx(
        a["contact_duration"] * 10**0.4, rel=0.02)
    assert soft.metrics["restitution"] == pytest.approx(0.5, abs=0.02)
    assert soft.errors["contact_duration"] > 1.0
    skin = by["skin 0.1 d"]
    assert skin.status == "ok" and skin.setting.skin == pytest.approx(0.1 * 0.02)
    assert skin.error == pytest.approx(by["study"].error, rel=1e-6)  # skin changes nothing
    # explicit positions: the seed changes nothing, two identical replicates, scatter 0
    # (a two-sphere collision is not chaotic), so no error reads "within scatter"
    assert ref.seeds == [1, 2]
    assert report.scatter == {k: 0.0 for k in acc.IMPACT_METRICS}
    assert fine.beyond_scatter and not fine.within_scatter("contact_duration")
    assert "auto: 2 particles" in report.case_reason

    table = acc.format_table(report)
    assert "refused" in table and "analytic" in table and "seeds 1, 2" in table
    acc.write_csv(report, tmp_path / "s.csv")
    rows = list(csv.DictReader((tmp_path / "s.csv").open()))
    assert len(rows) == len(report.results) + 1
    assert {r["status"] for r in rows} == {"ok", "refused"}
    note = acc.plot(report, tmp_path / "s.png")
    assert note is not None or (tmp_path / "s.png").stat().st_size > 1000


def small_bed(write_study) -> Path:
    """125 spheres dropped a little into a box: a bed in a few thousand steps."""
    r = 0.002
    g = [0.0025 + 0.0045 * i for i in range(5)]
    pos = [[x, y, 0.0025 + 0.0045 * k] for x in g for y in g for k in range(5)]
    return write_study({
        "name": "small-bed", "seed": 1,
        "materials": {"beads": {"density": 2500.0, "youngs_modulus": 5.0e6,
                                "poissons_ratio": 0.25}},
        "interactions": [{"materials": ["beads", "beads"], "restitution": 0.3,
                          "friction": 0.5}],
        "contact": {"type": "hertz_mindlin"},
        "particles": [{"type": "explicit", "material": "beads", "radius": r,
                       "positions": pos}],
        "walls": [{"type": "box", "name": "box", "lower": [0.0, 0.0, 0.0],
                   "upper": [0.0235, 0.0235, 0.05], "open_top": True, "material": "beads"}],
        "gravity": [0.0, 0.0, -9.81],
        "run": {"dt_rayleigh_fraction": 0.1, "duration": 0.08},
    })


def test_bed_sweep_returns_sane_numbers(write_study):
    path = small_bed(write_study)
    report = acc.sweep(path, [], dt_fractions=(0.2, 0.4), moduli=(1.0,), skins=(),
                       reference_fraction=0.05)
    assert report.case == "bed"
    assert report.metric_names == acc.BED_METRICS
    for r in report.all_results:
        assert r.status == "ok", r.message
        m = r.metrics
        assert 0.3 < m["solid_fraction"] < 0.75
        assert 0.01 < m["bed_height"] < 0.025
        assert 0.0 <= m["coordination"] <= 12.0
        # the floor carries the weight, less what the side walls hold by friction
        assert 0.5 < m["floor_force"] < 1.05
        assert all(math.isfinite(e) and e >= 0.0 for e in r.errors.values())
    assert report.reference.error == 0.0
    assert max(r.error for r in report.results) < 0.5
    # a lattice given position by position: the seed changes nothing, so no scatter
    # estimate, and the table says so instead of calling any error small
    assert report.reference.seeds == [1, 2]
    assert all(math.isnan(s) for s in report.scatter.values())
    assert "no scatter estimate" in acc.format_table(report)
    assert "auto: 125 particles at the start, not two" in report.case_reason


def random_bed(write_study, duration: float = 0.08, lift: float = 0.0) -> Path:
    """About 100 spheres of random radii (1.8-2.2 mm) on a jittered lattice, dropped into a
    box: every seed packs them differently. Rolling friction stops the last rolling grains,
    so that the bed is at rest (kinetic energy 0.5-1.5e-3 m g d per particle) by 0.08 s.
    ``lift`` raises the lattice: the bed is still falling at the end of a short run."""
    return write_study({
        "name": "random-bed", "seed": 1,
        "materials": {"beads": {"density": 2500.0, "youngs_modulus": 1.0e6,
                                "poissons_ratio": 0.25}},
        "interactions": [{"materials": ["beads", "beads"], "restitution": 0.1,
                          "friction": 0.5, "rolling_friction": 0.1}],
        "contact": {"type": "hertz_mindlin"},
        "rolling": {"type": "constant_torque"},
        "particles": [{"type": "lattice", "material": "beads",
                       "region": {"shape": "box", "lower": [0.0, 0.0, lift],
                                  "upper": [0.0235, 0.0235, 0.024 + lift]},
                       "size": {"kind": "uniform", "of": "radius", "min": 0.0018,
                                "max": 0.0022},
                       "spacing": 0.0046, "jitter": 0.0001}],
        "walls": [{"type": "box", "name": "box", "lower": [0.0, 0.0, 0.0],
                   "upper": [0.0235, 0.0235, 0.05 + lift], "open_top": True,
                   "material": "beads"}],
        "gravity": [0.0, 0.0, -9.81],
        "run": {"dt_rayleigh_fraction": 0.1, "duration": duration},
    })


def test_bed_sweep_shows_the_scatter_of_replicates(write_study, tmp_path):
    path = random_bed(write_study)
    report = acc.sweep(path, [], dt_fractions=(0.3,), moduli=(1.0,), skins=(),
                       reference_fraction=0.05, replicates=3)
    ref = report.reference
    assert report.case == "bed" and ref.status == "ok"
    assert ref.seeds == [1, 2, 3] and len(ref.replicate_metrics) == 3
    # three packings (the seeds differ, so do the beds): every metric scatters, and the
    # scatter is the replicates' own
    assert len({tuple(m.values()) for m in ref.replicate_metrics}) == 3
    for k in acc.BED_METRICS:
        values = [m[k] for m in ref.replicate_metrics]
        assert report.scatter[k] > 0.0, (k, values)
        assert report.scatter[k] == pytest.approx(
            np.std(values, ddof=1) / abs(np.mean(values)), rel=1e-9)
        assert ref.metrics[k] == pytest.approx(np.mean(values), rel=1e-12)
    for r in report.results:
        assert r.status == "ok", r.message
        assert r.scatter == report.scatter
        for k in acc.BED_METRICS:  # "within scatter" is exactly error <= scatter
            assert r.within_scatter(k) == (r.errors[k] <= report.scatter[k])
    table = acc.format_table(report)
    assert "seeds 1, 2, 3" in table and "±" in table
    study = next(r for r in report.results if r.setting.kind == "study")
    assert study.seeds == [1]      # settings run once unless asked
    study_row = table.splitlines()[3]
    assert study_row.startswith("study")
    assert study_row.endswith("within scatter") == (not study.beyond_scatter)
    acc.write_csv(report, tmp_path / "b.csv")
    rows = list(csv.DictReader((tmp_path / "b.csv").open()))
    assert rows[0]["setting"].startswith("reference") and rows[0]["replicates"] == "3"
    # each run's own figures: the reference (0.5 % of the Rayleigh time) closes its energy
    # balance far better than the coarsest setting (the residual is second order in dt)
    assert "residual" in table.splitlines()[0] and "overlap/r" in table.splitlines()[0]
    reference_residual = abs(float(rows[0]["energy_residual_relative"]))
    coarsest = max(rows[1:], key=lambda row: float(row["dt_rayleigh_fraction"]))
    assert reference_residual < 1e-3
    assert abs(float(coarsest["energy_residual_relative"])) > 10 * reference_residual
    assert all(float(row["max_overlap_fraction"]) > 0.0 for row in rows)
    for k in acc.BED_METRICS:
        assert float(rows[0][f"rel_scatter_{k}"]) == pytest.approx(report.scatter[k])
        assert float(rows[0][f"std_{k}"]) > 0.0
        assert rows[1][f"within_scatter_{k}"] in ("0", "1")
    assert acc.plot(report, tmp_path / "b.png") is None
    assert (tmp_path / "b.png").stat().st_size > 1000


def test_a_bed_still_falling_is_refused(write_study):
    # the lattice starts 5 cm up and the run ends after 0.05 s: still falling at 0.5 m/s
    path = random_bed(write_study, duration=0.05, lift=0.05)
    with pytest.raises(StudyError) as exc:
        acc.sweep(path, [], dt_fractions=(0.3,), moduli=(1.0,), skins=(),
                  reference_fraction=0.05)
    msg = str(exc.value)
    assert "case bed (auto:" in msg and "has not settled" in msg
    assert "the run of the study as given" in msg   # refused before the reference ran
    assert "m g d" in msg and "run.duration" in msg
    # the same through the command line: exit code 2 and the reason
    res = CliRunner().invoke(app, ["accuracy", str(path), "--dt-fractions", "0.3",
                                   "--moduli", "1", "--skins", "", "-q"])
    assert res.exit_code == 2 and "has not settled" in res.output


def test_bed_checks_each_condition():
    def facts(**kw):
        base = {"time": 1.0, "particles_end": 10.0, "energy_per_particle": 1e-9,
                "energy_scale": 1e-5, "floor_force": 0.5}
        return acc.Result(acc.Setting("x", 0.1), facts={**base, **kw})

    assert acc._fails_bed(facts(), "the run", 0.01) is None
    assert "no particles" in acc._fails_bed(facts(particles_end=0.0), "the run", 0.01)
    msg = acc._fails_bed(facts(energy_per_particle=2e-7), "the run", 0.01)
    assert "has not settled" in msg and "0.02 m g d" in msg
    assert acc._fails_bed(facts(energy_per_particle=2e-7), "the run", 0.05) is None
    assert "no floor" in acc._fails_bed(facts(floor_force=0.0), "the run", 0.01)


def test_cases_that_do_not_fit_are_refused_before_any_run(write_study):
    with pytest.raises(StudyError, match="exactly two particles at the start"):
        acc.sweep(small_bed(write_study), [], case="impact")
    with pytest.raises(StudyError, match="do not approach each other"):
        acc.sweep(TWO_SPHERE, ["particles[0].velocities=[[-1.0, 0, 0], [1.0, 0, 0]]"])
    with pytest.raises(StudyError, match="case bed needs gravity"):
        acc.sweep(TWO_SPHERE, [], case="bed")
    with pytest.raises(StudyError, match="case: 'flow' is not one of auto, bed, impact"):
        acc.sweep(TWO_SPHERE, [], case="flow")
    with pytest.raises(StudyError, match="replicates"):
        acc.sweep(TWO_SPHERE, [], replicates=0)


def test_accuracy_command(tmp_path):
    out = tmp_path / "acc"
    res = CliRunner().invoke(app, ["accuracy", str(TWO_SPHERE), "--dt-fractions",
                                   "0.05,2", "--moduli", "1", "--skins", "",
                                   "--reference", "0.02", "-o", str(out), "-q"])
    assert res.exit_code == 0, res.output
    assert "dt 200 % E x1" in res.stdout and "refused" in res.stdout
    assert (tmp_path / "acc.csv").is_file()
    bad = CliRunner().invoke(app, ["accuracy", str(TWO_SPHERE), "--moduli", "1,x"])
    assert bad.exit_code == 2 and "--moduli" in bad.output
    bad = CliRunner().invoke(app, ["accuracy", str(TWO_SPHERE), "--replicates", "0"])
    assert bad.exit_code == 2 and "--replicates" in bad.output
