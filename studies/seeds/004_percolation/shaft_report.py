"""Table and figure of the seed 004 expanding-shaft sweep (Figs. 23 and 24 of the thesis)::

    granflow sweep studies/seeds/004_percolation/expanding_shaft.yaml --workers 1
    python studies/seeds/004_percolation/shaft_report.py \
        --sweep expanding_shaft_sweep/expanding_shaft.nc

reads from the sweep's one combined file (``virtual_boxes_*`` and ``interface_*``,
collected with ``records: all``; a member that did not finish ``ok`` is listed as
missing) per member:

* the pellets inside the virtual boxes ``overall``, ``wall`` (the annulus r > 0.045 m)
  and ``centre`` (r < 0.035 m), each the coke layer's lower 0.035 m and descending with
  it, at ``--times`` (default 0.5, 1.0 and 1.5 s: the descent's start, middle and end);
* the U of the interface at the wall (Fig. 24), from ``tracer_timeline`` (group
  ``interface``: the mean centre height of each material per 15 mm bin of x in the
  section y = 0 +- 1 cm): the mean height of a material's particles in the bins whose
  centre lies at |x| > 0.045 m (by the wall) minus that in the bins at |x| < 0.035 m
  (the centre), each a count-weighted mean over those bins (so an empty bin is no NaN);
  positive for the coke: its layer stands higher at the wall, the U;

then per shaft angle the mean and range (min - max) over the replicates and whether the
ranges of two angles stand apart (a trend with the angle above the scatter). It writes
``--figure`` (default ``expanding_shaft_sweep.png``): the overall count against time and
the coke's mean height across the section at the last time, one line per member.

With ``--control A.nc ...`` (``granflow run`` outputs of the 90-degree shaft, its cone's
radius 0.2 m down moved by 10 um, each with one of the sweep's seeds) it prints each
control's counts minus those of the 90-degree member of its seed: how far two runs of one
bed drift apart by the descent alone, the yardstick for the angles' paired differences.

Before the sweep has finished (no combined file yet) ``--study SWEEP.yaml --root FOLDER``
builds the same combined Dataset in memory, with granflow's own combine, from the members
finished so far::

    python studies/seeds/004_percolation/shaft_report.py \
        --study studies/seeds/004_percolation/expanding_shaft.yaml --root expanding_shaft_sweep
"""

from __future__ import annotations

import argparse
import math
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

REGIONS = ("overall", "centre", "wall")  # as expanding_shaft.yaml lists them
TRACERS = ("pellet", "coke")  # the interface analysis' materials, in its order
PELLET = 0  # material index of the pellets (the study lists them first)
WALL_FROM = 0.045  # bins centred at |x| beyond this are the wall's [m] (the wall annulus)
CENTRE_TO = 0.035  # bins centred at |x| within this are the centre's [m] (centre box)
#: the shaft angle of each case label [degrees]
ANGLES = {"deg90": 90.0, "deg86_5": 86.5, "deg83": 83.0}


@dataclass
class ShaftMember:
    """One member's records: box counts (k, region) and the section's interface
    heights and counts (k, tracer, bin) of the pellets and the coke."""

    label: str
    name: str
    replicate: int
    seed: int
    seconds: float  # wall time on its worker (member_seconds) [s]
    time: np.ndarray
    count: np.ndarray
    interface_time: np.ndarray
    height: np.ndarray
    in_bin: np.ndarray
    bin_centre: np.ndarray

    @property
    def angle(self) -> float:
        return ANGLES[self.label]


