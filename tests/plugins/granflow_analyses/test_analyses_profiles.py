"""Solid fraction profiles (axial, radial) and radial occupancy against known answers:
simple cubic lattices and stacks of known solid fraction, a ring of spheres at the wall,
the sphere-annulus shell volume against a numerical integration, counts of particles
placed at known wall distances."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from scipy import integrate

from granflow.geometry.regions import BoxRegion, CylinderRegion
from granflow.interfaces import ParticleView
from granflow.io.study import StudyError
from granflow.tools.analyse import load_analyses
from granflow_analyses.profiles import (
    RadialOccupancy,
    SolidFractionProfile,
    cylinder_bin_volumes,
)

R = 0.005          # sphere radius [m]
A = 2.0 * R        # simple cubic lattice spacing: touching spheres [m]
SC = math.pi / 6.0  # solid fraction of a simple cubic lattice of touching spheres


def view(position, radius, material=None, names=("glass", "steel"),
         density=(2500.0, 7800.0)) -> ParticleView:
    position = np.asarray(position, dtype=np.float64).reshape(-1, 3)
    n = len(position)
    radius = np.broadcast_to(np.asarray(radius, dtype=np.float64), (n,)).copy()
    material = (np.zeros(n, np.int32) if material is None
                else np.asarray(material, dtype=np.int32))
    density = np.asarray(density, dtype=np.float64)
    mass = density[material] * 4.0 / 3.0 * np.pi * radius**3
    return ParticleView(time=0.0, step=0, ids=np.arange(n), position=position,
                        velocity=np.zeros((n, 3)), angular_velocity=np.zeros((n, 3)),
                        radius=radius, mass=mass, material=material,
                        material_names=tuple(names), density=density)


def lattice(nx: int, ny: int, nz: int) -> np.ndarray:
    """Centres of a simple cubic lattice of spacing A filling [0, n A] per axis."""
    g = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"),
                 axis=-1).reshape(-1, 3)
    return (g + 0.5) * A


def cap(r: float, a: float, b: float) -> float:
    """Volume of a sphere of radius r about 0 between heights a < b (clipped to it)."""
    a, b = max(a, -r), min(b, r)
    if b <= a:
        return 0.0
    return math.pi * (r * r * (b - a) - (b**3 - a**3) / 3.0)


def profile(config: dict) -> SolidFractionProfile:
    return SolidFractionProfile(SolidFractionProfile.Config.model_validate(config))


# ----------------------------------------------------------------------------- axial


def test_axial_profile_of_a_simple_cubic_lattice_is_pi_over_6_in_half_cells():
    # every slab of half a lattice spacing, aligned with the lattice, holds one half of
    # each sphere of one layer: pi/6 exactly (rounding only)
    box = {"shape": "box", "lower": [0, 0, 0], "upper": [4 * A, 4 * A, 6 * A]}
    p = profile({"type": "solid_fraction_profile", "region": box, "bin_width": A / 2})
    out = p.compute(view(lattice(4, 4, 6), R))
    assert out["solid_fraction"].shape == (12,)
    np.testing.assert_allclose(out["solid_fraction"], SC, rtol=1e-13)


def test_axial_profile_in_thirds_of_a_cell_against_the_cap_volumes():
    # slabs of A/3: each holds a cap of every sphere of a layer; the expected value is
    # the spherical-cap formula per layer, written out here on its own
    box = {"shape": "box", "lower": [0, 0, 0], "upper": [3 * A, 3 * A, 4 * A]}
    p = profile({"type": "solid_fraction_profile", "region": box, "bin_width": A / 3})
    out = p.compute(view(lattice(3, 3, 4), R))
    edges = np.arange(13) * A / 3
    layers = (np.arange(4) + 0.5) * A
    expect = [9 * sum(cap(R, lo - zc, hi - zc) for zc in layers) / (9 * A * A * (hi - lo))
              for lo, hi in zip(edges[:-1], edges[1:], strict=True)]
    np.testing.assert_allclose(out["solid_fraction"], expect, rtol=1e-12)
    # a third of a cell around a layer's mid-plane is fuller than pi/6, its ends emptier
    assert out["solid_fraction"][1] > SC > out["solid_fraction"][0]


def test_axial_profile_by_material_separates_alternating_layers():
    pos = lattice(3, 3, 4)
    layer = np.round(pos[:, 2] / A - 0.5).astype(int)
    box = {"shape": "box", "lower": [0, 0, 0], "upper": [3 * A, 3 * A, 4 * A]}
    p = profile({"type": "solid_fraction_profile", "region": box, "bin_width": A,
                 "per_material": True})
    out = p.compute(view(pos, R, material=layer % 2))
    by = out["solid_fraction_by_material"]
    expect = np.zeros((4, 2))
    expect[np.arange(4), np.arange(4) % 2] = SC
    np.testing.assert_allclose(by, expect, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(out["solid_fraction"], SC, rtol=1e-13)


def test_axial_profile_of_a_cylinder_holding_a_stack_on_its_axis():
    # one sphere per slab of one spacing: (4/3 pi R^3) / (pi Rc^2 A); a slab cut through
    # a sphere's middle halves it
    rc = 3.0 * R
    pos = np.column_stack([np.zeros(5), np.zeros(5), (np.arange(5) + 0.5) * A])
    cyl = {"shape": "cylinder", "center": [0, 0], "radius": rc, "z_min": 0.0,
           "z_max": 5 * A}
    p = profile({"type": "solid_fraction_profile", "region": cyl, "bin_width": A})
    phi = p.compute(view(pos, R))["solid_fraction"]
    np.testing.assert_allclose(phi, (4 / 3 * R**3) / (rc**2 * A), rtol=1e-13)
    half = profile({"type": "solid_fraction_profile", "region": dict(cyl, z_min=0.5 * A),
                    "bin_width": A})
    phi = half.compute(view(pos, R))["solid_fraction"]
    np.testing.assert_allclose(phi, (4 / 3 * R**3) / (rc**2 * A), rtol=1e-12)


# ----------------------------------------------------------------------------- radial


def shell_volume_oracle(radius: float, d: float, r_in: float, r_out: float,
                        z0: float, z1: float) -> float:
    """Volume of a sphere (radius, its centre at height 0 and distance d from the axis)
    inside the annulus r_in <= r <= r_out, z0 <= z <= z1, by nested quadrature: over
    height of the disc's area in the annulus, itself the integral over the radius r of
    r times the angle of the circle r inside the disc."""

    def angle(r: float, rho: float) -> float:
        if d == 0.0:
            return 2.0 * math.pi if r < rho else 0.0
        c = (r * r + d * d - rho * rho) / (2.0 * r * d)
        return 2.0 * math.acos(min(max(c, -1.0), 1.0))

    def area(z: float) -> float:
        rho = math.sqrt(max(radius * radius - z * z, 0.0))
        lo, hi = max(r_in, d - rho, 0.0), min(r_out, d + rho)
        if hi <= lo:
            return 0.0
        kinks = [x for x in (rho - d, d - rho) if lo < x < hi]
        return integrate.quad(lambda r: r * angle(r, rho), lo, hi, points=kinks or None,
                              epsabs=0.0, epsrel=1e-12, limit=200)[0]

    a, b = max(z0, -radius), min(z1, radius)
    if b <= a:
        return 0.0
    kinks = [math.sqrt(radius**2 - x**2) * s for x in (abs(d - r_in), d + r_in,
                                                       abs(d - r_out), d + r_out)
             if 0.0 < x < radius for s in (-1.0, 1.0)]
    kinks = sorted(k for k in kinks if a < k < b)
    return integrate.quad(area, a, b, points=kinks or None, epsabs=0.0, epsrel=1e-11,
                          limit=200)[0]


@pytest.mark.parametrize(("d", "r_in", "r_out", "z0", "z1"), [
    (0.0, 0.002, 0.004, -1.0, 1.0),          # centred: a shell cut by two cylinders
    (0.003, 0.001, 0.006, -1.0, 1.0),        # off axis, cut by both circles
    (0.012, 0.010, 0.014, -1.0, 1.0),        # far out, the annulus crossing it
    (0.006, 0.0, 0.004, -0.002, 0.004),      # a cylinder and a slab of it
    (0.004, 0.0045, 0.02, -1.0, 0.003),      # the inner circle inside the sphere
])
def test_sphere_annulus_shell_volume_against_a_numerical_oracle(d, r_in, r_out, z0, z1):
    # tolerance 1e-9 of the sphere's volume: the Gauss quadrature of the exact lens area
    # (~1e-13, see granflow_analyses.volumes) against scipy's adaptive quadrature
    sphere = 4.0 / 3.0 * math.pi * R**3
    expect = shell_volume_oracle(R, d, r_in, r_out, z0, z1)
    region = CylinderRegion(center=(0.0, 0.0), radius=r_out, inner_radius=r_in,
                            z_min=z0, z_max=z1)
    got = cylinder_bin_volumes(np.array([[d, 0.0, 0.0]]), np.array([R]), np.ones(1),
                               np.zeros(1, np.int64), 1, region,
                               r_edges=np.array([r_in, r_out]))[0, 0]
    assert got == pytest.approx(expect, abs=1e-9 * sphere)
    assert expect > 0.01 * sphere  # the cases do cut the sphere


def ring_column(rc: float, layers: int) -> np.ndarray:
    """Rings of 12 spheres touching the wall of a column of radius rc, ``layers`` high."""
    phi = np.arange(12) * 2 * np.pi / 12
    ring = np.column_stack([(rc - R) * np.cos(phi), (rc - R) * np.sin(phi), np.zeros(12)])
    return np.concatenate([ring + [0, 0, (k + 0.5) * A] for k in range(layers)])


def test_radial_profile_of_rings_at_the_wall():
    # every sphere lies in the outermost annulus (width one diameter): its solid
    # fraction is their volume over the annulus', the inner annuli are empty
    rc, layers = 0.03, 4
    pos = ring_column(rc, layers)
    cyl = {"shape": "cylinder", "center": [0, 0], "radius": rc, "z_min": 0.0,
           "z_max": layers * A}
    p = profile({"type": "solid_fraction_profile", "region": cyl, "direction": "radial",
                 "bin_width": A})
    phi = p.compute(view(pos, R))["solid_fraction"]
    assert len(phi) == 3  # 0.03 / 0.01
    shell = math.pi * (rc**2 - (rc - A) ** 2) * layers * A
    assert phi[0] == pytest.approx(len(pos) * 4 / 3 * math.pi * R**3 / shell, rel=1e-12)
    np.testing.assert_allclose(phi[1:], 0.0, atol=1e-15)
    decl = p.declare(view(pos, R))
    np.testing.assert_allclose(decl.static["wall_distance_lower"], [0, A, 2 * A], atol=1e-15)
    np.testing.assert_allclose(decl.static["r_upper"], [rc, rc - A, rc - 2 * A], atol=1e-15)


def test_radial_profile_in_thin_annuli_keeps_the_solid_volume():
    # annuli of a fifth of a diameter cut the spheres; summed over the annuli the solid
    # volume is every sphere's (all inside the cylinder), and each annulus' share is
    # the oracle's shell volume
    rc = 0.03
    pos = ring_column(rc, 2)
    cyl = {"shape": "cylinder", "center": [0, 0], "radius": rc, "z_min": 0.0,
           "z_max": 2 * A}
    p = profile({"type": "solid_fraction_profile", "region": cyl, "direction": "radial",
                 "bin_width": A / 5})
    phi = p.compute(view(pos, R))["solid_fraction"]
    solid = float((phi * p.bin_volume).sum())
    assert solid == pytest.approx(len(pos) * 4 / 3 * math.pi * R**3, rel=1e-12)
    expect = shell_volume_oracle(R, rc - R, rc - A / 5, rc, -1.0, 1.0) * len(pos)
    assert phi[0] * p.bin_volume[0] == pytest.approx(expect, rel=1e-9)


def test_radial_needs_a_cylinder_and_says_so(tmp_path):
    path = tmp_path / "analyses.yaml"
    path.write_text(yaml.safe_dump({"analyses": [
        {"type": "solid_fraction_profile", "direction": "radial", "bin_width": 0.001,
         "region": {"shape": "box", "lower": [0, 0, 0], "upper": [1, 1, 1]}}]}))
    with pytest.raises(StudyError, match="direction: radial needs a cylinder region"):
        load_analyses(path)
    path.write_text(yaml.safe_dump({"analyses": [
        {"type": "solid_fraction_profile", "bin_width": -0.001,
         "region": {"shape": "box", "lower": [0, 0, 0], "upper": [1, 1, 1]}}]}))
    with pytest.raises(StudyError, match="bin_width"):
        load_analyses(path)


# ----------------------------------------------------------------------------- occupancy


def occupancy(**extra) -> RadialOccupancy:
    cfg = {"type": "radial_occupancy", "bin_width": 0.002,
           "region": {"center": [0.01, 0.0], "radius": 0.01, "z_min": 0.0, "z_max": 0.02},
           **extra}
    return RadialOccupancy(RadialOccupancy.Config.model_validate(cfg))


def at_wall_distance(s: float, angle: float, z: float) -> list[float]:
    return [0.01 + (0.01 - s) * math.cos(angle), (0.01 - s) * math.sin(angle), z]


def test_radial_occupancy_counts_the_followed_particles_by_wall_distance():
    fines = [at_wall_distance(s, a, 0.01) for s, a in
             ((0.0005, 0.0), (0.001, 2.0), (0.0015, 4.0), (0.0031, 1.0), (0.0039, 3.0),
              (0.0099, 5.0))]
    outside = [at_wall_distance(0.0005, 0.0, 0.03)]          # above the column
    packed = [at_wall_distance(0.005, 1.0, 0.01)]             # not followed
    pos = fines + outside + packed
    mat = [1] * 7 + [0]
    a = occupancy(materials=["steel"])
    v = view(pos, 1e-4, material=mat)
    a.declare(v)
    out = a.compute(v)
    np.testing.assert_array_equal(out["count"], [3, 2, 0, 0, 1])
    assert out["particles"] == 6
    np.testing.assert_allclose(out["fraction"], np.array([3, 2, 0, 0, 1]) / 6)
    # over records the seed's occupancy is the ratio of the summed counts
    v2 = view([at_wall_distance(0.0041, 0.5, 0.015), at_wall_distance(0.0001, 0.5, 0.015)],
              1e-4, material=[1, 1])
    out2 = a.compute(v2)
    occ = (out["count"] + out2["count"]) / (out["particles"] + out2["particles"])
    np.testing.assert_allclose(occ, np.array([4, 2, 1, 0, 1]) / 8)


def test_radial_occupancy_of_an_empty_column_is_nan_and_materials_are_checked():
    a = occupancy()
    v = view([[1.0, 1.0, 1.0]], 1e-4)
    a.declare(v)
    out = a.compute(v)
    assert out["particles"] == 0 and np.isnan(out["fraction"]).all()
    with pytest.raises(StudyError, match="no material named 'fines'"):
        occupancy(materials=["fines"]).declare(v)


def test_bin_regions_are_the_shared_regions():
    # the profile takes the regions of granflow.geometry.regions by shape
    p = profile({"type": "solid_fraction_profile", "bin_width": 0.1,
                 "region": {"shape": "box", "lower": [0, 0, 0], "upper": [1, 1, 1]}})
    assert isinstance(p.config.region, BoxRegion)
