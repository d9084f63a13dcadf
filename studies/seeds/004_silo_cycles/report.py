"""Tables and figure of the seed 004 silo cycles (thesis section 6.2.3, Figs. 36-39 and
Table 4), per cycle and per number of openings::

    granflow sweep studies/seeds/004_silo_cycles/reduced.yaml --workers 1
    python studies/seeds/004_silo_cycles/report.py --sweep silo_cycles_sweep/reduced.nc

or from member outputs directly, ``LABEL=PATH`` (a label given twice: two replicates; an
unfinished member counts the cycles it has finished)::

    python studies/seeds/004_silo_cycles/report.py one=a.nc one=b.nc three=c.nc

The cycles come from the study each member ran: cycle k starts when the outlet opens
(its k-th ``between`` window) and its emptying ends when the feed starts again (the next
time of the fine feed's rate table with a rate > 0). Per cycle, from the analyses'
records (``size_fraction`` group ``fines``, ``region_count`` group ``inventory``):

* ``silo`` / ``bottom`` / ``left`` / ``right``: the fines' (15 mm class) mass fraction
  in the region at the start of the cycle ("total fill") and when its emptying ends
  (thesis Figs. 36, 38, 39);
* ``outflow``: the fines' share of the mass let out during the cycle, from the
  ``outflow_mass_total`` per class at the cycle's opening and the next's (Fig. 37), and
  that mass [kg]; the same for the first and the second half of the emptying (the thesis:
  the fines stored at the bottom raise the fines fraction "towards the end of the
  discharge");
* the pellets of each size in the silo at total fill and when emptying stops (Table 4).

Prints one table per quantity (rows: label and replicate; columns: cycles; the last
column of the fill states is the fill after the last cycle), then per number of openings
the mean and the range over the replicates of the fill states, the gain, the outflow's
mean and the cycles with a fines-richer first half, with the pairs of opening counts
whose replicate ranges do not overlap; and writes ``--figure``
(default ``fines_against_cycle.png``): the fines fraction against cycle in the silo, its
bottom and the outflow, one colour per number of openings, one marker per replicate.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from granflow.io.study import apply_overrides, parse_yaml

FINE = 0  # size class of the 15 mm pellets (the study's first class)
SIZES = ("fine", "medium", "coarse")  # the study's first three materials, in its order
REGIONS = ("silo", "bottom", "left", "right")  # as reduced.yaml lists them
LABELS = {"one": 1, "two": 2, "three": 3}


@dataclass
class Member:
    """One run's records: times (k,), fines fraction (k, region), outflow per class since
    the start (k, class) [kg], pellets per size in the silo (k, size), and its cycles."""

    label: str
    replicate: int
    times: np.ndarray
    fraction: np.ndarray
    outflow_total: np.ndarray
    counts: np.ndarray
    opens: list[float]      # [s] the cycles' starts (outlet opens)
    closes: list[float]     # [s] the outlet closes
    recharges: list[float]  # [s] the cycles' emptying ends (the feed starts again)
    end: float              # [s] the run's duration

    def at(self, values: np.ndarray, t: float) -> np.ndarray:
        """The record nearest to ``t``, or NaN when the member has not reached it."""
        if t > self.times[-1] + 1e-9:
            return np.full(values.shape[1:], np.nan)
        return values[int(np.argmin(np.abs(self.times - t)))]

    def cycles(self) -> list[dict]:
        rows = []
        # the outflow of a cycle: from its opening to the next cycle's (the particles cut
        # when the openings close are removed in the step after the window)
        nexts = self.opens[1:] + [self.end]
        for start, close, end, after in zip(self.opens, self.closes, self.recharges, nexts,
                                            strict=True):
            out = self.at(self.outflow_total, after) - self.at(self.outflow_total, start)
            half = self.at(self.outflow_total, 0.5 * (start + close))
            early = half - self.at(self.outflow_total, start)
            late = self.at(self.outflow_total, after) - half
            rows.append({"fill": self.at(self.fraction, start),
                         "emptied": self.at(self.fraction, end),
                         "outflow_mass": float(out.sum()),
                         "outflow_fines": float(out[FINE] / out.sum()) if out.sum() > 0
                         else np.nan,
                         "outflow_fines_early": share(early), "outflow_fines_late": share(late),
                         "count_fill": self.at(self.counts, start),
                         "count_emptied": self.at(self.counts, end)})
        return rows

    def last_fill(self) -> np.ndarray:
        """The fines fraction per region at the last record (the fill after the last
        cycle) when the member ran to the end, NaN otherwise."""
        return self.at(self.fraction, self.end)


def share(mass_by_class: np.ndarray) -> float:
    """The fines' share of a mass per class, NaN without mass."""
    total = float(mass_by_class.sum())
    return float(mass_by_class[FINE]) / total if total > 0.0 else np.nan