def sweep_members(ds: xr.Dataset) -> tuple[list[ShaftMember], list[str]]:
    """The members of a combined sweep Dataset that finished ok, and a line for each of
    the others (case, replicate, seed, status)."""
    found, missing = [], []
    for c, label in enumerate(ds["shaft_angle"].values):
        for r in ds["replicate"].values:
            at = {"shaft_angle": c, "replicate": int(r)}
            status = str(ds["status"].isel(at).values)
            seed = int(ds["seed"].isel(at).values)
            if status != "ok":
                missing.append(f"{label} replicate {int(r)} (seed {seed}): {status}")
                continue
            names = [str(n) for n in ds["virtual_boxes_region_name"].isel(at).values]
            if tuple(names) != REGIONS:
                raise ValueError(f"{label} replicate {int(r)}: virtual boxes {names}, "
                                 f"expected {list(REGIONS)} (expanding_shaft.yaml's)")
            t = np.asarray(ds["virtual_boxes_time"].isel(at).values, float)
            kept = np.isfinite(t)  # NaN past a member's last record
            count = ds["virtual_boxes_count"].isel({**at, "virtual_boxes_material": PELLET})
            ti = np.asarray(ds["interface_time"].isel(at).values, float)
            kept_i = np.isfinite(ti)
            lower = np.asarray(ds["interface_bin_lower"].isel(at).values, float)
            upper = np.asarray(ds["interface_bin_upper"].isel(at).values, float)
            found.append(ShaftMember(
                str(label), str(ds["member"].isel(at).values), int(r), seed,
                float(ds["member_seconds"].isel(at).values), t[kept],
                np.asarray(count.values, float)[kept], ti[kept_i],
                np.asarray(ds["interface_height"].isel(at).values, float)[kept_i],
                np.asarray(ds["interface_count"].isel(at).values, float)[kept_i],
                0.5 * (lower + upper)))
    return found, missing


def member_file(path: Path, label: str = "deg90") -> ShaftMember:
    """A run's records from its own output file (``granflow run``), as a member of the
    case ``label`` (its seed from the file's ``seed`` attribute)."""
    with xr.open_dataset(path) as frames:
        seed = int(frames.attrs.get("seed", -1))
    with xr.open_dataset(path, group="virtual_boxes") as g:
        names = [str(n) for n in g["region_name"].values]
        if tuple(names) != REGIONS:
            raise ValueError(f"{path}: virtual boxes {names}, expected {list(REGIONS)}")
        time = np.asarray(g["time"].values, float)
        count = np.asarray(g["count"].values[:, :, PELLET], float)
    with xr.open_dataset(path, group="interface") as g:
        centre = 0.5 * (np.asarray(g["bin_lower"].values) + np.asarray(g["bin_upper"].values))
        return ShaftMember(label, path.stem, -1, seed, math.nan, time, count,
                           np.asarray(g["time"].values, float),
                           np.asarray(g["height"].values, float),
                           np.asarray(g["count"].values, float), centre)


def control_lines(controls: list[ShaftMember], members: list[ShaftMember],
                  times: tuple[float, ...]) -> list[str]:
    """Per control run (the 90-degree shaft perturbed far below round-off's reach on the
    bed, the same seed): its overall and wall counts at ``times`` minus those of the
    sweep's 90-degree member of its seed, the run-to-run spread with one bed."""
    lines = []
    for c in controls:
        twin = next((m for m in members if m.angle == 90.0 and m.seed == c.seed), None)
        if twin is None:
            lines.append(f"control {c.name} (seed {c.seed}): no 90-degree member of its seed")
            continue
        mine, theirs = row(c, times), row(twin, times)
        cells = [f"{k} {mine[k] - theirs[k]:+.0f}" for t in times
                 for k in (f"overall@{t:g}", f"wall@{t:g}", f"centre@{t:g}")]
        lines.append(f"control {c.name} (seed {c.seed}) minus {twin.name}: "
                     + ", ".join(cells))
    return lines


def in_memory(study: Path, root: Path) -> xr.Dataset:
    """The combined Dataset of the members of ``study``'s sweep finished under ``root``
    so far (the others not_run), made by the sweep's own combine."""
    from granflow.sweep.combine import combine
    from granflow.sweep.member_run import read_result
    from granflow.sweep.members import expand
    from granflow.sweep.spec import load_sweep

    sweep = load_sweep(study)
    members = expand(sweep)
    results = {}
    for m in members:
        result = read_result(m.result(root))
        if result is not None:
            results[m.name] = result
    return combine(sweep, members, results, root)


