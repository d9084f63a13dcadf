"""Table and figure of the seed 004 vibrated-bed sweep (Fig. 31 of the thesis)::

    granflow sweep studies/seeds/004_vibrated_bed/reduced.yaml --workers 1
    python studies/seeds/004_vibrated_bed/report.py --sweep vibrated_bed_sweep/reduced.nc

or from member outputs directly, ``LABEL=PATH`` (a label given twice: two replicates; an
unfinished member counts up to its last record)::

    python studies/seeds/004_vibrated_bed/report.py f20_a6=a.nc f20_a6=b.nc f10_a6=c.nc

prints per member the small particles passed (``crossed_total`` of the ``passed``
plane_crossing analysis: distinct small particles below the funnel's exit) when the
vibration starts and every 0.25 s up to 1 s later (``n_*``), at the same times the small
particles in the lower half of the bed or below it (``low_*``: centre less than 0.06 m
above the sieve, which moves with the rig) and the median height above the sieve of
those still above it (``z50_*`` [m]), both averaged over the frames of the 0.1 s before,
the mass passed at the end, the rate over the first 0.5 s of vibration, the time
after the start at which half of the layer had passed and the largest overlap of any
contact over the run over the smaller radius (``max_overlap``); then per case the mean
and the range over its replicates of the counts at 0.5 and 1 s, the median height at
1 s and the largest overlap, with the cases whose ranges do not overlap; and writes
``--figure`` (default ``passed_against_time.png``): the number passed and the number in
the lower half against time since the vibration started, per case, one line per
replicate.
"""

from __future__ import annotations

import argparse
import warnings
from collections import defaultdict
from pathlib import Path

import numpy as np
import xarray as xr

#: the reduced study's vibration starts here [s]
VIBRATION_START = 0.5
SMALL = "small"
MARKS = (0.0, 0.25, 0.5, 0.75, 1.0)  # [s] after the vibration starts
SIEVE = 1  # wall index of the sieve (reduced.yaml lists pipe, sieve, funnel, box)
#: the lower half of the settled bead bed (about 0.12 m deep) [m above the sieve]
LOWER_HALF = 0.06
#: the frames averaged for the penetration at a time [s]
WINDOW = 0.1
#: the figure's line style per seed (the sweep's replicates: seeds 4, 5, 6), in the
#: order of the seeds found
LINE_STYLES = ("-", "--", ":", "-.")


