"""Bed metrics of ``granflow_analyses.bed`` and the exact sphere-region volumes of
``granflow_analyses.volumes`` on cases with a known answer: a simple cubic lattice of
touching spheres (coordination 6 inside, 6 (n - 1) / n on average; solid fraction pi/6 in
any box a whole number of periods wide, wherever it sits; a known bed height), spheres
against cylinders, balls and planes in closed form or by independent quadrature, and the
analyses' records on a hand-made state."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from granflow.geometry.regions import (
    BoxRegion,
    CylinderRegion,
    HalfSpaceRegion,
    SphereRegion,
)
from granflow.interfaces import ParticleView
from granflow.io.study import StudyError
from granflow_analyses.bed import (
    BedHeight,
    Coordination,
    SolidFraction,
    WallForce,
    bed_height,
    coordination,
    solid_fraction,
    wall_loads,
)
from granflow_analyses.volumes import volumes_inside

# closed forms summed over O(10^3) spheres; the clipped spheres' quadrature is good to
# 3e-13 of a sphere's volume (granflow_analyses.volumes)
ROUNDOFF = 1e-12


def lattice(n: int, a: float) -> np.ndarray:
    g = (np.arange(n) + 0.5) * a
    return np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)


def ball(R: float) -> float:
    return 4.0 / 3.0 * math.pi * R**3


def cap(R: float, h: float) -> float:
    return math.pi * h * h * (3.0 * R - h) / 3.0


def view_of(pos: np.ndarray, r: np.ndarray, **kw) -> ParticleView:
    n = len(r)
    rho = kw.pop("density", np.array([2500.0]))
    mat = kw.pop("material", np.zeros(n, np.int32))
    return ParticleView(
        time=0.0, step=0, ids=np.arange(n), position=pos, velocity=np.zeros((n, 3)),
        angular_velocity=np.zeros((n, 3)), radius=r,
        mass=kw.pop("mass", rho[mat] * 4.0 / 3.0 * np.pi * r**3), material=mat,
        material_names=kw.pop("names", ("beads",)), density=rho, **kw)


# ----------------------------------------------------------------------------- lattice


def test_simple_cubic_lattice_coordination_is_6_inside():
    """Spacing 0.999 d: each sphere overlaps its 6 face neighbours only (the next are
    sqrt(2) a away). Inside (an interior box) 6; over all n^3 spheres the 3 n^2 (n - 1)
    pairs give 6 (n - 1) / n."""
    n, r = 8, 0.001
    a = 2 * r * 0.999
    pos = lattice(n, a)
    rad = np.full(len(pos), r)
    inside = BoxRegion(lower=[0.9 * a] * 3, upper=[(n - 0.9) * a] * 3)
    z, k = coordination(pos, rad, inside)
    assert z == 6.0 and k == (n - 2) ** 3
    z_all, k_all = coordination(pos, rad)
    assert z_all == pytest.approx(6.0 * (n - 1) / n, rel=1e-15) and k_all == n**3
    # exactly touching spheres (spacing d) are not in contact: overlap must be > 0
    assert coordination(lattice(4, 2 * r), np.full(64, r))[0] == 0.0


@pytest.mark.parametrize("offset", [0.0, 0.137, 0.5, 0.91])
def test_simple_cubic_solid_fraction_is_pi_over_6_in_any_box_of_whole_periods(offset):
    """Touching spheres (d = a): the solid is periodic with period a, so a box k periods
    wide holds pi/6 of its volume wherever it sits; at an offset the box's faces cut
    spheres, which the kernel clips exactly (sides: quadrature to 3e-13)."""
    n, a = 10, 0.004
    pos = lattice(n, a)
    rad = np.full(len(pos), 0.5 * a)
    lo = np.array([2.0, 3.0, 2.0]) * a + offset * a
    box = BoxRegion(lower=lo.tolist(), upper=(lo + np.array([4, 3, 5]) * a).tolist())
    assert solid_fraction(pos, rad, box) == pytest.approx(math.pi / 6, rel=ROUNDOFF)


def test_bed_height_of_a_lattice_is_its_top():
    n, r = 6, 0.002
    pos = lattice(n, 2 * r)
    rad = np.full(len(pos), r)
    top = (n - 0.5) * 2 * r + r
    assert bed_height(pos, rad, floor=0.0) == pytest.approx(top, rel=1e-15)
    # default floor: the lowest sphere bottom (0 here); a raised floor subtracts
    assert bed_height(pos, rad) == pytest.approx(top, rel=1e-15)
    assert bed_height(pos, rad, floor=0.003) == pytest.approx(top - 0.003, rel=1e-14)
    # columns one spacing wide: the centres span 5 spacings, so 5 x 5 columns, the last
    # row and column holding two lattice columns; the top sphere missing at the corner
    # (x, y lowest) lowers one of the 25 by one layer
    high = np.flatnonzero(pos[:, 2] == pos[:, 2].max())
    keep = np.setdiff1d(np.arange(len(pos)), high[[0]])
    assert pos[high[0], 0] == pos[:, 0].min() and pos[high[0], 1] == pos[:, 1].min()
    got = bed_height(pos[keep], rad[keep], floor=0.0, column=2 * r)
    assert got == pytest.approx(top - 2 * r / 25, rel=1e-14)


# ----------------------------------------------------------------------------- volumes


def test_cylinder_volumes_in_closed_form():
    R = 0.01
    c = np.array([[0.3, -0.2, 0.5]])
    r = np.array([R])

    def cyl(radius, inner=0.0, z0=0.0, z1=1.0):
        return CylinderRegion(center=[0.3, -0.2], radius=radius, inner_radius=inner,
                              z_min=z0, z_max=z1)

    assert volumes_inside(cyl(0.05), c, r)[0] == pytest.approx(ball(R), rel=1e-15)
    # coaxial, thinner cylinder: the sphere less two caps and the band outside:
    # 4/3 pi (R^3 - (R^2 - Rc^2)^{3/2})
    for rc in (0.002, 0.006, 0.0099):
        exact = 4.0 / 3.0 * math.pi * (R**3 - (R * R - rc * rc) ** 1.5)
        assert volumes_inside(cyl(rc), c, r)[0] == pytest.approx(exact, rel=1e-13)
    # an annulus about it: what the inner cylinder leaves, 4/3 pi (R^2 - Ri^2)^{3/2}
    exact = 4.0 / 3.0 * math.pi * (R * R - 0.004**2) ** 1.5
    assert volumes_inside(cyl(0.05, 0.004), c, r)[0] == pytest.approx(exact, rel=1e-13)
    # cut by the cylinder's top: a cap (exact)
    assert volumes_inside(cyl(0.05, z1=0.5 + 0.3 * R), c, r)[0] == pytest.approx(
        ball(R) - cap(R, 0.7 * R), rel=1e-14)


def _lens_area_by_chords(rho: float, d: float, rc: float, ri: float) -> float:
    """Area of the disc (radius rho, centre (d, 0)) inside the annulus ri..rc about the
    origin, by adaptive quadrature of its chords (an oracle independent of the lens
    formula)."""

    def chord(x: float) -> float:
        h = math.sqrt(max(rho * rho - (x - d) ** 2, 0.0))
        out = math.sqrt(max(rc * rc - x * x, 0.0))
        length = max(0.0, min(h, out) - max(-h, -out))
        if ri > 0 and abs(x) < ri:
            inn = math.sqrt(ri * ri - x * x)
            length -= max(0.0, min(h, inn) - max(-h, -inn))
        return length

    a, b = d - rho, d + rho
    pts = [p for p in (-rc, -ri, ri, rc) if a < p < b]
    return integrate.quad(chord, a, b, points=pts or None, limit=200, epsabs=1e-16,
                          epsrel=1e-12)[0]


def test_cylinder_volumes_of_cut_spheres_against_independent_quadrature():
    """Spheres across a cylinder's or annulus' wall (some nearly tangent to it): the
    kernel (24-point pieces in the polar angle) against scipy's adaptive quadrature over
    height of chord-integrated areas. Bound 1e-10 of the sphere's volume: the nested
    quadrature's own accuracy (measured: 8e-12 at worst)."""
    rng = np.random.default_rng(8)
    for _ in range(12):
        R = rng.uniform(0.2, 0.5)
        rc = rng.uniform(0.6, 1.5)
        ri = rng.choice([0.0, rng.uniform(0.1, 0.5)])
        d = rc + rng.uniform(-0.9, 0.9) * R
        if rng.random() < 0.3:
            d = rc - R * (1 - 10.0 ** rng.uniform(-7, -2))  # nearly internally tangent
        region = CylinderRegion(center=[0.0, 0.0], radius=rc, inner_radius=ri, z_min=-5.0,
                                z_max=5.0)
        got = volumes_inside(region, np.array([[d, 0.0, 0.0]]), np.array([R]))[0]
        ref = integrate.quad(lambda u, R=R, d=d, rc=rc, ri=ri: _lens_area_by_chords(
            math.sqrt(max(R * R - u * u, 0.0)), d, rc, ri), -R, R, limit=200,
            epsabs=1e-15, epsrel=1e-11)[0]
        assert got == pytest.approx(ref, abs=1e-10 * ball(R))


