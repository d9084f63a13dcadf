"""Void fraction per height (``granflow_analyses.void_fraction``) against analytic cases:
the simple cubic lattice (solid fraction pi/6 in slabs of its period), spherical caps,
half and quarter spheres on the box's sides and corners, and adaptive quadrature for
spheres clipped anywhere; then the analysis' output in a run with rigid bodies."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml
from conftest import material
from scipy import integrate

from granflow.engine.simulation import Simulation
from granflow.io.recorder import particle_view
from granflow.io.study import StudyError, load_study
from granflow_analyses.void_fraction import slab_edges, slab_volumes, solid_volumes
from granflow_analyses.volumes import disc_rectangle_area

# closed forms against closed forms: sums of O(10^3) terms of O(1)
ROUNDOFF = 1e-12


def cap(R: float, h: float) -> float:
    """Volume of a spherical cap of height h (0 <= h <= 2R)."""
    return math.pi * h * h * (3.0 * R - h) / 3.0


def sphere_between(R: float, zc: float, z0: float, z1: float) -> float:
    """Volume of the sphere (radius R at height zc) between heights z0 < z1, by caps."""
    lo, hi = max(z0, zc - R), min(z1, zc + R)
    if hi <= lo:
        return 0.0
    return cap(R, hi - (zc - R)) - cap(R, lo - (zc - R))


def cubic_lattice(n: int, a: float) -> np.ndarray:
    i = (np.arange(n) + 0.5) * a
    return np.array(np.meshgrid(i, i, i, indexing="ij")).reshape(3, -1).T


@pytest.mark.parametrize("per_period", [1, 2, 4])
def test_simple_cubic_lattice_is_pi_over_6_in_slabs_of_its_period(per_period):
    """Touching spheres (d = a) on a cubic lattice: pi/6 in any slab one period thick,
    or in halves of it (the halves are mirror images); quarters hold caps."""
    a, n = 0.004, 6
    pos = cubic_lattice(n, a)
    r = np.full(len(pos), 0.5 * a)
    lo, hi = np.zeros(3), np.full(3, n * a)
    edges = slab_edges(0.0, n * a, a / per_period)
    assert len(edges) == n * per_period + 1
    frac = solid_volumes(pos, r, lo, hi, edges)[:, 0] / slab_volumes(lo, hi, edges)
    if per_period in (1, 2):
        np.testing.assert_allclose(frac, math.pi / 6.0, rtol=ROUNDOFF)
    else:
        R = 0.5 * a
        q = np.array([cap(R, R / 2), cap(R, R) - cap(R, R / 2)]) / (a * a * a / 4)
        np.testing.assert_allclose(frac, np.tile([q[0], q[1], q[1], q[0]], n),
                                   rtol=ROUNDOFF)


def test_single_sphere_cut_by_slabs_gives_the_caps():
    rng = np.random.default_rng(3)
    R, zc = 0.01, 0.0137
    edges = np.sort(np.concatenate([[0.0, 0.03], rng.uniform(0.0, 0.03, 7)]))
    lo, hi = np.array([-1.0, -1.0, 0.0]), np.array([1.0, 1.0, 0.03])
    v = solid_volumes(np.array([[0.2, -0.3, zc]]), np.array([R]), lo, hi, edges)[:, 0]
    ref = [sphere_between(R, zc, edges[j], edges[j + 1]) for j in range(len(edges) - 1)]
    np.testing.assert_allclose(v, ref, rtol=ROUNDOFF, atol=ROUNDOFF * R**3)
    assert v.sum() == pytest.approx(4.0 / 3.0 * math.pi * R**3, rel=ROUNDOFF)
    # a weight (the solid a particle stands for) and groups
    w = solid_volumes(np.array([[0.0, 0.0, zc]] * 2), np.array([R, R]), lo, hi, edges,
                      volume=np.array([1e-6, 3e-6]), group=np.array([1, 0]), n_groups=2)
    assert w[:, 1].sum() == pytest.approx(1e-6, rel=ROUNDOFF)
    np.testing.assert_allclose(w[:, 0], 3.0 * w[:, 1], rtol=ROUNDOFF)


def test_spheres_on_sides_and_corners_are_clipped_to_halves_and_quarters():
    R = 0.01
    lo, hi = np.zeros(3), np.array([0.1, 0.08, 0.05])
    edges = np.array([0.0, 0.012, 0.02, 0.031, 0.05])
    caps = np.array([sphere_between(R, 0.02, edges[j], edges[j + 1]) for j in range(4)])
    centres = {"side x0": ([0.0, 0.04, 0.02], 0.5), "side y1": ([0.05, 0.08, 0.02], 0.5),
               "corner": ([0.1, 0.0, 0.02], 0.25), "outside": ([0.1 + R, 0.04, 0.02], 0.0)}
    for name, (c, share) in centres.items():
        v = solid_volumes(np.array([c]), np.array([R]), lo, hi, edges)[:, 0]
        np.testing.assert_allclose(v, share * caps, rtol=1e-13, atol=1e-13 * R**3,
                                   err_msg=name)


def _chord_area(r: float, cx: float, cy: float, x0: float, x1: float, y0: float,
                y1: float) -> float:
    """Disc-rectangle area by adaptive quadrature of the chords inside, split where a
    chord's end meets y0 or y1 (kinks)."""

    def chord(x: float) -> float:
        h = math.sqrt(max(r * r - (x - cx) ** 2, 0.0))
        return max(0.0, min(cy + h, y1) - max(cy - h, y0))

    a, b = max(x0, cx - r), min(x1, cx + r)
    if b <= a:
        return 0.0
    kinks = [cx + s * math.sqrt(r * r - (y - cy) ** 2) for y in (y0, y1)
             if abs(y - cy) < r for s in (-1.0, 1.0)]
    points = [x for x in kinks if a < x < b] or None
    return integrate.quad(chord, a, b, points=points, limit=200, epsabs=1e-15,
                          epsrel=1e-13)[0]


