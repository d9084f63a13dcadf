"""Numbers of a settled bed from a granflow output of the bodies studies.

    python studies/bodies/report.py coke_pour.nc
    python studies/bodies/report.py layered_bed.nc --json layered.json

From the last frame: the kinetic energy, the force on the walls against the weight of
everything in the container, the bed height (highest sphere top), the solid fraction of
the bed's middle (centres between 20 % and 80 % of the bed height; a sphere's volume is
its mass over its material's density, which for a body member is its share of the body
volume), and per material the layer extremes ``h_max`` (highest top) and ``h_min``
(lowest bottom) and the layer thickness ``h_max - h_min`` (Natsui et al. 2019, Fig. 8).
The container's cross-section is taken from the study's first wall (a cylinder or a
box). Frozen particles (the ``freeze`` operation) carry no weight and hold what rests on
them: the walls then see only what the frozen particles pressed on them when frozen.
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
import xarray as xr
import yaml


def cross_section(study: dict) -> float:
    wall = study["walls"][0]
    if wall["type"] == "cylinder":
        return math.pi * wall["radius"] ** 2
    if wall["type"] == "box":
        lo, hi = wall["lower"], wall["upper"]
        return (hi[0] - lo[0]) * (hi[1] - lo[1])
    raise ValueError(f"no cross-section for a {wall['type']!r} wall")


def report(path: str) -> dict:
    with xr.open_dataset(path) as ds:
        study = yaml.safe_load(ds.attrs["study"])
        names = list(ds["material"].attrs["material_names"])
        pos = ds["position"].isel(time=-1).values
        here = np.isfinite(pos[:, 0])
        pos = pos[here]
        r = ds["radius"].values[here]
        m = ds["mass"].values[here]
        mat = ds["material"].values[here]
        ke = float(ds["kinetic_energy"].isel(time=-1))
        wall_f = ds["wall_force"].isel(time=-1).values
        t = float(ds["time"].values[-1])
    g = np.asarray(study.get("gravity", [0, 0, -9.81]), dtype=float)
    rho = np.array([study["materials"][n]["density"] for n in names])
    vol = m / rho[mat]
    top = pos[:, 2] + r
    H = float(top.max())
    z = pos[:, 2]
    mid = (z >= 0.2 * H) & (z <= 0.8 * H)
    area = cross_section(study)
    out = {
        "time": t, "particles": int(here.sum()), "kinetic_energy": ke,
        "weight": float(-(m.sum() * g[2])), "wall_force_z": float(-wall_f[:, 2].sum()),
        "bed_height": H, "solid_fraction_middle": float(vol[mid].sum() / (area * 0.6 * H)),
        "layers": {},
    }
    for k, name in enumerate(names):
        sel = mat == k
        if not sel.any():
            continue
        out["layers"][name] = {
            "h_max": float(top[sel].max()), "h_min": float((z[sel] - r[sel]).min()),
            "thickness": float(top[sel].max() - (z[sel] - r[sel]).min()),
            "z10": float(np.percentile(z[sel], 10)), "z50": float(np.median(z[sel])),
            "mass": float(m[sel].sum()), "volume": float(vol[sel].sum())}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("output", help="granflow netCDF output")
    ap.add_argument("--json", help="also write the numbers to this file")
    a = ap.parse_args()
    out = report(a.output)
    print(f"t = {out['time']:.4g} s, {out['particles']} particles, kinetic energy "
          f"{out['kinetic_energy']:.3g} J")
    print(f"weight {out['weight']:.5g} N, force on the walls {out['wall_force_z']:.5g} N "
          f"(ratio {out['wall_force_z'] / out['weight']:.5f})")
    print(f"bed height {1e3 * out['bed_height']:.1f} mm, solid fraction of its middle "
          f"{out['solid_fraction_middle']:.3f}")
    for name, lay in out["layers"].items():
        print(f"  {name}: h_max {1e3 * lay['h_max']:.1f} mm, h_min {1e3 * lay['h_min']:.1f} mm,"
              f" thickness {1e3 * lay['thickness']:.1f} mm; centres: 10 % below "
              f"{1e3 * lay['z10']:.1f} mm, median {1e3 * lay['z50']:.1f} mm; volume "
              f"{lay['volume']:.4g} m^3")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(out, fh, indent=2)


if __name__ == "__main__":
    main()
