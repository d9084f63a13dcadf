"""Table and figure of the seed 004 percolation sweep (Figs. 13 and 15 of the thesis)::

    granflow sweep studies/seeds/004_percolation/reduced.yaml --workers 1
    python studies/seeds/004_percolation/report.py --sweep percolation_sweep/reduced.nc

reads the virtual boxes of every member from the sweep's combined file (its
``virtual_boxes_*`` variables, collected with ``records: all``; a member that did not
finish ``ok`` has none there and is listed as missing), or from member outputs directly,
``LABEL=PATH`` (a label given twice: two replicates; an unfinished member counts up to
its last record)::

    python studies/seeds/004_percolation/report.py r4_v06=a.nc r4_v06=b.nc r2_v06=c.nc

It prints per member the pellets inside the virtual box "overall" (the coke layer's lower
0.035 m, descending with it) when the descent starts (0.5 s) and at ``--until`` (default:
the earliest last record of the members given, so that every member is compared over the
same descent), the gain per second over that window and over its first part (to
``--early``, default 0.8 s: while pellets are left outside the box), the gain per cm
descended, the pellets that entered the box in the window (the sum of ``entered``), the
left / centre / right thirds (equal areas) at ``--until`` and the member's wall time
(``member_seconds``); then per case the mean and range (min - max) over the replicates,
and whether the cases' ranges stand apart (the trends of Figs. 13 and 15 above the
scatter). It writes ``--figure`` (default ``percolation_sweep.png``): the count against
time, every case in one figure, one line per replicate.
"""

from __future__ import annotations

import argparse
import math
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

#: the reduced study's descent starts here (ramped over 50 ms) [s]
DESCENT_START = 0.5
REGIONS = ("overall", "left", "centre", "right")  # as reduced.yaml lists them
PELLET = 0  # material index of the pellets (the study lists them first)
#: the quantities summarised per case (mean and range over the replicates)
SUMMARISED = ("n_start", "n_until", "per_s", "per_s_early", "per_cm", "wall_over_centre",
              "seconds")


@dataclass
class Member:
    """One member's virtual boxes: times (k,), pellet counts and entries (k, region)."""

    label: str
    name: str
    time: np.ndarray
    count: np.ndarray
    entered: np.ndarray
    replicate: int = 0
    seed: int = -1
    seconds: float = math.nan  # wall time on its worker (member_seconds) [s]


def speed_of(label: str) -> float:
    """Descent speed [m/s] from a case label ``rN_vSS`` (SS: hundredths of m/s)."""
    return int(label.split("_v")[1]) / 100.0


def ratio_of(label: str) -> int:
    """Size ratio 1:N from a case label ``rN_vSS``."""
    return int(label.split("_v")[0][1:])


def case_order(label: str) -> tuple[float, int]:
    """The thesis's order: the size ratios at the fastest descent, then the slower ones."""
    return (-speed_of(label), ratio_of(label))


def member_file(label: str, path: Path, replicate: int) -> Member:
    """A member's virtual boxes from its own output file (its seed from the file's
    ``seed`` attribute; -1 where it has none)."""
    with xr.open_dataset(path) as frames:
        seed = int(frames.attrs.get("seed", -1))
    with xr.open_dataset(path, group="virtual_boxes") as g:
        return Member(label, path.stem, np.asarray(g["time"].values, float),
                      np.asarray(g["count"].values[:, :, PELLET], float),
                      np.asarray(g["entered"].values[:, :, PELLET], float), replicate, seed)


def sweep_members(combined: Path) -> tuple[list[Member], list[str]]:
    """The members of a combined sweep file that finished ok, and a line for each of the
    others (case, replicate, seed, status)."""
    found, missing = [], []
    with xr.open_dataset(combined) as ds:
        for c, label in enumerate(ds["case"].values):
            for r in ds["replicate"].values:
                at = {"case": c, "replicate": int(r)}
                status = str(ds["status"].isel(at).values)
                seed = int(ds["seed"].isel(at).values)
                if status != "ok":
                    missing.append(f"{label} replicate {int(r)} (seed {seed}): {status}")
                    continue
                t = np.asarray(ds["virtual_boxes_time"].isel(at).values, float)
                kept = np.isfinite(t)  # NaN past a member's last record
                pellets = {**at, "virtual_boxes_material": PELLET}
                count = ds["virtual_boxes_count"].isel(pellets)
                entered = ds["virtual_boxes_entered"].isel(pellets)
                found.append(Member(str(label), str(ds["member"].isel(at).values), t[kept],
                                    np.asarray(count.values, float)[kept],
                                    np.asarray(entered.values, float)[kept], int(r), seed,
                                    float(ds["member_seconds"].isel(at).values)))
    return found, missing


