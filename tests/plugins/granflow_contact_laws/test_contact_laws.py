"""Built-in contact and rolling laws (plugins/granflow_contact_laws) and granflow.testing.

Kernels are checked against the plain-Python oracles of ``reference.py`` on random
contacts; the physics against closed forms (Hertz impact, sliding impact, rolling
deceleration); the restitution calibration against the closed form of the clamped
linear oscillator; and the contract checks of :mod:`granflow.testing` both pass for the
built-in laws and fail for deliberately broken ones.
"""

from __future__ import annotations

import math
import os

import numba
import numpy as np
import pydantic
import pytest

import granflow_contact_laws as gcl
from granflow import testing as gt
from granflow.contact.batch import BATCH, H0, OH0, P0, RI, RJ, pair_geometry, store_result
from granflow.interfaces import HistorySlot
from granflow.plugin.registry import Registry
from granflow_contact_laws import EPSD, ConstantTorque, HertzMindlin, LinearSpringDashpot
from granflow_contact_laws import reference as ref
from granflow_contact_laws import restitution as rest
from granflow_contact_laws.hertz_mindlin import _hm_force, hertz_mindlin_pair_kernel
from granflow_contact_laws.rolling import constant_torque_wall_kernel

LSD = {"type": "linear_spring_dashpot", "normal_stiffness": 1e3}
CONTACT_LAWS = [(HertzMindlin, None), (LinearSpringDashpot, LSD)]
CONTACT_IDS = ["hertz_mindlin", "linear_spring_dashpot"]
ROLLING_LAWS = [ConstantTorque, EPSD]
E_VALUES = (0.1, 0.3, 0.5, 0.7, 0.9)


# ------------------------------------------------------------------ registration, config


def test_registers_all_laws_with_their_tags():
    registry = Registry()
    gcl.granflow_register(registry=registry)
    assert registry.get("contact", "hertz_mindlin") is HertzMindlin
    assert registry.get("contact", "linear_spring_dashpot") is LinearSpringDashpot
    assert registry.get("rolling", "constant_torque") is ConstantTorque
    assert registry.get("rolling", "epsd") is EPSD


def test_config_validation_and_defaults():
    mats = gt.material_table()
    lsd = gt.make_law(LinearSpringDashpot, LSD, mats)
    assert lsd.tangential_stiffness == pytest.approx(2.0 / 7.0 * 1e3, rel=1e-15)
    for bad in ({"type": "linear_spring_dashpot"},
                {"type": "linear_spring_dashpot", "normal_stiffness": -1.0},
                {**LSD, "tangential_stiffness": 0.0}):
        with pytest.raises(pydantic.ValidationError):
            LinearSpringDashpot.Config.model_validate(bad)
    with pytest.raises(pydantic.ValidationError):
        EPSD.Config(damping_ratio=-0.1)
    hm = gt.make_law(HertzMindlin, {"type": "hertz_mindlin", "tangential_damping": False},
                     mats)
    assert hm.pair_parameters()[0, 0, 4] == 0.0


def test_kernels_work_through_instances():
    # the simulation calls law.pair_kernel on an instance: must not bind as a method
    mats = gt.material_table()
    for cls, cfg in CONTACT_LAWS:
        law = gt.make_law(cls, cfg, mats)
        assert law.pair_kernel is type(law).pair_kernel
        assert law.wall_kernel is type(law).wall_kernel
    for cls in ROLLING_LAWS:
        law = gt.make_law(cls, None, mats)
        assert law.pair_kernel is type(law).pair_kernel


def test_pair_parameters_layout_and_missing_pairs():
    nan = math.nan
    mats = gt.material_table(
        3, youngs_modulus=[1e7, 2e7, 5e7], poissons_ratio=[0.2, 0.3, 0.25],
        restitution=[[0.5, 0.7, nan], [0.7, 1.0, 0.4], [nan, 0.4, 0.9]],
        friction=[[0.3, 0.4, nan], [0.4, 0.5, 0.2], [nan, 0.2, 0.1]],
        rolling_friction=[[0.01, 0.02, nan], [0.02, 0.03, 0.0], [nan, 0.0, 0.05]])
    hm = gt.make_law(HertzMindlin, None, mats).pair_parameters()
    assert hm.shape == (3, 3, 5) and hm.dtype == np.float64
    assert hm[0, 1, 0] == mats.effective_youngs_modulus(0, 1)
    assert hm[0, 1, 1] == mats.effective_shear_modulus(0, 1)
    assert hm[0, 1, 2] == 0.4
    assert hm[0, 1, 3] == rest.hertz_damping_coefficient(0.7) == hm[0, 1, 4]
    assert hm[1, 1, 3] == 0.0 == hm[1, 1, 4]           # e = 1: exactly no damping
    assert np.isnan(hm[0, 2, 2:]).all() and np.isnan(hm[2, 0, 2:]).all()
    assert np.isfinite(np.delete(hm.reshape(9, 5), [2, 6], axis=0)).all()
    lsd = gt.make_law(LinearSpringDashpot, LSD, mats).pair_parameters()
    assert lsd.shape == (3, 3, 5)
    assert lsd[1, 2, 3] == rest.linear_damping_ratio(0.4) and lsd[1, 1, 3] == 0.0
    assert np.isnan(lsd[0, 2, 3])
    epsd = gt.make_law(EPSD, {"type": "epsd", "damping_ratio": 0.2}, mats).pair_parameters()
    assert epsd.shape == (3, 3, 2) and epsd[1, 2, 0] == 0.0 and epsd[0, 0, 1] == 0.2
    ct = gt.make_law(ConstantTorque, None, mats).pair_parameters()
    assert ct.shape == (3, 3, 1) and ct[2, 2, 0] == 0.05
    bad = gt.material_table(2, restitution=[[0.5, 0.0], [0.0, 0.5]])
    with pytest.raises(ValueError, match="'m0'-'m1'"):
        gt.make_law(HertzMindlin, None, bad).pair_parameters()


def test_critical_time_step():
    """2/omega of the stiffer mode: normal (Sn/m*) or tangential with free spin
    (3.5 St/m*, a solid sphere's contact-point mobility is 3.5/m)."""
    mats = gt.material_table()
    hm = gt.make_law(HertzMindlin, None, mats)
    E = mats.effective_youngs_modulus(0, 0)
    G = mats.effective_shear_modulus(0, 0)
    R, m, d = 5e-4, 1e-5, 1e-5
    k = max(2.0 * E * math.sqrt(R * d), 3.5 * 8.0 * G * math.sqrt(R * d))
    assert 3.5 * 8.0 * G > 2.0 * E  # for these materials the tangential mode is stiffer
    assert hm.critical_time_step(0, 0, R, m, d) == pytest.approx(2.0 / math.sqrt(k / m),
                                                                rel=1e-14)
    assert hm.critical_time_step(0, 0, R, m, 0.0) == math.inf
    lsd = gt.make_law(LinearSpringDashpot, LSD, mats)
    kt = lsd.tangential_stiffness
    assert lsd.critical_time_step(0, 0, R, m, d) == pytest.approx(
        2.0 / math.sqrt(max(1e3, 3.5 * kt) / m))