def passed(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Times (k,), small particles passed (k,), their mass (k,) [kg] and the number of
    small particles charged, from a member's output."""
    with xr.open_dataset(path) as frames:
        names = frames["material"].attrs["flag_meanings"].split()
        small = names.index(SMALL)
        charged = int((frames["material"].values == small).sum())
    with xr.open_dataset(path, group="passed") as g:
        return (np.asarray(g["time"].values, float),
                np.asarray(g["crossed_total"].values[:, small], float),
                np.asarray(g["crossed_mass_total"].values[:, small], float), charged)


def seed_of(path: Path) -> int:
    """The seed a member ran with: its recorded study with its recorded overrides."""
    from granflow.io.study import recorded_study

    with xr.open_dataset(path) as frames:
        study = recorded_study(frames.attrs.get("study", ""),
                               frames.attrs.get("study_overrides"))
    return int(study.get("seed", 0))


def largest_overlap(path: Path) -> float:
    """The largest overlap of any contact over the run, as a fraction of the smaller
    radius (the run's accuracy summary in the output's attributes; NaN if the run did not
    finish)."""
    with xr.open_dataset(path) as frames:
        return float(frames.attrs.get("accuracy_max_overlap_fraction", np.nan))


def penetration(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Frame times (k,), the median height above the sieve (which moves with the rig)
    of the small particles still above it (k,) [m], and the number of small particles
    whose centre is below LOWER_HALF above the sieve, passed ones included (k,)."""
    with xr.open_dataset(path) as frames, xr.open_dataset(path, group="wall_motion") as w:
        small = frames["material"].attrs["flag_meanings"].split().index(SMALL)
        z = frames["position"].sel(spatial="z").values[:, frames["material"].values == small]
        sieve = w[f"translation_{SIEVE}"].values[:, 2]
        rel = z - sieve[:, None]
        above = np.where(rel > 0, rel, np.nan)
        with warnings.catch_warnings():  # frames before the charge hold no small one
            warnings.simplefilter("ignore", RuntimeWarning)
            median = np.nanmedian(above, axis=1)
        lower = (np.isfinite(rel) & (rel < LOWER_HALF)).sum(axis=1)
        return np.asarray(frames["time"].values, float), median, lower.astype(float)


def at(times: np.ndarray, values: np.ndarray, t: float) -> float:
    """The value at the record nearest to ``t`` (NaN past the last record)."""
    if t > times[-1] + 1e-6:
        return float("nan")
    return float(values[int(np.argmin(np.abs(times - t)))])


def window_mean(times: np.ndarray, values: np.ndarray, t: float) -> float:
    """Mean over the frames in (t - WINDOW, t]: whole periods at 10, 20, 40 and 50 Hz, so
    that the phase of the bed's bounce at the frame does not count (the value at the
    frame nearest ``t`` for t <= the vibration start)."""
    if t > times[-1] + 1e-6:
        return float("nan")
    if t <= VIBRATION_START + 1e-9:
        return at(times, values, t)
    inside = (times > t - WINDOW + 1e-9) & (times <= t + 1e-9)
    return float(np.mean(values[inside]))


def row(label: str, path: Path) -> dict:
    t, n, mass, charged = passed(path)
    marks = {f"n_{m:g}": at(t, n, VIBRATION_START + m) for m in MARKS}
    half = np.nonzero(n >= 0.5 * charged)[0]
    tf, median, lower = penetration(path)
    marks |= {f"z50_{m:g}": window_mean(tf, median, VIBRATION_START + m) for m in MARKS}
    marks |= {f"low_{m:g}": window_mean(tf, lower, VIBRATION_START + m) for m in MARKS}
    return {"label": label, "member": path.stem, "seed": seed_of(path), "last": float(t[-1]),
            "charged": charged,
            **marks, "mass_end": float(mass[-1]), "max_overlap": largest_overlap(path),
            "rate_0_0.5": (marks["n_0.5"] - marks["n_0"]) / 0.5,
            "t_half": float(t[half[0]] - VIBRATION_START) if half.size else float("nan")}


def members_of_sweep(combined: Path) -> list[tuple[str, Path]]:
    """(case label, member output) of every member of a combined sweep file that has an
    output (finished or not)."""
    out = []
    with xr.open_dataset(combined) as ds:
        folder = Path(ds.attrs["members_folder"])
        if not folder.is_dir():
            folder = combined.parent / "members"
        for c, label in enumerate(ds["case"].values):
            for name in ds["member"].isel(case=c).values:
                path = folder / f"{name}.nc"
                if path.is_file():
                    out.append((str(label), path))
    return out


def describe(label: str) -> str:
    """'f20_a6' -> '20 Hz, 0.6 cm'; amplitude 0 -> 'at rest (control)'."""
    f, a = label.split("_")
    if int(a[1:]) == 0:
        return "at rest (control)"
    return f"{int(f[1:])} Hz, {int(a[1:]) / 10:.1f} cm"


#: the quantities of ``row`` summarised over the replicates of a case
SUMMARISED = ("n_0.5", "n_1", "low_0.5", "low_0.75", "low_1", "z50_1", "max_overlap")


def mean_and_range(values: list[float]) -> tuple[float, float, float, int]:
    """Mean, smallest and largest of the replicates' values and how many there are
    (NaN ones, of a member that stopped before, left out)."""
    finite = [v for v in values if np.isfinite(v)]
    if not finite:
        return np.nan, np.nan, np.nan, 0
    return float(np.mean(finite)), float(min(finite)), float(max(finite)), len(finite)


def apart(a: tuple, b: tuple) -> bool:
    """Whether two cases' replicate ranges (``mean_and_range``) do not overlap: the
    difference between the cases stands above the scatter of the replicates."""
    return a[2] < b[1] or b[2] < a[1]


def summary(rows: list[dict]) -> dict[str, dict[str, tuple]]:
    """Per quantity of SUMMARISED and per case label (in the order first seen): mean and
    range over the replicates."""
    labels = list(dict.fromkeys(r["label"] for r in rows))
    return {q: {lab: mean_and_range([r[q] for r in rows if r["label"] == lab])
                for lab in labels} for q in SUMMARISED}


def print_summary(rows: list[dict]) -> None:
    print("\nmean [smallest, largest] (replicates) per case; 'apart from': the cases whose "
          "ranges do not overlap this one's (two replicates or more in both)")
    for q, by_label in summary(rows).items():
        print(f"{q}:")
        for lab, s in by_label.items():
            # a range needs two replicates at least to say anything about the scatter
            others = [o for o, so in by_label.items() if o != lab and s[3] >= 2
                      and so[3] >= 2 and apart(s, so)]
            print(f"  {lab:>8}: {s[0]:8.3g} [{s[1]:.3g}, {s[2]:.3g}] ({s[3]})  apart from: "
                  f"{', '.join(others) or 'none'}")


def figure(members: list[tuple[str, Path]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by_label: dict[str, list[tuple]] = defaultdict(list)
    seeds: list[int] = []
    for label, p in members:
        t, n, _, _ = passed(p)
        tf, _, lower = penetration(p)
        seed = seed_of(p)
        seeds += [seed] if seed not in seeds else []
        by_label[label].append((seed, t - VIBRATION_START, n, tf - VIBRATION_START, lower))
    styles = {s: LINE_STYLES[k % len(LINE_STYLES)] for k, s in enumerate(sorted(seeds))}
    fig, (ax_n, ax_low) = plt.subplots(1, 2, figsize=(9.0, 3.8), dpi=90)
    for label, runs in by_label.items():
        colour = None
        for k, (seed, t, n, tf, lower) in enumerate(sorted(runs, key=lambda r: r[0])):
            style = {"lw": 1.2, "ls": styles[seed], "color": colour}  # a case: one colour
            line, = ax_n.plot(t, n, label=describe(label) if k == 0 else None, **style)
            colour = line.get_color()
            ax_low.plot(tf, lower, **{**style, "color": colour})
    for ax in (ax_n, ax_low):
        ax.axvline(0.0, color="0.5", lw=0.8, ls="--")
        ax.set_xlabel("time since the vibration started [s]")
        ax.grid(alpha=0.3)
    ax_n.set_ylabel("small particles passed (cumulative) [1]")
    ax_low.set_ylabel(f"small particles < {LOWER_HALF} m above the sieve [1]")
    ax_n.legend(fontsize=8)
    names = {"-": "solid", "--": "dashed", ":": "dotted", "-.": "dash-dot"}
    fig.suptitle("Seed 004 vibrated bed, reduced (600 small particles; Fig. 31); "
                 + ", ".join(f"{names[ls]}: seed {s}" for s, ls in styles.items()), fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    print(f"wrote {path}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("members", nargs="*", help="LABEL=PATH of member outputs")
    parser.add_argument("--sweep", type=Path, action="append", default=[],
                        help="a sweep's combined file (repeatable)")
    parser.add_argument("--figure", type=Path, default=Path("passed_against_time.png"))
    args = parser.parse_args()
    members = [(lab, Path(p)) for lab, p in (m.split("=", 1) for m in args.members)]
    for combined in args.sweep:
        members += members_of_sweep(combined)
    if not members:
        parser.error("give --sweep COMBINED.nc or LABEL=PATH members")
    cols = ["label", "member", "seed", "last", "charged", *(f"n_{m:g}" for m in MARKS),
            *(f"low_{m:g}" for m in MARKS), *(f"z50_{m:g}" for m in MARKS),
            "mass_end", "rate_0_0.5", "t_half", "max_overlap"]
    print(" | ".join(cols))
    rows = []
    for label, p in members:
        r = row(label, p)
        rows.append(r)
        print(" | ".join(f"{r[c]:.3g}" if isinstance(r[c], float) else str(r[c])
                         for c in cols))
    print_summary(rows)
    figure(members, args.figure)


if __name__ == "__main__":
    main()