def nearest(times: np.ndarray, values: np.ndarray, t: float) -> np.ndarray:
    """The record nearest to time ``t``."""
    return values[int(np.argmin(np.abs(times - t)))]


def row(m: Member, until: float, early: float) -> dict:
    """The table's numbers of one member over the window DESCENT_START ... until."""
    o = REGIONS.index("overall")
    n0, n1 = nearest(m.time, m.count, DESCENT_START), nearest(m.time, m.count, until)
    n_early = nearest(m.time, m.count, early)[o]
    window = (m.time > DESCENT_START + 1e-9) & (m.time <= until + 1e-9)
    span = until - DESCENT_START
    left, centre, right = (n1[REGIONS.index(k)] for k in ("left", "centre", "right"))
    return {"label": m.label, "member": m.name, "replicate": m.replicate, "seed": m.seed,
            "last": float(m.time[-1]), "n_start": n0[o], "n_until": n1[o],
            "per_s": (n1[o] - n0[o]) / span,
            "per_s_early": (n_early - n0[o]) / (early - DESCENT_START),
            "per_cm": (n1[o] - n0[o]) / (100.0 * speed_of(m.label) * span),
            "entered": float(m.entered[window, o].sum()),
            "left": left, "centre": centre, "right": right,
            # the mean of the two wall thirds over the middle one (Figs. 17-19)
            "wall_over_centre": 0.5 * (left + right) / centre if centre > 0 else math.nan,
            "seconds": m.seconds}


def summary(rows: list[dict]) -> dict[str, dict[str, tuple[float, float, float]]]:
    """Per case label: quantity -> (mean, min, max) over its replicates."""
    by_label: dict[str, list[dict]] = defaultdict(list)
    for r in rows:
        by_label[r["label"]].append(r)
    return {label: {q: (float(np.mean([r[q] for r in rs])), float(min(r[q] for r in rs)),
                        float(max(r[q] for r in rs))) for q in SUMMARISED}
            for label, rs in sorted(by_label.items(), key=lambda kv: case_order(kv[0]))}


def apart(a: tuple[float, float, float], b: tuple[float, float, float]) -> str:
    """Whether two (mean, min, max) ranges stand apart: 'apart' or 'overlap'."""
    return "apart" if a[2] < b[1] or b[2] < a[1] else "overlap"


def trends(cases: dict[str, dict[str, tuple[float, float, float]]]) -> list[str]:
    """Lines comparing neighbouring size ratios at 0.06 m/s (Fig. 13) and the two
    velocities at 1:4 (Fig. 15): the ranges over the replicates apart or overlapping."""
    lines = []
    fast = sorted((lb for lb in cases if speed_of(lb) == 0.06), key=ratio_of)
    for q in ("n_start", "n_until", "per_s", "per_s_early"):
        pairs = [f"1:{ratio_of(a)}-1:{ratio_of(b)} {apart(cases[a][q], cases[b][q])}"
                 for a, b in zip(fast, fast[1:], strict=False)]
        lines.append(f"Fig. 13, {q}: " + ", ".join(pairs))
    if "r4_v06" in cases and "r4_v02" in cases:
        for q in ("n_until", "per_s", "per_s_early", "per_cm"):
            lines.append(f"Fig. 15, {q}: 0.06 against 0.02 m/s "
                         f"{apart(cases['r4_v06'][q], cases['r4_v02'][q])}")
    return lines


def velocity_pairs(rows: list[dict]) -> list[str]:
    """Fig. 15 seed by seed: the two velocities of one seed share their bed up to the
    descent start, so their gains compare without the bed-to-bed scatter."""
    by_seed: dict[int, dict[str, dict]] = defaultdict(dict)
    for r in rows:
        by_seed[r["seed"]][r["label"]] = r
    lines = []
    for seed, runs in sorted(by_seed.items()):
        if "r4_v06" in runs and "r4_v02" in runs:
            fast, slow = runs["r4_v06"], runs["r4_v02"]
            lines.append(f"seed {seed}: gain/s 0.06 / 0.02 m/s {fast['per_s']:.0f} / "
                         f"{slow['per_s']:.0f} ({fast['per_s'] / slow['per_s'] - 1:+.0%}), "
                         f"early {fast['per_s_early']:.0f} / {slow['per_s_early']:.0f} "
                         f"({fast['per_s_early'] / slow['per_s_early'] - 1:+.0%})")
    return lines