# ------------------------------------------------------------------ kernels vs reference


def _plain_runs(law, s: dict, dt: float) -> tuple[list, list]:
    """The plain pair and wall kernels of ``law`` run on the scene ``s`` of
    :func:`_random_setup` with step ``dt``: their argument lists afterwards (the pair's
    forces, history, fn, kn at 10-14 and stats at 15; the wall's at 16-21 and 22), what
    the ledger's and the balance's kernels must reproduce."""
    n, m, nw = len(s["radius"]), len(s["col"]), s["n_wc"]
    pair = [s["row_start"], s["col"], s["pos"], s["vel"], s["omega"], s["radius"],
            s["mass"], s["material"], law.pair_parameters(), dt, s["hist"].copy(),
            np.zeros(m), np.zeros(m), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(4)]
    law.pair_kernel(*pair)
    wall = [nw, s["wc_particle"], s["wc_material"], s["wc_wall"], s["wc_normal"],
            s["wc_overlap"], s["wc_point"], s["wc_wall_vel"], s["pos"], s["vel"],
            s["omega"], s["radius"], s["mass"], s["material"], law.pair_parameters(),
            dt, s["wc_hist"].copy(), np.zeros(nw), np.zeros(nw), np.zeros((n, 3)),
            np.zeros((n, 3)), np.zeros((3, 3)), np.zeros(4)]
    law.wall_kernel(*wall)
    return pair, wall


