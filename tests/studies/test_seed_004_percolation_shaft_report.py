"""Seed 004 (``004_…``) expanding shaft: ``shaft_report.py`` of
``studies/seeds/004_percolation`` reads every member's virtual boxes and section interface
from the sweep's one combined file (made by granflow's own combine from the members of
``expanding_shaft.yaml``), lists the members that did not finish, and its counts, wall
rises, per-angle ranges and trend verdicts equal the values computed by hand from the
synthetic members' known numbers."""

from __future__ import annotations

import importlib.util
import json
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
EDGES = np.round(np.arange(-0.09, 0.09 + 1e-9, 0.015), 10)  # the study's 12 bins of x
CENTRES = 0.5 * (EDGES[:-1] + EDGES[1:])


def load_report():
    spec = importlib.util.spec_from_file_location("shaft_report", FOLDER / "shaft_report.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclass looks its module up there
    spec.loader.exec_module(module)
    return module


def slope_of(case: int, replicate: int) -> float:
    """The synthetic members' gain [pellets/s] in the overall box after 0.5 s: cases
    (90, 86.5, 83 degrees) 100 per s apart, replicates within 20."""
    return 1000.0 + 100.0 * case + 10.0 * replicate


def coke_height(case: int) -> np.ndarray:
    """The coke's mean height per bin [m]: 0.01 m per case higher in the bins by the
    wall (|x| > 0.045 m) than at the centre, between them a height no measure reads."""
    h = np.full(CENTRES.size, -0.03)
    h[np.abs(CENTRES) > 0.045] = -0.03 + 0.01 * (case + 1)
    h[(np.abs(CENTRES) >= 0.035) & (np.abs(CENTRES) <= 0.045)] = 5.0
    return h


def write_member(path: Path, case: int, replicate: int, seed: int) -> None:
    """A member output with the groups expanding_shaft.yaml collects: the overall box's
    pellets 400 until 0.5 s, then rising by the slope; the centre 1/4 and the wall 3/4 of
    it. The section: the coke at coke_height, two coke spheres a bin, but none in the
    outermost bins (NaN there, as in the real runs); the pellets flat at -0.04 m."""
    n = np.where(TIMES <= 0.5, 400.0, 400.0 + slope_of(case, replicate) * (TIMES - 0.5))
    count = np.zeros((TIMES.size, 3, MATERIALS))
    count[:, 0, 0], count[:, 1, 0], count[:, 2, 0] = n, 0.25 * n, 0.75 * n
    count[:, 0, 1] = 999.0  # coke: must not be read as pellets
    boxes = xr.Dataset({"count": (("time", "region", "material"), count),
                        "region_name": ("region", np.array(["overall", "centre", "wall"],
                                                           dtype=object))},
                       coords={"time": TIMES})
    in_bin = np.full((TIMES.size, 2, CENTRES.size), 2, dtype=np.int64)
    in_bin[:, :, [0, -1]] = 0
    height = np.empty((TIMES.size, 2, CENTRES.size))
    height[:, 0, :] = -0.04
    height[:, 1, :] = coke_height(case)
    height[in_bin == 0] = np.nan
    interface = xr.Dataset({"height": (("time", "tracer", "bin"), height),
                            "count": (("time", "tracer", "bin"), in_bin),
                            "bin_lower": ("bin", EDGES[:-1]), "bin_upper": ("bin", EDGES[1:]),
                            "tracer_name": ("tracer", np.array(["pellet", "coke"],
                                                               dtype=object))},
                           coords={"time": TIMES})
    xr.Dataset(attrs={"seed": seed}).to_netcdf(path, mode="w")
    boxes.to_netcdf(path, group="virtual_boxes", mode="a")
    interface.to_netcdf(path, group="interface", mode="a")
    xr.Dataset({"h_min": ("time", np.zeros(TIMES.size))},
               coords={"time": TIMES}).to_netcdf(path, group="coke_layer", mode="a")


@pytest.fixture(scope="module")
def combined(tmp_path_factory):
    """The combined file of expanding_shaft.yaml's sweep, every member ok but the last."""
    root = tmp_path_factory.mktemp("expanding_shaft_sweep")
    (root / "members").mkdir()
    sweep = load_sweep(FOLDER / "expanding_shaft.yaml")
    members = expand(sweep)
    results = {}
    for i, m in enumerate(members[:-1]):
        write_member(m.output(root), m.index[0], m.replicate, m.seed)
        results[m.name] = {"status": "ok", "member_seconds": 100.0 + i}
    path = write_combined(combine(sweep, members, results, root), root / "expanding_shaft.nc")
    return path, sweep, members, results, root


def test_the_report_reads_each_member_and_its_hand_computed_numbers(combined):
    path, sweep, members, _, _ = combined
    report = load_report()
    with xr.open_dataset(path) as ds:
        found, missing = report.sweep_members(ds.load())
    labels = [c.label for c in sweep.section.axes[0].cases]
    last = members[-1]
    assert len(found) == len(members) - 1
    assert missing == [f"{labels[last.index[0]]} replicate {last.replicate} "
                       f"(seed {last.seed}): not_run"]
    for m in found:
        own = next(x for x in members if x.name == m.name)
        case = own.index[0]
        assert (m.label, m.replicate, m.seed) == (labels[case], own.replicate, own.seed)
        r = report.row(m, (0.5, 1.0, 1.5))
        slope = slope_of(case, own.replicate)
        for t in (0.5, 1.0, 1.5):
            n = 400.0 + slope * (t - 0.5)
            assert r[f"overall@{t:g}"] == pytest.approx(n, rel=1e-9)
            assert r[f"centre@{t:g}"] == pytest.approx(0.25 * n, rel=1e-9)
            assert r[f"wall@{t:g}"] == pytest.approx(0.75 * n, rel=1e-9)
        # by hand: the coke 0.01 m per case higher by the wall; the pellets flat; the
        # empty outermost bins (NaN heights) and the bins in between not read
        assert r["coke_rise"] == pytest.approx(0.01 * (case + 1), abs=1e-12)
        assert r["pellet_rise"] == pytest.approx(0.0, abs=1e-12)
        assert r["seconds"] == 100.0 + members.index(own)
        assert r["angle"] == {"deg90": 90.0, "deg86_5": 86.5, "deg83": 83.0}[m.label]


def test_the_ranges_and_trend_verdicts_over_the_replicates(combined):
    path, sweep, members, _, _ = combined
    report = load_report()
    with xr.open_dataset(path) as ds:
        found, _ = report.sweep_members(ds.load())
    rows = [report.row(m, (0.5, 1.5)) for m in found]
    angles = report.summary(rows, ["overall@1.5", "overall@0.5", "coke_rise"])
    assert list(angles) == [90.0, 86.5, 83.0]
    for case, angle in enumerate(angles):
        n = 3 if case < 2 else 2  # the last member (83 degrees, replicate 2) is missing
        counts = [400.0 + slope_of(case, k) for k in range(n)]
        assert angles[angle]["overall@1.5"] == pytest.approx(
            (np.mean(counts), min(counts), max(counts)))
    lines = report.trends(angles, ["overall@1.5", "overall@0.5", "coke_rise"])
    # slopes' ranges 20 wide, 100 apart: apart; the same 400 at 0.5 s: overlapping
    assert lines[0] == "overall@1.5: 90-86.5 apart, 90-83 apart, 86.5-83 apart"
    assert lines[1] == "overall@0.5: 90-86.5 overlap, 90-83 overlap, 86.5-83 overlap"
    assert report.apart((5.0, 4.0, 6.0), (7.0, 5.5, 8.0)) == "overlap"


def test_the_in_memory_combine_equals_the_combined_file(combined):
    path, sweep, members, results, root = combined
    report = load_report()
    for m in members[:-1]:  # the results the sweep would have written beside each output
        (root / "members" / f"{m.name}.json").write_text(json.dumps(results[m.name]))
    with xr.open_dataset(path) as ds:
        from_file, _ = report.sweep_members(ds.load())
    from_members, missing = report.sweep_members(
        report.in_memory(FOLDER / "expanding_shaft.yaml", root))
    assert len(missing) == 1
    assert [m.name for m in from_members] == [m.name for m in from_file]
    for a, b in zip(from_members, from_file, strict=True):
        np.testing.assert_array_equal(a.count, b.count)
        np.testing.assert_array_equal(a.height, b.height)


def test_the_figure_draws_every_member(combined, tmp_path):
    pytest.importorskip("matplotlib")
    path, _, members, _, _ = combined
    report = load_report()
    with xr.open_dataset(path) as ds:
        found, missing = report.sweep_members(ds.load())
    out = tmp_path / "shaft.png"
    assert report.figure(found, out, 1.5, missing) == len(members) - 1
    assert out.stat().st_size > 0


def test_a_control_run_is_compared_with_the_ninety_degree_member_of_its_seed(combined,
                                                                          tmp_path):
    path, _, members, _, _ = combined
    report = load_report()
    with xr.open_dataset(path) as ds:
        found, _ = report.sweep_members(ds.load())
    # a 90-degree run of seed 4 (the member of case 0, replicate 0 has slope 1000 per s)
    # that gains 10 per s more: the slope of replicate 1; one of a seed with no member
    control = tmp_path / "control_seed4.nc"
    write_member(control, 0, 1, 4)
    stray = tmp_path / "control_seed9.nc"
    write_member(stray, 0, 0, 9)
    runs = [report.member_file(control), report.member_file(stray)]
    assert runs[0].seed == 4 and runs[0].angle == 90.0
    twin = next(m for m in found if m.angle == 90.0 and m.seed == 4)
    np.testing.assert_array_equal(runs[0].time, twin.time)
    lines = report.control_lines(runs, found, (0.5, 1.5))
    # by hand: the same 400 at 0.5 s; 10 per s over 1 s more at 1.5 s, 3/4 of it by the
    # wall (7.5, written to whole pellets)
    assert lines[0].startswith(f"control control_seed4 (seed 4) minus {twin.name}: "
                               "overall@0.5 +0, wall@0.5 +0, centre@0.5 +0, "
                               "overall@1.5 +10, ")
    assert lines[1] == "control control_seed9 (seed 9): no 90-degree member of its seed"
