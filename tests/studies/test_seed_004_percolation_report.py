"""Seed 004 (``004_…``) percolation: ``report.py`` of ``studies/seeds/004_percolation``
reads every member's virtual boxes from the sweep's one combined file (made by granflow's
own combine from the members of ``reduced.yaml``), lists the members that did not finish,
and its gains, per-case means and ranges and trend verdicts equal the values computed by
hand from the members' outputs (synthetic counts linear in time, so the exact answer is
known)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from granflow.sweep.combine import combine, write_combined
from granflow.sweep.members import expand
from granflow.sweep.spec import load_sweep

ROOT = next(p for p in Path(__file__).resolve().parents if (p / "pyproject.toml").is_file())
FOLDER = ROOT / "studies" / "seeds" / "004_percolation"
TIMES = np.round(np.arange(0.0, 1.5 + 1e-9, 0.02), 10)  # the study's records, every 0.02 s
MATERIALS = 3  # pellet, coke, wall


def load_report():
    spec = importlib.util.spec_from_file_location("percolation_report", FOLDER / "report.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclass looks its module up there
    spec.loader.exec_module(module)
    return module


def slope_of(case: int, replicate: int) -> float:
    """The synthetic members' gain [pellets/s] in the overall box after the descent start:
    cases 0, 1, ... far apart (100 per s between them), replicates 0-2 within 20."""
    return 200.0 + 100.0 * case + 10.0 * replicate


def write_member(path: Path, start: float, slope: float, seed: int) -> None:
    """A member output with the groups reduced.yaml collects: the overall box's pellets
    ``start`` until 0.5 s, then rising by ``slope`` per s; the thirds 1 : 2 : 1 of it
    (left : centre : right); one entry per record."""
    n = np.where(TIMES <= 0.5, start, start + slope * (TIMES - 0.5))
    count = np.zeros((TIMES.size, 4, MATERIALS))
    count[:, 0, 0] = n
    count[:, 1, 0], count[:, 2, 0], count[:, 3, 0] = 0.25 * n, 0.5 * n, 0.25 * n
    count[:, 0, 1] = 999.0  # coke: must not be read as pellets
    boxes = xr.Dataset({"count": (("time", "region", "material"), count),
                        "entered": (("time", "region", "material"), np.ones_like(count))},
                       coords={"time": TIMES})
    xr.Dataset(attrs={"seed": seed}).to_netcdf(path, mode="w")
    boxes.to_netcdf(path, group="virtual_boxes", mode="a")
    for group in ("percolation_velocity", "coke_layer", "pellet_layer"):
        xr.Dataset({"value": ("time", np.zeros(TIMES.size))},
                   coords={"time": TIMES}).to_netcdf(path, group=group, mode="a")


@pytest.fixture(scope="module")
def combined(tmp_path_factory):
    """The combined file of reduced.yaml's sweep, every member ok but the last (not run)."""
    root = tmp_path_factory.mktemp("percolation_sweep")
    (root / "members").mkdir()
    sweep = load_sweep(FOLDER / "reduced.yaml")
    members = expand(sweep)
    results = {}
    for i, m in enumerate(members[:-1]):
        write_member(m.output(root), 100.0 * m.index[0], slope_of(*m.index), m.seed)
        results[m.name] = {"status": "ok", "member_seconds": 60.0 + i}
    path = write_combined(combine(sweep, members, results, root), root / "reduced.nc")
    return path, sweep, members


def test_the_report_reads_each_member_from_the_combined_file(combined):
    path, sweep, members = combined
    report = load_report()
    found, missing = report.sweep_members(path)
    labels = [c.label for c in sweep.section.axes[0].cases]
    assert len(found) == len(members) - 1
    last = members[-1]
    assert missing == [f"{labels[last.index[0]]} replicate {last.replicate} "
                       f"(seed {last.seed}): not_run"]
    for m in found:
        own = next(x for x in members if x.name == m.name)
        assert (m.label, m.replicate, m.seed) == (labels[own.index[0]], own.replicate,
                                                 own.seed)
        # the oracle: the member's own output file, read by the member-file path
        direct = report.member_file(m.label, own.output(path.parent), own.replicate)
        np.testing.assert_array_equal(m.time, direct.time)
        np.testing.assert_array_equal(m.count, direct.count)
        np.testing.assert_array_equal(m.entered, direct.entered)
        assert direct.seed == m.seed
        assert m.seconds == 60.0 + members.index(own)


def test_the_gains_means_ranges_and_trends_are_the_hand_computed_ones(combined):
    path, sweep, members = combined
    report = load_report()
    found, _ = report.sweep_members(path)
    labels = [c.label for c in sweep.section.axes[0].cases]
    rows = [report.row(m, 1.5, 0.8) for m in found]
    for r in rows:
        case = labels.index(r["label"])
        slope = slope_of(case, r["replicate"])
        # linear counts: the gain per s over any window after 0.5 s is the slope, exactly
        # (to round-off of the records' times)
        assert r["per_s"] == pytest.approx(slope, rel=1e-9)
        assert r["per_s_early"] == pytest.approx(slope, rel=1e-9)
        assert r["per_cm"] == pytest.approx(slope / (100.0 * report.speed_of(r["label"])),
                                            rel=1e-9)
        assert r["n_start"] == pytest.approx(100.0 * case)
        assert r["entered"] == 50  # one entry a record, 50 records in 0.5 ... 1.5 s
        assert r["wall_over_centre"] == pytest.approx(0.5)  # thirds 1 : 2 : 1
    cases = report.summary(rows)
    # the thesis's order: 1:2 ... 1:5 at 0.06 m/s, then 1:4 at 0.02 m/s
    assert list(cases) == ["r2_v06", "r3_v06", "r4_v06", "r5_v06", "r4_v02"]
    for label, qs in cases.items():
        case = labels.index(label)
        n = 3 if case < len(labels) - 1 else 2  # the last case's third member is missing
        slopes = [slope_of(case, k) for k in range(n)]
        mean, lo, hi = qs["per_s"]
        assert (mean, lo, hi) == pytest.approx((np.mean(slopes), min(slopes), max(slopes)))
    lines = report.trends(cases)
    # the slopes' ranges (20 wide) are 100 apart: every neighbour pair apart
    assert "overlap" not in " ".join(line for line in lines if "per_s:" in line)
    # Fig. 15 seed by seed: r4_v06 (case 0) against r4_v02 (case 1), slopes 200 + 10 r
    # against 300 + 10 r
    assert labels[:2] == ["r4_v06", "r4_v02"]
    pairs = report.velocity_pairs(rows)
    assert [p.split(":")[0] for p in pairs] == ["seed 4", "seed 5", "seed 6"]
    assert pairs[0].startswith("seed 4: gain/s 0.06 / 0.02 m/s 200 / 300 (-33%)")
    assert report.apart((5.0, 4.0, 6.0), (7.0, 5.5, 8.0)) == "overlap"
    assert report.apart((5.0, 4.0, 6.0), (7.0, 6.5, 8.0)) == "apart"


def test_the_figure_draws_every_case_from_the_combined_file(combined, tmp_path):
    pytest.importorskip("matplotlib")
    path, _, members = combined
    report = load_report()
    found, missing = report.sweep_members(path)
    out = tmp_path / "sweep.png"
    assert report.figure(found, out, missing) == len(members) - 1  # one line a member
    assert out.stat().st_size > 0
