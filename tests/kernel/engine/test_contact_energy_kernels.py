"""The per-contact accuracy and energy kernels against a plain-Python oracle.

The oracle evaluates the definitions of :mod:`granflow.engine.contact_energy_kernels`
contact by contact with numpy vector algebra (cross products for the contact-point
velocities), independently of the kernels' unrolled arithmetic. Contacts are made to
cover every branch: apart, touching with fn = 0 (clamped), sticking, and at the Coulomb
limit (the spring set to mu fn / kt along a random tangent, as the law leaves it).
Agreement to 1e-12 relative: the same formulas in another order of operations.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from granflow.engine import contact_energy_kernels as cek

RNG_SEED = 7


def hertz_form(n_materials: int = 2) -> np.ndarray:
    """A Hertz-Mindlin-like form per material pair (mixed values, mu = 0.4 / 0.6)."""
    form = np.zeros((n_materials, n_materials, cek.N_FORM))
    for a in range(n_materials):
        for b in range(n_materials):
            form[a, b] = (4.0 / 3.0 * 1e9 * (1 + a + b), 0.5, 1.5, 8.0 * 4e8 * (1 + a * b),
                          0.5, 1.1 * (a + 1), 0.9, 0.4 + 0.2 * (a == b))
    return form


def linear_form(n_materials: int = 2) -> np.ndarray:
    form = np.zeros((n_materials, n_materials, cek.N_FORM))
    form[:, :] = (2e5, 0.0, 1.0, 2e5 * 2 / 7, 0.0, 0.3, 0.3, 0.5)
    return form


def oracle_contact(form_ab, delta, depth, normal, v_rel, v_rel_half, r_eff, m_eff, fn, xi):
    """The terms of one touching contact (the module's definitions, term by term)."""
    out = np.zeros(cek.N_TERMS)
    a_n, b_n, q, a_t, b_t, _c_n, c_t, mu = form_ab
    out[cek.TOUCHING] = 1
    out[cek.OVERLAP_SUM] = depth
    out[cek.OVERLAP_MAX] = depth
    out[cek.LOADED] = fn > 0
    kn = a_n * r_eff ** b_n
    fe = kn * delta ** q
    kt = a_t * r_eff ** b_t * delta ** (q - 1)
    out[cek.ELASTIC_NORMAL] = kn * delta ** (q + 1) / (q + 1)
    out[cek.ELASTIC_TANGENTIAL] = 0.5 * kt * float(xi @ xi)
    vn = float(v_rel @ normal)
    out[cek.POWER_NORMAL_DAMPING] = (fe - fn) * vn
    ft = np.zeros(3)
    if fn > 0:
        vt = v_rel - vn * normal
        vt_half = v_rel_half - float(v_rel_half @ normal) * normal
        if abs(kt * np.linalg.norm(xi) - mu * fn) <= cek.COULOMB_TOLERANCE * mu * fn:
            out[cek.AT_LIMIT] = 1
            ft = -kt * xi
        else:
            ct = c_t * math.sqrt(kt * m_eff)
            out[cek.POWER_TANGENTIAL_DAMPING] = ct * float(vt_half @ vt)
            ft = -kt * xi - ct * vt_half
        out[cek.POWER_TANGENTIAL] = -float(ft @ vt)
    return out, ft


def combine(total, one):
    depth_max = max(total[cek.OVERLAP_MAX], one[cek.OVERLAP_MAX])
    total += one
    total[cek.OVERLAP_MAX] = depth_max


def make_pairs(rng, n=9):
    """Spheres on a line, neighbours overlapping or not; every pair listed (CSR)."""
    radius = rng.uniform(0.004, 0.006, n)
    x = np.zeros(n)
    for i in range(1, n):
        gap = [-0.02, -0.005, 0.01][i % 3] * radius[i]  # overlap, slight, apart
        x[i] = x[i - 1] + radius[i - 1] + radius[i] + gap
    pos = np.column_stack([x, rng.normal(0, 1e-5, n), rng.normal(0, 1e-5, n)])
    rows, cols = [], []
    for i in range(n):
        rows.append(len(cols))
        cols.extend(range(i + 1, n))
    rows.append(len(cols))
    return pos, radius, np.array(rows, np.int64), np.array(cols, np.int64)


def tangent(rng, normal):
    t = np.cross(normal, rng.normal(size=3))
    return t / np.linalg.norm(t)


def random_motion(rng, radius):
    """Masses (glass spheres), materials (0 or 1) and random velocities and spins of the
    spheres of ``radius``: at the half step and at the step (a little apart)."""
    n = len(radius)
    mass = 2500.0 * 4 / 3 * np.pi * radius ** 3
    material = rng.integers(0, 2, n)
    vel_half = rng.normal(0, 0.3, (n, 3))
    omega_half = rng.normal(0, 20.0, (n, 3))
    vel = vel_half + rng.normal(0, 0.01, (n, 3))
    omega = omega_half + rng.normal(0, 1.0, (n, 3))
    return mass, material, vel_half, omega_half, vel, omega


@pytest.mark.parametrize("form_of", [hertz_form, linear_form])
def test_pair_terms_match_oracle(form_of):
    rng = np.random.default_rng(RNG_SEED)
    form = form_of()
    pos, radius, row_start, col = make_pairs(rng)
    n, m = len(radius), len(col)
    mass, material, vel_half, omega_half, vel, omega = random_motion(rng, radius)
    fn = np.zeros(m)
    hist = np.zeros((m, 3))
    expected = np.zeros(cek.N_TERMS)
    kinds = []
    for i in range(n):
        for k in range(row_start[i], row_start[i + 1]):
            j = col[k]
            d_vec = pos[i] - pos[j]
            d = np.linalg.norm(d_vec)
            delta = radius[i] + radius[j] - d
            if delta <= 0:
                kinds.append("apart")
                fn[k] = 0.0  # a pair apart has none
                continue
            normal = d_vec / d
            a, b = material[i], material[j]
            a_n, b_n, q, a_t, b_t, _, _, mu = form[a, b]
            r_eff = radius[i] * radius[j] / (radius[i] + radius[j])
            m_eff = mass[i] * mass[j] / (mass[i] + mass[j])
            kind = ["clamped", "sticking", "limit"][sum(x != "apart" for x in kinds) % 3]
            kinds.append(kind)
            fn[k] = 0.0 if kind == "clamped" else a_n * r_eff ** b_n * delta ** q * 0.9
            kt = a_t * r_eff ** b_t * delta ** (q - 1)
            t = tangent(rng, normal)
            hist[k] = t * (mu * fn[k] / kt if kind == "limit" else 0.3 * mu * fn[k] / kt)
            arm_i, arm_j = radius[i] - delta / 2, radius[j] - delta / 2

            def relative(v, w, i=i, j=j, arm_i=arm_i, arm_j=arm_j, normal=normal):
                return v[i] - v[j] - np.cross(arm_i * w[i] + arm_j * w[j], normal)

            one, _ = oracle_contact(form[a, b], delta, delta / min(radius[i], radius[j]),
                                    normal, relative(vel, omega),
                                    relative(vel_half, omega_half), r_eff, m_eff, fn[k],
                                    hist[k])
            combine(expected, one)
    assert {"apart", "clamped", "sticking", "limit"} <= set(kinds)
    out = np.full(cek.N_TERMS, np.nan)  # the kernel clears it
    cek.pair_contact_terms(row_start, col, pos, vel_half, omega_half, vel, omega, radius,
                           mass, material, True, form, hist, fn, out)
    np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-300)
    assert out[cek.AT_LIMIT] >= 1 and out[cek.POWER_TANGENTIAL_DAMPING] != 0.0


