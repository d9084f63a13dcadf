"""Plain-Python oracles of the built-in kernels, for tests.

Each function takes exactly the arguments of the kernel it mirrors and updates the same
arrays in place, but is written contact by contact with numpy vector algebra (contact
point, lever arms and ``np.cross``) rather than the kernels' unrolled components, so a
slip in either shows up as a mismatch. Slow: use on a few hundred contacts.
"""

from __future__ import annotations

import math

import numpy as np

_DAMP_HM = 2.0 * math.sqrt(5.0 / 6.0)
_OMEGA_TINY = 1e-12


def _tangential(xi: np.ndarray, n: np.ndarray, vt: np.ndarray, kt: float, ct: float,
                mu: float, fn: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Shear spring: rotate onto the tangent plane, increment, Coulomb-limit.

    Returns (tangential force on i, new spring displacement)."""
    length = np.linalg.norm(xi)
    if length > 0.0:
        proj = xi - np.dot(xi, n) * n
        norm = np.linalg.norm(proj)
        xi = proj * (length / norm) if norm > 0.0 else proj
    xi = xi + vt * dt
    ft = -kt * xi - ct * vt
    if np.linalg.norm(ft) > mu * fn:
        ft = ft * (mu * fn / np.linalg.norm(ft))
        xi = -ft / kt
    return ft, xi


def hertz_mindlin_contact(n: np.ndarray, delta: float, v_rel: np.ndarray, R: float, m: float,
                          p: np.ndarray, xi: np.ndarray, dt: float):
    """One Hertz-Mindlin contact: (Fn, dFn/dd, Ft on i, new xi)."""
    E, G, mu, bn, bt = p
    sn = 2.0 * E * math.sqrt(R * delta)
    st = 8.0 * G * math.sqrt(R * delta)
    vn = float(np.dot(v_rel, n))
    vt = v_rel - vn * n
    fn = 4.0 / 3.0 * E * math.sqrt(R) * delta ** 1.5 - _DAMP_HM * bn * math.sqrt(sn * m) * vn
    fn = max(fn, 0.0)
    ft, xi = _tangential(xi, n, vt, st, _DAMP_HM * bt * math.sqrt(st * m), mu, fn, dt)
    return fn, sn, ft, xi


def linear_contact(n: np.ndarray, delta: float, v_rel: np.ndarray, R: float, m: float,
                   p: np.ndarray, xi: np.ndarray, dt: float):
    """One linear spring-dashpot contact: (Fn, kn, Ft on i, new xi)."""
    kn, kt, mu, zn, zt = p
    vn = float(np.dot(v_rel, n))
    vt = v_rel - vn * n
    fn = max(kn * delta - 2.0 * zn * math.sqrt(kn * m) * vn, 0.0)
    ft, xi = _tangential(xi, n, vt, kt, 2.0 * zt * math.sqrt(kt * m), mu, fn, dt)
    return fn, kn, ft, xi


def _contact_pair(contact, row_start, col, pos, vel, omega, radius, mass, material, params,
                  dt, hist, fn_out, kn_out, force, torque, stats):
    stats[:] = 0.0, 0.0, -1, -1
    touching = 0
    for i in range(len(row_start) - 1):
        for k in range(row_start[i], row_start[i + 1]):
            j = int(col[k])
            d = pos[i] - pos[j]
            dist = np.linalg.norm(d)
            delta = radius[i] + radius[j] - dist
            if delta <= 0.0 or dist == 0.0:
                hist[k] = 0.0
                fn_out[k] = kn_out[k] = 0.0
                continue
            n = d / dist
            point = pos[i] - (radius[i] - delta / 2) * n
            assert np.allclose(point, pos[j] + (radius[j] - delta / 2) * n)
            v_rel = (vel[i] + np.cross(omega[i], point - pos[i])
                     - vel[j] - np.cross(omega[j], point - pos[j]))
            R = 1.0 / (1.0 / radius[i] + 1.0 / radius[j])
            m = 1.0 / (1.0 / mass[i] + 1.0 / mass[j])
            fn, kn, ft, xi = contact(n, delta, v_rel, R, m, params[material[i], material[j]],
                                     hist[k].copy(), dt)
            f = fn * n + ft
            force[i] += f
            force[j] -= f
            torque[i] += np.cross(point - pos[i], f)
            torque[j] += np.cross(point - pos[j], -f)
            hist[k] = xi
            fn_out[k], kn_out[k] = fn, kn
            touching += 1
            ratio = delta / min(radius[i], radius[j])
            if ratio > stats[1]:
                stats[1:] = ratio, i, j
    stats[0] = touching


def _contact_wall(contact, n_wc, wc_particle, wc_material, wc_wall, wc_normal, wc_overlap,
                  wc_point, wc_wall_vel, pos, vel, omega, radius, mass, material, params, dt,
                  wc_hist, wc_fn, wc_kn, force, torque, wall_force, stats):
    stats[:] = 0.0, 0.0, -1, -1
    touching = 0
    for k in range(n_wc):
        i = int(wc_particle[k])
        delta = wc_overlap[k]
        if delta <= 0.0:
            wc_hist[k] = 0.0
            wc_fn[k] = wc_kn[k] = 0.0
            continue
        n = wc_normal[k]
        lever = -(radius[i] - delta / 2) * n
        v_rel = vel[i] + np.cross(omega[i], lever) - wc_wall_vel[k]
        fn, kn, ft, xi = contact(n, delta, v_rel, radius[i], mass[i],
                                 params[material[i], wc_material[k]], wc_hist[k].copy(), dt)
        f = fn * n + ft
        force[i] += f
        wall_force[wc_wall[k]] -= f
        torque[i] += np.cross(lever, f)
        wc_hist[k] = xi
        wc_fn[k], wc_kn[k] = fn, kn
        touching += 1
        if delta / radius[i] > stats[1]:
            stats[1:] = delta / radius[i], i, -1 - wc_wall[k]
    stats[0] = touching


def hertz_mindlin_pair(*args) -> None:
    _contact_pair(hertz_mindlin_contact, *args)


def hertz_mindlin_wall(*args) -> None:
    _contact_wall(hertz_mindlin_contact, *args)


def linear_pair(*args) -> None:
    _contact_pair(linear_contact, *args)


def linear_wall(*args) -> None:
    _contact_wall(linear_contact, *args)


# ---------------------------------------------------------------- rolling resistance


def constant_torque_moment(w: np.ndarray, R: float, fn: float, p: np.ndarray) -> np.ndarray:
    """Rolling torque on i for relative rotation rate ``w``."""
    norm = np.linalg.norm(w)
    if norm <= _OMEGA_TINY:
        return np.zeros(3)
    return -p[0] * R * fn * w / norm


def tangential(v: np.ndarray, n: np.ndarray) -> np.ndarray:
    """The part of ``v`` in the plane normal to the unit vector ``n`` (rolling only)."""
    return v - (v @ n) * n


def epsd_moment(w: np.ndarray, R: float, Ir: float, fn: float, kn: float, p: np.ndarray,
                spring: np.ndarray, dt: float, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """EPSD (Ai et al. 2011): (total rolling torque on i, new spring torque); ``w`` is
    tangential already and the stored spring loses its part along ``n``."""
    mu_r, eta = p
    kr = 2.25 * kn * (mu_r * R) ** 2
    spring = tangential(spring, n) - kr * w * dt
    limit = mu_r * R * fn
    if np.linalg.norm(spring) > limit:
        spring = spring * (limit / np.linalg.norm(spring))
        return spring, spring
    return spring - eta * 2.0 * math.sqrt(Ir * kr) * w, spring


def _rolling_pair(epsd, row_start, col, pos, omega, radius, mass, inertia, material, params,
                  dt, fn, kn, hist, torque):
    for i in range(len(row_start) - 1):
        for k in range(row_start[i], row_start[i + 1]):
            if fn[k] <= 0.0:
                hist[k] = 0.0
                continue
            j = int(col[k])
            n = (pos[i] - pos[j]) / np.linalg.norm(pos[i] - pos[j])
            w = tangential(omega[i] - omega[j], n)
            R = 1.0 / (1.0 / radius[i] + 1.0 / radius[j])
            p = params[material[i], material[j]]
            if epsd:
                Ir = 1.0 / (1.0 / (inertia[i] + mass[i] * radius[i] ** 2)
                            + 1.0 / (inertia[j] + mass[j] * radius[j] ** 2))
                mr, hist[k] = epsd_moment(w, R, Ir, fn[k], kn[k], p, hist[k].copy(), dt, n)
            else:
                mr = constant_torque_moment(w, R, fn[k], p)
            torque[i] += mr
            torque[j] -= mr


def _rolling_wall(epsd, n_wc, wc_particle, wc_material, wc_normal, wc_overlap, wc_wall_omega,
                  pos, omega, radius, mass, inertia, material, params, dt, wc_fn, wc_kn,
                  wc_hist, torque):
    for k in range(n_wc):
        if wc_fn[k] <= 0.0:
            wc_hist[k] = 0.0
            continue
        i = int(wc_particle[k])
        n = wc_normal[k]
        w = tangential(omega[i] - wc_wall_omega[k], n)
        p = params[material[i], wc_material[k]]
        if epsd:
            Ir = inertia[i] + mass[i] * radius[i] ** 2
            mr, wc_hist[k] = epsd_moment(w, radius[i], Ir, wc_fn[k], wc_kn[k], p,
                                         wc_hist[k].copy(), dt, n)
        else:
            mr = constant_torque_moment(w, radius[i], wc_fn[k], p)
        torque[i] += mr


def constant_torque_pair(*args) -> None:
    _rolling_pair(False, *args)


def constant_torque_wall(*args) -> None:
    _rolling_wall(False, *args)


def epsd_pair(*args) -> None:
    _rolling_pair(True, *args)


def epsd_wall(*args) -> None:
    _rolling_wall(True, *args)


# ---------------------------------------------------------------- fused energy ledger


def _contact_powers(form_ab: np.ndarray, delta: float, R: float, n: np.ndarray,
                    u: np.ndarray, fn: float, ft: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """(normal damping, tangential, tangential damping power, loaded, at the Coulomb
    limit) of one contact from the law's spring-dashpot form (``form_ab``, see
    granflow.engine.contact_energy_kernels.FORM_FIELDS): ``u`` the full-step relative
    surface velocity, ``fn``, ``ft``, ``xi`` what the law gave."""
    a_n, b_n, q, a_t, b_t, _, _, mu = form_ab
    fe = a_n * R ** b_n * delta ** q
    kt = a_t * R ** b_t * delta ** (q - 1.0)
    un = float(u @ n)
    ut = u - un * n
    damping_force = ft + kt * xi  # -ct vt while sticking; nothing at the limit
    loaded = fn > 0.0
    # at the limit: the spring truncated to mu fn (a sticking spring may exceed it)
    at_limit = loaded and abs(kt * np.linalg.norm(xi) - mu * fn) <= 1e-6 * mu * fn
    return np.array([(fe - fn) * un, -float(ft @ ut), -float(damping_force @ ut),
                     float(loaded), float(at_limit)])


def ledger_pair(contact, form, row_start, col, pos, vel, omega, prev, radius,
                mass, material, params, dt, hist, fn_out, kn_out, force, torque,
                stats) -> None:
    """The ledger pair kernel (``contact``: :func:`hertz_mindlin_contact` or
    :func:`linear_contact`; ``form`` the law's spring-dashpot form; ``params`` with the
    ledger's columns after the law's five): the plain kernel's results, and in
    ``stats[4:11]`` the powers at the full-step velocities estimated as ``vel +
    prev[:, :3]`` (angular likewise, ``prev[:, 3:]``: each particle's half kick) and the
    sampled sums."""
    dvel, domega = prev[:, :3], prev[:, 3:]
    law_params = params[:, :, :5]
    sums = np.zeros(6)  # powers (3), overlap / radius, loaded, at the limit
    hist_in = hist.copy()
    _contact_pair(contact, row_start, col, pos, vel, omega, radius, mass, material,
                  law_params, dt, hist, fn_out, kn_out, force, torque, stats[:4])
    for i in range(len(row_start) - 1):
        for k in range(row_start[i], row_start[i + 1]):
            j = int(col[k])
            d = pos[i] - pos[j]
            dist = np.linalg.norm(d)
            delta = radius[i] + radius[j] - dist
            if delta <= 0.0 or dist == 0.0:
                continue
            n = d / dist
            arm_i = -(radius[i] - delta / 2) * n
            arm_j = (radius[j] - delta / 2) * n
            v_rel = (vel[i] + np.cross(omega[i], arm_i) - vel[j] - np.cross(omega[j], arm_j))
            u = v_rel + (dvel[i] + np.cross(domega[i], arm_i) - dvel[j]
                         - np.cross(domega[j], arm_j))
            R = 1.0 / (1.0 / radius[i] + 1.0 / radius[j])
            m = 1.0 / (1.0 / mass[i] + 1.0 / mass[j])
            fn, _, ft, xi = contact(n, delta, v_rel, R, m, law_params[material[i], material[j]],
                                    hist_in[k].copy(), dt)
            p = _contact_powers(form[material[i], material[j]], delta, R, n, u, fn, ft, xi)
            sums += [p[0], p[1], p[2], delta / min(radius[i], radius[j]), p[3], p[4]]
    stats[4:7] = sums[:3]
    stats[7] = 0.0
    stats[8:11] = sums[3:]


def _touching_walls(n_wc, wc_particle, wc_overlap, wc_normal, wc_wall_vel, radius, vel,
                    omega):
    """The touching wall contacts: ``(k, particle, overlap, normal, lever, v_rel)``, the
    lever from the centre to the contact point and the surface's velocity there relative
    to the wall (as the plain wall oracle takes them)."""
    for k in range(n_wc):
        i = int(wc_particle[k])
        delta = wc_overlap[k]
        if delta <= 0.0:
            continue
        n = wc_normal[k]
        lever = -(radius[i] - delta / 2) * n
        yield k, i, delta, n, lever, vel[i] + np.cross(omega[i], lever) - wc_wall_vel[k]


def ledger_wall(contact, form, n_wc, wc_particle, wc_material, wc_wall, wc_normal,
                wc_overlap, wc_point, wc_wall_vel, pos, vel, omega, prev,
                radius, mass, material, params, dt, wc_hist, wc_fn, wc_kn, force, torque,
                wall_force, stats) -> None:
    """The ledger wall kernel: the plain one's results, and in ``stats[4:11]`` the powers
    (``stats[7]`` the moving walls' input F . v_wall) and the sampled sums."""
    dvel, domega = prev[:, :3], prev[:, 3:]
    law_params = params[:, :, :5]
    sums = np.zeros(7)
    hist_in = wc_hist.copy()
    _contact_wall(contact, n_wc, wc_particle, wc_material, wc_wall, wc_normal, wc_overlap,
                  wc_point, wc_wall_vel, pos, vel, omega, radius, mass, material,
                  law_params, dt, wc_hist, wc_fn, wc_kn, force, torque, wall_force, stats[:4])
    for k, i, delta, n, lever, v_rel in _touching_walls(n_wc, wc_particle, wc_overlap,
                                                        wc_normal, wc_wall_vel, radius,
                                                        vel, omega):
        u = v_rel + dvel[i] + np.cross(domega[i], lever)
        a, b = material[i], wc_material[k]
        fn, _, ft, xi = contact(n, delta, v_rel, radius[i], mass[i], law_params[a, b],
                                hist_in[k].copy(), dt)
        p = _contact_powers(form[a, b], delta, radius[i], n, u, fn, ft, xi)
        wall_input = float((fn * n + ft) @ wc_wall_vel[k])
        sums += [p[0], p[1], p[2], wall_input, delta / radius[i], p[3], p[4]]
    stats[4:11] = sums


# ------------------------------------------------------------ every run's energy balance


def _elastic_force(form_ab: np.ndarray, R: float, delta: float) -> float:
    """fe = a_n R^b_n d^q of the law's spring-dashpot form (0 at d <= 0)."""
    a_n, b_n, q = form_ab[:3]
    return a_n * R ** b_n * max(delta, 0.0) ** q


def _trapezoid(form_ab: np.ndarray, R: float, delta: float, before: float) -> float:
    return 0.5 * (_elastic_force(form_ab, R, delta) + _elastic_force(form_ab, R, before)) * (
        delta - before)


def balance_pair(contact, form, row_start, col, pos, vel, omega, radius, mass, material,
                 params, dt, hist, fn_out, kn_out, force, torque, stats) -> None:
    """The balance pair kernel (``params`` with the balance's two columns after the
    law's five): the plain kernel's results, and in ``stats[4]`` the trapezoidal work
    into the elastic normal springs over the step, from the overlap before the drift
    (the centres' distance less (v_i - v_j) dt, not below 0) to the overlap now."""
    _contact_pair(contact, row_start, col, pos, vel, omega, radius, mass, material,
                  params[:, :, :5], dt, hist, fn_out, kn_out, force, torque, stats[:4])
    work = 0.0
    for i in range(len(row_start) - 1):
        for k in range(row_start[i], row_start[i + 1]):
            j = int(col[k])
            d = pos[i] - pos[j]
            delta = radius[i] + radius[j] - np.linalg.norm(d)
            if delta <= 0.0:
                continue
            before = max(radius[i] + radius[j] - np.linalg.norm(d - (vel[i] - vel[j]) * dt),
                         0.0)
            R = 1.0 / (1.0 / radius[i] + 1.0 / radius[j])
            work += _trapezoid(form[material[i], material[j]], R, delta, before)
    stats[4] = work


def balance_wall(contact, form, n_wc, wc_particle, wc_material, wc_wall, wc_normal,
                 wc_overlap, wc_point, wc_wall_vel, pos, vel, omega, radius, mass, material,
                 params, dt, wc_hist, wc_fn, wc_kn, force, torque, wall_force, stats) -> None:
    """The balance wall kernel: the plain one's results, in ``stats[4]`` the elastic work
    (the overlap before the drift: d + vn dt, ``vn`` the surface's normal velocity
    relative to the wall) and in ``stats[5]`` the moving walls' input F . v_wall."""
    law_params = params[:, :, :5]
    hist_in = wc_hist.copy()
    _contact_wall(contact, n_wc, wc_particle, wc_material, wc_wall, wc_normal, wc_overlap,
                  wc_point, wc_wall_vel, pos, vel, omega, radius, mass, material,
                  law_params, dt, wc_hist, wc_fn, wc_kn, force, torque, wall_force, stats[:4])
    work = wall_input = 0.0
    for k, i, delta, n, _, v_rel in _touching_walls(n_wc, wc_particle, wc_overlap,
                                                    wc_normal, wc_wall_vel, radius, vel,
                                                    omega):
        a, b = material[i], wc_material[k]
        work += _trapezoid(form[a, b], radius[i], delta, max(delta + float(v_rel @ n) * dt,
                                                              0.0))
        fn, _, ft, _ = contact(n, delta, v_rel, radius[i], mass[i], law_params[a, b],
                               hist_in[k].copy(), dt)
        wall_input += float((fn * n + ft) @ wc_wall_vel[k])
    stats[4] = work
    stats[5] = wall_input