def schedule(study: dict) -> tuple[list[float], list[float], list[float], float]:
    """The outlet's opening and closing times, for each opening the next time the feed
    charges again, and the run's duration [s], of a study (as parsed, after overrides)."""
    outlet = next(op for op in study["operations"] if op["type"] == "outlet")
    windows = outlet["open"]["of"] if outlet["open"]["kind"] == "any" else [outlet["open"]]
    opens = [float(w["start"]) for w in windows]
    closes = [float(w["end"]) for w in windows]
    feed = next(op for op in study["operations"] if op["type"] == "feed")
    charging = [float(t) for t, v in zip(feed["rate"]["times"], feed["rate"]["values"],
                                         strict=True) if v > 0]
    recharges = [min(t for t in charging if t > start) for start in opens]
    return opens, closes, recharges, float(study["run"]["duration"])


def from_file(label: str, replicate: int, path: Path) -> Member:
    with xr.open_dataset(path) as frames:
        # a sweep member's file holds the base study and, apart, the overrides it ran with
        study = apply_overrides(parse_yaml(frames.attrs["study"], str(path)),
                                [line for line in frames.attrs.get("study_overrides",
                                                                   "").splitlines() if line])
    with (xr.open_dataset(path, group="fines") as fines,
          xr.open_dataset(path, group="inventory") as inventory):
        opens, closes, recharges, end = schedule(study)
        return Member(label, replicate, np.asarray(fines["time"].values, float),
                      np.asarray(fines["mass_fraction"].values[:, :, FINE], float),
                      np.asarray(fines["outflow_mass_total"].values, float),
                      np.asarray(inventory["count"].values[:, 0, :len(SIZES)], float),
                      opens, closes, recharges, end)


def from_sweep(path: Path) -> list[Member]:
    """The finished members of the combined file; the replicate is the member's index
    along the axes other than ``openings`` (the sweep's ``run_seed`` and ``replicate``)."""
    members = []
    with xr.open_dataset(path) as ds:
        others = [d for d in ds["status"].dims if d != "openings"]
        for label in ds["openings"].values:
            flat = ds.sel(openings=label).stack(member_index=others)
            for rep in range(flat.sizes["member_index"]):
                one = flat.isel(member_index=rep)
                if str(one["status"].values) != "ok":
                    print(f"note: {label} replicate {rep}: {one['status'].values} "
                          f"{one['message'].values}")
                    continue
                times = np.asarray(one["fines_time"].values, float)
                keep = np.isfinite(times)
                opens, closes, recharges, end = schedule(
                    parse_yaml(str(one["study_text"].values), str(path)))
                members.append(Member(
                    str(label), rep, times[keep],
                    np.asarray(one["fines_mass_fraction"].values[keep, :, FINE], float),
                    np.asarray(one["fines_outflow_mass_total"].values[keep], float),
                    np.asarray(one["inventory_count"].values[keep, 0, :len(SIZES)], float),
                    opens, closes, recharges, end))
    return sorted(members, key=lambda m: (LABELS.get(m.label, 0), m.replicate))


def percent(x: float) -> str:
    return "  -  " if not np.isfinite(x) else f"{100 * x:5.2f}"