def test_wall_terms_match_oracle():
    rng = np.random.default_rng(RNG_SEED + 1)
    form = hertz_form()
    n = 5
    radius = rng.uniform(0.004, 0.006, n)
    mass, material, vel_half, omega_half, vel, omega = random_motion(rng, radius)
    k_count = 6
    particle = np.array([0, 1, 2, 3, 4, 0], np.int64)
    wall_material = rng.integers(0, 2, k_count)
    normal = rng.normal(size=(k_count, 3))
    normal /= np.linalg.norm(normal, axis=1)[:, None]
    overlap = radius[particle] * np.array([0.01, -0.002, 0.003, 0.02, 0.005, 0.001])
    wall_vel = rng.normal(0, 0.1, (k_count, 3))
    fn = np.zeros(k_count)
    hist = np.zeros((k_count, 3))
    expected = np.zeros(cek.N_TERMS)
    for k in range(k_count):
        delta = overlap[k]
        if delta <= 0:
            continue
        i = particle[k]
        a, b = material[i], wall_material[k]
        a_n, b_n, q, a_t, b_t, _, _, mu = form[a, b]
        kind = ["clamped", "sticking", "limit"][k % 3]
        fn[k] = 0.0 if kind == "clamped" else 1.1 * a_n * radius[i] ** b_n * delta ** q
        kt = a_t * radius[i] ** b_t * delta ** (q - 1)
        t = tangent(rng, normal[k])
        hist[k] = t * (mu * fn[k] / kt if kind == "limit" else 0.5 * mu * fn[k] / kt)
        arm = radius[i] - delta / 2

        def relative(v, w, i=i, k=k, arm=arm):
            return v[i] - np.cross(arm * w[i], normal[k]) - wall_vel[k]

        one, ft = oracle_contact(form[a, b], delta, delta / radius[i], normal[k],
                                 relative(vel, omega), relative(vel_half, omega_half),
                                 radius[i], mass[i], fn[k], hist[k])
        one[cek.POWER_WALL_INPUT] = float((fn[k] * normal[k] + ft) @ wall_vel[k])
        combine(expected, one)
    out = np.full(cek.N_TERMS, np.nan)
    cek.wall_contact_terms(k_count, particle, wall_material, normal, overlap, wall_vel,
                           vel_half, omega_half, vel, omega, radius, mass, material, True,
                           form, hist, fn, out)
    np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-300)