def test_disc_rectangle_area_against_quadrature():
    rng = np.random.default_rng(11)
    for _ in range(200):
        r = rng.uniform(0.2, 1.5)
        cx, cy = rng.uniform(-1.0, 1.0, 2)
        x0, x1 = np.sort(rng.uniform(-1.5, 1.5, 2))
        y0, y1 = np.sort(rng.uniform(-1.5, 1.5, 2))
        ref = _chord_area(r, cx, cy, x0, x1, y0, y1)
        got = disc_rectangle_area(r, cx, cy, x0, x1, y0, y1)
        assert got == pytest.approx(ref, rel=1e-12, abs=1e-14 * r * r)
    assert disc_rectangle_area(1.0, 0.0, 0.0, -2.0, 2.0, -2.0, 2.0) == pytest.approx(math.pi,
                                                                                     rel=1e-15)


def _sphere_in_unit_box(R: float, c: np.ndarray, a: float, b: float) -> float:
    """Volume of the sphere inside the unit square's column between heights a < b, by
    adaptive quadrature of the exact disc areas, split where a disc reaches a side or a
    corner of the square."""

    def area(z: float) -> float:
        rho2 = R * R - (z - c[2]) ** 2
        return (disc_rectangle_area(math.sqrt(rho2), c[0], c[1], 0.0, 1.0, 0.0, 1.0)
                if rho2 > 0 else 0.0)

    dist = [c[0], 1 - c[0], c[1], 1 - c[1]] + [math.hypot(c[0] - X, c[1] - Y)
                                               for X in (0, 1) for Y in (0, 1)]
    kinks = [c[2] + s * math.sqrt(R * R - d * d) for d in dist if abs(d) < R
             for s in (-1.0, 1.0)]
    points = [z for z in kinks if a < z < b] or None
    return integrate.quad(area, a, b, points=points, limit=400, epsabs=1e-15,
                          epsrel=1e-13)[0]


def test_clipped_sphere_slab_volumes_against_adaptive_quadrature():
    """Spheres crossing the box's sides anywhere (a third nearly tangent to one): the
    kernel's quadrature (24 points a piece, in the polar angle) against scipy's adaptive
    quadrature of the exact disc areas over height, split at the same kinks. Bound 1e-13
    of the sphere's volume (measured: below 1e-15)."""
    rng = np.random.default_rng(4)
    lo, hi = np.zeros(3), np.ones(3)
    edges = np.linspace(0.0, 1.0, 6)
    for _ in range(40):
        R = rng.uniform(0.05, 0.4)
        c = rng.uniform(-0.2, 1.2, 3)
        if rng.random() < 0.3:
            c[0] = R * (1.0 - 10.0 ** rng.uniform(-8, -1))
        v = solid_volumes(c[None], np.array([R]), lo, hi, edges)[:, 0]
        ref = [_sphere_in_unit_box(R, c, max(edges[j], c[2] - R), min(edges[j + 1], c[2] + R))
               if min(edges[j + 1], c[2] + R) > max(edges[j], c[2] - R) else 0.0
               for j in range(5)]
        np.testing.assert_allclose(v, ref, rtol=0, atol=1e-13 * 4.0 / 3.0 * math.pi * R**3)


