"""The voxel phase map: its numba kernel against a plain quadrature of sphere-box
volumes, a simple cubic lattice of known solid fraction in every voxel, the phase of
each voxel, and its written layout."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError
from scipy import integrate

from granflow.interfaces import ParticleView
from granflow_analyses.voxels import VOID, VoxelPhaseMap, phases, voxel_volumes

R = 0.005           # sphere radius [m]
A = 2.0 * R         # simple cubic lattice spacing: touching spheres [m]
SC = math.pi / 6.0  # solid fraction of a simple cubic lattice of touching spheres


def view(position, radius, material) -> ParticleView:
    n = len(position)
    material = np.asarray(material, dtype=np.int32)
    density = np.array([2500.0, 7800.0])
    radius = np.full(n, radius)
    return ParticleView(time=0.0, step=0, ids=np.arange(n), position=position,
                        velocity=np.zeros((n, 3)), angular_velocity=np.zeros((n, 3)),
                        radius=radius, mass=density[material] * 4 / 3 * np.pi * radius**3,
                        material=material, material_names=("glass", "steel"),
                        density=density)


def lattice(nx: int, ny: int, nz: int) -> np.ndarray:
    """Centres of a simple cubic lattice of spacing A filling [0, n A] per axis."""
    g = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"),
                 axis=-1).reshape(-1, 3)
    return (g + 0.5) * A


def sphere_box_volume_oracle(c: np.ndarray, r: float, lo: np.ndarray,
                             hi: np.ndarray) -> float:
    """Volume of the ball (c, r) inside the box [lo, hi] by nested quadrature: over z of
    the disc's area in the rectangle, the integral over x of its chord clipped to y."""

    def area(z: float) -> float:
        rho2 = r * r - (z - c[2]) ** 2
        if rho2 <= 0.0:
            return 0.0
        rho = math.sqrt(rho2)
        x0, x1 = max(lo[0], c[0] - rho), min(hi[0], c[0] + rho)
        if x1 <= x0:
            return 0.0

        def chord(x: float) -> float:
            h = math.sqrt(max(rho2 - (x - c[0]) ** 2, 0.0))
            return max(0.0, min(hi[1], c[1] + h) - max(lo[1], c[1] - h))

        kinks = [c[0] + s * math.sqrt(max(rho2 - (y - c[1]) ** 2, 0.0))
                 for y in (lo[1], hi[1]) if abs(y - c[1]) < rho for s in (-1, 1)]
        kinks = sorted(k for k in kinks if x0 < k < x1)
        return integrate.quad(chord, x0, x1, points=kinks or None, epsabs=0.0,
                              epsrel=1e-12, limit=200)[0]

    a, b = max(lo[2], c[2] - r), min(hi[2], c[2] + r)
    if b <= a:
        return 0.0
    # heights where the disc reaches a side or a corner of the rectangle
    kinks = []
    for d in (c[0] - lo[0], hi[0] - c[0], c[1] - lo[1], hi[1] - c[1],
              *(math.hypot(c[0] - x, c[1] - y) for x in (lo[0], hi[0])
                for y in (lo[1], hi[1]))):
        if abs(d) < r:
            kinks += [c[2] - math.sqrt(r * r - d * d), c[2] + math.sqrt(r * r - d * d)]
    kinks = sorted(k for k in kinks if a < k < b)
    return integrate.quad(area, a, b, points=kinks or None, epsabs=0.0, epsrel=1e-10,
                          limit=200)[0]


def test_voxel_kernel_against_a_plain_quadrature():
    # spheres of two materials cut by voxel faces and edges and by the grid's own
    # boundary; every voxel and material against the nested quadrature, to 1e-9 of a
    # sphere's volume (the kernel's quadrature is ~1e-13, scipy's adaptive one ~1e-10)
    rng = np.random.default_rng(4)
    lower, upper = np.array([0.0, 0.0, 0.0]), np.array([0.03, 0.02, 0.02])
    divisions = (3, 2, 2)
    pos = rng.uniform(-0.003, [0.033, 0.023, 0.023], size=(6, 3))
    pos[0] = [0.01, 0.01, 0.01]          # centred on a voxel corner
    rad = rng.uniform(0.003, 0.008, size=6)
    mat = np.array([0, 1, 0, 1, 1, 0])
    got = voxel_volumes(pos, rad, np.ones(6), mat, 2, lower, upper, divisions)
    size = (upper - lower) / divisions
    expect = np.zeros_like(got)
    for idx in np.ndindex(*divisions):
        lo = lower + np.array(idx) * size
        for i in range(6):
            expect[idx + (mat[i],)] += sphere_box_volume_oracle(pos[i], rad[i], lo, lo + size)
    scale = 4.0 / 3.0 * math.pi * rad.max() ** 3
    np.testing.assert_allclose(got, expect, rtol=0.0, atol=1e-9 * scale)
    assert (expect > 0).sum() > 12   # the spheres spread over most voxels and materials


def test_every_half_cell_voxel_of_a_simple_cubic_lattice_is_pi_over_6():
    # a voxel of half the lattice spacing holds one eighth of one sphere: pi/6; the
    # layers' materials alternate, and with a threshold below pi/6 each voxel is solid
    # of its layer's material, above it void
    pos = lattice(2, 2, 3)
    layer = np.round(pos[:, 2] / A - 0.5).astype(int)
    cfg = {"type": "voxel_phase_map", "divisions": [4, 4, 6],
           "region": {"lower": [0, 0, 0], "upper": [2 * A, 2 * A, 3 * A]}}
    vmap = VoxelPhaseMap(VoxelPhaseMap.Config.model_validate(cfg))
    v = view(pos, R, material=layer % 2)
    out = vmap.compute(v)
    np.testing.assert_allclose(out["solid_fraction"], SC, rtol=1e-12)
    voxel_layer = np.arange(6) // 2
    np.testing.assert_array_equal(out["phase"], np.broadcast_to(voxel_layer % 2, (4, 4, 6)))
    by = out["solid_fraction_by_material"]
    np.testing.assert_allclose(by.sum(axis=-1), out["solid_fraction"], rtol=1e-14)
    strict = VoxelPhaseMap(VoxelPhaseMap.Config.model_validate(
        dict(cfg, solid_threshold=0.6)))
    assert (strict.compute(v)["phase"] == VOID).all()
    decl = vmap.declare(v)
    np.testing.assert_allclose(decl.static["z_center"], (np.arange(6) + 0.5) * A / 2)
    assert [d.size for d in decl.dimensions] == [4, 4, 6, 2]


def test_phase_takes_the_material_with_most_solid():
    by = np.array([[0.2, 0.3], [0.1, 0.05], [0.0, 0.0], [0.4, 0.4]])
    np.testing.assert_array_equal(phases(by, 0.5), [1, VOID, VOID, 0])


def test_bad_divisions_are_refused_naming_the_axis():
    base = {"type": "voxel_phase_map",
            "region": {"lower": [0, 0, 0], "upper": [1, 1, 1]}}
    with pytest.raises(ValidationError, match="divisions along y is 0"):
        VoxelPhaseMap.Config.model_validate(dict(base, divisions=[2, 0, 2]))
    with pytest.raises(ValidationError, match="at most 10000000"):
        VoxelPhaseMap.Config.model_validate(dict(base, divisions=[1000, 1000, 11]))
    with pytest.raises(ValidationError, match="solid_threshold"):
        VoxelPhaseMap.Config.model_validate(dict(base, divisions=[2, 2, 2],
                                                 solid_threshold=1.5))
