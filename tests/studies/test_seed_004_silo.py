"""Seed 004 (``004_…``, Omorodion 2019, thesis section 6.2.3): the silo-cycle studies of
``studies/seeds/004_silo_cycles`` load with the thesis's numbers, the feeds charge equal
numbers of the three pellet sizes, the sweep opens one, two (the outer ones) or three
openings for the same opening area x time per cycle, and a few steps write the fines
fraction and the inventory that the frames give."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from granflow.engine.simulation import Simulation
from granflow.io.study import load_study
from granflow.sweep.members import expand
from granflow.sweep.spec import load_sweep

ROOT = next(p for p in Path(__file__).resolve().parents if (p / "pyproject.toml").is_file())
FOLDER = ROOT / "studies" / "seeds" / "004_silo_cycles"
REDUCED = FOLDER / "reduced.yaml"
FULL_THREE = FOLDER / "silo_cycles_full.yaml"
FULL_ONE = FOLDER / "silo_one_opening_full.yaml"

#: the thesis's pellet diameters [m] (section 6.2.3: 15, 20 and 25 mm)
SIZES = {"fine": 0.015, "medium": 0.02, "coarse": 0.025}
SIZE_CLASS = {"fine": 0, "medium": 1, "coarse": 2}


def feeds(model) -> dict:
    return {op.material: op for op in model.operations if op.type == "feed"}


def outlet(model):
    return next(op for op in model.operations if op.type == "outlet")


def open_windows(model) -> list[tuple[float, float]]:
    return [(w.start, w.end) for w in outlet(model).open.of]


def openings(model) -> dict:
    floor = next(w for w in model.walls if w.type == "outlet_plane")
    return {o.name: o for o in floor.openings}


@pytest.mark.parametrize("path", [REDUCED, FULL_THREE, FULL_ONE])
def test_the_feeds_charge_equal_numbers_of_the_three_sizes(path):
    """Section 6.2.3: equal numbers of the three sizes, so 12.5 / 29.6 / 57.9 % of the
    mass. Each feed's number rate (mass rate over one pellet's mass) is the same for the
    three at every entry of the rate table, to 0.1 % (rates given to 4-5 digits)."""
    model = load_study(path).model
    by_material = feeds(model)
    assert {m: op.size.diameter for m, op in by_material.items()} == SIZES
    densities = {m: model.materials[m].density for m in SIZES}
    tables = {m: op.rate for m, op in by_material.items()}
    times = tables["fine"].times
    assert all(t.times == times for t in tables.values())
    for k in range(len(times)):
        per_second = [tables[m].values[k] / (densities[m] * math.pi / 6.0 * SIZES[m] ** 3)
                      for m in SIZES]
        if per_second[0] == 0.0:
            assert per_second == [0.0, 0.0, 0.0]
        else:
            assert max(per_second) / min(per_second) == pytest.approx(1.0, abs=1e-3)


def test_the_full_variants_have_the_thesis_numbers():
    """Section 6.2.3: 1 m silo, one 0.3 m square opening, seven cycles of ~4 s emptying
    and 7.5 s charging; 6.2.3.1: the 1.4 m silo (1.1 m high) with three such openings in
    a row."""
    one = load_study(FULL_ONE).model
    assert one.walls[0].radius == 0.5
    assert [tuple(o.size) for o in openings(one).values()] == [(0.3, 0.3)]
    windows = open_windows(one)
    assert len(windows) == 7 and all(b - a == 4.0 for a, b in windows)
    three = load_study(FULL_THREE).model
    assert three.walls[0].radius == 0.7 and three.walls[0].length_max >= 1.1
    holes = openings(three)
    assert list(holes) == ["left", "centre", "right"]
    assert all(tuple(o.size) == (0.3, 0.3) for o in holes.values())
    windows = open_windows(three)
    assert len(windows) == 7 and all(b - a == 4.0 for a, b in windows)
    # what a cycle charges is what the emptying takes out by Table 4 (three openings:
    # 207,432 -> 52,067 pellets, ~69,000 -> ~17,400 of each size), to 2 %
    rates = feeds(three)
    charged = sum(op.rate.values[2] for op in rates.values()) * 7.5
    per_triple = sum(three.materials[m].density * math.pi / 6.0 * d**3
                     for m, d in SIZES.items())
    assert charged == pytest.approx((207_432 - 52_067) / 3.0 * per_triple, rel=0.02)


def test_the_sweep_opens_one_two_or_three_openings_for_the_same_area_time():
    sweep = load_sweep(REDUCED)
    members = expand(sweep)
    assert len(members) == 9  # 3 opening counts x 3 replicates
    expected = {"one": ["centre"], "two": ["left", "right"],
                "three": ["left", "centre", "right"]}
    axis = [a.name for a in sweep.section.axes].index("openings")
    labels = [c.label for c in sweep.section.axes[axis].cases]
    base_charge = open_windows(load_study(REDUCED).model)
    for m in members:
        model = load_study(REDUCED, list(m.overrides)).model
        chosen = outlet(model).openings
        assert chosen == expected[labels[m.index[axis]]]
        assert model.seed == m.seed
        windows = open_windows(model)
        assert len(windows) == 7  # the seven cycles
        # every case opens when the one-opening case does, n openings for 0.7 s / n
        assert [a for a, _ in windows] == [a for a, _ in base_charge]
        for a, b in windows:
            assert len(chosen) * (b - a) == pytest.approx(0.7, abs=2e-3)
        # the feeds charge only while the openings are closed
        table = feeds(model)["fine"].rate
        for start, value in zip(table.times, table.values, strict=True):
            if value > 0.0:
                assert not any(a <= start < b for a, b in windows)
    assert sorted({m.seed for m in members}) == [43, 44, 45]
    # every opening count once with each seed, and the first seed's three run first
    assert sorted((m.seed, len(outlet(load_study(REDUCED, list(m.overrides)).model).openings))
                  for m in members) == [(s, n) for s in (43, 44, 45) for n in (1, 2, 3)]
    assert [m.seed for m in members[:3]] == [43, 43, 43]
    # the openings lie inside the silo and apart (the corners of the outer ones)
    holes = openings(load_study(REDUCED).model)
    radius = load_study(REDUCED).model.walls[0].radius
    for o in holes.values():
        corner = math.hypot(abs(o.center[0]) + o.size[0] / 2, abs(o.center[1]) + o.size[1] / 2)
        assert corner < radius


def test_a_few_steps_write_the_fines_fraction_and_the_inventory(tmp_path):
    """300 steps: the feeds insert every 100 steps; the analyses' silo and bottom fines
    fraction and the silo's count per size are those of the frames (the oracle: masses
    and positions of the frames, to round-off)."""
    short = load_study(REDUCED, ["run.steps=300", "run.duration=null",
                                 "output.every_steps=100", "output.every=null",
                                 "output.checkpoint_interval=0"])
    out = tmp_path / "out.nc"
    sim = Simulation.from_study(short, output_path=out)
    sim.run()
    with (xr.open_dataset(out) as frames, xr.open_dataset(out, group="fines") as fines,
          xr.open_dataset(out, group="inventory") as inventory):
        names = frames["material"].attrs["flag_meanings"].split()
        material = frames["material"].values
        z = frames["position"].values[:, :, 2]
        present = np.isfinite(z)
        mass = 4400.0 * 4.0 / 3.0 * np.pi * frames["radius"].values ** 3
        regions = list(fines["region_name"].values)
        assert regions == ["silo", "bottom", "left", "right"]
        # (time, region, material): along the study's materials, as the frames' flags
        counts = inventory["count"].values
        last = -1
        assert present[last].sum() > 40  # three feed batches of ~19 pellets by now
        for name, top in (("silo", 0.45), ("bottom", 0.05)):
            inside = present[last] & (z[last] >= 0.0) & (z[last] <= top)
            fine = inside & (material == names.index("fine"))
            expected = mass[fine].sum() / mass[inside].sum() if inside.any() else np.nan
            got = fines["mass_fraction"].values[last, regions.index(name),
                                                SIZE_CLASS["fine"]]
            np.testing.assert_allclose(got, expected, rtol=1e-12, equal_nan=True)
        inside = present[last] & (z[last] >= 0.0)
        for m in SIZES:
            got = counts[last, 0, names.index(m)]
            assert got == (inside & (material == names.index(m))).sum()
        # equal numbers inserted: each size's count within a feed batch of the others
        got = [counts[last, 0, names.index(m)] for m in SIZES]
        assert max(got) - min(got) <= 0.1 * max(got)
        # nothing has left yet: the outlet opens at 0.8 s
        assert float(fines["outflow_mass_total"].values[last].sum()) == 0.0


def _report():
    import importlib.util
    import sys

    spec = importlib.util.spec_from_file_location("silo_report", FOLDER / "report.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclass looks its module up
    spec.loader.exec_module(module)
    return module


def test_the_report_takes_each_cycles_outflow_between_openings():
    """A made-up member: records every 0.1 s, outflow only while open (0.8-1.5 s: 1 kg/s
    of fines and 3 kg/s of the rest; 1.8-2.5 s: 2 and 2 kg/s). The report's cycle outflow
    is what left from one opening to the next (fines 25 % and 50 %), the halves split at
    the window's middle, and the fill states are the records at the openings."""
    report = _report()
    study = load_study(REDUCED).model
    opens, closes, recharges, end = report.schedule(report.parse_yaml(REDUCED.read_text(),
                                                                      str(REDUCED)))
    # seven cycles of 1 s: open at 0.8 + k s, closed and recharged at 1.5 + k s
    assert opens == pytest.approx([0.8 + k for k in range(7)])
    assert closes == pytest.approx([1.5 + k for k in range(7)])
    assert recharges == pytest.approx([1.5 + k for k in range(7)])
    assert end == study.run.duration == 7.8
    times = np.round(np.arange(0.0, 2.81, 0.1), 10)
    rates = np.zeros((len(times), 3))
    rates[(times > 0.8) & (times <= 1.5)] = [1.0, 1.0, 2.0]
    rates[(times > 1.8) & (times <= 2.5)] = [2.0, 1.0, 1.0]
    total = np.cumsum(rates * 0.1, axis=0)
    fraction = np.linspace(0.1, 0.2, len(times))[:, None] * np.ones((1, 4))
    member = report.Member("one", 0, times, fraction, total, np.ones((len(times), 3)),
                           opens[:2], closes[:2], recharges[:2], 2.8)
    rows = member.cycles()
    assert [c["outflow_fines"] for c in rows] == pytest.approx([0.25, 0.5])
    assert [c["outflow_mass"] for c in rows] == pytest.approx([2.8, 2.8])
    assert rows[0]["fill"] == pytest.approx(fraction[8])
    assert rows[1]["emptied"] == pytest.approx(fraction[25])
    assert member.last_fill() == pytest.approx(fraction[-1])
    # an unfinished member has no fill after its last cycle
    member.end = 3.8
    assert np.isnan(member.last_fill()).all()