def figure(members: list[Member], path: Path, missing: list[str]) -> int:
    """Draw the members' counts against time into ``path``; the number of lines drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = sorted({m.label for m in members}, key=case_order)
    styles = ("-", "--", ":", "-.")
    fig, ax = plt.subplots(figsize=(7.0, 4.6), dpi=110)
    o = REGIONS.index("overall")
    drawn = 0
    for i, label in enumerate(labels):
        colour = f"C{i}"
        runs = sorted((m for m in members if m.label == label), key=lambda m: m.replicate)
        for k, m in enumerate(runs):  # every replicate its own line, one colour a case
            ax.plot(m.time, m.count[:, o], color=colour, lw=1.2, ls=styles[k % len(styles)],
                    label=(f"1:{ratio_of(label)}, {speed_of(label):.2f} m/s" if k == 0
                           else None))
            drawn += 1
    ax.axvline(DESCENT_START, color="0.5", lw=0.8, ls="--")
    ax.text(DESCENT_START + 0.02, 0.97, "descent starts", fontsize=8, va="top",
            transform=ax.get_xaxis_transform())
    ax.set_xlabel("time [s]")
    ax.set_ylabel("pellets in the virtual box (coke layer) [1]")
    seeds = sorted({m.seed for m in members if m.seed >= 0})
    about = f"seeds {', '.join(map(str, seeds))}" if seeds else "replicates"
    title = ("Seed 004 reduced: pellets percolated into the descending coke layer\n"
             f"(one line per replicate, solid / dashed / dotted: {about}")
    title += f"; {len(missing)} member(s) missing)" if missing else ")"
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8, loc="upper left")  # empty: no pellet before 0.28 s
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    print(f"wrote {path}")
    return drawn


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("members", nargs="*", help="LABEL=PATH of member outputs")
    parser.add_argument("--sweep", type=Path, action="append", default=[],
                        help="a sweep's combined file (repeatable)")
    parser.add_argument("--until", type=float, default=None,
                        help="end of the compared window [s]")
    parser.add_argument("--early", type=float, default=0.8,
                        help="end of the window of the early gain per s [s]")
    parser.add_argument("--figure", type=Path, default=Path("percolation_sweep.png"))
    args = parser.parse_args()
    members: list[Member] = []
    replicates: dict[str, int] = defaultdict(int)
    for text in args.members:
        label, _, path = text.partition("=")
        if not path:
            parser.error(f"member {text!r}: give LABEL=PATH (e.g. r4_v06=a.nc)")
        members.append(member_file(label, Path(path), replicates[label]))
        replicates[label] += 1
    missing: list[str] = []
    for combined in args.sweep:
        found, not_ok = sweep_members(combined)
        members += found
        missing += not_ok
    # one member run in two sweeps (the same name: the same run) counts once, the copy
    # that got furthest
    furthest: dict[str, Member] = {}
    for m in members:
        if m.name not in furthest or m.time[-1] > furthest[m.name].time[-1]:
            furthest[m.name] = m
    members = list(furthest.values())
    if not members:
        parser.error("no member with virtual boxes: give member outputs LABEL=PATH or "
                     "--sweep COMBINED.nc of a sweep with finished members")
    until = args.until or min(float(m.time[-1]) for m in members)
    print(f"window: {DESCENT_START} s (descent start) to {until:.2f} s; early gain to "
          f"{args.early:.2f} s")
    print("label    seed  member          last[s]  N(start)  N(until)  gain/s  early/s  "
          "gain/cm  entered  left  centre  right  wall/ctr  run[s]")
    rows = []
    for m in sorted(members, key=lambda m: (case_order(m.label), m.replicate)):
        r = row(m, until, args.early)
        if r["last"] < until - 1e-9:  # stopped before the window's end: its start only
            print(f"{r['label']:8s} {r['seed']:4d}  {r['member']:14s} {r['last']:7.2f}  "
                  f"{r['n_start']:8.0f}  (stopped before {until:.2f} s)")
            continue
        rows.append(r)
        print(f"{r['label']:8s} {r['seed']:4d}  {r['member']:14s} {r['last']:7.2f}  "
              f"{r['n_start']:8.0f}  {r['n_until']:8.0f}  {r['per_s']:6.0f}  "
              f"{r['per_s_early']:7.0f}  {r['per_cm']:7.1f}  {r['entered']:7.0f}  "
              f"{r['left']:4.0f}  {r['centre']:6.0f}  {r['right']:5.0f}  "
              f"{r['wall_over_centre']:8.2f}  {r['seconds']:6.0f}")
    for line in missing:
        print(f"missing: {line}")
    if rows:
        cases = summary(rows)
        print("\nper case, mean [min - max] over the replicates:")
        for label, qs in cases.items():
            n = sum(1 for r in rows if r["label"] == label)
            print(f"{label:8s} ({n}) " + "  ".join(
                f"{q} {mean:.4g} [{lo:.4g} - {hi:.4g}]" for q, (mean, lo, hi) in qs.items()))
        print()
        for line in trends(cases) + velocity_pairs(rows):
            print(line)
    figure(members, args.figure, missing)


if __name__ == "__main__":
    main()
