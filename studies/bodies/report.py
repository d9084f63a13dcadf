"""Numbers of a settled bed from a granflow output of the bodies studies.

    python studies/bodies/report.py coke_pour.nc
    python studies/bodies/report.py layered_bed.nc --json layered.json --slab 0.005

From the last frame: the kinetic energy, the force on the walls against the weight of
everything in the container, the bed height (highest sphere top), the solid fraction of
the bed's middle (between 20 % and 80 % of the bed height), the void fraction per height
in slabs of ``--slab`` metres from the floor up to the bed height, overall and per
material, and per material the layer extremes ``h_max`` (highest top) and ``h_min``
(lowest bottom) and the layer thickness ``h_max - h_min`` (Natsui et al. 2019, Fig. 8).

Solid volumes are those of the ``void_fraction_profile`` analysis' kernel
(:mod:`granflow_analyses.void_fraction`): each sphere's exact intersection with a slab, a
sphere standing for its mass over its material's density (for a body member its share of
the body's volume, overlaps counted once; for a lattice fill its cube), over the slab's
volume in the container. The container is the study's first wall (a cylinder or a box);
every particle lies inside it, so the spheres are cut by the slabs only and the volumes
are exact for either shape. Frozen particles (the ``freeze`` operation) carry no weight
and hold what rests on them: the walls then see only what the frozen particles pressed
on them when frozen.
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
import xarray as xr
import yaml

from granflow_analyses.void_fraction import slab_edges, solid_volumes

#: default slab thickness of the void-fraction profile [m]
SLAB = 0.005


def container(study: dict) -> tuple[float, np.ndarray, np.ndarray, float]:
    """Cross-section area [m^2], x/y bounds (lower, upper) and floor height [m] of the
    study's first wall (a vertical cylinder or a box)."""
    wall = study["walls"][0]
    if wall["type"] == "cylinder":
        if [float(v) for v in wall["axis"]] != [0.0, 0.0, 1.0]:
            raise ValueError("the container cylinder must be vertical (axis [0, 0, 1])")
        R, c = wall["radius"], wall["axis_point"]
        lo = np.array([c[0] - R, c[1] - R])
        return math.pi * R**2, lo, lo + 2.0 * R, float(c[2] + wall.get("length_min", 0.0))
    if wall["type"] == "box":
        lo, hi = wall["lower"], wall["upper"]
        return ((hi[0] - lo[0]) * (hi[1] - lo[1]), np.array(lo[:2], dtype=float),
                np.array(hi[:2], dtype=float), float(lo[2]))
    raise ValueError(f"no cross-section for a {wall['type']!r} wall")


def solid_per_slab(pos: np.ndarray, r: np.ndarray, vol: np.ndarray, mat: np.ndarray,
                   n_materials: int, study: dict, edges: np.ndarray) -> np.ndarray:
    """Solid fraction per slab (rows) and material (columns) in the container."""
    area, lo, hi, _ = container(study)
    v = solid_volumes(pos, r, np.append(lo, edges[0]), np.append(hi, edges[-1]), edges,
                      volume=vol, group=mat, n_groups=n_materials)
    return v / (area * np.diff(edges))[:, None]


def report(path: str, slab: float = SLAB) -> dict:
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
    floor = container(study)[3]
    middle = solid_per_slab(pos, r, vol, mat, len(names), study,
                            np.array([floor + 0.2 * (H - floor), floor + 0.8 * (H - floor)]))
    edges = slab_edges(floor, H, slab)
    by = solid_per_slab(pos, r, vol, mat, len(names), study, edges)
    out = {
        "time": t, "particles": int(here.sum()), "kinetic_energy": ke,
        "weight": float(-(m.sum() * g[2])), "wall_force_z": float(-wall_f[:, 2].sum()),
        "bed_height": H, "solid_fraction_middle": float(middle.sum()),
        "void_fraction_profile": {
            "z_lower": edges[:-1].tolist(), "z_upper": edges[1:].tolist(),
            "void_fraction": (1.0 - by.sum(axis=1)).tolist(),
            "solid_fraction_by_material": {name: by[:, k].tolist()
                                           for k, name in enumerate(names)
                                           if np.any(mat == k)}},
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
    ap.add_argument("--slab", type=float, default=SLAB,
                    help=f"slab thickness of the void-fraction profile [m] (default {SLAB})")
    a = ap.parse_args()
    out = report(a.output, a.slab)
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
    prof = out["void_fraction_profile"]
    names = list(prof["solid_fraction_by_material"])
    print("void fraction per height (slab bottom..top [mm]: void; solid per material)")
    print("  " + "  ".join(["z [mm]".ljust(13), "void".rjust(6), *(n.rjust(6) for n in names)]))
    for j, (z0, z1) in enumerate(zip(prof["z_lower"], prof["z_upper"], strict=True)):
        solid = [prof["solid_fraction_by_material"][n][j] for n in names]
        print("  " + "  ".join([f"{1e3 * z0:5.1f}..{1e3 * z1:5.1f}".ljust(13),
                                f"{prof['void_fraction'][j]:6.3f}",
                                *(f"{v:6.3f}" for v in solid)]))
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(out, fh, indent=2)


if __name__ == "__main__":
    main()
