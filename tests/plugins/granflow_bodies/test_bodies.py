"""Tests of rigid multi-sphere bodies (granflow.engine.rigid_bodies) and the bodies plugin
(granflow_bodies: templates, insertion, the rigid_bodies integrator, freeze operations,
joint springs).

Deterministic: every study is seeded and the kernels run in a fixed order. Every numba
kernel is compared with its plain-Python oracle in :mod:`granflow_bodies.reference`.
Each tolerance says where it comes from.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml
from numpy.polynomial import polynomial as npp
from pydantic import ValidationError
from scipy import integrate
from scipy.spatial import cKDTree

from granflow.engine import rigid_body_kernels as bk
from granflow.engine.checkpoint import load_checkpoint, save_checkpoint
from granflow.engine.rigid_bodies import RigidBodies
from granflow.engine.simulation import Simulation
from granflow.engine.state import BODY_MEMBER, FIXED
from granflow.geometry.mass_properties import (
    BodyTemplate,
    quat_to_matrix,
    random_quaternions,
    union_mass_properties,
    union_moments,
)
from granflow.io.study import StudyError, load_study
from granflow_bodies import reference as ref
from granflow_bodies.insertion import BodiesInsertion, first_free, layouts
from granflow_bodies.joint_springs import SF_BALANCE, JointSprings, joint_spring_forces
from granflow_bodies.templates import (
    builtin_template,
    fill_mesh,
    inside_mesh,
    mean_projected_area,
    points_inside_mesh,
    projected_disc_area,
    stl_template,
)

# round-off of a sum of O(10) products of O(1) numbers, relative: 1e-12 covers it with a
# thousand-fold margin (kernels and oracles add in different orders)
ROUNDOFF = 1e-12

# --------------------------------------------------------------------------- helpers


def build(tmp_path: Path, data: dict, overrides: list[str] | None = None) -> Simulation:
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return Simulation.from_study(load_study(path, overrides or []))


def study(particles: list, walls: list | None = None, *, E: float = 1e7, dt: float = 4e-5,
          duration: float = 0.1, gravity=(0.0, 0.0, -9.81), restitution: float = 0.3,
          operations: list | None = None, bonds: list | None = None,
          materials: dict | None = None) -> dict:
    data = {
        "name": "bodies-test", "seed": 7,
        "materials": materials or {
            "coke": {"density": 1050.0, "youngs_modulus": E, "poissons_ratio": 0.22},
            "ore": {"density": 3950.0, "youngs_modulus": E, "poissons_ratio": 0.24},
            "steel": {"density": 7800.0, "youngs_modulus": E, "poissons_ratio": 0.3}},
        "interaction_defaults": {"restitution": restitution, "friction": 0.43},
        "contact": {"type": "hertz_mindlin"},
        "gravity": list(gravity),
        "particles": particles,
        "walls": walls or [],
        "operations": operations if operations is not None else [{"type": "rigid_bodies"}],
        "run": {"dt": dt, "duration": duration},
    }
    if bonds is not None:
        data["bonds"] = bonds
    return split_integration(data)


def split_integration(data: dict) -> dict:
    """``rigid_bodies`` given among the operations goes to ``integration:``."""
    ops = data.get("operations") or []
    rigid = [o for o in ops if o.get("type") == "rigid_bodies"]
    if rigid:
        data["integration"] = rigid
        data["operations"] = [o for o in ops if o.get("type") != "rigid_bodies"]
    return data


def floor() -> dict:
    return {"type": "plane", "name": "floor", "point": [0, 0, 0], "normal": [0, 0, 1],
            "material": "steel"}


def axial_union_reference(xc: np.ndarray, r: np.ndarray) -> tuple[float, float, float]:
    """Exact volume, axial and transverse moment of inertia (about the centre of mass,
    unit density) of a union of spheres whose centres lie on the x axis.

    Every cross-section x = const of such a union is a disc of radius
    rho(x) = max_k sqrt(r_k^2 - (x - x_k)^2); rho^2 is piecewise quadratic in x with
    break points where the spheres begin, end or take over from each other, so the
    moments are integrals of polynomials, evaluated exactly per piece."""
    brk = set(np.concatenate([xc - r, xc + r]).tolist())
    for a in range(len(xc)):
        for b in range(a + 1, len(xc)):
            # r_a^2 - (x - x_a)^2 = r_b^2 - (x - x_b)^2 is linear in x
            x = (r[a] ** 2 - r[b] ** 2 - xc[a] ** 2 + xc[b] ** 2) / (2 * (xc[b] - xc[a]))
            brk.add(float(x))
    brk = np.array(sorted(brk))
    lo, hi = (xc - r).min(), (xc + r).max()
    brk = brk[(brk >= lo) & (brk <= hi)]
    pieces = []
    for a, b in zip(brk[:-1], brk[1:], strict=True):
        m = 0.5 * (a + b)
        val = r**2 - (m - xc) ** 2
        k = int(np.argmax(val))
        if val[k] <= 0:
            continue
        rho2 = np.array([r[k] ** 2 - xc[k] ** 2, 2 * xc[k], -1.0])  # coefficients in x
        pieces.append((a, b, rho2))

    def integral(poly):
        return sum(npp.polyval(b, npp.polyint(poly(rho2))) - npp.polyval(a, npp.polyint(poly(rho2)))
                   for a, b, rho2 in pieces)

    V = integral(lambda q: np.pi * q)
    xbar = integral(lambda q: np.pi * npp.polymul(q, [0, 1])) / V
    I_ax = integral(lambda q: 0.5 * np.pi * npp.polymul(q, q))
    I_tr = integral(lambda q: 0.25 * np.pi * npp.polymul(q, q)
                    + np.pi * npp.polymul(q, npp.polypow([-xbar, 1], 2)))
    return V, I_ax, I_tr


def coke7_reference(D: float = 0.01, r: float = 0.008) -> tuple[float, float]:
    """Volume and principal moment (unit density) of Adema's 7-sphere coke by
    integrating over directions the exact length R(u) of the ray from the centre.

    The union is star-shaped about the central sphere's centre (every outer sphere's
    chord along a ray from it starts inside the central sphere: at most
    D cos - sqrt(D^2 cos^2 - (D^2 - r^2)) <= 0.6 D < r), so along direction u it is the
    segment [0, R(u)] with R = max(r, exit distances of the outer spheres). Then
    V = int R^3/3 dOmega and int |x|^2 dV = int R^5/5 dOmega; cubic symmetry makes
    the inertia tensor isotropic, I = 2/3 int |x|^2 dV. Adaptive quadrature (relative
    tolerance 1e-9) over one octant, times 8."""
    cos_min = math.sqrt(1.0 - r * r / (D * D))

    def ray(th, ph):
        u = (math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th))
        best = r
        for c in u:
            if c >= cos_min:
                best = max(best, D * c + math.sqrt(D * D * c * c - (D * D - r * r)))
        return best

    kw = {"epsabs": 0.0, "epsrel": 1e-9}
    with warnings.catch_warnings():
        # quadpack warns of round-off at the kinks of R(u); the result agrees with the
        # column quadrature at its finest (h = r/256) to 8e-7, so it is good to ~1e-6
        warnings.simplefilter("ignore", integrate.IntegrationWarning)
        V = 8 * integrate.dblquad(lambda ph, th: ray(th, ph) ** 3 / 3 * math.sin(th),
                                  0, math.pi / 2, 0, math.pi / 2, **kw)[0]
        J = 8 * integrate.dblquad(lambda ph, th: ray(th, ph) ** 5 / 5 * math.sin(th),
                                  0, math.pi / 2, 0, math.pi / 2, **kw)[0]
    return V, 2.0 / 3.0 * J


def coke7_centres(D: float = 0.01) -> np.ndarray:
    return np.array([[0, 0, 0], [D, 0, 0], [-D, 0, 0], [0, D, 0], [0, -D, 0], [0, 0, D],
                     [0, 0, -D]], dtype=float)


# --------------------------------------------------------------------------- mass properties

#: largest relative errors (volume, principal moments) of the column quadrature measured
#: at the default h = r/128, where the grid starts at a sphere's edge: single sphere
#: 4.2e-6, dumbbell 5.5e-6, lens 1.5e-5, unequal lens 7.4e-6, 7-sphere coke 3.1e-6.
#: Bound 3e-5: twice the worst.
DEFAULT_QUADRATURE_BOUND = 3e-5
#: at h = r/160 and r/192 (grid not aligned with the spheres) the largest measured is
#: 3.1e-5 (the errors fall roughly like (h/r)^1.5, with scatter); bound 6e-5, twice it
MISALIGNED_QUADRATURE_BOUND = 6e-5


@pytest.mark.parametrize("cols", [None, 160])
def test_single_sphere_and_dumbbell_inertia_vs_analytic(cols):
    r = 0.008
    h = None if cols is None else r / cols
    bound = DEFAULT_QUADRATURE_BOUND if cols is None else MISALIGNED_QUADRATURE_BOUND
    V = 4 / 3 * np.pi * r**3
    inertia = 0.4 * V * r**2
    p = union_mass_properties(np.zeros((1, 3)), np.array([r]), h=h, method="quadrature")
    assert abs(p.volume / V - 1) < bound
    assert np.all(np.abs(p.principal_moments / inertia - 1) < bound)
    # non-overlapping dumbbell: two spheres 2.5 r apart (gap 0.5 r), along a skew axis
    d = 2.5 * r
    axis = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
    c = np.array([[0.01, 0.02, 0.03], [0.01, 0.02, 0.03]]) + np.outer([0, d], axis)
    V_ref, I_ax, I_tr = axial_union_reference(np.array([0.0, d]), np.array([r, r]))
    assert V_ref == pytest.approx(2 * V, rel=ROUNDOFF)  # the reference itself
    assert I_tr == pytest.approx(2 * inertia + 2 * V * (d / 2) ** 2, rel=ROUNDOFF)
    for method in ("quadrature", "exact", "auto"):
        q = union_mass_properties(c, np.array([r, r]), h=h, method=method)
        tol = bound if method == "quadrature" else ROUNDOFF
        assert abs(q.volume / V_ref - 1) < tol
        assert abs(q.principal_moments[0] / I_ax - 1) < tol  # smallest: about the axis
        assert np.all(np.abs(q.principal_moments[1:] / I_tr - 1) < tol)
        assert np.allclose(q.centre, c.mean(axis=0), rtol=0, atol=tol * d)
        # the smallest principal axis is the dumbbell's axis
        assert abs(abs(q.principal_axes[:, 0] @ axis) - 1) < max(tol, 1e-9)


@pytest.mark.parametrize("cols", [None, 160])
def test_overlapping_spheres_lens_vs_analytic(cols):
    r, d = 0.008, 0.01
    h = None if cols is None else r / cols
    bound = DEFAULT_QUADRATURE_BOUND if cols is None else MISALIGNED_QUADRATURE_BOUND
    lens = np.pi * (4 * r + d) * (2 * r - d) ** 2 / 12  # volume of the lens
    V_ref, I_ax, I_tr = axial_union_reference(np.array([0.0, d]), np.array([r, r]))
    assert V_ref == pytest.approx(2 * 4 / 3 * np.pi * r**3 - lens, rel=ROUNDOFF)
    q = union_mass_properties(np.array([[0, 0, 0], [d, 0, 0]]), np.array([r, r]), h=h)
    assert abs(q.volume / V_ref - 1) < bound
    assert abs(q.principal_moments[0] / I_ax - 1) < bound
    assert np.all(np.abs(q.principal_moments[1:] / I_tr - 1) < bound)
    # unequal overlapping spheres (r and 0.6 r, 1.1 r apart)
    rr = np.array([r, 0.6 * r])
    V2, I2a, I2t = axial_union_reference(np.array([0.0, 1.1 * r]), rr)
    q = union_mass_properties(np.array([[0, 0, 0], [1.1 * r, 0, 0]]), rr, h=h)
    assert abs(q.volume / V2 - 1) < bound
    assert abs(q.principal_moments[0] / I2a - 1) < bound
    assert np.all(np.abs(q.principal_moments[1:] / I2t - 1) < bound)


def test_adema_coke7_inertia_vs_reference_and_peer_mass():
    V_ref, I_ref = coke7_reference()
    t = builtin_template("adema_coke7")
    assert t.count == 7
    assert abs(t.volume / V_ref - 1) < DEFAULT_QUADRATURE_BOUND
    assert np.all(np.abs(t.principal_moments / I_ref - 1) < DEFAULT_QUADRATURE_BOUND)
    # 3.6 cm across (Adema): extent along a principal axis
    ext = (t.offsets[:, 0] + t.radii).max() - (t.offsets[:, 0] - t.radii).min()
    assert ext == pytest.approx(0.036, rel=1e-12)
    # the peer benchmark P2 (LIGGGHTS multisphere, Monte Carlo union) reports 4.87e-4 kg
    # for this shape scaled by 1/4 at 2500 kg/m^3, to the three digits it prints
    assert 2500.0 * t.volume / 64 == pytest.approx(4.87e-4, abs=0.005e-4)


def test_union_column_kernel_vs_oracle():
    rng = np.random.default_rng(3)
    c = rng.normal(scale=0.004, size=(6, 3))
    r = rng.uniform(0.002, 0.005, 6)
    h = 0.0004
    mom, _ = union_moments(c, r, h)
    lo = (c[:, :2] - r[:, None]).min(axis=0)
    hi = (c[:, :2] + r[:, None]).max(axis=0)
    nx, ny = (np.ceil((hi - lo) / h).astype(int) + 1).tolist()
    oracle = ref.union_column_moments(c, r, lo[0], lo[1], h, nx, ny)
    scale = np.abs(oracle).max(axis=0)
    assert np.all(np.abs(mom - oracle) <= ROUNDOFF * np.maximum(np.abs(oracle), 1e-30)
                  + 1e-12 * scale)


def test_principal_frame_and_body_offsets():
    t = builtin_template("coke_d")
    p = t.properties
    A = p.principal_axes
    assert np.linalg.det(A) == pytest.approx(1.0, abs=ROUNDOFF)
    # in the body frame the inertia tensor is diagonal
    D = A.T @ p.inertia_tensor @ A
    assert np.allclose(D, np.diag(p.principal_moments), rtol=0,
                       atol=ROUNDOFF * p.principal_moments.max())
    assert np.all(np.diff(p.principal_moments) > 0)  # an asymmetric body
    # the four irregular coke shapes are scaled to d_v = 20 mm (two quadratures at
    # different grids: d_v is off by at most a third of twice their volume error, 6e-5)
    for name in ("coke_a", "coke_b", "coke_c", "coke_d"):
        tt = builtin_template(name)
        assert tt.volume_equivalent_diameter == pytest.approx(0.020, rel=2e-5)
        assert 0.6 < tt.info["carman_sphericity"] < 1.0


# --------------------------------------------------------------------------- rotation kernels


def test_quaternion_kernels_vs_oracle():
    rng = np.random.default_rng(11)
    for q in random_quaternions(rng, 20):
        R = quat_to_matrix(q)
        assert np.allclose(R, ref.rotation_matrix(q), rtol=0, atol=ROUNDOFF)
        assert np.allclose(R @ R.T, np.eye(3), rtol=0, atol=1e-14)
        L = rng.normal(size=3)
        inertia = rng.uniform(0.5, 2.0, 3)
        dt = 0.05
        got = bk.free_rotation(q, L, inertia, dt)
        want = ref.free_rotation(q, L, inertia, dt)
        assert np.allclose(got, want, rtol=0, atol=1e-13)
        # the world angular momentum is unchanged by a free step: omega x ...
        w0 = ref.world_omega(q, L, inertia)
        w1 = ref.world_omega(got, L, inertia)
        e0, e1 = 0.5 * w0 @ L, 0.5 * w1 @ L
        # energy error of one step is O(dt^3 |omega|^3): below 1e-3 here
        assert abs(e1 / e0 - 1) < 1e-3


def test_half_angle_series_matches_math_to_rounding():
    """The Taylor series of the half-angle sine and cosine (below |x| = 1/16) against
    math.sin / math.cos: within 2 ulp on both sides of the switch (truncation < 3e-19)."""
    xs = np.concatenate([np.geomspace(1e-12, bk.SMALL_HALF_ANGLE, 400),
                         -np.geomspace(1e-12, bk.SMALL_HALF_ANGLE, 50),
                         np.linspace(bk.SMALL_HALF_ANGLE, 3.0, 50)])
    for x in xs:
        s, c = bk.half_angle_sin_cos(float(x))
        assert abs(s - math.sin(x)) <= 2 * np.spacing(abs(math.sin(x)))
        assert abs(c - math.cos(x)) <= 2 * np.spacing(1.0)


def test_spherical_top_turns_exactly_about_its_angular_momentum():
    """Three equal moments: one free step is the exact turn about L by |L| dt / I (the
    oracle: Rodrigues' formula on the rotation matrix), for small and large angles, and
    many steps compose to the turn by the whole angle (no splitting error: 1e4 steps
    agree with one turn to 1e-12, round-off growing with the step count)."""
    rng = np.random.default_rng(23)
    for q in random_quaternions(rng, 10):
        L = rng.normal(size=3)
        inertia = np.full(3, rng.uniform(0.5, 2.0))
        for dt in (1e-4, 0.05, 3.0):
            got = bk.free_rotation(q, L, inertia, dt)
            want = ref.free_rotation(q, L, inertia, dt)  # q and -q: the same turn
            assert np.allclose(got * np.sign(got @ want), want, rtol=0, atol=1e-13)
    q = random_quaternions(rng, 1)[0]
    L = np.array([0.3, -1.2, 0.7])
    inertia = np.full(3, 0.8)
    many = q.copy()
    for _ in range(10_000):
        many = bk.free_rotation(many, L, inertia, 1e-4)
    once = ref.free_rotation(q, L, inertia, 1.0)
    assert np.allclose(many * np.sign(many @ once), once, rtol=0, atol=1e-12)
    assert np.array_equal(bk.free_rotation(q, np.zeros(3), inertia, 1e-4), q)


def test_cubic_clump_is_a_spherical_top():
    """The 7-sphere coke (a sphere with six on the axes: cubic symmetry) has three equal
    principal moments; the quadrature gives them equal to 1e-6, and the template sets
    them to their mean (within the quadrature bound of the reference, as before). An
    asymmetric clump keeps its three distinct moments."""
    t = builtin_template("adema_coke7")
    m = t.principal_moments
    assert m[0] == m[1] == m[2]
    _, I_ref = coke7_reference()
    assert np.all(np.abs(m / I_ref - 1) < DEFAULT_QUADRATURE_BOUND)
    assert np.all(np.diff(builtin_template("coke_d").principal_moments) > 0)
    # exact sums: a single sphere is a spherical top, a dumbbell is not
    one = union_mass_properties(np.zeros((1, 3)), np.array([0.01]), method="exact")
    assert one.principal_moments[0] == one.principal_moments[2]
    two = union_mass_properties(np.array([[0, 0, 0], [0.02, 0, 0]]), np.full(2, 0.01),
                                method="exact")
    assert two.principal_moments[2] > two.principal_moments[0]


def _body_dict(rng: np.random.Generator, nb: int, k: int):
    """Random bodies with k members each, and member arrays, for the phase oracles."""
    n = nb * k
    B = {
        "position": rng.normal(size=(nb, 3)), "quaternion": random_quaternions(rng, nb),
        "velocity": rng.normal(size=(nb, 3)), "angular_momentum": rng.normal(size=(nb, 3)),
        "omega": np.zeros((nb, 3)), "mass": rng.uniform(1, 2, nb),
        "inertia": rng.uniform(0.1, 0.3, (nb, 3)), "gravity_moment": 0.01 * rng.normal(
            size=(nb, 3)), "member_start": np.arange(nb, dtype=np.int64) * k,
        "member_count": np.full(nb, k, np.int64), "offset_start":
            np.arange(nb, dtype=np.int64) * k, "offset": 0.3 * rng.normal(size=(n, 3)),
        "force": np.zeros((nb, 3)), "torque": np.zeros((nb, 3)),
        "gravity": np.array([0.0, 0.0, -9.81])}
    for b in range(nb):
        B["omega"][b] = ref.world_omega(B["quaternion"][b], B["angular_momentum"][b],
                                        B["inertia"][b])
    pos, vel, om = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    bk.place_members(nb, pos, vel, om, B["position"], B["quaternion"], B["velocity"],
                     B["omega"], B["member_start"], B["member_count"], B["offset_start"],
                     B["offset"])
    mass = rng.uniform(0.1, 0.3, n)
    inertia = rng.uniform(0.01, 0.02, n)
    force, torque = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    flags = np.zeros(n, np.uint8)
    flags[k] = FIXED  # body 1 is frozen
    return B, pos, vel, om, force, torque, mass, inertia, flags


def _args(B):
    return (B["position"], B["quaternion"], B["velocity"], B["angular_momentum"],
            B["omega"], B["mass"], B["inertia"], B["gravity_moment"], B["member_start"],
            B["member_count"], B["offset_start"], B["offset"], B["force"], B["torque"])


def _kick_args(B):
    return (B["position"], B["quaternion"], B["velocity"], B["angular_momentum"],
            B["omega"], B["mass"], B["inertia"], B["gravity_moment"], B["member_start"],
            B["member_count"], B["force"], B["torque"])


def test_place_drift_kick_kernels_vs_oracle():
    rng = np.random.default_rng(5)
    nb, k, dt = 4, 5, 1e-3
    B, pos, vel, om, force, torque, mass, inertia, flags = _body_dict(rng, nb, k)
    # body 2 a spherical top (turned exactly, not split), placed again with its omega
    B["inertia"][2] = 0.2
    B["omega"][2] = ref.world_omega(B["quaternion"][2], B["angular_momentum"][2],
                                    B["inertia"][2])
    bk.place_members(nb, pos, vel, om, B["position"], B["quaternion"], B["velocity"],
                     B["omega"], B["member_start"], B["member_count"], B["offset_start"],
                     B["offset"])
    # place_members against the oracle
    for b in range(nb):
        R = ref.rotation_matrix(B["quaternion"][b])
        rows = slice(b * k, b * k + k)
        r = B["offset"][rows] @ R.T
        assert np.allclose(pos[rows], B["position"][b] + r, rtol=0, atol=ROUNDOFF)
        assert np.allclose(vel[rows], B["velocity"][b] + np.cross(B["omega"][b], r),
                           rtol=0, atol=ROUNDOFF)
    O_ = {key: np.array(v, copy=True) for key, v in B.items()}
    opos, ovel, oom = pos.copy(), vel.copy(), om.copy()
    bk.bodies_drift(nb, dt, B["gravity"], pos, vel, om, force, torque, flags, *_args(B))
    ref.bodies_drift(dt, opos, ovel, oom, force, torque, flags, O_)
    for key in ("position", "velocity", "angular_momentum", "omega", "force", "torque"):
        assert np.allclose(B[key], O_[key], rtol=0, atol=1e-12), key
    assert np.allclose(np.abs(B["quaternion"] @ np.ones(4)),
                       np.abs(O_["quaternion"] @ np.ones(4)), rtol=0, atol=1e-12)
    assert np.allclose(pos, opos, rtol=0, atol=1e-12)
    assert np.allclose(vel, ovel, rtol=0, atol=1e-12)
    assert np.allclose(om, oom, rtol=0, atol=1e-12)
    assert np.all(B["velocity"][1] == 0.0)  # the frozen body
    # kick: new forces at the new positions
    force2, torque2 = rng.normal(size=force.shape), rng.normal(size=torque.shape)
    stats = np.zeros((nb, 5))
    bk.bodies_kick(nb, dt, B["gravity"], pos, vel, om, force2, torque2, flags,
                   *_kick_args(B), stats)
    ostats = ref.bodies_kick(dt, opos, ovel, oom, force2, torque2, flags, O_)
    for key in ("velocity", "angular_momentum", "omega", "force", "torque"):
        assert np.allclose(B[key], O_[key], rtol=0, atol=1e-12), key
    assert np.allclose(vel, ovel, rtol=0, atol=1e-12)
    assert np.allclose(stats, ostats, rtol=1e-12, atol=1e-12)


# --------------------------------------------------------------------------- templates, STL


def icosphere(radius: float, level: int) -> np.ndarray:
    t = (1 + 5**0.5) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t),
         (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
         (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
         (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    verts = [np.array(p, float) / np.linalg.norm(p) for p in v]
    for _ in range(level):
        cache, nf = {}, []

        def mid(a, b, verts=verts, cache=cache):
            key = (min(a, b), max(a, b))
            if key not in cache:
                m = verts[a] + verts[b]
                verts.append(m / np.linalg.norm(m))
                cache[key] = len(verts) - 1
            return cache[key]

        for a, b, c in f:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            nf += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        f = nf
    V = np.array(verts) * radius
    return V[np.array(f)]


def cube(side: float) -> np.ndarray:
    c = np.array([[x, y, z] for x in (0, side) for y in (0, side) for z in (0, side)])
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4),
             (1, 5, 7, 3)]
    tris = []
    for a, b, cc, d in quads:
        tris += [(a, b, cc), (a, cc, d)]
    return c[np.array(tris)] - side / 2


def write_ascii_stl(path: Path, tris: np.ndarray) -> None:
    lines = ["solid test"]
    for t in tris:
        lines += ["facet normal 0 0 0", " outer loop"]
        lines += [f"  vertex {x:.17g} {y:.17g} {z:.17g}" for x, y, z in t]
        lines += [" endloop", "endfacet"]
    lines.append("endsolid test")
    path.write_text("\n".join(lines) + "\n")


def test_inside_mesh_and_projection_kernels_vs_oracle():
    rng = np.random.default_rng(2)
    tris = icosphere(0.01, 1) + np.array([0.001, -0.002, 0.0005])
    pts = rng.uniform(-0.012, 0.012, (120, 3))
    assert np.array_equal(points_inside_mesh(pts, tris), ref.inside_mesh(pts, tris))
    # the kernel with a single bin (every triangle tested) agrees too
    lo = tris[:, :, :2].min(axis=(0, 1))
    one = inside_mesh(pts, tris, lo, 1.0, 1, 1, np.array([0, len(tris)]),
                      np.arange(len(tris), dtype=np.int64))
    assert np.array_equal(one, ref.inside_mesh(pts, tris))
    xy = rng.normal(scale=0.003, size=(8, 2))
    r = rng.uniform(0.001, 0.003, 8)
    assert projected_disc_area(xy, r, 1e-4) == pytest.approx(
        ref.projected_disc_area(xy, r, 1e-4), rel=ROUNDOFF)


def test_stl_lattice_fill_reports_count_diameter_sphericity(tmp_path):
    # a sphere of diameter 20 mm (icosphere, 1280 faces) filled at d_p = 1 mm
    R = 0.01
    tris = icosphere(R, 3)
    path = tmp_path / "ball.stl"
    write_ascii_stl(path, tris)
    t = stl_template(path, 0.001)
    info = t.info
    V_mesh = info["mesh_volume"]
    # the icosphere's volume is below the sphere's (its faces are chords: measured
    # -0.86 %); bound 1 %
    assert V_mesh == pytest.approx(4 / 3 * np.pi * R**3, rel=0.01)
    # lattice points inside ~ V / d_p^3 up to the surface layer, at most about
    # (area x d_p / 2) / V = 1.5 d_p / R = 15 % and mostly cancelling; measured 4142 vs
    # 4153; bound 5 %
    assert t.count == pytest.approx(V_mesh / 0.001**3, rel=0.05)
    # d_v counts each point as its lattice cube (Natsui Table 1 / Eq. 16)
    assert info["volume_equivalent_diameter"] == pytest.approx(
        (6 / np.pi * t.count * 0.001**3) ** (1 / 3), rel=1e-12)
    assert t.volume == pytest.approx(t.count * 0.001**3, rel=1e-12)
    # the voxel inertia of a filled ball is close to the ball's of the same volume,
    # 0.4 M R^2 (the lattice surface is ragged on the scale d_p / R = 10 %; measured
    # +0.44 %); bound 3 %
    M = t.volume
    R_v = info["volume_equivalent_diameter"] / 2
    assert np.allclose(t.principal_moments, 0.4 * M * R_v**2, rtol=0.03)
    # Wadell sphericity of the mesh is 1 for a sphere, minus faceting
    assert info["wadell_sphericity"] == pytest.approx(1.0, abs=0.005)
    # Carman's from the sphere assembly: pi d_v^2 / 4 over the assembly's mean projected
    # area, 1 for a ball up to the assembly's outline, which reaches up to d_p / 2 beyond
    # the ball of d_v (up to 2 d_p / d_v = 10 % more area); measured 0.963
    assert 0.90 < info["carman_sphericity"] < 1.02
    # a cube: Wadell sphericity (pi/6)^(1/3) * ... = pi^(1/3) 6^(2/3) / 6 = 0.806
    side = 0.0105
    write_ascii_stl(tmp_path / "cube.stl", cube(side))
    tc = stl_template(tmp_path / "cube.stl", 0.001)
    assert tc.info["wadell_sphericity"] == pytest.approx(np.pi ** (1 / 3) * 6 ** (2 / 3) / 6,
                                                         rel=1e-12)
    # an 10.5 mm cube centred on the lattice holds 11^3 points at spacing 1 mm
    assert tc.count == 11**3
    # an open surface is refused
    write_ascii_stl(tmp_path / "open.stl", cube(side)[:-1])
    with pytest.raises(ValueError, match="not a closed surface"):
        stl_template(tmp_path / "open.stl", 0.001)
    # fill_mesh agrees with the brute-force oracle on the lattice it tests
    c = fill_mesh(icosphere(0.004, 1), 0.001)
    assert len(c) == int(ref.inside_mesh(c, icosphere(0.004, 1)).sum())


def test_mean_projected_area_of_sphere_is_pi_r2():
    r = 0.005
    # one sphere: pi r^2 in every direction; the raster (300 cells per radius here)
    # counts cell centres in the disc, a lattice-point count whose error is far below
    # perimeter x h / area = 2 h / r = 7e-3; measured 1.7e-4; bound 1e-3
    a = mean_projected_area(np.zeros((1, 3)), np.array([r]))
    assert a == pytest.approx(np.pi * r * r, rel=1e-3)


# --------------------------------------------------------------------------- insertion


def coke_pour(count: int = 30, **kw) -> dict:
    return {"type": "bodies", "material": "coke",
            "template": {"kind": "builtin", "name": "adema_coke7"}, "count": count,
            "region": {"shape": "cylinder", "center": [0, 0], "radius": 0.07,
                       "z_min": 0.0, "z_max": 0.25},
            "size": {"kind": "normal", "of": "diameter", "mean": 0.0288, "std": 0.0015,
                     "cap": 0.25}, **kw}


def test_body_insertion_no_overlap_sizes_orientations(tmp_path):
    data = study([coke_pour(40)], [
        {"type": "cylinder", "name": "tube", "axis_point": [0, 0, 0], "axis": [0, 0, 1],
         "radius": 0.071, "length_min": 0.0, "length_max": 0.3, "bottom": True,
         "material": "steel"}], duration=1e-4)
    sim = build(tmp_path, data)
    st, ext = sim.state, sim.extensions[0]
    assert isinstance(ext, RigidBodies) and ext.n == 40 and st.n == 280
    # no two members of different bodies overlap (touching allowed: 1e-12 m slack)
    pos, rad, body = st.live("position"), st.live("radius"), st.live("body")
    pairs = cKDTree(pos).query_pairs(2 * rad.max(), output_type="ndarray")
    other = body[pairs[:, 0]] != body[pairs[:, 1]]
    gap = (np.linalg.norm(pos[pairs[:, 0]] - pos[pairs[:, 1]], axis=1)
           - rad[pairs[:, 0]] - rad[pairs[:, 1]])[other]
    assert gap.min() >= -1e-12
    # inside the region (and the tube)
    assert np.all(np.hypot(pos[:, 0], pos[:, 1]) + rad <= 0.07 + 1e-12)
    # sizes: the drawn diameters are the bodies' volume-equivalent diameters, within caps
    d_v = (6 * ext.mass[:40] / 1050.0 / np.pi) ** (1 / 3)
    assert np.all((d_v > 0.0288 * 0.75) & (d_v < 0.0288 * 1.25))
    assert np.std(d_v) > 0
    # member flags, body ids, contact mass
    assert np.all(st.flags[:280] & BODY_MEMBER)
    assert np.all(st.contact_mass[:280] == np.repeat(ext.mass[:40], 7))
    assert np.allclose(np.bincount(body, weights=st.mass[:280]), ext.mass[:40],
                       rtol=1e-13, atol=0)
    # a seeded study gives the same bodies
    sim2 = build(tmp_path, data)
    assert np.array_equal(sim2.state.live("position"), pos)


def test_random_quaternions_are_uniform():
    # the mean of R over uniformly random rotations is 0; 20000 samples, each entry of R
    # has variance 1/3, so the mean's standard error is 0.0041: bound 5 sigma = 0.02
    R = np.array([quat_to_matrix(q) for q in random_quaternions(np.random.default_rng(0),
                                                                20000)])
    assert np.abs(R.mean(axis=0)).max() < 0.02


def test_first_free_kernel_vs_oracle():
    rng = np.random.default_rng(8)
    placed = rng.uniform(0, 0.05, (60, 3))
    prad = rng.uniform(0.002, 0.004, 60)
    cand = rng.uniform(0, 0.05, (30, 4, 3))
    radii = np.array([0.003, 0.002, 0.0025, 0.002])
    ok = rng.random(30) > 0.2
    cell = 2 * 0.004 + 1e-9
    lo = np.zeros(3)
    dims = np.full(3, int(np.ceil(0.05 / cell)), np.int64)
    from granflow.geometry.placement import grid_insert

    head = np.full(int(dims.prod()), -1, np.int64)
    nxt = np.full(60, -1, np.int64)
    for j in range(60):
        grid_insert(j, placed, lo, 1 / cell, dims, head, nxt)
    got = first_free(cand, radii, ok, placed, prad, lo, 1 / cell, dims, head, nxt)
    assert got == ref.first_free(cand, radii, ok, placed, prad)
    assert got >= 0


def test_rigid_bodies_operation_required_and_checked(tmp_path):
    data = study([coke_pour(3)], operations=[], duration=1e-4)
    data["bonds"] = []
    # without rigid_bodies the sub-spheres stay free: nothing turns them into bodies
    sim = build(tmp_path, data)
    assert sim.extensions == [] and not np.any(sim.state.flags & BODY_MEMBER)
    # rigid_bodies with no bodies is an error
    bad = study([{"type": "explicit", "material": "coke", "radius": 0.005,
                  "positions": [[0, 0, 0.1]]}], duration=1e-4)
    with pytest.raises(StudyError, match="no `bodies` insertion"):
        build(tmp_path, bad)


# --------------------------------------------------------------------------- rigid dynamics


def test_torque_free_asymmetric_clump_conserves_energy_and_momentum(tmp_path):
    """An asymmetric clump spinning near its intermediate axis (the unstable one:
    it tumbles) for 1e4 steps of dt = 1e-4 s (omega dt = 2e-3, a DEM-like step).

    Energy: the DLM splitting's error is O((omega dt)^2) times the body's asymmetry,
    bounded, no drift: measured 4.7e-8; bound 1e-6 (the issue's). Natsui's Eqs. (9)-(14)
    (orientation turned about the frozen omega) give 1.6e-4 here: shown, not asserted
    beyond being worse. Angular momentum: no torque acts, so L is exactly constant
    (bound: round-off). The orientation follows Euler's equations: compared with a
    tight solve_ivp integration (DOP853, rtol 1e-12), the member positions after 1 s
    agree to 1e-5 of the body size (the splitting's global error, O(dt^2): measured
    7.1e-7)."""
    data = study([{"type": "bodies", "material": "coke",
                   "template": {"kind": "builtin", "name": "coke_d"}, "count": 1,
                   "orientation": "template", "angular_velocity": [3.0, 20.0, 1.0],
                   "region": {"shape": "box", "lower": [-0.1, -0.1, -0.1],
                              "upper": [0.1, 0.1, 0.1]}}],
                 gravity=(0, 0, 0), dt=1e-4, duration=1.0)
    sim = build(tmp_path, data)
    ext = sim.extensions[0]
    L0 = ext.angular_momentum[0].copy()
    I_b = ext.inertia[0].copy()
    w0 = ext.omega[0].copy()
    q0 = ext.quaternion[0].copy()
    x0 = ext.position[0].copy()
    n = ext.member_count[0]
    E = np.empty(sim.total_steps)
    for k in range(sim.total_steps):
        sim.step()
        E[k] = sim.last_stats[0] + sim.last_stats[1]
    assert sim.total_steps == 10_000
    E0 = 0.5 * w0 @ L0
    assert np.abs(E / E0 - 1).max() < 1e-6
    assert np.linalg.norm(ext.angular_momentum[0] - L0) <= 1e-14 * np.linalg.norm(L0)
    # the exact body energy replaced the members' in the step statistics
    assert E[-1] == pytest.approx(0.5 * ext.omega[0] @ ext.angular_momentum[0], rel=1e-12)
    assert np.array_equal(ext.position[0], x0)

    # reference: Euler's equations in the body frame + quaternion kinematics
    def rhs(t, y):
        w, q = y[:3], y[3:]
        dw = np.array([(I_b[1] - I_b[2]) * w[1] * w[2] / I_b[0],
                       (I_b[2] - I_b[0]) * w[2] * w[0] / I_b[1],
                       (I_b[0] - I_b[1]) * w[0] * w[1] / I_b[2]])
        q0_, q1, q2, q3 = q
        dq = 0.5 * np.array([-q1 * w[0] - q2 * w[1] - q3 * w[2],
                             q0_ * w[0] + q2 * w[2] - q3 * w[1],
                             q0_ * w[1] - q1 * w[2] + q3 * w[0],
                             q0_ * w[2] + q1 * w[1] - q2 * w[0]])
        return np.concatenate([dw, dq])

    R0 = ref.rotation_matrix(q0)
    sol = integrate.solve_ivp(rhs, (0, 1.0), np.concatenate([R0.T @ w0, q0]), rtol=1e-12,
                              atol=1e-14, method="DOP853")
    Rref = ref.rotation_matrix(sol.y[3:, -1] / np.linalg.norm(sol.y[3:, -1]))
    off = ext.offset[:n]
    got = sim.state.position[:n] - ext.position[0]
    size = np.linalg.norm(off, axis=1).max()
    assert np.abs(got - off @ Rref.T).max() < 1e-5 * size
    # Natsui's scheme on the same motion: worse energy behaviour
    q, dev = q0.copy(), 0.0
    for _ in range(2000):
        q = ref.natsui_rotation_step(q, L0, I_b, 1e-4)
        w = ref.world_omega(q, L0, I_b)
        dev = max(dev, abs(0.5 * w @ L0 / E0 - 1))
    assert dev > 10 * np.abs(E / E0 - 1).max()


def test_clump_resting_on_plane_carries_exactly_its_weight(tmp_path):
    """An irregular clump (members' mass-weighted centre off the union's centre of mass)
    dropped from just above a plane comes to rest and presses on it with exactly its
    weight. With the gravity moment of the members not removed it would roll for ever.
    At rest (kinetic energy < 1e-20 J) the contact forces balance the weight to
    round-off: bound 1e-9 relative (measured 2.2e-16, kinetic energy 5e-31 J)."""
    data = study([{"type": "bodies", "material": "coke",
                   "template": {"kind": "builtin", "name": "coke_d"}, "count": 1,
                   "region": {"shape": "box", "lower": [-0.05, -0.05, 0.0],
                              "upper": [0.05, 0.05, 0.0295]}}], [floor()],
                 restitution=0.2, dt=4e-5, duration=0.6)
    sim = build(tmp_path, data)
    ext = sim.extensions[0]
    assert np.linalg.norm(ext.gravity_moment[0]) > 1e-4  # shares are off the COM
    W = ext.mass[0] * 9.81
    sim.run()
    assert sim.last_stats[0] + sim.last_stats[1] < 1e-20
    assert -sim.wall_force[0, 2] == pytest.approx(W, rel=1e-9)
    assert np.abs(sim.wall_force[0, :2]).max() < 1e-9 * W
    assert np.linalg.norm(ext.force[0]) < 1e-9 * W
    assert sim.wall_contact_count >= 3  # it rests on three (or more) sub-spheres


def test_body_checkpoint_continues_bit_for_bit(tmp_path):
    data = study([coke_pour(12)], [floor()], dt=4e-5, duration=0.02)
    a = build(tmp_path, data)
    for _ in range(150):
        a.step()
    a.loaded.text = a.loaded.text  # the checkpoint checks the study text
    path = tmp_path / "c.npz"
    save_checkpoint(a, path)
    arrays = a.extensions[0].state_arrays()
    for _ in range(150):
        a.step()
    b = build(tmp_path, data)
    load_checkpoint(b, path)
    b.extensions[0].load_state_arrays(arrays)
    for _ in range(150):
        b.step()
    assert np.array_equal(a.state.live("position"), b.state.live("position"))
    assert np.array_equal(a.extensions[0].live("quaternion"),
                          b.extensions[0].live("quaternion"))


def test_removing_a_member_removes_its_body(tmp_path):
    sim = build(tmp_path, study([coke_pour(5)], [floor()], duration=1e-3))
    ext = sim.extensions[0]
    victim = int(ext.member_start[2]) + 3
    mask = np.zeros(sim.state.n, bool)
    mask[victim] = True
    sim.remove(mask, 3)
    sim.step()
    assert ext.n == 4 and sim.state.n == 28
    # the remaining bodies still own contiguous members
    for b in range(ext.n):
        s = ext.member_start[b]
        assert np.all(sim.state.body[s: s + 7] == ext.ids[b])
    # a removal of everything leaves no body
    sim.remove(np.ones(sim.state.n, bool), 3)
    ext.drift(sim)
    assert ext.n == 0


def test_freeze_operation_at_rest(tmp_path):
    ops = [{"type": "rigid_bodies"},
           {"type": "freeze", "time": 0.05, "materials": ["coke"], "max_speed": 0.5,
            "check_every": 10}]
    sim = build(tmp_path, study([coke_pour(6)], [floor()], operations=ops, duration=0.3))
    sim.run()
    fz = sim.operations[0]  # rigid_bodies is an integrator, not an operation
    assert fz.done and fz.frozen_count == 42
    assert np.all(sim.state.flags[:42] & FIXED)
    assert np.all(sim.state.velocity[:42] == 0.0)
    ext = sim.extensions[0]
    assert np.all(ext.frozen(sim)) and np.all(ext.velocity[:6] == 0.0)


def test_freeze_at_start_then_release(tmp_path):
    """Hold bodies in the air (frozen at t = 0: no weight, not integrated), release them:
    they fall from rest. Frozen, the bodies keep their place to the bit."""
    ops = [{"type": "rigid_bodies"}, {"type": "freeze", "time": 0.0},
           {"type": "release", "time": 0.02}]
    pour = coke_pour(4)
    pour["region"]["z_min"] = 0.05  # well above the floor: no body lands in the run
    sim = build(tmp_path, study([pour], [floor()], operations=ops, duration=0.04))
    ext = sim.extensions[0]
    sim.step()
    x0 = ext.live("position").copy()
    while sim.time < 0.02 - 1e-12:
        sim.step()
    assert np.array_equal(ext.live("position"), x0)
    sim.step()  # released after this step
    assert not np.any(sim.state.flags[: sim.state.n] & FIXED)
    sim.run()
    # free fall from rest: v = g (t - dt/2), exact for velocity Verlet under a constant
    # force (round-off only; bound 1e-9 relative). The dt/2: the forces of the release
    # step were computed while frozen, without weight, and feed the first half kick.
    t = sim.time - sim.operations[1].frozen_at - 0.5 * sim.dt
    assert np.allclose(ext.velocity[:4, 2], -9.81 * t, rtol=1e-9, atol=0)


# --------------------------------------------------------------------------- joint springs


def test_joint_spring_kernel_vs_oracle():
    rng = np.random.default_rng(4)
    n, m = 12, 30
    pos = rng.uniform(0, 0.01, (n, 3))
    vel = rng.normal(size=(n, 3))
    bi = rng.integers(0, n, m)
    bj = (bi + 1 + rng.integers(0, n - 1, m)) % n
    r0 = pos[bi] - pos[bj] + 1e-4 * rng.normal(size=(m, 3))
    mat = rng.integers(0, 2, m)
    mred = rng.uniform(1e-5, 2e-5, m)
    ired = rng.uniform(1e-11, 2e-11, m)
    om = rng.normal(scale=10.0, size=(n, 3))
    kn, ks = np.array([1.0, 0.01]), np.array([0.5, 0.02])
    zeta, brk = np.array([0.3, 0.0]), np.array([np.inf, 0.05])
    zeta_r = np.array([0.4, 0.2])
    act, oact = np.ones(m, bool), np.ones(m, bool)
    f, of = np.zeros((n, 3)), np.zeros((n, 3))
    t, ot = np.zeros((n, 3)), np.zeros((n, 3))
    out = np.zeros(4)
    joint_spring_forces(m, bi, bj, r0, mat, mred, ired, act, kn, ks, zeta, zeta_r, brk, pos,
                        vel, om, f, t, out)
    e, broken, smax = ref.joint_spring_forces(bi, bj, r0, mat, mred, ired, oact, kn, ks, zeta,
                                              zeta_r, brk, pos, vel, om, of, ot)
    assert np.allclose(f, of, rtol=1e-12, atol=1e-15)
    assert np.allclose(t, ot, rtol=1e-12, atol=1e-20) and np.abs(t).max() > 0
    assert np.abs(t.sum(axis=0)).max() < 1e-12 * np.abs(t).max()  # no net torque
    assert out[0] == pytest.approx(e, rel=1e-12) and out[1] == broken
    assert out[2] == pytest.approx(smax, rel=1e-12)
    assert np.array_equal(act, oact) and broken > 0
    assert np.abs(f.sum(axis=0)).max() < 1e-12  # action = reaction
    # the dashpots' power: what the damped forces and torques take from the motion
    # beyond the undamped ones, summed over the particles (1e-12 of it)
    f0, t0 = np.zeros((n, 3)), np.zeros((n, 3))
    joint_spring_forces(m, bi, bj, r0, mat, mred, ired, np.ones(m, bool), kn, ks,
                        np.zeros(2), np.zeros(2), brk, pos, vel, om, f0, t0, np.zeros(4))
    damped = -float(((f - f0) * vel).sum() + ((t - t0) * om).sum())
    assert damped > 0 and out[3] == pytest.approx(damped, rel=1e-12)


def test_joint_spring_force_is_gradient_of_its_energy():
    """F = -dU/dx (central differences, step 1e-9 m: truncation O(h^2) ~ 1e-18 relative,
    round-off ~ 1e-16 / 1e-9 * |U| ~ 1e-7 of |F|: bound 1e-5)."""
    rng = np.random.default_rng(9)
    pos = np.array([[0.0, 0.0, 0.0], [0.002, 0.0003, -0.0002]])
    r0 = np.array([[-0.002, 0.0, 0.0]])  # bond i=0, j=1 at creation
    args = (np.array([0]), np.array([1]), r0, np.array([0]), np.array([1e-5]),
            np.array([1e-11]))
    kn, ks, brk = np.array([0.7]), np.array([0.4]), np.array([np.inf])
    z = zr = np.zeros(1)

    zero = np.zeros((2, 3))

    def energy(p):
        out = np.zeros(4)
        joint_spring_forces(1, *args, np.ones(1, bool), kn, ks, z, zr, brk, p, zero, zero,
                            np.zeros((2, 3)), np.zeros((2, 3)), out)
        return out[0]

    f = np.zeros((2, 3))
    joint_spring_forces(1, *args, np.ones(1, bool), kn, ks, z, zr, brk, pos, zero, zero, f,
                        np.zeros((2, 3)), np.zeros(4))
    h = 1e-9
    for i in range(2):
        for c in range(3):
            dp = pos.copy()
            dp[i, c] += h
            dm = pos.copy()
            dm[i, c] -= h
            g = (energy(dp) - energy(dm)) / (2 * h)
            assert -g == pytest.approx(f[i, c], abs=1e-5 * np.abs(f).max())
    del rng


def ore_body(spacing: float = 0.002, centre=(0.0, 0.0), **kw) -> dict:
    x, y = centre
    return {"type": "bodies", "material": "ore", "rigid": False, "count": 1,
            "template": {"kind": "ellipsoid", "semi_axes": [0.005, 0.005, 0.005],
                         "spacing": spacing},
            "region": {"shape": "box", "lower": [x - 0.02, y - 0.02, 0.0],
                       "upper": [x + 0.02, y + 0.02, 0.0125]}, **kw}


def joint_bond(k: float, zeta: float = 0.5) -> list:
    return [{"type": "joint_springs",
             "materials": {"ore": {"stiffness": k, "damping_ratio": zeta}}}]


def flattening(st, p0: np.ndarray, rows: slice | None = None) -> float:
    """1 - H / H_rigid of the spheres ``rows``: H the body's height now, H_rigid the
    height it would have if it had only turned rigidly (best-fit rotation of its initial
    shape, Kabsch)."""
    rows = rows or slice(0, len(p0))
    p, q = st.position[rows], p0[rows]
    a, b = q - q.mean(axis=0), p - p.mean(axis=0)
    U, _, Vt = np.linalg.svd(b.T @ a)
    R = U @ np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))]) @ Vt
    d = 2 * st.radius[rows.start]
    return 1.0 - (np.ptp(p[:, 2]) + d) / (np.ptp((a @ R.T)[:, 2]) + d)


#: ore lumps settled side by side in one run, each in its own 40 mm cell (a body
#: flattened to a heap is < 30 mm wide: they never touch), at independent random
#: orientations: the flattening of a lattice body depends on how its lattice lies on
#: the plate (orientation scatter of one body: std 0.02-0.03)
ORIENTATIONS = 6


def settle_softening(tmp_path, k: float, spacing: float = 0.002, dt: float = 6e-5,
                     duration: float = 0.3) -> tuple[np.ndarray, dict]:
    cells = [(0.04 * (i % 3), 0.04 * (i // 3)) for i in range(ORIENTATIONS)]
    data = study([ore_body(spacing, c) for c in cells], [floor()], E=1e6, dt=dt,
                 duration=duration, operations=[], bonds=joint_bond(k))
    sim = build(tmp_path, data)
    p0 = sim.state.live("position").copy()
    sim.run()
    n = sim.state.n // ORIENTATIONS
    flat = np.array([flattening(sim.state, p0, slice(i * n, (i + 1) * n))
                     for i in range(ORIENTATIONS)])
    return flat, sim.bonds[0].softening_numbers["ore"]


def test_softening_body_flattens_as_ka_falls_with_transition_at_sf(tmp_path):
    """Ore lumps (an ellipsoid of radius 5 mm filled at d_p = 2 mm: 81 sub-spheres,
    d_v = 10.7 mm, rho = 3950, mass rho N d_p^3) dropped on a plate, six orientations,
    settled for 0.3 s (measured: the height is steady from 0.3 s to 1.2 s for
    k_a >= 0.01 and within 0.005 at 0.001) at k_a = 1, 0.1, 0.01, 0.001 N/m. The
    contacts' Young's modulus (1 MPa) hardly matters: at 2 MPa the flattenings differ by
    < 0.005.

    Measured mean flattening 1 - H/H_rigid over the six orientations (std in brackets):
    0.093 (0.025), 0.354 (0.028), 0.644 (0.023), 0.806 (0.052): it grows with every
    tenfold softer spring and saturates towards a frictional heap of sub-spheres.
    Asserted: each step > 0.1, twice three standard errors of a difference of two
    six-orientation means (3 sqrt(2) 0.03 / sqrt(6) = 0.05).

    Natsui's mode change is at Sf = 12/pi (gravity dominates above). The number that
    sets a lattice body's gravity strain is the softening number Pi = rho g d_v d_p / k_a
    (the body-scale Sf; 0.83 / k_a here): the body's stiffness is K ~ k_a d_v / d_p
    (d_v/d_p springs in series, (d_v/d_p)^2 side by side; derivation and plate
    compression in studies/seeds/000_softened_bed/README.md). The mode change falls
    between k_a = 1 (Pi 0.83: mean flattening < 0.15) and 0.1 (Pi 8.3: > 0.25), and the
    mean flattening reaches a quarter of the height (deformation of order one) at
    k_a = 0.25 (log interpolation), where Pi* = 3.3, 13 % below 12/pi. Bound 30 %
    (it was a factor 2): the orientation scatter of the six-orientation means (0.011)
    over the flattening's slope (0.26 per decade of k_a) moves k* by ~14 %, twice that
    is 28 %. Natsui's own use of Sf, k = k_a (rho g d_v^2 / k_a = 4.5 / k_a), is 18
    there, more than twice 12/pi (asserted: it would put the mode change at k_a = 1.2
    N/m, where this body keeps ~90 % of its height).

    Not asserted: the same lump filled at d_p = 1.25 mm (254 spheres) flattens 0.77 +-
    0.06 times as much at k_a = 0.1 and 0.73 at k_a = 1 (8 orientations). Pi is then
    0.625 times as large, which predicts 0.63 at k_a = 1 (small strain, flattening
    proportional to Pi) and 0.85 at k_a = 0.1 (the flattening curve above, log-linear
    between Pi 0.83 and 8.3); Natsui's Sf predicts 1.0 at both: Pi is the closer, not an
    exact collapse at 5-9 sub-spheres across."""
    flat, sf = {}, {}
    for k in (1.0, 0.1, 0.01, 0.001):
        f, sf[k] = settle_softening(tmp_path, k)
        flat[k] = float(f.mean())
    assert sf[1.0]["Sf_body_first"] < SF_BALANCE < sf[0.1]["Sf_body_first"]
    assert flat[1.0] < 0.15 and flat[0.1] > 0.25
    ks = sorted(flat, reverse=True)
    assert all(flat[b] - flat[a] > 0.1 for a, b in zip(ks, ks[1:], strict=False))
    # where the mean flattening reaches a quarter: log-linear between the bracketing k_a
    quarter = 0.25
    a, b = next((a, b) for a, b in zip(ks, ks[1:], strict=False)
                if flat[a] < quarter <= flat[b])
    w = (quarter - flat[a]) / (flat[b] - flat[a])
    k_star = 10 ** ((1 - w) * math.log10(a) + w * math.log10(b))
    pi_star = sf[1.0]["Sf_body_first"] / k_star  # the softening number at the transition
    sf_natsui = sf[1.0]["Sf_first"] / k_star
    assert abs(pi_star / SF_BALANCE - 1) < 0.3
    assert sf_natsui > 2 * SF_BALANCE


def separated_block(**extra) -> dict:
    """One softening body: a 3x3x3 block of ore spheres 2 mm apart whose radii (0.4 of
    the spacing) keep them from touching, placed near the origin."""
    a = 0.002
    g = np.arange(3) * a
    centres = np.array([[x, y, z] for x in g for y in g for z in g])
    return {"type": "bodies", "material": "ore", "rigid": False, "count": 1,
            "template": {"kind": "spheres", "centres": centres.tolist(),
                         "radii": [0.4 * a] * 27},
            "region": {"shape": "box", "lower": [-0.05, -0.05, -0.05],
                       "upper": [0.05, 0.05, 0.05]}, **extra}


def test_undamped_joint_spring_body_energy_is_bounded(tmp_path):
    """A 3x3x3 block of spheres (r = 0.4 d_p: they never touch) joined by undamped joint
    springs (k_a = 1 N/m), spinning at 20 rad/s in zero gravity: centrifugal stretching
    and the springs' resistance to rotation exchange energy with the motion. Kinetic
    plus spring energy over 1e4 steps at dt = 4e-5 s (omega_max dt <= 0.05 for the
    stiffest sphere, Gershgorin bound): velocity Verlet keeps it bounded with an
    O((omega dt)^2) oscillation, no drift. Measured max deviation 4.5e-5; bound 1e-4.
    Drift (mean of the last 2000 steps vs the first 2000): measured -1.9e-7; bound
    1e-5."""
    data = study([separated_block(orientation="template",
                                  angular_velocity=[0.0, 5.0, 20.0])],
                 gravity=(0, 0, 0), E=1e6, dt=4e-5, duration=0.4, operations=[],
                 bonds=joint_bond(1.0, zeta=0.0))
    sim = build(tmp_path, data)
    bond = sim.bonds[0]
    assert bond.n == 54  # nearest neighbours only: 1.5 (r_i + r_j) = 1.2 d_p
    E = np.empty(sim.total_steps)
    for k in range(sim.total_steps):
        sim.step()
        E[k] = sim.last_stats[0] + sim.last_stats[1] + bond.energy
    assert sim.contact_count == 0
    E0 = E[0]
    assert np.abs(E / E0 - 1).max() < 1e-4
    assert abs(E[-2000:].mean() / E[:2000].mean() - 1) < 1e-5
    assert bond.max_strain > 1e-4  # the springs did work


def test_spin_dashpot_damps_relative_spin_and_conserves_spin_momentum(tmp_path):
    """Sub-spheres of a softening body (not touching: r = 0.4 d_p) given random spins in
    zero gravity. With spin_damping_ratio 0.5 the spin dashpots between joined spheres
    turn the spread of the spins into a common spin: their torques are equal and opposite,
    so sum(I w) stays put (round-off: bound 1e-12 relative; measured 7e-17) while the
    spread falls by more than 100 in 0.1 s (rotational rate of a bond sqrt(k_s d_p^2 /
    I*) = 1.9e3 rad/s, so 0.1 s is ~100 damping times: measured factor 3e15)."""
    data = study([separated_block()],
                 gravity=(0, 0, 0), E=1e6, dt=4e-5, duration=0.1, operations=[],
                 bonds=[{"type": "joint_springs", "materials": {"ore": {
                     "stiffness": 1.0, "damping_ratio": 0.0, "spin_damping_ratio": 0.5}}}])
    sim = build(tmp_path, data)
    st = sim.state
    w = np.random.default_rng(1).normal(scale=50.0, size=(27, 3))
    st.angular_velocity[:27] = w
    sim.energy_reference += 0.5 * float((st.inertia[:27, None] * w**2).sum())
    spin0 = (st.inertia[:27, None] * w).sum(axis=0)
    spread0 = np.std(w, axis=0).max()
    sim.run()
    spin = (st.inertia[:27, None] * st.angular_velocity[:27]).sum(axis=0)
    assert np.abs(spin - spin0).max() < 1e-12 * np.abs(st.inertia[:27, None] * w).sum()
    assert np.std(st.angular_velocity[:27], axis=0).max() < spread0 / 100


def test_joint_springs_bonds_schedule_breakage_and_dt_check(tmp_path):
    body = ore_body(angular_velocity=[0.0, 0.0, 50.0])  # spinning: its bonds stretch
    data = study([body], [floor()], E=2e6, operations=[], duration=2e-3,
                 bonds=[{"type": "joint_springs", "materials": {"ore": {
                     "schedule": [[0.0, 1.0], [1e-3, 0.01]], "break_strain": 1e-12}}}])
    sim = build(tmp_path, data)
    b = sim.bonds[0]
    # 81 lattice spheres: each joined to its face (d_p) and edge (1.41 d_p) neighbours
    # within 1.5 d_p, not to body-diagonal ones (1.73 d_p)
    lengths = np.linalg.norm(b.r0, axis=1)
    assert np.allclose(np.unique(np.round(lengths / 0.002, 9)), [1.0, 2**0.5])
    assert np.all(sim.state.body[: sim.state.n] == -1)  # free spheres, touching each other
    # each sub-sphere weighs its lattice cube, rho d_p^3 (Natsui Eq. 16)
    assert np.allclose(sim.state.mass[: sim.state.n], 3950.0 * 0.002**3, rtol=1e-12)
    b.stiffness_at(5e-4)
    assert b._kn[sim.materials.index("ore")] == pytest.approx(0.505, rel=1e-12)
    sim.run()
    assert b.broken > 0  # a tiny break strain breaks the bonds that stretch
    # a dt too long for stiff springs is refused with the bound
    stiff = study([ore_body()], [floor()], E=2e6, operations=[],
                  bonds=[{"type": "joint_springs", "materials": {"ore": {"stiffness": 1e4}}}])
    with pytest.raises(StudyError, match="too long for the joint springs"):
        build(tmp_path, stiff)
    # softening bodies of a material without springs
    bad = study([ore_body()], operations=[],
                bonds=[{"type": "joint_springs", "materials": {"coke": {"stiffness": 1}}}])
    with pytest.raises(StudyError, match="have no joint springs"):
        build(tmp_path, bad)


def test_body_insertion_plugin_is_registered():
    from granflow.plugin.registry import load_registry

    reg = load_registry()
    assert reg.get("insertion", "bodies") is BodiesInsertion
    for kind, name in (("integration", "rigid_bodies"), ("operation", "freeze"),
                       ("bond", "joint_springs")):
        assert reg.get(kind, name) is not None


def test_template_description_mentions_counts():
    t = builtin_template("adema_coke7")
    assert isinstance(t, BodyTemplate)
    assert "7 sub-spheres" in t.describe()


def test_joint_springs_body_field_numbers_each_softening_body(tmp_path):
    """``body_field`` registers an integer field holding each sub-sphere's softening body:
    two ore bodies give 0 and 1 on exactly their own members (the body layouts' rows),
    written to every frame; without it no field is registered."""
    two = ore_body(count=2)
    two["region"] = {"shape": "box", "lower": [-0.03, -0.03, 0.0],
                     "upper": [0.03, 0.03, 0.03]}
    data = study([two], [floor()], operations=[], duration=1e-3,
                 bonds=[{"type": "joint_springs", "body_field": "ore_body",
                         "materials": {"ore": {"stiffness": 1.0}}}])
    sim = build(tmp_path, data)
    st = sim.state
    field = st.ore_body[:st.n]
    (lay,) = [x for x in layouts(sim) if not x.rigid]
    for b in range(2):
        assert (field[lay.members(b)] == b).all()
    assert sorted(np.unique(field).tolist()) == [0, 1]
    assert np.count_nonzero(field == 0) == np.count_nonzero(field == 1) == len(lay.members(0))
    plain = build(tmp_path, study([two], [floor()], operations=[], duration=1e-3,
                                  bonds=[{"type": "joint_springs",
                                          "materials": {"ore": {"stiffness": 1.0}}}]))
    assert not hasattr(plain.state, "ore_body")
    with pytest.raises(ValidationError):
        JointSprings.Config(type="joint_springs", body_field="1 bad",
                            materials={"ore": {"stiffness": 1.0}})


def test_joint_spring_dashpots_are_in_the_energy_balance(tmp_path):
    """A spinning block of 27 separated spheres (no contacts, zero gravity) joined by
    damped joint springs (damping_ratio 0.3, spin_damping_ratio 0.5) loses 95 % of its
    energy in 0.1 s to the dashpots, which book it (``sim.book_dissipation``) as
    dissipated: the run's energy balance closes to -8.4e-3 of the input at dt = 4e-5 s and
    -4.2e-3 at 2e-5 s (bound 1.2e-2; first order, since the dashpots' power is taken at
    the half-step velocities of the force pass: ratio 1.7-2.3). Unbooked, the whole
    dissipation was the residual (0.96 of the input)."""
    residuals = []
    for dt in (4e-5, 2e-5):
        data = study([separated_block(orientation="template",
                                      angular_velocity=[0.0, 5.0, 20.0])],
                     gravity=(0, 0, 0), E=1e6, dt=dt, duration=0.1, operations=[],
                     bonds=[{"type": "joint_springs", "materials": {"ore": {
                         "stiffness": 1.0, "damping_ratio": 0.3,
                         "spin_damping_ratio": 0.5}}}])
        (tmp_path / f"dt{dt:g}").mkdir()
        sim = build(tmp_path / f"dt{dt:g}", data)
        for _ in range(sim.total_steps):
            sim.step()
        balance = sim.accuracy.energy_balance(sim)
        assert sim.contact_count == 0
        assert balance["dissipated_booked"] > 0.9 * balance["input"]
        assert balance["dissipated"] == pytest.approx(balance["dissipated_booked"], rel=1e-9)
        residuals.append(balance["residual_relative"])
    assert abs(residuals[0]) < 1.2e-2
    assert 1.7 < residuals[0] / residuals[1] < 2.3
