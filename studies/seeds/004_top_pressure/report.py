"""Table and figure of the seed 004 top-pressure sweeps (thesis Figs. 25-27)::

    granflow sweep studies/seeds/004_top_pressure/reduced.yaml --workers 2
    granflow sweep studies/seeds/004_top_pressure/charged_plate.yaml --workers 2
    python studies/seeds/004_top_pressure/report.py top_pressure_sweep/members/*.nc \
        charged_plate_sweep/members/*.nc

Members of both studies may be given together. A servo member's top pressure is the
largest target of its record stream ``servo_lid`` (the end of the target's ramp); a
charged-plate member's is the weight of its plate and charge over the section (the
``plate`` stream's ``weight_pressure`` plus the ``charge`` stream's mass g / area), and
its lid pressure the pellets' push on the plate's lower sheet (``plate`` stream,
``pressure`` of its first wall). The seed is the member's ``seed`` attribute. Printed
per member: the top pressure asked, the pressure the lid or plate held over the descent
(mean and spread of its record stream), the pressure on the bottom plate (its
``wall_force`` over the section, mean over the descent), the pellets inside the virtual
box (the coke layer's lower 0.035 m, descending with it) when the descent starts, at
``--until`` (default: the earliest last frame of the members) and the gain in between;
then per top pressure and kind the gains' mean and range over the seeds. ``--figure``
(default ``top_pressure_sweep.png``): pellets in the box against time per top pressure
(one line style per seed) and the lid's pressure below.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np
import xarray as xr

DESCENT_START = 0.7  # the bottom ramps to 0.06 m/s over 0.7-0.75 s [s]
AREA = 0.01  # the shaft's section [m^2]
PELLET = 0  # material index of the pellets (the study lists them first)
G = 9.81  # [m/s^2]
SEED_STYLES = ("-", "--", ":", "-.")


def member(path: Path) -> dict:
    with xr.open_dataset(path) as ds:
        seed = str(ds.attrs.get("seed", "?"))
    with xr.open_dataset(path, group="virtual_boxes") as g:
        t = np.asarray(g["time"].values, float)
        count = np.asarray(g["count"].values[:, 0, PELLET], float)  # region "overall"
    try:
        with xr.open_dataset(path, group="servo_lid") as s:
            ts = np.asarray(s["time"].values, float)
            lid = np.asarray(s["pressure"].values, float)
            target = float(np.max(s["target_pressure"].values))  # the ramp's end value
        kind = "servo"
    except OSError:  # a charged-plate member: no servo, a free plate and its charge
        with xr.open_dataset(path, group="plate") as s:
            ts = np.asarray(s["time"].values, float)
            lid = np.asarray(s["pressure"].values[:, 0], float)  # the lower sheet
            area = float(s.attrs["area"])
            target = float(s.attrs["weight_pressure"])
        with xr.open_dataset(path, group="charge") as c:
            target += float(np.sum(c["mass"].values)) * G / area
        kind = "plate"
    with xr.open_dataset(path) as ds:
        tf = np.asarray(ds["time"].values, float)
        names = [str(n) for n in ds["wall_name"].values] if "wall_name" in ds else None
        force = np.asarray(ds["wall_force"].values, float)
    # wall_force is the particles' force on the wall: the bed presses the bottom down
    bottom = -force[:, names.index("bottom") if names else 4, 2] / AREA
    return {"path": path, "pressure": target, "kind": kind,
            "seed": seed, "t": t, "count": count, "ts": ts, "lid": lid,
            "tf": tf, "bottom": bottom}


def at(times: np.ndarray, values: np.ndarray, t: float) -> float:
    return float(values[int(np.argmin(np.abs(times - t)))])


def label(r: dict) -> str:
    return f"{r['pressure']:.0f} Pa " + ("servo lid" if r["kind"] == "servo" else
                                         "charged plate")


def figure(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (top, low) = plt.subplots(2, 1, figsize=(6.4, 6.4), dpi=100, sharex=True,
                                   height_ratios=[2, 1])
    colours: dict[str, str] = {}
    seeds = sorted({r["seed"] for r in rows})
    for r in sorted(rows, key=lambda r: (r["kind"] != "servo", r["pressure"], r["seed"])):
        key = label(r)
        style = SEED_STYLES[seeds.index(r["seed"]) % len(SEED_STYLES)]
        line, = top.plot(r["t"], r["count"], color=colours.get(key), lw=1.2, ls=style,
                         label=key if key not in colours else None)
        colours.setdefault(key, line.get_color())
        low.plot(r["ts"], r["lid"], color=colours[key], lw=1.0, ls=style)
    for ax in (top, low):
        ax.axvline(DESCENT_START, color="0.5", lw=0.8, ls="--")
        ax.grid(alpha=0.3)
    styles = ", ".join(f"{SEED_STYLES[k % len(SEED_STYLES)]!r} seed {s}"
                       for k, s in enumerate(seeds))
    top.set_ylabel("pellets in the virtual box [1]")
    top.set_title("Seed 004 reduced, top pressure: pellets percolated into the\n"
                  f"descending coke layer (line styles: {styles})", fontsize=9)
    top.legend(title="top pressure", fontsize=7)
    low.set_ylabel("lid / plate pressure [Pa]")
    low.set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(path)
    print(f"wrote {path}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("members", nargs="+", type=Path, help="member outputs")
    parser.add_argument("--until", type=float, default=None)
    parser.add_argument("--figure", type=Path, default=Path("top_pressure_sweep.png"))
    args = parser.parse_args()
    rows = [member(p) for p in args.members]
    until = args.until or min(float(r["t"][-1]) for r in rows)
    print(f"descent from {DESCENT_START} s; compared at {until:.3f} s")
    print("kind   target[Pa] seed  lid mean[Pa] (min..max)   bottom[Pa]  N(start)  N(until)"
          "  gain")
    gains: dict[str, list[float]] = defaultdict(list)
    for r in sorted(rows, key=lambda r: (r["kind"] != "servo", r["pressure"], r["seed"])):
        d = (r["ts"] > DESCENT_START + 0.05) & (r["ts"] <= until + 1e-9)
        b = (r["tf"] > DESCENT_START + 0.05) & (r["tf"] <= until + 1e-9)
        lid = r["lid"][d]
        n0, n1 = at(r["t"], r["count"], DESCENT_START), at(r["t"], r["count"], until)
        spread = f"({lid.min():6.0f}..{lid.max():6.0f})" if lid.size else "(none)"
        print(f"{r['kind']:6s} {r['pressure']:10.0f} {r['seed']:>4s}"
              f"  {lid.mean() if lid.size else 0:10.0f}"
              f" {spread:17s} {r['bottom'][b].mean() if b.any() else 0:10.0f}"
              f"  {n0:8.0f}  {n1:8.0f}  {n1 - n0:5.0f}")
        gains[label(r)].append(n1 - n0)
    print("gain over the seeds: mean (min..max) [pellets]")
    for key, values in gains.items():
        v = np.asarray(values)
        print(f"  {key:28s} {v.mean():6.0f} ({v.min():.0f}..{v.max():.0f}), "
              f"{len(v)} seed(s)")
    figure(rows, args.figure)


if __name__ == "__main__":
    main()