def tables(members: list[Member]) -> None:
    n_cycles = max(len(m.opens) for m in members)
    head = " ".join(f"  c{k + 1} " for k in range(n_cycles))
    for region in ("silo", "bottom", "left", "right"):
        r = REGIONS.index(region)
        print(f"\nfines mass fraction [%] in '{region}' at total fill (cycle start; last "
              f"column: after the last recharge) / when emptying stops")
        print(f"{'case':>6} rep  fill: {head}  end  | emptied: {head}")
        for m in members:
            rows = m.cycles()
            fill = " ".join(percent(c["fill"][r]) for c in rows)
            emptied = " ".join(percent(c["emptied"][r]) for c in rows)
            end = percent(m.last_fill()[r])
            print(f"{m.label:>6} {m.replicate:3d}  fill: {fill} {end} | emptied: {emptied}")
    print("\nfines mass fraction [%] of the outflow per cycle, and the mass let out [kg]")
    print(f"{'case':>6} rep  fines: {head} | mass: {head}")
    for m in members:
        rows = m.cycles()
        fines = " ".join(percent(c["outflow_fines"]) for c in rows)
        mass = " ".join(f"{c['outflow_mass']:5.2f}" for c in rows)
        print(f"{m.label:>6} {m.replicate:3d}  fines: {fines} | mass: {mass}")
    print("\nfines mass fraction [%] of the outflow in the first and the second half of each "
          "emptying")
    print(f"{'case':>6} rep  first half: {head} | second half: {head}")
    for m in members:
        rows = m.cycles()
        early = " ".join(percent(c["outflow_fines_early"]) for c in rows)
        late = " ".join(percent(c["outflow_fines_late"]) for c in rows)
        print(f"{m.label:>6} {m.replicate:3d}  first half: {early} | second half: {late}")
    print("\npellets in the silo (Table 4), mean over the cycles: at total fill / when "
          "emptying stops, per size (fine, medium, coarse), and the fines' share of the count")
    for m in members:
        rows = m.cycles()
        fill = np.nanmean([c["count_fill"] for c in rows], axis=0)
        emptied = np.nanmean([c["count_emptied"] for c in rows], axis=0)
        print(f"{m.label:>6} {m.replicate:3d}  fill {np.round(fill).astype(int)} "
              f"(total {fill.sum():.0f}, fines {100 * fill[0] / fill.sum():.1f} %)  "
              f"emptied {np.round(emptied).astype(int)} (total {emptied.sum():.0f}, "
              f"fines {100 * emptied[0] / emptied.sum():.1f} %)")


def mean_and_range(values: list[float]) -> tuple[float, float, float]:
    """Mean, smallest and largest of the replicates' values (NaN ones left out)."""
    finite = [v for v in values if np.isfinite(v)]
    if not finite:
        return np.nan, np.nan, np.nan
    return float(np.mean(finite)), float(min(finite)), float(max(finite))


def apart(a: tuple[float, float, float], b: tuple[float, float, float]) -> bool:
    """Whether two cases' replicate ranges (``mean_and_range``) do not overlap: the
    difference between the cases stands above the scatter of the replicates."""
    return a[2] < b[1] or b[2] < a[1]


def per_member(m: Member) -> dict[str, float]:
    """The summary quantities of one member [%, and a count of cycles]: the fines
    fraction in the silo and at its bottom at fill 1, fill 4 and after the last recharge,
    its gain from fill 1, the outflow's mean over the cycles, and the cycles whose first
    half of the emptying is fines-richer than the second."""
    rows = m.cycles()
    out: dict[str, float] = {}
    for region in ("silo", "bottom"):
        r = REGIONS.index(region)
        first, last = rows[0]["fill"][r], m.last_fill()[r]
        fourth = rows[min(3, len(rows) - 1)]["fill"][r]
        out |= {f"{region} fill 1": 100 * first, f"{region} fill 4": 100 * fourth,
                f"{region} last fill": 100 * last, f"{region} gain": 100 * (last - first)}
    out["outflow mean"] = 100 * float(np.nanmean([c["outflow_fines"] for c in rows]))
    out["first half richer"] = float(sum(c["outflow_fines_early"] > c["outflow_fines_late"]
                                         for c in rows))
    return out


