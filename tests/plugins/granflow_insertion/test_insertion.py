"""Tests of the built-in insertion plugins (granflow_insertion).

Deterministic: every generator is seeded. Tolerances are stated where numbers are
compared; statistical bounds give the sample size and the bound in standard errors.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
import pytest
from pydantic import ValidationError
from scipy.spatial import cKDTree
from scipy.stats import truncnorm

import granflow_insertion
from granflow.engine.materials import MaterialTable
from granflow.geometry.regions import BoxRegion, CylinderRegion
from granflow.interfaces import InsertionContext, ParticleBatch, PluginConfig, Wall
from granflow.plugin.distributions import DiscreteSize, NormalSize, UniformSize
from granflow.plugin.registry import Registry
from granflow_insertion import (
    CsvInsertion,
    ExplicitInsertion,
    LatticeInsertion,
    RandomFillInsertion,
)
from granflow_insertion.common import InsertionFileError
from granflow_insertion.lattice import closest_jittered

# --------------------------------------------------------------------------- helpers


def materials() -> MaterialTable:
    n = 2
    return MaterialTable(names=("glass", "steel"), density=np.array([2500.0, 7800.0]),
                         youngs_modulus=np.full(n, 5e6), poissons_ratio=np.full(n, 0.25),
                         restitution=np.full((n, n), 0.5), friction=np.full((n, n), 0.5),
                         rolling_friction=np.zeros((n, n)))


def empty() -> ParticleBatch:
    return ParticleBatch(np.zeros((0, 3)), np.zeros(0), np.zeros(0))


def context(seed: int = 1, walls: list[Wall] | None = None,
            existing: ParticleBatch | None = None, study_dir: Path = Path(".")
            ) -> InsertionContext:
    return InsertionContext(materials(), walls or [], existing or empty(),
                            np.random.default_rng(seed), study_dir, "particles[0]")


class FakePlane(Wall):
    """A plane through ``point``; particles belong on the side ``normal`` points to."""

    class Config(PluginConfig):
        type: Literal["fake_plane"] = "fake_plane"
        name: str = "plane"
        material: str = "steel"
        point: tuple[float, float, float]
        normal: tuple[float, float, float]

    def __init__(self, point, normal) -> None:
        super().__init__(self.Config(point=point, normal=normal), Path("."))
        n = np.asarray(normal, dtype=np.float64)
        self.n, self.p = n / np.linalg.norm(n), np.asarray(point, dtype=np.float64)

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        return (points - self.p) @ self.n

    def detect(self, n, pos, radius, contacts) -> int:
        raise AssertionError("insertion never asks a wall for contacts")

    def move(self, displacement, rotation=None, origin=None) -> None:
        raise AssertionError("insertion never moves a wall")


class NoDistanceWall(FakePlane):
    """A wall that cannot tell distances: fills must skip it, not fail."""

    def signed_distance(self, points: np.ndarray) -> None:
        return None


def max_overlap(batch: ParticleBatch) -> float:
    """Largest r_i + r_j - |x_i - x_j| over all pairs (negative: nothing touches)."""
    pairs = cKDTree(batch.position).query_pairs(2.0 * batch.radius.max(), output_type="ndarray")
    if len(pairs) == 0:
        return -np.inf
    d = np.linalg.norm(batch.position[pairs[:, 0]] - batch.position[pairs[:, 1]], axis=1)
    return float(np.max(batch.radius[pairs[:, 0]] + batch.radius[pairs[:, 1]] - d))


def explicit(**kw) -> ExplicitInsertion:
    return ExplicitInsertion(ExplicitInsertion.Config(material="glass", **kw))


def fill(**kw) -> RandomFillInsertion:
    return RandomFillInsertion(RandomFillInsertion.Config(material="glass", **kw))


def lattice(**kw) -> LatticeInsertion:
    return LatticeInsertion(LatticeInsertion.Config(material="glass", **kw))


BOX = {"shape": "box", "lower": [0.0, 0.0, 0.0], "upper": [0.04, 0.04, 0.04]}
D4 = {"kind": "constant", "diameter": 0.004}


# --------------------------------------------------------------------------- registration


def test_registers_four_insertions():
    registry = Registry()
    granflow_insertion.granflow_register(registry=registry)
    assert set(registry.plugins["insertion"]) == {"explicit", "csv", "lattice", "random_fill"}


def test_extra_keys_refused():
    with pytest.raises(ValidationError, match="spacing"):
        ExplicitInsertion.Config(material="glass", radius=0.001, positions=[[0, 0, 0]],
                                 spacing=0.1)


def test_unknown_material_names_field_value_and_valid_names():
    ins = explicit(radius=0.001, positions=[[0, 0, 0]])
    ins.config.material = "sand"
    with pytest.raises(ValueError, match=r"particles\[0\]\.material: unknown material 'sand'; "
                                         r"valid: glass, steel"):
        ins.generate(context())


# --------------------------------------------------------------------------- explicit


def test_explicit_reproduces_input():
    positions = [[0.0, 0.0, 0.01], [0.01, 0.0, 0.01], [0.0, 0.01, 0.02]]
    batch = explicit(radii=[0.001, 0.002, 0.003], positions=positions,
                     velocities=[0.0, 0.0, -1.0],
                     angular_velocities=[[1, 0, 0], [0, 2, 0], [0, 0, 3]],
                     ).generate(context())
    assert len(batch) == 3
    # exact: the numbers are copied, not computed
    np.testing.assert_array_equal(batch.position, positions)
    np.testing.assert_array_equal(batch.radius, [0.001, 0.002, 0.003])
    np.testing.assert_array_equal(batch.velocity, [[0, 0, -1]] * 3)  # one triple for all
    np.testing.assert_array_equal(batch.angular_velocity, np.diag([1.0, 2.0, 3.0]))
    np.testing.assert_array_equal(batch.material, [0, 0, 0])

    steel = ExplicitInsertion(ExplicitInsertion.Config(material="steel", radius=0.001,
                                                       positions=[[0, 0, 0]]))
    batch = steel.generate(context())
    assert batch.material.tolist() == [1] and batch.radius.tolist() == [0.001]


@pytest.mark.parametrize(("kw", "message", "loc"), [
    ({"radius": -0.01, "positions": [[0, 0, 0]]}, "-0.01 is not > 0", ("radius",)),
    ({"radii": [0.01, 0.0], "positions": [[0, 0, 0]] * 2}, "0.0 is not > 0", ("radii", 1)),
    ({"radius": 0.01, "radii": [0.01], "positions": [[0, 0, 0]]},
     "exactly one of radius", ()),
    ({"positions": [[0, 0, 0]]}, "exactly one of radius", ()),
    ({"radii": [0.01], "positions": [[0, 0, 0], [1, 1, 1]]},
     "radii has 1 entries but positions has 2", ()),
    ({"radius": 0.01, "positions": [[0, 0, 0], [1, 1, 1]], "velocities": [[0, 0, 0]] * 3},
     "velocities has 3 entries but positions has 2", ()),
    ({"radius": 0.01, "positions": [[0, 0, float("nan")]]}, "nan is not a finite number",
     ("positions", 0, 2)),
])
def test_explicit_validation(kw, message, loc):
    with pytest.raises(ValidationError) as info:
        ExplicitInsertion.Config(material="glass", **kw)
    errors = info.value.errors()
    assert any(message in e["msg"] and e["loc"] == loc for e in errors), errors


def test_explicit_overlap_names_pair_and_overlap():
    ins = explicit(radius=0.001, positions=[[0, 0, 0], [0.1, 0, 0], [0.1015, 0, 0]])
    with pytest.raises(ValueError, match=r"positions\[1\] .* overlaps positions\[2\] .* by "
                                         r"0\.0005 m"):
        ins.generate(context())


def test_explicit_touching_is_allowed():
    # centres exactly 2 r apart: touching within rounding is not an overlap
    batch = explicit(radius=0.001, positions=[[0, 0, 0], [0.002, 0, 0]]).generate(context())
    assert len(batch) == 2


def test_explicit_overlap_with_existing():
    existing = ParticleBatch(np.array([[0.0, 0.0, 0.0]]), np.array([0.002]), np.array([0]))
    ins = explicit(radius=0.001, positions=[[0.1, 0, 0], [0.0025, 0, 0]])
    with pytest.raises(ValueError, match=r"positions\[1\] .* overlaps already inserted "
                                         r"particle 0 .* by 0\.0005 m"):
        ins.generate(context(existing=existing))


# --------------------------------------------------------------------------- csv

# the first lines of ../shared/peers/box_settle.csv (P1), copied
P1_LINES = """x,y,z,d
0.0045582,0.0045850,0.0025892,0.0040000
0.0046929,0.0046073,0.0067698,0.0040000
0.0046695,0.0045460,0.0111918,0.0040000
0.0047725,0.0045645,0.0155947,0.0040000
"""


def test_csv_reads_p1_style_diameters(tmp_path):
    (tmp_path / "p1.csv").write_text(P1_LINES)
    batch = CsvInsertion(CsvInsertion.Config(material="glass", path="p1.csv")).generate(
        context(study_dir=tmp_path))
    expected = np.loadtxt(P1_LINES.splitlines()[1:], delimiter=",")
    assert len(batch) == 4
    np.testing.assert_array_equal(batch.position, expected[:, :3])
    np.testing.assert_array_equal(batch.radius, expected[:, 3] / 2.0)  # d -> radius, exact
    np.testing.assert_array_equal(batch.velocity, np.zeros((4, 3)))


def test_csv_reads_radius_and_velocity_columns(tmp_path):
    sub = tmp_path / "data"
    sub.mkdir()
    (sub / "p.csv").write_text("# made by hand\nid, X, y, z, radius, vx, vy, vz\n"
                               "7, 0.0, 0.0, 0.0, 0.001, 0.1, 0.2, 0.3\n"
                               "8, 0.01, 0.0, 0.0, 0.002, 0.0, 0.0, -1.0\n")
    batch = CsvInsertion(CsvInsertion.Config(material="steel", path="data/p.csv")).generate(
        context(study_dir=tmp_path))
    np.testing.assert_array_equal(batch.position, [[0, 0, 0], [0.01, 0, 0]])
    np.testing.assert_array_equal(batch.radius, [0.001, 0.002])
    np.testing.assert_array_equal(batch.velocity, [[0.1, 0.2, 0.3], [0, 0, -1]])
    np.testing.assert_array_equal(batch.material, [1, 1])


def test_csv_missing_file_names_resolved_path(tmp_path):
    ins = CsvInsertion(CsvInsertion.Config(material="glass", path="nope/p1.csv"))
    with pytest.raises(InsertionFileError) as info:
        ins.generate(context(study_dir=tmp_path))
    assert isinstance(info.value, ValueError) and isinstance(info.value, FileNotFoundError)
    assert str((tmp_path / "nope" / "p1.csv").resolve()) in str(info.value)
    assert "particles[0].path" in str(info.value)


@pytest.mark.parametrize(("text", "message"), [
    ("x,y,d\n0,0,0.001\n", "lacks column(s) z; its header names x, y, d"),
    ("x,y,z\n0,0,0\n", "lacks column(s) radius or d"),
    ("x,y,z,d,radius\n0,0,0,0.002,0.001\n", "give one of radius or d"),
    ("x,y,z,d,vx\n0,0,0,0.002,1\n", "not all of vx, vy, vz"),
    ("x,y,z,d\n", "no data rows"),
    ("x,y,z,d\n0,0,0,0.002\n1,1,1,-0.002\n", "data row 2 has a radius that is not > 0"),
    ("x,y,z,d\n0,0,0\n", "has 3 values per row but its header names 4 columns"),
    ("x,y,z,d\n0,0,a,0.002\n", "is not a numeric CSV after its header line"),
    ("x,y,z,d\n0,0,0,0.002\n0.001,0,0,0.002\n", "p.csv data row 1 .* overlaps p.csv data row 2"),
])
def test_csv_errors(tmp_path, text, message):
    (tmp_path / "p.csv").write_text(text)
    ins = CsvInsertion(CsvInsertion.Config(material="glass", path="p.csv"))
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        ins.generate(context(study_dir=tmp_path))


# --------------------------------------------------------------------------- lattice


def test_lattice_simple_cubic_count_and_spacing():
    # 0.04 box, r = 2 mm, spacing 4.04 mm: centres span 0.036 -> 9 sites per axis
    batch = lattice(region=BOX, size=D4).generate(context())
    assert len(batch) == 9**3
    tree = cKDTree(batch.position)
    d, _ = tree.query(batch.position, k=2)
    # every nearest neighbour exactly one spacing away (rounding: 1e-12 relative)
    np.testing.assert_allclose(d[:, 1], 2 * 0.002 * 1.01, rtol=1e-12)
    assert BoxRegion(**BOX).contains_sphere(batch.position, batch.radius).all()
    # centred horizontally: equal margins on both sides (1e-12 m)
    lo, hi = batch.position.min(axis=0), batch.position.max(axis=0)
    np.testing.assert_allclose(lo[:2], 0.04 - hi[:2], atol=1e-12)
    assert lo[2] == pytest.approx(0.002, abs=1e-12)  # bottom layer on the floor


def test_lattice_count_fills_from_the_bottom():
    batch = lattice(region=BOX, size=D4, spacing=0.005, count=20).generate(context())
    assert len(batch) == 20
    # 8 x 8 sites per layer at 5 mm: the first 20 are the bottom layer's first rows
    assert np.all(batch.position[:, 2] == pytest.approx(0.002, abs=1e-12))
    with pytest.raises(ValueError, match=r"count: 1000 particles asked for but the region "
                                         r"holds only 512 simple_cubic sites"):
        lattice(region=BOX, size=D4, spacing=0.005, count=1000).generate(context())


def test_lattice_hcp_neighbours():
    batch = lattice(region=BOX, size=D4, packing="hcp").generate(context())
    spacing = 2 * 0.002 * 1.01
    tree = cKDTree(batch.position)
    d, _ = tree.query(batch.position, k=2)
    np.testing.assert_allclose(d[:, 1], spacing, rtol=1e-12)
    # interior sites have the 12 neighbours of close packing at one spacing (1e-9 relative)
    counts = np.array([len(n) - 1 for n in tree.query_ball_point(batch.position,
                                                                 spacing * (1 + 1e-9))])
    assert counts.max() == 12
    # denser than simple cubic at the same spacing
    assert len(batch) > 9**3


def test_lattice_cylinder_and_walls():
    region = {"shape": "cylinder", "center": [0.01, -0.01], "radius": 0.02, "z_min": 0.0,
              "z_max": 0.03}
    wall = FakePlane(point=[0.0, 0.0, 0.0], normal=[1.0, 0.0, 0.0])  # keeps x >= 0
    batch = lattice(region=region, size=D4, jitter=0.0002).generate(context(walls=[wall]))
    assert len(batch) > 0
    assert CylinderRegion(**region).contains_sphere(batch.position, batch.radius).all()
    assert np.all(batch.position[:, 0] >= batch.radius)
    assert max_overlap(batch) <= 0.0


def test_lattice_jitter_deterministic_and_bounded():
    kw = {"region": BOX, "size": D4, "spacing": 0.00432, "jitter": 0.00015}
    plain = lattice(region=BOX, size=D4, spacing=0.00432, jitter=0.0).sites(context())
    a = lattice(**kw).generate(context(seed=3))
    b = lattice(**kw).generate(context(seed=3))
    c = lattice(**kw).generate(context(seed=4))
    np.testing.assert_array_equal(a.position, b.position)
    assert not np.array_equal(a.position, c.position)
    # the jitter margin keeps fewer sites than a plain lattice; compare the same sites
    sites = lattice(**kw).sites(context())
    assert len(sites) == len(a) <= len(plain)
    assert np.abs(a.position - sites).max() <= 0.00015
    assert max_overlap(a) <= 0.0
    assert BoxRegion(**BOX).contains_sphere(a.position, a.radius).all()


def test_lattice_spacing_must_fit_radius_and_jitter():
    with pytest.raises(ValidationError, match=r"spacing 0.0039 with jitter 0 .* use spacing "
                                              r">= 0.004"):
        LatticeInsertion.Config(material="glass", region=BOX, size=D4, spacing=0.0039)
    # touching spheres are allowed, in either packing
    for packing in ("simple_cubic", "hcp"):
        LatticeInsertion.Config(material="glass", region=BOX, size=D4, spacing=0.004,
                                packing=packing)
    # the P1 lattice: 4.32 mm spacing, +-0.15 mm jitter, d = 4 mm fits (4.02 mm apart)
    LatticeInsertion.Config(material="glass", region=BOX, size=D4, spacing=0.00432,
                            jitter=0.00015)
    assert closest_jittered("simple_cubic", 0.00432, 0.00015) == pytest.approx(0.00402,
                                                                               rel=1e-12)
    with pytest.raises(ValidationError, match="spacing 0.00432 with jitter 0.0002 "):
        LatticeInsertion.Config(material="glass", region=BOX, size=D4, spacing=0.00432,
                                jitter=0.0002)


def test_lattice_avoids_existing_particles():
    existing = ParticleBatch(np.array([[0.02, 0.02, 0.002]]), np.array([0.005]), np.array([0]))
    batch = lattice(region=BOX, size=D4).generate(context(existing=existing))
    assert len(batch) < 9**3
    d = np.linalg.norm(batch.position - existing.position[0], axis=1)
    assert np.all(d >= batch.radius + 0.005)


# --------------------------------------------------------------------------- random fill


def test_random_fill_count_no_overlap_inside_region_and_walls():
    region = {"shape": "box", "lower": [0.0, 0.0, 0.0], "upper": [0.05, 0.05, 0.1]}
    # a tilted plane cutting through the box, and one wall that cannot tell distances
    wall = FakePlane(point=[0.0, 0.0, 0.02], normal=[-0.3, 0.0, 1.0])
    size = {"kind": "uniform", "of": "diameter", "min": 0.002, "max": 0.004}
    ctx = context(seed=11, walls=[wall, NoDistanceWall(point=[0, 0, 0], normal=[0, 0, 1])])
    batch = fill(region=region, size=size, count=3000, velocity=[0, 0, -1]).generate(ctx)
    assert len(batch) == 3000
    assert max_overlap(batch) <= 0.0  # touching allowed, overlap not
    assert BoxRegion(**region).contains_sphere(batch.position, batch.radius).all()
    assert np.all(wall.signed_distance(batch.position) >= batch.radius)
    assert np.all(batch.radius >= 0.001) and np.all(batch.radius <= 0.002)
    np.testing.assert_array_equal(batch.velocity, np.tile([0.0, 0.0, -1.0], (3000, 1)))


def test_random_fill_seeds():
    kw = {"region": BOX, "size": D4, "count": 200}
    a = fill(**kw).generate(context(seed=5))
    b = fill(**kw).generate(context(seed=5))
    c = fill(**kw).generate(context(seed=6))
    np.testing.assert_array_equal(a.position, b.position)
    np.testing.assert_array_equal(a.radius, b.radius)
    assert not np.array_equal(a.position, c.position)


def test_random_fill_cylinder_and_existing():
    region = {"shape": "cylinder", "center": [0.0, 0.0], "radius": 0.02, "z_min": 0.0,
              "z_max": 0.04}
    existing = lattice(region=region, size=D4, count=30).generate(context())
    size = {"kind": "normal", "of": "radius", "mean": 0.0015, "std": 0.0003}
    batch = fill(region=region, size=size, count=1000).generate(context(existing=existing))
    assert CylinderRegion(**region).contains_sphere(batch.position, batch.radius).all()
    both = ParticleBatch(np.vstack([existing.position, batch.position]),
                         np.concatenate([existing.radius, batch.radius]), np.zeros(1030))
    assert max_overlap(both) <= 0.0


@pytest.mark.parametrize("target", [0.05, 0.25])
def test_random_fill_solid_fraction(target):
    size = {"kind": "discrete", "of": "diameter", "values": [0.002, 0.003],
            "number_fractions": [0.5, 0.5]}
    batch = fill(region=BOX, size=size, solid_fraction=target).generate(context())
    fraction = np.sum(4.0 / 3.0 * np.pi * batch.radius**3) / 0.04**3
    assert fraction == pytest.approx(target, rel=0.02)  # brief: within 2 %
    assert max_overlap(batch) <= 0.0


def test_random_fill_jams_with_a_helpful_error():
    small = {"shape": "box", "lower": [0, 0, 0], "upper": [0.02, 0.02, 0.02]}
    with pytest.raises(ValueError, match=r"placed only \d+ of \d+ particles .* after 100 "
                                         r"attempts .* jams near solid fraction 0.38.*taller"):
        fill(region=small, size=D4, solid_fraction=0.5, max_attempts=100).generate(context())


def test_random_fill_hopeless_targets_fail_at_once():
    with pytest.raises(ValueError, match=r"fill 0.700 of the region's volume; random "
                                         r"sequential addition jams near solid fraction 0.38"):
        fill(region=BOX, size=D4, solid_fraction=0.7).generate(context())
    outside = FakePlane(point=[0.0, 0.0, 1.0], normal=[0.0, 0.0, 1.0])  # keeps z >= 1 m
    with pytest.raises(ValueError, match="inside the walls"):
        fill(region=BOX, size=D4, count=10, max_attempts=50).generate(context(walls=[outside]))


def test_random_fill_validation():
    with pytest.raises(ValidationError, match="exactly one of count or solid_fraction"):
        RandomFillInsertion.Config(material="glass", region=BOX, size=D4)
    with pytest.raises(ValidationError, match="exactly one of count or solid_fraction"):
        RandomFillInsertion.Config(material="glass", region=BOX, size=D4, count=3,
                                   solid_fraction=0.1)
    with pytest.raises(ValidationError) as info:
        RandomFillInsertion.Config(material="glass", region=BOX, size=D4, count=0)
    assert info.value.errors()[0]["loc"] == ("count",)
    assert "0 is not > 0" in info.value.errors()[0]["msg"]
    with pytest.raises(ValidationError, match="upper z = 0.0 is not > lower z = 0.0"):
        RandomFillInsertion.Config(material="glass", size=D4, count=1,
                                   region={"shape": "box", "lower": [0, 0, 0],
                                           "upper": [1, 1, 0]})
    with pytest.raises(ValueError, match="too small for a particle of radius 0.002"):
        fill(region={"shape": "box", "lower": [0, 0, 0], "upper": [0.003, 1, 1]}, size=D4,
             count=1).generate(context())


# --------------------------------------------------------------------------- sizes


def test_normal_thesis_distribution_mean_and_std():
    # std = 5 % of the mean, capped at +-25 % (5 std: the cap hardly truncates)
    n, mean, std = 200_000, 0.002, 0.0001
    size = NormalSize(of="radius", mean=mean, std=std, cap=0.25)
    r = size.sample(np.random.default_rng(2), n)
    assert r.min() >= 0.0015 and r.max() <= 0.0025
    # standard errors: std/sqrt(n) for the mean, std/sqrt(2n) for the std; bound 5 SE
    assert abs(r.mean() - mean) < 5 * std / np.sqrt(n)
    assert abs(r.std() - std) < 5 * std / np.sqrt(2 * n)


def test_normal_caps_truncate():
    # wide: std = 20 % of the mean, caps at +-25 % = 1.25 std, so truncation matters
    n, mean, std, cap = 200_000, 0.004, 0.0008, 0.25
    r = NormalSize(of="diameter", mean=mean, std=std, cap=cap).sample(
        np.random.default_rng(3), n)
    d = 2 * r
    assert d.min() >= mean * (1 - cap) and d.max() <= mean * (1 + cap)
    truncated = truncnorm(-1.25, 1.25, loc=mean, scale=std)
    # 5 standard errors of the mean and (normal-theory approximation) of the std
    assert abs(d.mean() - mean) < 5 * truncated.std() / np.sqrt(n)
    assert abs(d.std() - truncated.std()) < 5 * truncated.std() / np.sqrt(2 * n)
    # and the caps are hit with the truncated normal's density, not piled up: the
    # outermost 1 % of the range holds ~(density there) x width (3 SE of a count)
    width = 0.01 * 2 * cap * mean
    expected = n * (truncated.cdf(mean * (1 + cap)) - truncated.cdf(mean * (1 + cap) - width))
    observed = np.sum(d > mean * (1 + cap) - width)
    assert abs(observed - expected) < 3 * np.sqrt(expected)


def test_normal_zero_std_and_bad_cap():
    r = NormalSize(of="diameter", mean=0.004, std=0.0).sample(np.random.default_rng(0), 5)
    np.testing.assert_array_equal(r, 0.002)
    with pytest.raises(ValidationError, match=r"1.5 is not in \(0, 1\)"):
        NormalSize(of="radius", mean=0.002, std=0.0001, cap=1.5)
    with pytest.raises(ValidationError, match="of"):
        NormalSize(mean=0.002, std=0.0001)  # which measure is required


def test_uniform_bounds_and_measure():
    r = UniformSize(of="diameter", min=0.002, max=0.004).sample(np.random.default_rng(0),
                                                                10_000)
    assert r.min() >= 0.001 and r.max() <= 0.002
    with pytest.raises(ValidationError, match="max 0.001 is less than min 0.002"):
        UniformSize(of="radius", min=0.002, max=0.001)


def test_discrete_mass_fractions():
    # equal mass in r = 1 mm and r = 2 mm: by number 8/9 small, 1/9 large
    size = DiscreteSize(of="radius", values=[0.001, 0.002], mass_fractions=[0.5, 0.5])
    np.testing.assert_allclose(size.probabilities(), [8 / 9, 1 / 9], rtol=1e-12)
    n = 20_000
    r = size.sample(np.random.default_rng(4), n)
    mass = r**3
    large = mass[r == 0.002].sum() / mass.sum()
    # the large-class number fraction x has SE sqrt(x(1-x)/n) = 0.0022 and the mass fraction
    # 8x/(1+7x) moves 2.53 times as much: SE 0.0056; bound 0.025 (~4.5 SE)
    assert abs(large - 0.5) < 0.025
    assert size.max_radius() == 0.002


def test_discrete_validation():
    with pytest.raises(ValidationError, match=r"number_fractions sum to 0.999, not 1"):
        DiscreteSize(of="radius", values=[1e-3, 2e-3, 3e-3],
                     number_fractions=[0.333, 0.333, 0.333])
    with pytest.raises(ValidationError, match="exactly one of number_fractions or mass"):
        DiscreteSize(of="radius", values=[1e-3], number_fractions=[1.0], mass_fractions=[1.0])
    with pytest.raises(ValidationError, match="mass_fractions has 1 entries but values has 2"):
        DiscreteSize(of="radius", values=[1e-3, 2e-3], mass_fractions=[1.0])
    with pytest.raises(ValidationError, match="-0.5 is not >= 0"):
        DiscreteSize(of="radius", values=[1e-3, 2e-3], mass_fractions=[1.5, -0.5])


def test_size_kind_discriminates():
    with pytest.raises(ValidationError, match="kind"):
        RandomFillInsertion.Config(material="glass", region=BOX, count=1,
                                   size={"kind": "lognormal", "mean": 0.001})
    with pytest.raises(ValidationError, match="exactly one of radius or diameter"):
        RandomFillInsertion.Config(material="glass", region=BOX, count=1,
                                   size={"kind": "constant"})
    c = RandomFillInsertion.Config(material="glass", region=BOX, count=1,
                                   size={"kind": "constant", "radius": 0.001})
    assert c.size.max_radius() == 0.001