def test_ball_and_half_space_volumes():
    R = 0.01
    p = np.array([[0.0, 0.0, 0.0]])
    r = np.array([R])
    # two equal spheres a radius apart share two caps of height R/2
    region = SphereRegion(center=[R, 0.0, 0.0], radius=R)
    assert volumes_inside(region, p, r)[0] == pytest.approx(2 * cap(R, R / 2), rel=1e-14)
    assert volumes_inside(SphereRegion(center=[0.0, 0.0, 0.001], radius=0.05), p, r)[0] \
        == pytest.approx(ball(R), rel=1e-15)
    assert volumes_inside(SphereRegion(center=[0.0, 0.0, 0.1], radius=0.05), p, r)[0] == 0
    # a plane 0.3 R above the centre, normal up: the cap of height 0.7 R
    plane = HalfSpaceRegion(point=[0.0, 0.0, 0.3 * R], normal=[0.0, 0.0, 2.0])
    assert volumes_inside(plane, p, r)[0] == pytest.approx(cap(R, 0.7 * R), rel=1e-14)
    with pytest.raises(ValueError, match="finite volume"):
        solid_fraction(p, r, plane)


# ----------------------------------------------------------------------------- analyses


def test_analyses_on_a_lattice_view():
    n, r = 8, 0.001
    a = 2 * r
    pos = lattice(n, a)
    rad = np.full(len(pos), r)
    view = view_of(pos, rad, wall_names=("floor", "side"),
                   wall_force=np.array([[0.1, 0.0, -5.0], [2.0, 0.0, 0.0]]))
    box = {"shape": "box", "lower": [a, a, a], "upper": [5 * a, 5 * a, 5 * a]}
    sf = SolidFraction(SolidFraction.Config(region=box))
    rec = sf.compute(view)
    assert rec["solid_fraction"] == pytest.approx(math.pi / 6, rel=ROUNDOFF)
    assert rec["solid_volume"] == pytest.approx(math.pi / 6 * (4 * a) ** 3, rel=ROUNDOFF)
    # volume: mass counts a sphere as its mass over its density: twice the mass, twice
    heavy = view_of(pos, rad, mass=2 * 2500.0 * 4 / 3 * np.pi * rad**3)
    assert sf.compute(heavy)["solid_fraction"] == pytest.approx(math.pi / 3, rel=ROUNDOFF)
    bh = BedHeight(BedHeight.Config())
    assert bh.compute(view) == pytest.approx({"bed_height": n * a, "floor": 0.0},
                                             rel=1e-14, abs=1e-18)
    pressed = view_of(pos * 0.999, rad)
    co = Coordination(Coordination.Config(region={"shape": "sphere",
                                                  "center": [n * a * 0.999 / 2] * 3,
                                                  "radius": 2 * a}))
    assert co.compute(pressed) == {"coordination": 6.0, "particles": 32}
    wf = WallForce(WallForce.Config(walls=["floor"]))
    decl = wf.declare(view)
    assert decl.static == {"wall_name": ["floor"]}
    rec = wf.compute(view)
    np.testing.assert_array_equal(rec["force"], [[0.1, 0.0, -5.0]])
    np.testing.assert_allclose(rec["load"], [5.0], rtol=1e-15)
    assert rec["weight"] == pytest.approx(float(view.mass.sum()) * 9.81, rel=1e-15)
    with pytest.raises(StudyError, match=r"walls: no wall named 'roof'; the walls are "
                                         r"\['floor', 'side'\]"):
        WallForce(WallForce.Config(walls=["roof"])).declare(view)


def test_wall_loads_follow_gravity():
    f = np.array([[1.0, 2.0, -3.0]])
    np.testing.assert_allclose(wall_loads(f, [0.0, 0.0, -9.81]), [3.0], rtol=1e-15)
    np.testing.assert_allclose(wall_loads(f, [-2.0, 0.0, 0.0]), [-1.0], rtol=1e-15)
    np.testing.assert_allclose(wall_loads(f, [0.0, 0.0, 0.0]), [3.0], rtol=1e-15)


def test_solid_fraction_refuses_a_half_space_when_read():
    with pytest.raises(ValueError, match="half_space"):
        SolidFraction.Config(region={"shape": "half_space", "point": [0, 0, 0],
                                     "normal": [0, 0, 1]})