def summary(members: list[Member]) -> dict[str, dict[str, tuple[float, float, float]]]:
    """Per quantity of ``per_member`` and per case label: mean and range over the
    replicates."""
    values: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for m in members:
        for name, v in per_member(m).items():
            values[name][m.label].append(v)
    return {name: {label: mean_and_range(v) for label, v in by_label.items()}
            for name, by_label in values.items()}


def summary_table(members: list[Member]) -> None:
    """Prints ``summary``: mean [smallest, largest] over the replicates per case, and
    which pairs of cases have ranges apart."""
    table = summary(members)
    labels = sorted({m.label for m in members}, key=lambda lab: LABELS.get(lab, 0))
    counts = {lab: sum(m.label == lab for m in members) for lab in labels}
    print("\nmean [smallest, largest] over the replicates ("
          + ", ".join(f"{lab}: {counts[lab]}" for lab in labels)
          + "); 'apart': the pairs of cases whose ranges do not overlap")
    for name, by_label in table.items():
        cells = "  ".join(f"{lab}: {s[0]:6.2f} [{s[1]:.2f}, {s[2]:.2f}]"
                          for lab in labels if (s := by_label.get(lab)) is not None)
        pairs = [f"{a}-{b}" for i, a in enumerate(labels) for b in labels[i + 1:]
                 if a in by_label and b in by_label and apart(by_label[a], by_label[b])]
        print(f"{name:>18}  {cells}  apart: {', '.join(pairs) or 'none'}")


def figure(members: list[Member], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {"one": "tab:blue", "two": "tab:orange", "three": "tab:green"}
    markers = ["o", "s", "^", "D"]
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), sharex=True)
    for m in members:
        rows = m.cycles()
        k = np.arange(1, len(rows) + 1)
        style = {"color": colours.get(m.label, "k"), "marker": markers[m.replicate % 4],
                 "label": f"{LABELS.get(m.label, m.label)} opening(s), replicate {m.replicate}"}
        for ax, region in zip(axes[:2], ("silo", "bottom"), strict=True):
            r = REGIONS.index(region)
            # the fill states at cycle starts 1 ... n and after the last recharge (n + 1)
            fill = [c["fill"][r] for c in rows] + [m.last_fill()[r]]
            ax.plot(np.arange(1, len(fill) + 1), 100 * np.asarray(fill), **style)
        axes[2].plot(k, [100 * c["outflow_fines"] for c in rows], **style)
    for ax, title, xlabel in zip(
            axes, ("in the silo at total fill (cf. Fig. 36)",
                   "at its bottom (lowest 5 cm) at total fill (cf. Fig. 38)",
                   "in the outflow of the cycle (cf. Fig. 37)"),
            ("fill before cycle (last: after the last recharge)",
             "fill before cycle (last: after the last recharge)", "cycle"), strict=True):
        ax.axhline(12.5, color="grey", lw=0.8, ls="--")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel(xlabel, fontsize=8)
        ax.xaxis.get_major_locator().set_params(integer=True)
        ax.set_ylabel("fines (15 mm) mass fraction [%]")
    axes[0].legend(fontsize=7)
    fig.suptitle("Seed 004 silo cycles (reduced): charged 12.5 % fines (dashed)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    print(f"\nwrote {path}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("members", nargs="*", help="LABEL=PATH of member outputs")
    parser.add_argument("--sweep", type=Path, help="the sweep's combined netCDF file")
    parser.add_argument("--figure", type=Path, default=Path("fines_against_cycle.png"))
    args = parser.parse_args()
    members = from_sweep(args.sweep) if args.sweep else []
    seen: dict[str, int] = defaultdict(int)
    for item in args.members:
        label, _, path = item.partition("=")
        if not path:
            parser.error(f"{item!r} is not LABEL=PATH")
        members.append(from_file(label, seen[label], Path(path)))
        seen[label] += 1
    if not members:
        parser.error("give --sweep FILE or LABEL=PATH member outputs")
    tables(members)
    summary_table(members)
    figure(members, args.figure)


if __name__ == "__main__":
    main()