def _random_setup(seed: int) -> dict:
    """~200 particle pairs (and 200 wall contacts) with random geometry, velocities,
    spins, materials and history; a tenth of them not touching.

    Pairs are "stars": each centre particle has three satellites of its own, so rows of
    the CSR list hold several partners and forces accumulate; whether the centre or the
    satellite owns the pair is random, so j < i and j > i both occur.
    """
    rng = np.random.default_rng(seed)
    n_mat = 3

    def sym(lo: float, hi: float) -> np.ndarray:
        a = rng.uniform(lo, hi, (n_mat, n_mat))
        return (a + a.T) / 2.0

    mats = gt.material_table(
        n_mat, density=rng.uniform(1000, 8000, n_mat),
        youngs_modulus=rng.uniform(5e6, 5e7, n_mat), poissons_ratio=rng.uniform(0.1, 0.4, n_mat),
        restitution=sym(0.2, 1.0), friction=sym(0.1, 0.8), rolling_friction=sym(0.0, 0.2))
    n_star, n_sat = 67, 3
    n = n_star * (1 + n_sat)
    radius = rng.uniform(0.5e-3, 1.5e-3, n)
    mass = 2500.0 * 4.0 / 3.0 * math.pi * radius ** 3 * rng.uniform(0.5, 2.0, n)
    inertia = 0.4 * mass * radius ** 2
    pos = np.zeros((n, 3))
    owners, partners = [], []
    for s in range(n_star):
        c = s * (1 + n_sat)
        pos[c] = 0.01 * np.array([s % 4, s // 4 % 4, s // 16]) - 0.015  # stars apart
        for q in range(1, n_sat + 1):
            u = rng.normal(size=3)
            u /= np.linalg.norm(u)
            # |overlap| >= 0.5 % of r: r_i + r_j - d is ill-conditioned near zero (relative
            # round-off ulp(r)/overlap, in kernel and oracle alike), which 1e-12 would see
            delta = rng.choice([-1.0, 1.0], p=[0.1, 0.9]) * rng.uniform(0.005, 0.1) * min(
                radius[c], radius[c + q])
            pos[c + q] = pos[c] + u * (radius[c] + radius[c + q] - delta)
            pair = (c, c + q) if rng.random() < 0.5 else (c + q, c)
            owners.append(pair[0])
            partners.append(pair[1])
    order = np.argsort(owners, kind="stable")
    owners = np.array(owners)[order]
    col = np.array(partners, np.int64)[order]
    row_start = np.searchsorted(owners, np.arange(n + 1)).astype(np.int64)
    m = len(col)
    vel = rng.normal(0.0, 0.5, (n, 3))
    omega = rng.normal(0.0, 500.0, (n, 3))
    omega[5] = omega[4]  # a pair with exactly no relative spin (rolling w = 0 branch)
    material = rng.integers(0, n_mat, n).astype(np.int32)
    # shear springs up to ~0.3 overlap long, random direction (also off the tangent
    # plane): about half the contacts stick, half slide
    hist = rng.normal(0.0, 1.0, (m, 3)) * rng.uniform(0, 0.3, (m, 1)) * 0.05 * 1e-3
    # wall contacts
    n_wc = 200
    wc_particle = rng.integers(0, n, n_wc).astype(np.int64)
    wc_normal = rng.normal(size=(n_wc, 3))
    wc_normal /= np.linalg.norm(wc_normal, axis=1)[:, None]
    wc_overlap = (rng.choice([-1.0, 1.0], n_wc, p=[0.1, 0.9]) * rng.uniform(0.005, 0.1, n_wc)
                  * radius[wc_particle])
    # rolling-law inputs: fn, kn as a contact law would write them (some apart)
    fn = np.where(rng.random(m) < 0.15, 0.0, rng.uniform(1e-4, 1e-1, m))
    kn = rng.uniform(1e2, 1e4, m)
    wc_fn = np.where(rng.random(n_wc) < 0.15, 0.0, rng.uniform(1e-4, 1e-1, n_wc))
    wc_kn = rng.uniform(1e2, 1e4, n_wc)
    # rolling springs around their limit mu_r R* Fn ~ 0.1 * 1e-3 * 0.05
    rolling_hist = rng.normal(0.0, 1.0, (m, 3)) * 5e-6 * rng.uniform(0, 2, (m, 1))
    wc_rolling_hist = rng.normal(0.0, 1.0, (n_wc, 3)) * 5e-6 * rng.uniform(0, 2, (n_wc, 1))
    return dict(
        mats=mats, row_start=row_start, col=col, pos=pos, vel=vel, omega=omega,
        radius=radius, mass=mass, inertia=inertia, material=material, dt=1e-6, hist=hist,
        n_wc=n_wc, wc_particle=wc_particle, wc_material=rng.integers(0, n_mat, n_wc).astype(
            np.int32), wc_wall=rng.integers(0, 3, n_wc).astype(np.int64),
        wc_normal=wc_normal, wc_overlap=wc_overlap, wc_point=rng.normal(size=(n_wc, 3)),
        wc_wall_vel=rng.normal(0.0, 0.3, (n_wc, 3)), wc_wall_omega=rng.normal(0, 50, (n_wc, 3)),
        wc_hist=rng.normal(0.0, 1.0, (n_wc, 3)) * rng.uniform(0, 0.3, (n_wc, 1)) * 5e-5,
        fn=fn, kn=kn, wc_fn=wc_fn, wc_kn=wc_kn, rolling_hist=rolling_hist,
        wc_rolling_hist=wc_rolling_hist)


def _assert_close(name: str, got: np.ndarray, want: np.ndarray) -> None:
    """Kernel vs oracle: within 1e-12 of the output's largest magnitude, and row by row
    (per contact / particle) within 1e-9 of the row's own size.

    Both evaluate the same float64 formulas (fastmath off) in a different order
    (components vs np.cross / norms), so they differ by a few ulp of the terms. A row
    can be a near-cancellation (a separating contact whose dashpot almost cancels its
    spring; a truncated spring follows that Fn), which turns those ulp into ~1e-12 of
    the row itself; 1e-9 row-wise stays far above that and far below any real slip.
    """
    g = np.asarray(got, dtype=np.float64).reshape(len(want), -1)
    w = np.asarray(want, dtype=np.float64).reshape(len(want), -1)
    diff = np.linalg.norm(g - w, axis=1)
    rows = np.linalg.norm(w, axis=1)
    overall = float(diff.max() / max(rows.max(), 1e-300))
    assert overall <= 1e-12, f"{name}: kernel differs from reference by {overall:.2e}"
    worst = float((diff / np.maximum(rows, 1e-300)).max())
    assert worst <= 1e-9, f"{name}: a row differs from reference by {worst:.2e} (relative)"


def _run_both(kernel, oracle, args: list, accumulators: tuple[int, ...]) -> tuple[list, list]:
    """Call kernel and oracle on separate copies of the same arrays; also check that the
    kernel *adds* to the arrays at ``accumulators`` (force, torque...), never zeroes."""
    a = [x.copy() if isinstance(x, np.ndarray) else x for x in args]
    b = [x.copy() if isinstance(x, np.ndarray) else x for x in args]
    kernel(*a)
    oracle(*b)
    c = [x.copy() if isinstance(x, np.ndarray) else x for x in args]
    for idx in accumulators:
        c[idx] += 1.0
    kernel(*c)
    for idx in accumulators:
        np.testing.assert_allclose(c[idx] - 1.0, a[idx], rtol=0, atol=1e-12 * (
            1.0 + np.abs(a[idx]).max()), err_msg=f"argument {idx} is not accumulated")
    return a, b


# 1e-12: both compute the same formulas in float64 (fastmath off); they differ only in
# operation order (components vs np.cross / norms), i.e. by a few ulp per contact.
@pytest.mark.parametrize("law_cls,config", CONTACT_LAWS, ids=CONTACT_IDS)
def test_contact_kernels_match_reference(law_cls, config):
    s = _random_setup(1)
    law = gt.make_law(law_cls, config, s["mats"])
    params = law.pair_parameters()
    m = len(s["col"])
    oracle_pair = ref.hertz_mindlin_pair if law_cls is HertzMindlin else ref.linear_pair
    oracle_wall = ref.hertz_mindlin_wall if law_cls is HertzMindlin else ref.linear_wall
    n = len(s["radius"])
    args = [s["row_start"], s["col"], s["pos"], s["vel"], s["omega"], s["radius"], s["mass"],
            s["material"], params, s["dt"], s["hist"], np.full(m, -1.0), np.full(m, -1.0),
            np.zeros((n, 3)), np.zeros((n, 3)), np.full(4, 7.0)]
    a, b = _run_both(law.pair_kernel, oracle_pair, args, (13, 14))
    for name, idx in (("hist", 10), ("fn", 11), ("kn", 12), ("force", 13), ("torque", 14)):
        _assert_close(f"pair {name}", a[idx], b[idx])
    np.testing.assert_array_equal(a[15], b[15])
    touching = int((a[11] > 0).sum())
    assert 150 < a[15][0] < m, "setup should mix touching and apart pairs"
    # both Coulomb branches were exercised: sliding springs sit at kt|xi| = mu Fn
    ft_limited = _count_sliding(law_cls, a, params, s)
    assert 20 < ft_limited < touching - 20, f"{ft_limited} sliding of {touching}"

    nw = s["n_wc"]
    wargs = [nw, s["wc_particle"], s["wc_material"], s["wc_wall"], s["wc_normal"],
             s["wc_overlap"], s["wc_point"], s["wc_wall_vel"], s["pos"], s["vel"], s["omega"],
             s["radius"], s["mass"], s["material"], params, s["dt"], s["wc_hist"],
             np.full(nw, -1.0), np.full(nw, -1.0), np.zeros((n, 3)), np.zeros((n, 3)),
             np.zeros((3, 3)), np.full(4, 7.0)]
    a, b = _run_both(law.wall_kernel, oracle_wall, wargs, (19, 20, 21))
    for name, idx in (("hist", 16), ("fn", 17), ("kn", 18), ("force", 19), ("torque", 20),
                      ("wall force", 21)):
        _assert_close(f"wall {name}", a[idx], b[idx])
    np.testing.assert_array_equal(a[22], b[22])
    assert a[22][3] < 0  # deepest contact names a wall as -1 - index


def _count_sliding(law_cls, out, params, s) -> int:
    """Touching pairs whose updated spring is at the Coulomb limit."""
    hist, fn = out[10], out[11]
    count = 0
    for i in range(len(s["row_start"]) - 1):
        for k in range(s["row_start"][i], s["row_start"][i + 1]):
            if fn[k] <= 0.0:
                continue
            j = s["col"][k]
            p = params[s["material"][i], s["material"][j]]
            delta = s["radius"][i] + s["radius"][j] - np.linalg.norm(s["pos"][i] - s["pos"][j])
            R = s["radius"][i] * s["radius"][j] / (s["radius"][i] + s["radius"][j])
            kt = 8 * p[1] * math.sqrt(R * delta) if law_cls is HertzMindlin else p[1]
            if abs(kt * np.linalg.norm(hist[k]) - p[2] * fn[k]) <= 1e-9 * p[2] * fn[k]:
                count += 1
    return count


@pytest.mark.parametrize("law_cls", ROLLING_LAWS, ids=["constant_torque", "epsd"])
def test_rolling_kernels_match_reference(law_cls):
    s = _random_setup(2)
    law = gt.make_law(law_cls, None, s["mats"])
    params = law.pair_parameters()
    width = law.history_width
    n = len(s["radius"])
    name = "constant_torque" if law_cls is ConstantTorque else "epsd"
    args = [s["row_start"], s["col"], s["pos"], s["omega"], s["radius"], s["mass"],
            s["inertia"], s["material"], params, s["dt"], s["fn"], s["kn"],
            np.ascontiguousarray(s["rolling_hist"][:, :width]), np.zeros((n, 3))]
    a, b = _run_both(law.pair_kernel, getattr(ref, f"{name}_pair"), args, (13,))
    _assert_close("pair torque", a[13], b[13])
    if width:
        _assert_close("pair hist", a[12], b[12])
        spring = np.linalg.norm(a[12], axis=1)
        at_limit = _epsd_at_limit(a[12], params, s)
        assert 20 < at_limit < (s["fn"] > 0).sum() - 20, "both EPSD branches exercised"
        assert (spring[s["fn"] == 0] == 0).all()
    nw = s["n_wc"]
    wargs = [nw, s["wc_particle"], s["wc_material"], s["wc_normal"], s["wc_overlap"],
             s["wc_wall_omega"], s["pos"], s["omega"], s["radius"], s["mass"], s["inertia"],
             s["material"], params, s["dt"], s["wc_fn"], s["wc_kn"],
             np.ascontiguousarray(s["wc_rolling_hist"][:, :width]), np.zeros((n, 3))]
    a, b = _run_both(law.wall_kernel, getattr(ref, f"{name}_wall"), wargs, (17,))
    _assert_close("wall torque", a[17], b[17])
    if width:
        _assert_close("wall hist", a[16], b[16])


def _epsd_at_limit(hist, params, s) -> int:
    count = 0
    for i in range(len(s["row_start"]) - 1):
        for k in range(s["row_start"][i], s["row_start"][i + 1]):
            if s["fn"][k] <= 0:
                continue
            j = s["col"][k]
            R = s["radius"][i] * s["radius"][j] / (s["radius"][i] + s["radius"][j])
            limit = params[s["material"][i], s["material"][j], 0] * R * s["fn"][k]
            if abs(np.linalg.norm(hist[k]) - limit) <= 1e-9 * limit:
                count += 1
    return count


# ------------------------------------------------------------------ restitution calibration


def _clamped_linear_restitution(zeta: float) -> float:
    """Closed form for the clamped linear oscillator (Schwager and Poeschel 2007)."""
    if zeta < 1.0:
        w = math.sqrt(1.0 - zeta * zeta)
        return math.exp(-zeta * math.atan2(2.0 * zeta * w, 2.0 * zeta * zeta - 1.0) / w)
    w = math.sqrt(zeta * zeta - 1.0)
    return math.exp(-zeta * math.atanh(2.0 * zeta * w / (2.0 * zeta * zeta - 1.0)) / w)


@pytest.mark.parametrize("e", (0.05, 0.1, 0.3, 0.5, 0.7, 0.9, 0.95, 0.999))
def test_calibration_against_closed_form(e):
    # the ODE integration (rtol 1e-12) reproduces the closed form to ~1e-11; 1e-9 is a
    # margin, still 1e7 below the 1 % the laws promise
    zeta = rest.linear_damping_ratio(e)
    assert _clamped_linear_restitution(zeta) == pytest.approx(e, rel=1e-9)
    # Hertz maps exactly onto the linear equation with beta = zeta (restitution docstring)
    assert rest.hertz_damping_coefficient(e) == pytest.approx(zeta, rel=1e-8)
    assert rest.hertz_collision(e).restitution == pytest.approx(e, rel=1e-9)
    # the textbook ratio, exact without the clamp, rebounds too fast once clamped
    textbook = rest.textbook_damping_ratio(e)
    assert _clamped_linear_restitution(textbook) > e + 1e-7
    assert rest.hertz_damping_coefficient(e) > textbook


def test_undamped_collision_and_zero_damping():
    assert rest.hertz_damping_coefficient(1.0) == 0.0 == rest.linear_damping_ratio(1.0)
    hertz = rest.solve_collision("hertz", 0.0)
    # classical nondimensional Hertz values: duration 3.2181, peak (5/4)^{2/5}
    assert hertz.contact_time == pytest.approx(3.2181, abs=1e-4)
    assert hertz.max_overlap == pytest.approx(1.25 ** 0.4, rel=1e-10)
    linear = rest.solve_collision("linear", 0.0)
    assert linear.contact_time == pytest.approx(math.pi, rel=1e-10)
    for bad in (0.0, -0.5, 1.5, math.nan):
        with pytest.raises(ValueError):
            rest.hertz_damping_coefficient(bad)


# ------------------------------------------------------------------ binary collisions


@pytest.mark.parametrize("geometry", ["pair", "wall"])
def test_hertz_impact_matches_analytic(geometry):
    # e = 1: Hertz's closed forms. dt = 2 % of the contact time; the measured duration is
    # interpolated between steps and the peak overlap fitted by a parabola, so the
    # error is O(dt^2): ~1e-4 measured, 1 % required
    mats = gt.material_table(restitution=1.0, friction=0.3)
    law = gt.make_law(HertzMindlin, None, mats)
    R, m = gt.effective_radius_mass(law, geometry)
    for speed in (0.3, 3.0):
        tc = law.contact_time(0, 0, R, m, speed)
        dmax = law.max_overlap(0, 0, R, m, speed)
        E = mats.effective_youngs_modulus(0, 0)
        assert tc == pytest.approx(2.868 * (m * m / (R * E * E * speed)) ** 0.2, rel=1e-12)
        for phase in (0.1, 0.6):
            res = gt.collide(law, geometry=geometry, speed=speed, dt=0.02 * tc,
                             onset_phase=phase)
            assert res.contact_time == pytest.approx(tc, rel=0.01)
            assert res.max_overlap == pytest.approx(dmax, rel=0.01)
            assert res.restitution == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize("law_cls,config", CONTACT_LAWS, ids=CONTACT_IDS)
@pytest.mark.parametrize("geometry", ["pair", "wall"])
def test_damped_impact_matches_calibration_integration(law_cls, config, geometry):
    # e = 0.5: contact_time() / max_overlap() come from the nondimensional clamped
    # integration. The force lasts until the clamp releases (force_time, measured to one
    # step), the overlap then closes in free flight (contact_time, interpolated): a 1 %
    # match at dt = 0.5 % of the contact time; the peak overlap within 1 %.
    mats = gt.material_table(restitution=0.5, friction=0.3)
    law = gt.make_law(law_cls, config, mats)
    sol = rest.hertz_collision(0.5) if law_cls is HertzMindlin else rest.linear_collision(0.5)
    R, m = gt.effective_radius_mass(law, geometry)
    speed = 1.5
    tc = law.contact_time(0, 0, R, m, speed)
    dt = 0.005 * tc
    res = gt.collide(law, geometry=geometry, speed=speed, dt=dt)
    assert abs(res.force_time - tc) <= 1.01 * dt
    T = tc / sol.contact_time
    geometric = T * (sol.contact_time + sol.overlap_at_release / sol.restitution)
    assert res.contact_time == pytest.approx(geometric, rel=0.01)
    assert res.max_overlap == pytest.approx(law.max_overlap(0, 0, R, m, speed), rel=0.01)
    if law_cls is LinearSpringDashpot:
        undamped = math.pi * math.sqrt(m / 1e3)
        assert tc < undamped  # the clamp releases before the elastic half period


@pytest.mark.parametrize("law_cls,config", CONTACT_LAWS, ids=CONTACT_IDS)
def test_restitution_within_one_percent(law_cls, config):
    # e in {0.1 .. 0.9}, both geometries, two speeds, three positions of first touch in a
    # step, dt = 0.2 % of the contact time: worst measured -0.34 % (Hertz) and -0.78 %
    # (linear) at e = 0.1; 1 % required.
    got = gt.check_restitution(law_cls, config, E_VALUES, tol=0.01, dt_fraction=0.002)
    assert len(got) == len(E_VALUES) * 2 * 2 * 3


@pytest.mark.parametrize("law_cls,config,e_ok", [(HertzMindlin, None, 0.5),
                                                 (LinearSpringDashpot, LSD, 0.7)],
                         ids=CONTACT_IDS)
def test_restitution_time_step_error(law_cls, config, e_ok):
    # At dt = 2 % of the contact time the O(dt) velocity-Verlet error still keeps e
    # within 1 % for e >= e_ok (measured over 12 onset phases: Hertz -0.61 % at e = 0.5,
    # linear -0.78 % at e = 0.7), but not for smaller e; it halves with dt.
    phases = np.linspace(0.04, 0.96, 6)
    gt.check_restitution(law_cls, config, [e for e in E_VALUES if e >= e_ok], tol=0.01,
                         dt_fraction=0.02, onset_phases=phases, speeds=(1.0,))
    errs = {}
    for frac in (0.02, 0.01):
        got = gt.check_restitution(law_cls, config, (0.1,), tol=1.0, dt_fraction=frac,
                                   onset_phases=(0.5,), speeds=(1.0,), geometries=("pair",))
        errs[frac] = (next(iter(got.values())) - 0.1) / 0.1
    assert abs(errs[0.02]) > 0.01  # documented: too coarse for e = 0.1
    assert 0.4 < errs[0.01] / errs[0.02] < 0.6  # first order in dt


@pytest.mark.parametrize("law_cls,config", CONTACT_LAWS, ids=CONTACT_IDS)
def test_energy_conserved_without_damping_and_friction(law_cls, config):
    # tolerance 1e-3 at dt = 1 % (see check_energy_conservation); measured <= 1.2e-4
    ratios = gt.check_energy_conservation(law_cls, config)
    assert all(abs(r - 1.0) < 2e-4 for r in ratios.values()), ratios


@pytest.mark.parametrize("law_cls,config", CONTACT_LAWS, ids=CONTACT_IDS)
@pytest.mark.parametrize("rolling", [None, ConstantTorque, EPSD],
                         ids=["no_rolling", "constant_torque", "epsd"])
def test_newton_third_law_and_history_sign(law_cls, config, rolling):
    # rtol 1e-10 for action-reaction (the kernels add exactly -F: measured 0 for forces,
    # ~1e-16 for the angular-momentum balance); history swap: bitwise equal measured,
    # 1e-9 allowed
    if rolling is None:
        gt.check_newton_third_law(law_cls, config)
        worst = gt.check_history_sign(law_cls, config)
    else:
        gt.check_newton_third_law(rolling, None, contact=(law_cls, config))
        worst = gt.check_history_sign(rolling, None, contact=(law_cls, config))
    assert worst <= 1e-12


@pytest.mark.parametrize("law_cls,config", CONTACT_LAWS, ids=CONTACT_IDS)
def test_history_must_be_negated_on_swap(law_cls, config):
    # the check is sensitive: keeping the history unchanged on a swap is wrong
    with pytest.raises(AssertionError, match="negated"):
        gt.check_history_sign(law_cls, config, swap_history=lambda h: h.copy())


@pytest.mark.parametrize("law_cls,config", CONTACT_LAWS, ids=CONTACT_IDS)
@pytest.mark.parametrize("e,mu", [(0.5, 0.1), (0.9, 0.2)])
def test_oblique_sliding_impact_on_plane(law_cls, config, e, mu):
    # Sliding throughout (tan(theta) = 4.5 mu (1+e) > 3.5 mu (1+e)): the tangential
    # impulse is mu times the normal one, so vt'/vt = 1 - mu (1+e)/tan(theta) and the
    # spin is 2.5 mu (1+e) v cos(theta) / R (positive about y here: the forward-rolling
    # sense for motion along +x above the plane z = 0). Within 2 % at dt = 1 % of the
    # contact time. The torque lever is R - overlap/2, which lowers the spin by about a
    # quarter of the peak overlap ratio, so a stiff material (E = 1e9 Pa, peak overlap
    # ~1 % of R) keeps that below 0.4 %. Measured: vt <= 2e-4, spin <= 0.4 %.
    mats = gt.material_table(restitution=e, friction=mu, youngs_modulus=1e9)
    cfg = {**LSD, "normal_stiffness": 1e5} if config else None
    law = gt.make_law(law_cls, cfg, mats)
    tan_theta = 4.5 * mu * (1.0 + e)
    theta = math.atan(tan_theta)
    v = 1.0
    dt = 0.01 * gt.contact_duration(law, "wall", v * math.cos(theta))
    res = gt.collide(law, geometry="wall", speed=v, angle=theta, dt=dt)
    vt_ratio = res.vel_after[0, 0] / res.vel_before[0, 0]
    assert vt_ratio == pytest.approx(1.0 - mu * (1.0 + e) / tan_theta, rel=0.02)
    spin = 2.5 * mu * (1.0 + e) * v * math.cos(theta) / gt.RADIUS
    assert res.omega_after[0, 1] == pytest.approx(spin, rel=0.02)
    assert abs(res.omega_after[0, 0]) < 1e-9 * spin and abs(res.omega_after[0, 2]) < 1e-9 * spin


@pytest.mark.parametrize("rolling", ROLLING_LAWS, ids=["constant_torque", "epsd"])
@pytest.mark.parametrize("law_cls,config", CONTACT_LAWS, ids=CONTACT_IDS)
def test_rolling_sphere_decelerates_at_five_sevenths_mu_r_g(rolling, law_cls, config):
    # A sphere rolling without slip on a plane under gravity with a rolling torque
    # mu_r R Fn decelerates at 5/7 mu_r g (I = 2/5 m R^2). The EPSD spring saturates in a
    # couple of steps, so it gives the same. 50 ms at 5 % of the critical step; slope
    # fitted after 10 ms of settling. Within 2 % (measured 1e-4).
    g, mu_r = 9.81, 0.1
    mats = gt.material_table(restitution=0.5, friction=0.5, rolling_friction=mu_r)
    law = gt.make_law(law_cls, config, mats)
    body = gt.TwoBody(law, rolling=gt.make_law(rolling, None, mats), geometry="wall",
                      gravity=(0.0, 0.0, -g))
    m, R = float(body.mass[0]), float(body.radius[0])
    if law_cls is HertzMindlin:
        kn = 4.0 / 3.0 * mats.effective_youngs_modulus(0, 0) * math.sqrt(R)
        d0 = (m * g / kn) ** (2.0 / 3.0)
    else:
        d0 = m * g / LSD["normal_stiffness"]
    dt = 0.05 * law.critical_time_step(0, 0, R, m, d0)
    body.pos[0] = (0.0, 0.0, R - d0)  # resting overlap
    v0 = 0.05
    body.vel[0] = (v0, 0.0, 0.0)
    body.omega[0] = (0.0, v0 / (R - 0.5 * d0), 0.0)  # rolling about the contact point
    body.compute_forces(dt)
    t, v = [], []
    while body.time < 0.05:
        body.step(dt)
        t.append(body.time)
        v.append(body.vel[0, 0])
    t, v = np.array(t), np.array(v)
    slope = np.polyfit(t[t > 0.01], v[t > 0.01], 1)[0]
    assert -slope == pytest.approx(5.0 / 7.0 * mu_r * g, rel=0.02)


def test_epsd_brings_a_slow_sphere_to_rest_constant_torque_creeps():
    # Below the rolling limit the EPSD spring-dashpot stops a slowly rolling sphere
    # (2 rad/s -> ~1e-5 rad/s within 60 ms, measured), while a constant torque ends in a
    # two-step cycle whose half-step spin flips sign every step, leaving a residual spin
    # of order mu_r g dt / R (0.016 rad/s here) for good: the known defect of that model.
    g = 9.81
    mats = gt.material_table(restitution=0.5, friction=0.5, rolling_friction=0.1)
    law = gt.make_law(HertzMindlin, None, mats)
    spins = {}
    for rolling in ROLLING_LAWS:
        body = gt.TwoBody(law, rolling=gt.make_law(rolling, None, mats), geometry="wall",
                          gravity=(0.0, 0.0, -g))
        m, R = float(body.mass[0]), float(body.radius[0])
        kn = 4.0 / 3.0 * mats.effective_youngs_modulus(0, 0) * math.sqrt(R)
        d0 = (m * g / kn) ** (2.0 / 3.0)
        dt = 0.05 * law.critical_time_step(0, 0, R, m, d0)
        body.pos[0] = (0.0, 0.0, R - d0)
        body.vel[0] = (0.002, 0.0, 0.0)
        body.omega[0] = (0.0, 0.002 / R, 0.0)
        body.compute_forces(dt)
        while body.time < 0.06:
            body.step(dt)
        spins[rolling] = abs(body.omega[0, 1])
    assert spins[EPSD] < 1e-3  # rad/s
    assert spins[ConstantTorque] > 10.0 * spins[EPSD]


# ------------------------------------------------------------------ broken laws fail


@numba.njit(cache=True)
def _weak_reaction_pair_kernel(row_start, col, pos, vel, omega, radius, mass, material,
                               params, dt, hist, fn_out, kn_out, force, torque, stats):
    # Hertz-Mindlin, but j receives only 90 % of the reaction
    before = force.copy()
    hertz_mindlin_pair_kernel(row_start, col, pos, vel, omega, radius, mass, material,
                              params, dt, hist, fn_out, kn_out, force, torque, stats)
    for i in range(row_start.shape[0] - 1):
        for k in range(row_start[i], row_start[i + 1]):
            j = col[k]
            for c in range(3):
                force[j, c] = before[j, c] + 0.9 * (force[j, c] - before[j, c])


@numba.njit(cache=True)
def _index_ordered_history_pair_kernel(row_start, col, pos, vel, omega, radius, mass,
                                       material, params, dt, hist, fn_out, kn_out, force,
                                       torque, stats):
    # Hertz-Mindlin storing the spring as seen from the lower-indexed particle: right in
    # itself, but the history no longer flips sign under a swap of the pair
    for i in range(row_start.shape[0] - 1):
        for k in range(row_start[i], row_start[i + 1]):
            if col[k] < i:
                for c in range(hist.shape[1]):
                    hist[k, c] = -hist[k, c]
    hertz_mindlin_pair_kernel(row_start, col, pos, vel, omega, radius, mass, material,
                              params, dt, hist, fn_out, kn_out, force, torque, stats)
    for i in range(row_start.shape[0] - 1):
        for k in range(row_start[i], row_start[i + 1]):
            if col[k] < i:
                for c in range(hist.shape[1]):
                    hist[k, c] = -hist[k, c]


@numba.njit(cache=True)
def _one_sided_rolling_pair_kernel(row_start, col, pos, omega, radius, mass, inertia,
                                   material, params, dt, fn, kn, hist, torque):
    # a rolling torque on i without the opposite torque on j
    for i in range(row_start.shape[0] - 1):
        for k in range(row_start[i], row_start[i + 1]):
            j = col[k]
            for c in range(3):
                torque[i, c] -= 1e-4 * fn[k] * (omega[i, c] - omega[j, c])


class WeakReaction(HertzMindlin):
    pair_kernel = staticmethod(_weak_reaction_pair_kernel)


class IndexOrderedHistory(HertzMindlin):
    pair_kernel = staticmethod(_index_ordered_history_pair_kernel)


class TextbookDamping(HertzMindlin):
    """Uncalibrated: the textbook beta, which the clamp makes rebound too fast."""

    def pair_parameters(self) -> np.ndarray:
        p = super().pair_parameters()
        e = self.materials.restitution
        p[:, :, 3] = p[:, :, 4] = np.vectorize(rest.textbook_damping_ratio)(e)
        return p


class LeakyElastic(HertzMindlin):
    """Damps even at e = 1."""

    def pair_parameters(self) -> np.ndarray:
        p = super().pair_parameters()
        p[:, :, 3] = 0.01
        return p


class OneSidedRolling(ConstantTorque):
    pair_kernel = staticmethod(_one_sided_rolling_pair_kernel)
    wall_kernel = staticmethod(constant_torque_wall_kernel)


def test_contract_checks_fail_for_broken_laws():
    with pytest.raises(AssertionError, match="action and reaction"):
        gt.check_newton_third_law(WeakReaction)
    with pytest.raises(AssertionError, match="negated vector"):
        gt.check_history_sign(IndexOrderedHistory)
    with pytest.raises(AssertionError, match="restitution off"):
        gt.check_restitution(TextbookDamping, e_values=(0.3,), onset_phases=(0.5,))
    with pytest.raises(AssertionError, match="kinetic energy"):
        gt.check_energy_conservation(LeakyElastic)
    with pytest.raises(AssertionError, match="action and reaction"):
        gt.check_newton_third_law(OneSidedRolling, contact=(HertzMindlin, None))
    with pytest.raises(TypeError, match="contact="):
        gt.check_newton_third_law(ConstantTorque)
    # the history check does not misfire on a law whose only defect is the history
    gt.check_newton_third_law(IndexOrderedHistory)


@pytest.mark.parametrize("law_cls", [ConstantTorque, EPSD])
def test_rolling_resists_rolling_not_twist(law_cls):
    """A sphere spinning about the contact normal feels no rolling torque; one that also
    rolls feels a torque in the tangent plane only (exact: the normal part is projected
    out before anything else)."""
    mats = gt.material_table(1, rolling_friction=[[0.1]])
    law = gt.make_law(law_cls, None, mats)
    params = law.pair_parameters()
    one = np.zeros(1, np.int64)
    for omega_z, omega_x in ((5.0, 0.0), (5.0, 3.0)):
        torque = np.zeros((1, 3))
        omega = np.array([[omega_x, 0.0, omega_z]])
        type(law).wall_kernel(
            1, one, np.zeros(1, np.int32), np.array([[0.0, 0.0, 1.0]]), np.array([1e-5]),
            np.zeros((1, 3)), np.zeros((1, 3)), omega, np.array([0.01]), np.array([0.01]),
            np.array([4e-7]), np.zeros(1, np.int32), params, 1e-5, np.array([1.0]),
            np.array([1e4]), np.zeros((1, 3)), torque)
        assert torque[0, 2] == 0.0
        if omega_x == 0.0:
            assert not torque.any()
        else:
            assert torque[0, 0] < 0.0 and torque[0, 1] == 0.0


# ------------------------------------------------------------------ the kernel skeleton

#: a third-party law on the skeleton of granflow.contact.batch: a frictionless linear
#: spring of stiffness STIFFNESS (the marker is replaced to stand in for an edit)
_SPRING_LAW = '''
import numba
from granflow.contact.batch import contact_law_kernels

STIFFNESS = 2.0  # factor on the parameter table's stiffness

@numba.njit(inline="always", error_model="numpy")
def spring_force(nx, ny, nz, delta, vx, vy, vz, R, m, k, dt):
    kn = STIFFNESS * k
    return kn * delta, kn, 0.0, 0.0, 0.0

spring_pair_kernel, spring_threaded_kernel, spring_wall_kernel = contact_law_kernels(
    force=spring_force, history=0, parameters=1, prefix="spring")
'''

_SPRING_RUN = '''
import json, os, sys
import numpy as np
import granflow  # noqa: F401
import spring_law as law
from granflow.contact import batch
pos = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0019], [0.0, 0.0021, 0.0]])
radius = np.full(3, 1e-3)
row_start = np.array([0, 2, 2, 2]); col = np.array([1, 2])
force, torque, stats = np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(4)
params = np.full((1, 1, 1), 100.0)
law.spring_pair_kernel(row_start, col, pos, np.zeros((3, 3)), np.zeros((3, 3)), radius,
                       np.ones(3), np.zeros(3, np.int32), params, 1e-6, np.zeros((2, 0)),
                       np.zeros(2), np.zeros(2), force, torque, stats)
path = law.spring_pair_kernel.py_func.__globals__["__file__"]
print(json.dumps({"force": force.tolist(), "stats": stats.tolist(),
                  "hits": sum(law.spring_pair_kernel.stats.cache_hits.values()),
                  "misses": sum(law.spring_pair_kernel.stats.cache_misses.values()),
                  "module": path, "mtime": os.stat(path).st_mtime_ns,
                  "in_dir": os.path.dirname(path) == str(batch.kernel_dir())}))
'''


def test_a_third_party_law_on_the_skeleton_is_cached_and_follows_edits(tmp_path):
    """A law module outside granflow writes only its force function; the skeleton's
    kernels are right (a linear spring, against its closed form), a second
    process loads them from numba's cache without rewriting the generated module (numba
    keys its cache by the file's time stamp), and an edit of the law module compiles them
    again with the new arithmetic."""
    import json
    import os
    import subprocess
    import sys

    (tmp_path / "spring_law.py").write_text(_SPRING_LAW)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"),
               GRANFLOW_KERNEL_DIR=str(tmp_path / "kernels"),
               PYTHONPATH=os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")]))

    def run() -> dict:
        out = subprocess.run([sys.executable, "-c", _SPRING_RUN], env=env, cwd=tmp_path,
                             capture_output=True, text=True, timeout=600)
        assert out.returncode == 0, out.stderr
        return json.loads(out.stdout.strip().splitlines()[-1])

    first = run()
    assert first["in_dir"] and first["misses"] == 1 and first["hits"] == 0
    # pair (0, 1) overlaps 1e-4 m along z, pair (0, 2) is apart: F = 2 * 100 * 1e-4 on 1
    f = np.array(first["force"])
    np.testing.assert_allclose(f[1], [0.0, 0.0, 0.02], rtol=1e-12)
    np.testing.assert_allclose(f[0], -f[1], rtol=0)
    assert not f[2].any()
    assert first["stats"][:2] == [1.0, pytest.approx(0.1, rel=1e-12)]
    second = run()
    assert second["hits"] == 1 and second["misses"] == 0
    assert (second["module"], second["mtime"]) == (first["module"], first["mtime"])
    (tmp_path / "spring_law.py").write_text(_SPRING_LAW.replace("STIFFNESS = 2.0",
                                                                "STIFFNESS = 3.0"))
    edited = run()
    assert edited["misses"] == 1 and edited["hits"] == 0
    np.testing.assert_allclose(np.array(edited["force"])[1], [0.0, 0.0, 0.03], rtol=1e-12)


def test_builtin_laws_use_the_skeleton():
    """Both built-in laws' kernels are the skeleton's, generated into the kernel folder,
    and carry the history limit of the batch scratch."""
    from granflow.contact import batch

    for law in (HertzMindlin, LinearSpringDashpot):
        for kernel in (law.pair_kernel, law.threaded_pair_kernel, law.wall_kernel):
            path = kernel.py_func.__globals__["__file__"]
            assert os.path.dirname(path) == str(batch.kernel_dir())
        assert law.pair_kernel.max_history_width == batch.HISTORY_SLOTS


def test_skeleton_refuses_what_it_cannot_compile():
    from granflow.contact import batch

    with pytest.raises(TypeError, match="law_batch must be a numba.njit function"):
        batch.contact_law_kernels(lambda n, a, o, dt: None, _index_ordered_history_pair_kernel)
    with pytest.raises(TypeError, match="must be defined at module level"):
        batch.contact_law_kernels(numba.njit(lambda n, a, o, dt: None),
                                  _index_ordered_history_pair_kernel)
    with pytest.raises(TypeError, match="must come from the same module"):
        batch.contact_law_kernels(_index_ordered_history_pair_kernel, batch.pair_geometry)
    with pytest.raises(TypeError, match="give force, or law_batch and law_wall$"):
        batch.contact_law_kernels(_hm_like_batch)
    with pytest.raises(TypeError, match="not both"):
        batch.contact_law_kernels(_hm_like_batch, _hm_like_wall, force=_hm_like_wall)
    for kw, message in ((dict(history=4), "history must be an integer from 0 to 3"),
                        (dict(parameters=9), "parameters must be an integer from 0 to 8"),
                        (dict(history=True), "history must be an integer")):
        with pytest.raises(ValueError, match=message):
            batch.contact_law_kernels(force=_hm_like_wall, **kw)


# Hertz-Mindlin written for the skeleton's other form (its own batch and wall functions,
# as the built-in law was before its force function served both)


@numba.njit(inline="always", error_model="numpy")
def _hm_like_batch(n_batch, a, o, dt):
    s = BATCH
    for b in range(n_batch):
        nx, ny, nz, delta, ai, aj, vx, vy, vz, R, m = pair_geometry(a, b)
        fn, kn, ftx, fty, ftz, hx, hy, hz = _hm_force(
            a[H0 * s + b], a[(H0 + 1) * s + b], a[(H0 + 2) * s + b], nx, ny, nz, delta,
            vx, vy, vz, R, m, a[P0 * s + b], a[(P0 + 1) * s + b], a[(P0 + 2) * s + b],
            a[(P0 + 3) * s + b], a[(P0 + 4) * s + b], dt)
        o[OH0 * s + b] = hx
        o[(OH0 + 1) * s + b] = hy
        o[(OH0 + 2) * s + b] = hz
        store_result(o, b, nx, ny, nz, delta, ai, aj, fn, kn, ftx, fty, ftz,
                     delta / min(a[RI * s + b], a[RJ * s + b]))


@numba.njit(inline="always", error_model="numpy")
def _hm_like_wall(wc_hist, k, delta, nx, ny, nz, vx, vy, vz, R, m, params, a, b, dt):
    fn, kn, ftx, fty, ftz, hx, hy, hz = _hm_force(
        wc_hist[k, 0], wc_hist[k, 1], wc_hist[k, 2], nx, ny, nz, delta, vx, vy, vz, R, m,
        params[a, b, 0], params[a, b, 1], params[a, b, 2], params[a, b, 3], params[a, b, 4],
        dt)
    wc_hist[k, 0] = hx
    wc_hist[k, 1] = hy
    wc_hist[k, 2] = hz
    return fn, kn, ftx, fty, ftz


def test_both_forms_of_the_skeleton_give_the_same_kernels(tmp_path, monkeypatch):
    """The law's own batch and wall functions, or one force function: the same arithmetic,
    so bit-identical forces, torques, history, fn, kn and stats on random contacts."""
    from granflow.contact import batch

    monkeypatch.setenv("GRANFLOW_KERNEL_DIR", str(tmp_path))
    pair, _, wall = batch.contact_law_kernels(_hm_like_batch, _hm_like_wall,
                                              prefix="hm_like")
    s = _random_setup(3)
    law = gt.make_law(HertzMindlin, None, s["mats"])
    params = law.pair_parameters()
    n = len(s["radius"])

    def pair_args():
        m = len(s["col"])
        return [s["row_start"], s["col"], s["pos"], s["vel"], s["omega"], s["radius"],
                s["mass"], s["material"], params, s["dt"], s["hist"].copy(), np.zeros(m),
                np.zeros(m), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(4)]

    def wall_args():
        nw = s["n_wc"]
        return [nw, s["wc_particle"], s["wc_material"], s["wc_wall"], s["wc_normal"],
                s["wc_overlap"], s["wc_point"], s["wc_wall_vel"], s["pos"], s["vel"],
                s["omega"], s["radius"], s["mass"], s["material"], params, s["dt"],
                s["wc_hist"].copy(), np.zeros(nw), np.zeros(nw), np.zeros((n, 3)),
                np.zeros((n, 3)), np.zeros((3, 3)), np.zeros(4)]

    for theirs, ours, make in ((pair, law.pair_kernel, pair_args),
                               (wall, law.wall_kernel, wall_args)):
        a, b = make(), make()
        theirs(*a)
        ours(*b)
        for x, y in zip(a, b, strict=True):
            if isinstance(x, np.ndarray):
                assert np.array_equal(x, y) and np.array_equal(np.signbit(x), np.signbit(y))
        assert a[-1][0] > 10  # contacts were touching


def test_a_history_wider_than_the_scratch_is_refused():
    class WideHistory(HertzMindlin):
        history_slots = (*HertzMindlin.history_slots, HistorySlot("extra", "keep"))

    with pytest.raises(ValueError, match=r"WideHistory\.history_width is 4 but its pair "
                                         r"kernel holds at most 3 history columns"):
        WideHistory.check_history()


def test_an_unwritable_kernel_folder_is_reported_not_fatal(tmp_path):
    """The generated module goes to a temporary folder (compiled in every process) when
    the kernel folder cannot be written; writing the same text twice leaves the file."""
    from granflow.contact import batch

    blocker = tmp_path / "a_file"
    blocker.write_text("")
    assert not batch._write_if_changed(blocker / "kernels" / "law.py", "text")
    target = tmp_path / "kernels" / "law.py"
    assert batch._write_if_changed(target, "text")
    stamp = target.stat().st_mtime_ns
    assert batch._write_if_changed(target, "text") and target.stat().st_mtime_ns == stamp