def nearest(times: np.ndarray, values: np.ndarray, t: float) -> np.ndarray:
    """The record nearest to time ``t``."""
    return values[int(np.argmin(np.abs(times - t)))]


def weighted_height(height: np.ndarray, in_bin: np.ndarray, bins: np.ndarray) -> float:
    """The mean height of the particles in the chosen bins (the bins' mean heights
    weighted by their counts) [m]; NaN where they hold none."""
    n = in_bin[bins].sum()
    if n == 0:
        return math.nan
    return float(np.nansum(height[bins] * in_bin[bins]) / n)


def wall_rise(m: ShaftMember, t: float, tracer: int) -> float:
    """The U of one material at time ``t``: its mean height by the wall (bins centred
    at |x| > WALL_FROM) minus at the centre (|x| < CENTRE_TO) [m]."""
    k = int(np.argmin(np.abs(m.interface_time - t)))
    wall = np.abs(m.bin_centre) > WALL_FROM
    centre = np.abs(m.bin_centre) < CENTRE_TO
    h, n = m.height[k, tracer], m.in_bin[k, tracer]
    return weighted_height(h, n, wall) - weighted_height(h, n, centre)


def row(m: ShaftMember, times: tuple[float, ...]) -> dict:
    """The table's numbers of one member: the boxes' counts at ``times`` and the coke's
    and pellets' rise at the wall at the last of them."""
    out = {"label": m.label, "angle": m.angle, "member": m.name, "replicate": m.replicate,
           "seed": m.seed, "last": float(m.time[-1]), "seconds": m.seconds}
    for t in times:
        counts = nearest(m.time, m.count, t)
        for i, region in enumerate(REGIONS):
            out[f"{region}@{t:g}"] = float(counts[i])
    for i, tracer in enumerate(TRACERS):
        out[f"{tracer}_rise"] = wall_rise(m, times[-1], i)
    return out


def summary(rows: list[dict], keys: list[str]) -> dict[float, dict[str, tuple]]:
    """Per shaft angle (90 first): quantity -> (mean, min, max) over its replicates."""
    by_angle: dict[float, list[dict]] = defaultdict(list)
    for r in rows:
        by_angle[r["angle"]].append(r)
    return {a: {q: (float(np.mean([r[q] for r in rs])), float(min(r[q] for r in rs)),
                    float(max(r[q] for r in rs))) for q in keys}
            for a, rs in sorted(by_angle.items(), reverse=True)}


def apart(a: tuple[float, float, float], b: tuple[float, float, float]) -> str:
    """Whether two (mean, min, max) ranges stand apart: 'apart' or 'overlap'."""
    return "apart" if a[2] < b[1] or b[2] < a[1] else "overlap"


def trends(angles: dict[float, dict[str, tuple]], keys: list[str]) -> list[str]:
    """Per quantity: each pair of angles apart or overlapping over the replicates."""
    order = list(angles)
    pairs = [(a, b) for i, a in enumerate(order) for b in order[i + 1:]]
    return [f"{q}: " + ", ".join(f"{a:g}-{b:g} {apart(angles[a][q], angles[b][q])}"
                                 for a, b in pairs) for q in keys]


