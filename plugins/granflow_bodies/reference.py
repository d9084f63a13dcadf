"""Plain-Python oracles of the bodies kernels (granflow.engine.rigid_body_kernels and this
plugin's).

Written independently of the kernels, from the formulas (rotation matrices rather than
quaternion algebra where that is the plainer route), for the tests to compare against.
Slow; only for small inputs. Also :func:`natsui_rotation_step`, the orientation update of
Natsui et al. (2019) Eqs. (9)-(14), for comparison with the splitting the kernel uses.
"""

from __future__ import annotations

import math

import numpy as np


def rotation_matrix(q) -> np.ndarray:
    """Natsui Eq. (10)."""
    w, x, y, z = (float(v) for v in q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def axis_rotation(axis: int, theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    if axis == 0:
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == 1:
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def matrix_to_quaternion(R: np.ndarray, like: np.ndarray) -> np.ndarray:
    """Unit quaternion of rotation matrix R, with the sign that is closest to ``like``."""
    w = math.sqrt(max(0.0, 1 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    x = math.copysign(math.sqrt(max(0.0, 1 + R[0, 0] - R[1, 1] - R[2, 2])) / 2,
                      R[2, 1] - R[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1 - R[0, 0] + R[1, 1] - R[2, 2])) / 2,
                      R[0, 2] - R[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1 - R[0, 0] - R[1, 1] + R[2, 2])) / 2,
                      R[1, 0] - R[0, 1])
    q = np.array([w, x, y, z])
    q /= np.linalg.norm(q)
    return q if q @ like >= 0 else -q


def free_rotation(q, L, inertia, dt) -> np.ndarray:
    """DLM splitting with rotation matrices: R1(dt/2) R2(dt/2) R3(dt) R2(dt/2) R1(dt/2);
    for a spherical top (three equal moments) the exact turn about L by |L| dt / I
    (Rodrigues' formula)."""
    R = rotation_matrix(q)
    if inertia[0] == inertia[1] == inertia[2]:
        L = np.asarray(L, dtype=float)
        ln = float(np.linalg.norm(L))
        if ln == 0.0:
            return np.asarray(q, dtype=float).copy()
        u = L / ln
        theta = ln * dt / inertia[0]
        K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
        turn = np.eye(3) + math.sin(theta) * K + (1 - math.cos(theta)) * K @ K
        return matrix_to_quaternion(turn @ R, np.asarray(q, dtype=float))
    Pi = R.T @ np.asarray(L, dtype=float)
    for axis, tau in ((0, dt / 2), (1, dt / 2), (2, dt), (1, dt / 2), (0, dt / 2)):
        theta = tau * Pi[axis] / inertia[axis]
        Rk = axis_rotation(axis, theta)
        R = R @ Rk
        Pi = Rk.T @ Pi
    return matrix_to_quaternion(R, np.asarray(q, dtype=float))


def world_omega(q, L, inertia) -> np.ndarray:
    R = rotation_matrix(q)
    return R @ np.diag(1.0 / np.asarray(inertia)) @ R.T @ np.asarray(L)


def natsui_rotation_step(q, L, inertia, dt) -> np.ndarray:
    """Natsui Eqs. (9)-(14): omega = R I^-1 R^T L, then turn q by |omega| dt about omega."""
    w = world_omega(q, L, inertia)
    ang = float(np.linalg.norm(w)) * dt
    if ang == 0.0:
        return np.asarray(q, dtype=float).copy()
    u = w / np.linalg.norm(w)
    dq = np.array([math.cos(ang / 2), *(math.sin(ang / 2) * u)])
    # world-frame turn: q' = dq * q
    a0, a1, a2, a3 = dq
    b0, b1, b2, b3 = q
    out = np.array([a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
                    a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
                    a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
                    a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0])
    return out / np.linalg.norm(out)


def _gather(b, pos, force, torque, B):
    s, c = int(B["member_start"][b]), int(B["member_count"][b])
    F = force[s:s + c].sum(axis=0)
    r = pos[s:s + c] - B["position"][b]
    T = np.cross(r, force[s:s + c]).sum(axis=0) + torque[s:s + c].sum(axis=0)
    R = rotation_matrix(B["quaternion"][b])
    T = T - B["mass"][b] * np.cross(R @ B["gravity_moment"][b], B["gravity"])
    return F, T


def _place(b, pos, vel, omega, B, move):
    s, c = int(B["member_start"][b]), int(B["member_count"][b])
    o = int(B["offset_start"][b])
    R = rotation_matrix(B["quaternion"][b])
    for k in range(c):
        r = R @ B["offset"][o + k]
        if move:
            pos[s + k] = B["position"][b] + r
        vel[s + k] = B["velocity"][b] + np.cross(B["omega"][b], r)
        omega[s + k] = B["omega"][b]


def bodies_drift(dt, pos, vel, omega, force, torque, flags, B) -> None:
    """Oracle of bodies_kernels.bodies_drift; ``B`` is a dict of the body arrays (and
    ``gravity``), updated in place like the particle arrays."""
    for b in range(len(B["mass"])):
        if flags[B["member_start"][b]] & 1:
            B["velocity"][b] = 0.0
            B["angular_momentum"][b] = 0.0
            B["omega"][b] = 0.0
            continue
        F, T = _gather(b, pos, force, torque, B)
        B["force"][b], B["torque"][b] = F, T
        B["velocity"][b] += 0.5 * dt * F / B["mass"][b]
        B["position"][b] += dt * B["velocity"][b]
        B["angular_momentum"][b] += 0.5 * dt * T
        B["quaternion"][b] = free_rotation(B["quaternion"][b], B["angular_momentum"][b],
                                           B["inertia"][b], dt)
        B["omega"][b] = world_omega(B["quaternion"][b], B["angular_momentum"][b],
                                    B["inertia"][b])
        _place(b, pos, vel, omega, B, True)


def bodies_kick(dt, pos, vel, omega, force, torque, flags, B) -> np.ndarray:
    """Oracle of bodies_kernels.bodies_kick; returns the bodies' step statistics (nb, 5):
    translational and rotational kinetic and gravitational energy, the largest member
    speed^2 and its particle index."""
    g = B["gravity"]
    nb = len(B["mass"])
    stats = np.zeros((nb, 5))
    for b in range(nb):
        s, c = int(B["member_start"][b]), int(B["member_count"][b])
        rows = slice(s, s + c)
        if not flags[s] & 1:
            F, T = _gather(b, pos, force, torque, B)
            B["force"][b], B["torque"][b] = F, T
            B["velocity"][b] += 0.5 * dt * F / B["mass"][b]
            B["angular_momentum"][b] += 0.5 * dt * T
            B["omega"][b] = world_omega(B["quaternion"][b], B["angular_momentum"][b],
                                        B["inertia"][b])
            _place(b, pos, vel, omega, B, False)
        M = B["mass"][b]
        stats[b, 0] = 0.5 * M * B["velocity"][b] @ B["velocity"][b]
        stats[b, 1] = 0.5 * B["omega"][b] @ B["angular_momentum"][b]
        stats[b, 2] = -M * B["position"][b] @ g
        v2 = (vel[rows] ** 2).sum(axis=1)
        stats[b, 3] = v2.max()
        stats[b, 4] = s + int(np.argmax(v2))
    return stats


def union_column_moments(centres, radii, x0, y0, h, nx, ny) -> np.ndarray:
    """Oracle of the column quadrature: every sphere tested for every column."""
    out = np.zeros(10)
    for ix in range(nx):
        x = x0 + (ix + 0.5) * h
        for iy in range(ny):
            y = y0 + (iy + 0.5) * h
            iv = []
            for (cx, cy, cz), r in zip(centres, radii, strict=True):
                w2 = r * r - (x - cx) ** 2 - (y - cy) ** 2
                if w2 > 0:
                    w = math.sqrt(w2)
                    iv.append((cz - w, cz + w))
            if not iv:
                continue
            iv.sort()
            merged = [list(iv[0])]
            for a, b in iv[1:]:
                if a <= merged[-1][1]:
                    merged[-1][1] = max(merged[-1][1], b)
                else:
                    merged.append([a, b])
            L = sum(b - a for a, b in merged)
            z1 = sum((b * b - a * a) / 2 for a, b in merged)
            z2 = sum((b**3 - a**3) / 3 for a, b in merged)
            out += h * h * np.array([L, x * L, y * L, z1, x * x * L, y * y * L, z2,
                                     x * y * L, x * z1, y * z1])
    return out


def joint_spring_forces(bi, bj, r0, material, mred, ired, active, kn, ks, zeta, zeta_r, brk,
                        pos, vel, omega, force, torque) -> tuple[float, int, float]:
    """Oracle of joint_springs.joint_spring_forces (updates force, torque and active in
    place)."""
    energy, broken, smax = 0.0, 0, -math.inf
    for k in range(len(bi)):
        if not active[k]:
            continue
        i, j, m = bi[k], bj[k], material[k]
        d = pos[i] - pos[j]
        L = float(np.linalg.norm(d))
        L0 = float(np.linalg.norm(r0[k]))
        strain = (L - L0) / L0
        smax = max(smax, strain)
        if strain > brk[m]:
            active[k] = False
            broken += 1
            continue
        n, n0 = d / L, r0[k] / L0
        c = n @ n0
        F = -kn[m] * (L - L0) * n + ks[m] * L0 * L0 / L * (n0 - c * n)
        v = vel[i] - vel[j]
        vn = v @ n
        F -= 2 * zeta[m] * math.sqrt(kn[m] * mred[k]) * vn * n
        F -= 2 * zeta[m] * math.sqrt(ks[m] * mred[k]) * (v - vn * n)
        force[i] += F
        force[j] -= F
        T = -2 * zeta_r[m] * math.sqrt(ks[m] * L0 * L0 * ired[k]) * (omega[i] - omega[j])
        torque[i] += T
        torque[j] -= T
        energy += 0.5 * kn[m] * (L - L0) ** 2 + ks[m] * L0 * L0 * (1 - c)
    return energy, broken, smax


def inside_mesh(points, tris) -> np.ndarray:
    """Oracle: parity of +z ray crossings, every triangle tested (Moller-Trumbore)."""
    out = np.zeros(len(points), bool)
    d = np.array([0.0, 0.0, 1.0])
    for p, o in enumerate(points):
        count = 0
        for a, b, c in tris:
            e1, e2 = b - a, c - a
            pv = np.cross(d, e2)
            det = e1 @ pv
            if abs(det) < 1e-300:
                continue
            tv = o - a
            u = (tv @ pv) / det
            qv = np.cross(tv, e1)
            v = (d @ qv) / det
            t = (e2 @ qv) / det
            if u > 0 and v > 0 and u + v < 1 and t > 0:
                count += 1
        out[p] = count % 2 == 1
    return out


def projected_disc_area(xy, radii, h) -> float:
    """Oracle: raster cells whose centre is in some disc, grid anchored as the kernel."""
    x0 = float((xy[:, 0] - radii).min())
    y0 = float((xy[:, 1] - radii).min())
    x1 = float((xy[:, 0] + radii).max())
    y1 = float((xy[:, 1] + radii).max())
    nx = int(math.ceil((x1 - x0) / h)) + 1
    ny = int(math.ceil((y1 - y0) / h)) + 1
    gx = x0 + (np.arange(nx) + 0.5) * h
    gy = y0 + (np.arange(ny) + 0.5) * h
    X, Y = np.meshgrid(gx, gy, indexing="ij")
    covered = np.zeros(X.shape, bool)
    for (cx, cy), r in zip(xy, radii, strict=True):
        covered |= (X - cx) ** 2 + (Y - cy) ** 2 < r * r
    return float(covered.sum()) * h * h


def first_free(members, radii, ok, placed_pos, placed_rad) -> int:
    """Oracle of insertion.first_free: brute force against every placed sphere."""
    for c in range(len(members)):
        if not ok[c]:
            continue
        free = True
        for k in range(members.shape[1]):
            d = np.linalg.norm(placed_pos - members[c, k], axis=1)
            if np.any(d < radii[k] + placed_rad):
                free = False
                break
        if free:
            return c
    return -1