def test_slab_edges_round_to_whole_slabs():
    e = slab_edges(0.0, 0.3, 0.005)
    assert len(e) == 61 and e[-1] == 0.3
    e = slab_edges(0.0, 0.31, 0.1)  # a thinner top slab
    np.testing.assert_allclose(np.diff(e), [0.1, 0.1, 0.1, 0.01], rtol=1e-12)


# ----------------------------------------------------------------------------- analysis


def bodies_study(**profile) -> dict:
    analysis = {"type": "void_fraction_profile",
          "region": {"lower": [0.0, 0.0, 0.0], "upper": [0.1, 0.1, 0.2]},
          "thickness": 0.01, **profile}
    return {
        "name": "void-fraction", "seed": 3,
        "materials": {"coke": material(1050.0, 1e7, 0.22),
                      "beads": material(2500.0, 1e7, 0.25)},
        "interaction_defaults": {"restitution": 0.3, "friction": 0.4},
        "contact": {"type": "hertz_mindlin"},
        "particles": [
            {"type": "bodies", "material": "coke",
             "template": {"kind": "builtin", "name": "adema_coke7"}, "count": 6,
             "region": {"shape": "box", "lower": [0.0, 0.0, 0.02], "upper": [0.1, 0.1, 0.15]}},
            {"type": "random_fill", "material": "beads", "count": 30,
             "size": {"kind": "constant", "diameter": 0.008},
             "region": {"shape": "box", "lower": [0.0, 0.0, 0.15], "upper": [0.1, 0.1, 0.2]}}],
        "walls": [{"type": "box", "name": "box", "lower": [0, 0, 0], "upper": [0.1, 0.1, 0.2],
                   "open_top": True, "material": "beads"}],
        "integration": [{"type": "rigid_bodies"}],
        "analyses": [analysis],
        "gravity": [0.0, 0.0, -9.81],
        "run": {"dt": 4e-5, "steps": 60},
        "output": {"path": "out.nc", "every_steps": 20},
    }


def run(tmp_path: Path, data: dict) -> Simulation:
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    sim = Simulation.from_study(load_study(path), output_path=tmp_path / "out.nc")
    sim.run()
    return sim


def test_profile_analysis_writes_fractions_per_slab_and_material(tmp_path):
    """Every frame gets the profile, in its own group with its own time; per material
    the fractions add up to the total; with ``volume: mass`` the bodies count as their
    union (overlaps once), so the solid in the box is the bodies' mass over density plus
    the beads' volume; with ``sphere`` the coke's overlapping sub-spheres count twice
    where they overlap."""
    sim = run(tmp_path, bodies_study(per_material=True))
    op = sim.analyses[0]
    p = op.profile(particle_view(sim))
    with xr.open_dataset(tmp_path / "out.nc") as root:
        frame_times = root["time"].values
    with xr.open_dataset(tmp_path / "out.nc", group="void_fraction") as ds:
        assert ds.sizes["slab"] == 20 and ds.sizes["time"] == 4
        np.testing.assert_array_equal(ds["time"].values, frame_times)
        np.testing.assert_array_equal(ds["step"].values, [0, 20, 40, 60])
        np.testing.assert_array_equal(ds["z_lower"].values, np.arange(20) * 0.01)
        np.testing.assert_array_equal(ds["solid_fraction"].values[-1], p["solid_fraction"])
        np.testing.assert_allclose(ds["void_fraction"].values,
                                   1.0 - ds["solid_fraction"].values, rtol=1e-15)
        by = ds["solid_fraction_by_material"].values
        np.testing.assert_allclose(by.sum(axis=2), ds["solid_fraction"].values, rtol=1e-13)
        assert list(ds["material_name"].values) == ["coke", "beads"]
    ext = sim.extensions[0]
    vol = op.slab_volume[:, None] * p["by_material"]
    assert vol[:, 0].sum() == pytest.approx(ext.mass[:6].sum() / 1050.0, rel=1e-12)
    assert vol[:, 1].sum() == pytest.approx(30 * 4 / 3 * math.pi * 0.004**3, rel=1e-12)

    sphere = run(tmp_path / "..", bodies_study(volume="sphere", name="vf_spheres"))
    q = sphere.analyses[0].profile(particle_view(sphere))
    st = sphere.state
    coke = st.material[: st.n] == 0
    assert (q["by_material"][:, 0] * op.slab_volume).sum() == pytest.approx(
        float((4 / 3 * math.pi * st.radius[: st.n][coke] ** 3).sum()), rel=1e-12)
    assert (q["by_material"][:, 0] * op.slab_volume).sum() > 1.2 * vol[:, 0].sum()


def test_profile_analysis_checks_gravity(tmp_path):
    data = bodies_study()
    data["gravity"] = [9.81, 0.0, 0.0]
    with pytest.raises(StudyError, match="gravity must point to -z"):
        run(tmp_path, data)