def figure(members: list[ShaftMember], path: Path, t: float, missing: list[str]) -> int:
    """The overall count against time and the coke's mean height across the section at
    ``t``, one line per member, one colour per angle; the number of members drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    styles = ("-", "--", ":", "-.")
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10.0, 4.4), dpi=110)
    angles = sorted({m.angle for m in members}, reverse=True)
    coke = TRACERS.index("coke")
    for m in sorted(members, key=lambda m: (-m.angle, m.replicate)):
        colour = f"C{angles.index(m.angle)}"
        ls = styles[m.replicate % len(styles)]
        label = f"{m.angle:g} degrees" if m.replicate == 0 else None
        ax.plot(m.time, m.count[:, REGIONS.index("overall")], color=colour, ls=ls, lw=1.2,
                label=label)
        k = int(np.argmin(np.abs(m.interface_time - t)))
        bx.plot(100.0 * m.bin_centre, 100.0 * m.height[k, coke], color=colour, ls=ls,
                marker="o", ms=3, lw=1.0, label=label)
    ax.axvline(0.5, color="0.5", lw=0.8, ls="--")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("pellets in the virtual box (coke layer) [1]")
    ax.legend(fontsize=8, loc="upper left")
    bx.set_xlabel("x [cm] (section y = 0 +- 1 cm)")
    bx.set_ylabel(f"coke's mean centre height at {t:g} s [cm]")
    for side in (-1.0, 1.0):  # the throat's wall; the cone's lies further out below
        bx.axvline(side * 6.5, color="0.5", lw=0.8, ls="--")
    bx.legend(fontsize=8)
    for a in (ax, bx):
        a.grid(alpha=0.3)
    seeds = sorted({m.seed for m in members})
    title = (f"Seed 004 reduced expanding shaft (one line per member, solid / dashed / "
             f"dotted: seeds {', '.join(map(str, seeds))}")
    title += f"; {len(missing)} member(s) missing)" if missing else ")"
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    print(f"wrote {path}")
    return len(members)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sweep", type=Path, help="the sweep's combined file")
    parser.add_argument("--study", type=Path, help="the sweep file (with --root: the "
                        "members finished so far, no combined file needed)")
    parser.add_argument("--root", type=Path, help="the sweep's output folder (with --study)")
    parser.add_argument("--times", type=float, nargs="+", default=[0.5, 1.0, 1.5],
                        help="times of the counts [s] (the last also of the U)")
    parser.add_argument("--figure", type=Path, default=Path("expanding_shaft_sweep.png"))
    parser.add_argument("--control", type=Path, nargs="*", default=[],
                        help="outputs of 90-degree runs with a slightly perturbed cone, "
                        "compared with the sweep's 90-degree member of the same seed")
    args = parser.parse_args()
    if args.sweep is not None:
        if not args.sweep.is_file():
            parser.error(f"--sweep {args.sweep}: no such file (the sweep writes it at its "
                         f"end; before, give --study SWEEP.yaml --root FOLDER)")
        with xr.open_dataset(args.sweep) as ds:
            members, missing = sweep_members(ds.load())
    elif args.study is not None and args.root is not None:
        members, missing = sweep_members(in_memory(args.study, args.root))
    else:
        parser.error("give --sweep COMBINED.nc, or --study SWEEP.yaml and --root FOLDER")
    if not members:
        parser.error("no member finished ok yet")
    times = tuple(args.times)
    counts = [f"{region}@{t:g}" for t in times for region in REGIONS]
    keys = counts + [f"{tracer}_rise" for tracer in TRACERS] + ["seconds"]
    print("angle  seed  member          " + "  ".join(f"{k:>11s}" for k in keys))
    rows = []
    for m in sorted(members, key=lambda m: (-m.angle, m.replicate)):
        r = row(m, times)
        rows.append(r)
        cells = [f"{r[k]:11.0f}" for k in counts]
        cells += [f"{100.0 * r[f'{tracer}_rise']:9.2f}cm" for tracer in TRACERS]
        print(f"{r['angle']:5g}  {r['seed']:4d}  {r['member']:14s}  " + "  ".join(cells)
              + f"  {r['seconds']:11.0f}")
    for line in missing:
        print(f"missing: {line}")
    angles = summary(rows, keys)
    print("\nper angle, mean [min - max] over the replicates (rises in cm):")
    for angle, qs in angles.items():
        n = sum(1 for r in rows if r["angle"] == angle)
        cells = []
        for q, (mean, lo, hi) in qs.items():
            f = 100.0 if q.endswith("_rise") else 1.0
            cells.append(f"{q} {f * mean:.4g} [{f * lo:.4g} - {f * hi:.4g}]")
        print(f"{angle:5g} ({n}) " + "  ".join(cells))
    print()
    for line in trends(angles, keys[:-1]):
        print(line)
    for line in control_lines([member_file(p) for p in args.control], members, times):
        print(line)
    figure(members, args.figure, times[-1], missing)


if __name__ == "__main__":
    main()