def test_the_report_summary_gives_mean_and_range_over_replicates():
    """Three made-up replicates of one case (the member of the test above with its fines
    fraction raised by 0, 1 and 3 points, and an outflow whose fines come first in the
    first emptying and last in the second): the summary's mean and range are those of
    the three, and two cases count as apart only where their ranges do not overlap."""
    report = _report()
    opens, closes, recharges, _ = report.schedule(report.parse_yaml(REDUCED.read_text(),
                                                                    str(REDUCED)))
    times = np.round(np.arange(0.0, 2.81, 0.1), 10)
    base = np.linspace(0.1, 0.2, len(times))[:, None] * np.ones((1, 4))
    rates = np.zeros((len(times), 3))
    # cycle 1 (open 0.8-1.5 s, middle 1.15 s): a fines-rich first half; cycle 2 (middle
    # 2.15 s): no fines in the first half
    rates[(times > 0.8) & (times <= 1.15)] = [3.0, 1.0, 0.0]
    rates[(times > 1.15) & (times <= 1.5)] = [1.0, 3.0, 0.0]
    rates[(times > 1.8) & (times <= 2.15)] = [0.0, 1.0, 1.0]
    rates[(times > 2.15) & (times <= 2.5)] = [2.0, 1.0, 1.0]
    total = np.cumsum(rates * 0.1, axis=0)
    members = [report.Member("one", r, times, base + shift, total, np.ones((len(times), 3)),
                             opens[:2], closes[:2], recharges[:2], 2.8)
               for r, shift in enumerate((0.0, 0.01, 0.03))]
    one = report.per_member(members[0])
    assert one["silo fill 1"] == pytest.approx(100 * base[8, 0])
    assert one["silo fill 4"] == pytest.approx(100 * base[18, 0])  # two cycles: the last
    assert one["silo gain"] == pytest.approx(100 * (base[28, 0] - base[8, 0]))
    # cycle 1: records 0.9-1.1 s at 0.3 kg of fines of 0.4 kg, 1.2-1.5 s at 0.1 of 0.4 kg:
    # 1.3 kg of fines of 2.8 kg; cycle 2: records 1.9-2.1 s at 0 of 0.2 kg, 2.2-2.5 s at
    # 0.2 of 0.4 kg: 0.8 of 2.2 kg
    assert one["outflow mean"] == pytest.approx(100 * (1.3 / 2.8 + 0.8 / 2.2) / 2)
    assert one["first half richer"] == 1.0
    table = report.summary(members)
    mean, low, high = table["silo last fill"]["one"]
    assert (mean, low, high) == pytest.approx((100 * base[28, 0] + 4 / 3, 100 * base[28, 0],
                                               100 * base[28, 0] + 3))
    # the same shift at the start and the end: the gain has no scatter
    assert table["bottom gain"]["one"][2] - table["bottom gain"]["one"][1] == pytest.approx(0.0)
    assert report.mean_and_range([1.0, np.nan, 3.0]) == (2.0, 1.0, 3.0)
    assert report.apart((1.0, 0.5, 1.5), (2.0, 1.6, 2.4))
    assert not report.apart((1.0, 0.5, 1.7), (2.0, 1.6, 2.4))
    assert not report.apart((2.0, 1.6, 2.4), (1.0, 0.5, 1.7))
