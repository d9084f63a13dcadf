"""Verification: a periodic face is not a wall.

A bed of equal spheres settled under gravity on a floor, in a box periodic in x and y,
must have the same solid fraction next to the periodic faces as anywhere else: the faces
are only where the coordinates wrap. The same bed between solid side walls shows the
wall effect every packed bed shows (porosity -> 1 at a flat wall, Benenati & Brosilow
1962, Mueller 1992): the spheres touching the wall leave the first quarter diameter
mostly empty (solid fraction ~0.25 against ~0.6 in the bulk). The side-wall bed is the
control: the flatness check that passes at the periodic faces must fail there.

Profile. Solid fraction in bins of 0.25 d of the distance from the faces x = 0 / x = L
(both sides, L - x counted like x) and the same for y, the two averaged, over the bed
interior z in [2 d, H - 2.5 d] (H: the height the bed would have at solid fraction 0.6;
the floor layering and the rough top are left out). A sphere counts when its centre lies
in that height window (an unbiased estimate inside a bed that is uniform in height over
the window) and contributes its exact volume between the bin's planes; in the periodic
box its images one period away count too, so a sphere straddling a face adds to the bins
on both sides of it. "Bulk" is the mean of the bins 1.5 d and further from the faces.

Tolerance. The check must not pass by being blind, nor fail by chance. The scatter a
bin shows in this bed is measured in the bed itself: the same profile is taken about 19
planes per direction spaced 0.5 d apart inside the periodic box (nothing is special
there: the box is translation invariant), and sigma_k is the rms deviation of bin k from
that profile's bulk (combined for the x and y profiles as independent estimates). A bin
near the face fails when it differs from the bulk by more than 4 sigma_k (0.03-0.05 in
the fast bed). Over 32 seeds of the fast bed sigma_k (0.009-0.010 on average) matched
the scatter of the face deviations from seed to seed (0.009-0.010), the largest face
deviation was 2.7 sigma_k and the mean deviation of every near bin was within 0.003 of
zero (+-0.002, one standard error): no bias at the face. The walls' first bin lies ~30
sigma_k below the bulk. The tolerance is also asserted to be below 0.08, a quarter of
the wall's deficit, so a noisy bed cannot make the check vacuous.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
import yaml

from granflow.engine.simulation import Simulation
from granflow.io.study import load_study

D = 0.01              # sphere diameter [m]
R = 0.5 * D
BIN = 0.25 * D        # bin width [m]
NEAR = 6              # bins 0..5: within 1.5 d of a face; bulk beyond
PACKED = 0.6          # solid fraction used only to place the height window
SIGMAS = 4.0          # tolerance: 4 sigma_k
MAX_TOLERANCE = 0.08  # the check must resolve a quarter of the wall's first-bin deficit


# ----------------------------------------------------------------------------- helpers

def slab_volume(centre: np.ndarray, radius: float, lo: float, hi: float) -> np.ndarray:
    """Exact volume of each sphere (centre coordinate along the slab normal) between the
    planes at ``lo`` < ``hi``: the integral of pi (r^2 - u^2) du over the part of
    [lo - c, hi - c] inside [-r, r]."""
    u1 = np.clip(lo - centre, -radius, radius)
    u2 = np.clip(hi - centre, -radius, radius)
    return math.pi * ((radius**2 * u2 - u2**3 / 3.0) - (radius**2 * u1 - u1**3 / 3.0))


def face_profile(centre: np.ndarray, length: float, periodic: bool,
                 origin: float = 0.0) -> np.ndarray:
    """Solid volume in bins of the distance from the faces at ``origin`` and
    ``origin + length`` (both sides summed), for sphere centres (coordinates along the
    face normal). Periodic: centres are taken modulo the period and the images one period
    either side count too (minimum image for a sphere straddling a face)."""
    c = np.asarray(centre, dtype=np.float64) - origin
    shifts = (0.0,)
    if periodic:
        c = np.mod(c, length)
        shifts = (-length, 0.0, length)
    n_bins = int(round(0.5 * length / BIN))
    out = np.zeros(n_bins)
    for k in range(n_bins):
        for s in shifts:
            out[k] += slab_volume(c + s, R, k * BIN, (k + 1) * BIN).sum()
            out[k] += slab_volume(c + s, R, length - (k + 1) * BIN, length - k * BIN).sum()
    return out


@dataclass
class Bed:
    position: np.ndarray
    length: float
    periodic: bool
    wall_seconds: float
    ke_per_particle: float  # final kinetic energy per particle / (m g d)

    @property
    def window(self) -> tuple[float, float]:
        n = len(self.position)
        height = n * math.pi / 6.0 * D**3 / (PACKED * self.length**2)
        return 2.0 * D, height - 2.5 * D

    def axis_profile(self, axis: int, origin: float = 0.0) -> np.ndarray:
        """Solid fraction by distance from the faces normal to ``axis``."""
        z1, z2 = self.window
        z = self.position[:, 2]
        inside = (z >= z1) & (z < z2)
        volume = face_profile(self.position[inside, axis], self.length, self.periodic,
                              origin)
        return volume / (2.0 * BIN * self.length * (z2 - z1))

    def profile(self) -> np.ndarray:
        return 0.5 * (self.axis_profile(0) + self.axis_profile(1))

    def null_sigma(self, planes: int) -> np.ndarray:
        """sigma_k of the near bins: the rms deviation from the bulk of the profile about
        ``planes - 1`` planes inside the periodic box (offsets length / planes apart),
        per direction, combined for the average of the x and y profiles."""
        assert self.periodic
        var = np.zeros(NEAR)
        for axis in (0, 1):
            devs = []
            for m in range(1, planes):
                p = self.axis_profile(axis, m * self.length / planes)
                devs.append(p[:NEAR] - p[NEAR:].mean())
            var += (np.asarray(devs) ** 2).mean(axis=0)
        return np.sqrt(var / 4.0)


def random_positions(n: int, length: float, height: float, periodic: bool,
                     rng: np.random.Generator) -> np.ndarray:
    """Random sequential addition of n spheres in [0, length]^2 x [0, height], clear of
    each other by 0.1 % of d (by minimum image across the periodic faces), and of the
    side walls when not periodic."""
    lo, hi = (0.0, length) if periodic else (R, length - R)
    out = np.empty((n, 3))
    k = 0
    while k < n:
        c = np.array([rng.uniform(lo, hi), rng.uniform(lo, hi), rng.uniform(R, height - R)])
        d = out[:k] - c
        if periodic:
            d[:, :2] -= length * np.round(d[:, :2] / length)
        if k and np.einsum("ij,ij->i", d, d).min() < (1.001 * D) ** 2:
            continue
        out[k] = c
        k += 1
    return out


def settle(directory, n: int, length_d: float, periodic: bool, seed: int,
           duration: float = 0.8) -> Bed:
    """n spheres dropped from a loose random fill (solid fraction 0.25) onto the floor,
    settled for ``duration``. Soft spheres (E = 5 MPa: the largest overlap under the bed's
    weight is ~1 % of d) and dt = 15 % of the Rayleigh time keep it to seconds. (At 20 %
    the bed does not come to rest: its kinetic energy stays at ~1e-4 m g d per particle,
    ~1e-3 in the 8000-sphere bed, half of it rotational; at 15 % it decays to 1e-5 and
    below.)"""
    length = length_d * D
    rng = np.random.default_rng(seed)
    fill_height = n * math.pi / 6.0 * D**3 / (0.25 * length**2)
    pos = random_positions(n, length, fill_height, periodic, rng)
    walls = [{"type": "plane", "name": "floor", "material": "glass", "point": [0.0, 0.0, 0.0],
              "normal": [0.0, 0.0, 1.0]}]
    if not periodic:
        for name, point, normal in [("x_lo", [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
                                    ("x_hi", [length, 0.0, 0.0], [-1.0, 0.0, 0.0]),
                                    ("y_lo", [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
                                    ("y_hi", [0.0, length, 0.0], [0.0, -1.0, 0.0])]:
            walls.append({"type": "plane", "name": name, "material": "glass",
                          "point": point, "normal": normal})
    data = {
        "name": f"settled-bed-{'periodic' if periodic else 'walls'}",
        "seed": seed,
        "materials": {"glass": {"density": 2500.0, "youngs_modulus": 5.0e6,
                                "poissons_ratio": 0.25}},
        "interactions": [{"materials": ["glass", "glass"], "restitution": 0.3,
                          "friction": 0.5}],
        "contact": {"type": "hertz_mindlin"},
        "particles": [{"type": "explicit", "material": "glass", "radius": R,
                       "positions": pos.tolist()}],
        "walls": walls,
        "gravity": [0.0, 0.0, -9.81],
        "run": {"dt_rayleigh_fraction": 0.15, "duration": duration},
    }
    if periodic:
        data["periodic"] = {"x": [0.0, length], "y": [0.0, length]}
    path = directory / f"{data['name']}-{n}-{seed}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    sim = Simulation.from_study(load_study(path))
    summary = sim.run()
    st = sim.state
    assert st.n == n
    m = float(st.mass[0])
    ke = sum(sim.kinetic_energy) / n / (m * 9.81 * D)
    return Bed(st.position[:n].copy(), length, periodic, summary["wall_seconds"], ke)


def violations(profile: np.ndarray, tolerance: np.ndarray) -> list[int]:
    """Bins within 1.5 d of the faces whose solid fraction differs from the bulk by more
    than their tolerance."""
    bulk = profile[NEAR:].mean()
    return [k for k in range(NEAR) if abs(profile[k] - bulk) > tolerance[k]]


def describe(profile: np.ndarray) -> str:
    return " ".join(f"{v:.3f}" for v in profile[:NEAR]) + f" | bulk {profile[NEAR:].mean():.3f}"


# ----------------------------------------------------------------------------- the beds

@pytest.fixture(scope="module")
def fast_beds(tmp_path_factory):
    """1500 spheres in a 10 d x 10 d box (bed ~13 d deep), periodic and walled: a few
    seconds each on two cores."""
    directory = tmp_path_factory.mktemp("periodic_bed")
    return (settle(directory, 1500, 10, True, seed=3),
            settle(directory, 1500, 10, False, seed=3))


def test_slab_volume_is_exact():
    v = 4.0 / 3.0 * math.pi * R**3
    c = np.array([0.3 * R])
    assert slab_volume(c, R, -1.0, 1.0)[0] == pytest.approx(v, rel=1e-14)
    assert slab_volume(c, R, 0.3 * R, 1.0)[0] == pytest.approx(0.5 * v, rel=1e-14)
    h = 0.4 * R  # a cap of height h: pi h^2 (3 r - h) / 3
    assert slab_volume(c, R, 1.3 * R - h, 5 * R)[0] == pytest.approx(
        math.pi * h**2 * (3 * R - h) / 3.0, rel=1e-12)
    assert slab_volume(c, R, 2 * R, 3 * R)[0] == 0.0
    # a sphere straddling the periodic face counts on both sides; the bins of a periodic
    # box hold every sphere's whole volume exactly once
    rng = np.random.default_rng(0)
    length = 10 * D
    centres = np.concatenate([[0.2 * R, length - 0.7 * R], rng.uniform(0, length, 50)])
    prof = face_profile(centres, length, periodic=True)
    assert prof.sum() == pytest.approx(len(centres) * v, rel=1e-12)
    one = face_profile(np.array([0.2 * R]), length, periodic=True)
    assert one[0] == pytest.approx(slab_volume(np.array([0.2 * R]), R, -BIN, BIN)[0])
    assert one[0] > 0.5 * v  # the part beyond x = 0 is in the same (distance) bin


def test_periodic_faces_show_no_wall_effect(fast_beds):
    periodic, _ = fast_beds
    assert periodic.ke_per_particle < 1e-3, "the bed has not settled"
    prof = periodic.profile()
    tol = SIGMAS * periodic.null_sigma(planes=20)
    assert tol.max() < MAX_TOLERANCE, f"the bed is too noisy to test: tolerance {tol}"
    bad = violations(prof, tol)
    assert not bad, (f"solid fraction near the periodic faces {describe(prof)}; "
                     f"bins {bad} off the bulk by more than {np.round(tol, 3)}")
    # the bulk is that of a random packing of frictional spheres
    assert 0.57 < prof[NEAR:].mean() < 0.64


def test_side_walls_show_the_wall_effect(fast_beds):
    """The control: the same bed between solid walls fails the same check, at the
    first bin, by far."""
    periodic, walled = fast_beds
    assert walled.ke_per_particle < 1e-3, "the bed has not settled"
    prof = walled.profile()
    tol = SIGMAS * periodic.null_sigma(planes=20)
    bulk = prof[NEAR:].mean()
    assert 0 in violations(prof, tol), f"no wall effect found: {describe(prof)}"
    # the first quarter diameter at a flat wall: ~0.25 (a random monolayer of touching
    # spheres puts 16 % of each sphere there; a hexagonal one would give 0.38)
    assert prof[0] < bulk - 0.2, describe(prof)
    assert prof[:2].mean() < bulk - 0.1, describe(prof)  # the first half diameter


@pytest.mark.validation
def test_large_periodic_bed_shows_no_wall_effect(tmp_path):
    """A 20 d x 20 d box, 8000 spheres (bed ~17 d deep): sigma_k halves, so the check
    resolves a change of ~0.02 in a 0.25 d bin; ~100 s on two cores."""
    periodic = settle(tmp_path, 8000, 20, True, seed=11, duration=1.2)
    walled = settle(tmp_path, 8000, 20, False, seed=11, duration=1.2)
    assert periodic.ke_per_particle < 1e-3 and walled.ke_per_particle < 1e-3
    tol = SIGMAS * periodic.null_sigma(planes=40)
    assert tol.max() < 0.04, tol
    prof = periodic.profile()
    assert not violations(prof, tol), f"{describe(prof)}; tolerance {np.round(tol, 3)}"
    wall = walled.profile()
    assert 0 in violations(wall, tol) and wall[0] < wall[NEAR:].mean() - 0.2, describe(wall)