def test_without_form_only_geometry_counts():
    """A law without a spring-dashpot form: overlaps and loaded contacts, no energies."""
    rng = np.random.default_rng(RNG_SEED + 2)
    pos, radius, row_start, col = make_pairs(rng)
    n, m = len(radius), len(col)
    vel = rng.normal(size=(n, 3))
    out = np.zeros(cek.N_TERMS)
    cek.pair_contact_terms(row_start, col, pos, vel, vel, vel, vel, radius, np.ones(n),
                           np.zeros(n, np.int64), False, np.zeros((1, 1, cek.N_FORM)),
                           np.zeros((m, 3)), np.ones(m), out)
    assert out[cek.TOUCHING] > 0 and out[cek.LOADED] == out[cek.TOUCHING]
    assert not out[cek.ELASTIC_NORMAL:].any()


def test_torque_power():
    rng = np.random.default_rng(RNG_SEED + 3)
    torque, omega = rng.normal(size=(7, 3)), rng.normal(size=(7, 3))
    assert cek.torque_power(torque, omega) == pytest.approx(float((torque * omega).sum()),
                                                            rel=1e-13)


def test_sticking_spring_above_the_limit_keeps_its_dashpot():
    """The law sticks while |-kt xi - ct vt| <= mu fn, so a sticking contact whose
    dashpot opposes its spring can hold kt |xi| above mu fn. The terms must take it as
    sticking (the force the law applied, its dashpot's work dissipated), not as sliding
    with Ft = -kt xi: that dropped the dashpot's work of such contacts, which clump beds
    with friction and damping meet on every impact (a residual of about 1 % of the input
    that did not shrink with dt)."""
    from granflow_contact_laws.tangential import tangential_spring

    form = hertz_form()
    a_n, b_n, q, a_t, b_t, _, c_t, mu = form[0, 1]
    radius, mass = np.array([0.005]), np.array([2e-3])
    delta = 1e-5
    fn = np.array([a_n * radius[0] ** b_n * delta ** q])
    kt = a_t * radius[0] ** b_t * delta ** (q - 1)
    ct = c_t * math.sqrt(kt * mass[0])
    normal = np.array([[0.0, 0.0, 1.0]])
    # the spring 2 % above the limit along +x, the tangential velocity against it
    speed = 0.05 * mu * fn[0] / ct
    vt = np.array([-speed, 0.0, 0.0])
    dt = 1e-6
    spring = np.array([1.02 * mu * fn[0] / kt, 0.0, 0.0])
    old = spring - vt * dt
    *updated, ftx, fty, ftz = tangential_spring(*old, *normal[0], *vt, kt, ct, mu * fn[0], dt)
    ft = np.array([ftx, fty, ftz])
    np.testing.assert_allclose(updated, spring, rtol=1e-12)
    assert np.linalg.norm(ft) < mu * fn[0]  # the law stuck, its spring above mu fn
    vel_half = np.array([vt])
    vel = np.array([vt * 1.1])  # the full-step velocity: the dashpot's work is ct vt_half.v
    omega = np.zeros((1, 3))
    out = np.full(cek.N_TERMS, np.nan)
    cek.wall_contact_terms(1, np.array([0]), np.array([1]), normal, np.array([delta]),
                           np.zeros((1, 3)), vel_half, omega, vel, omega, radius, mass,
                           np.array([0]), True, form, np.array([spring]), fn, out)
    assert out[cek.AT_LIMIT] == 0.0
    assert out[cek.POWER_TANGENTIAL] == pytest.approx(-float(ft @ vel[0]), rel=1e-12)
    assert out[cek.POWER_TANGENTIAL_DAMPING] == pytest.approx(
        ct * float(vt @ vel[0]), rel=1e-12)
