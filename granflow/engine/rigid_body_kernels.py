"""Numba kernels of the rigid (multi-sphere) bodies: quadrature of a sphere union's mass
properties, and the body phases of the velocity-Verlet step.

Conventions
-----------
* A quaternion is ``(w, x, y, z)`` with ``w >= 0`` not enforced; it maps the body frame
  (principal axes, origin at the centre of mass) to the world: ``x_world = R(q) x_body``
  with ``R`` of Natsui et al. (2019) Eq. (10).
* A body's angular momentum ``L`` is kept in the world frame; its angular velocity is
  ``omega = R diag(1/I) R^T L`` (Natsui Eq. (14): the inverse inertia tensor rotated to
  the current orientation, ``I^-1(t) = R I_init^-1 R^T``).
* Members of body ``b`` are the particles ``start[b] .. start[b] + count[b] - 1`` of the
  particle state; their body-frame offsets are ``offset[ostart[b] + k]``.

Rotation scheme
---------------
Natsui's Eqs. (9)-(13) turn the quaternion by ``|omega| dt`` about ``omega`` with omega
frozen over the step. For an asymmetric body, omega is not constant even without torque
(the body's angular velocity precesses about ``L``), so that update is only first order in
the orientation and lets the kinetic energy of a free asymmetric body drift. We use
instead the symmetric splitting of Dullweber, Leimkuhler & McLachlan (J. Chem. Phys. 107,
5840, 1997): the free-rotor Hamiltonian ``T = sum_k Pi_k^2 / (2 I_k)`` (``Pi`` the
body-frame angular momentum) is split into its three axial parts, each of which is an
exact rotation about one principal axis, composed as

    R1(dt/2) R2(dt/2) R3(dt) R2(dt/2) R1(dt/2).

Each sub-rotation leaves the world angular momentum unchanged, so the scheme conserves
``L`` to round-off in torque-free motion; it is symplectic and time reversible, so the
energy error stays bounded (O(dt^2), no secular drift). Torques enter as half kicks of
``L`` (``L += dt/2 T``) around it, the rotational counterpart of the spheres'
kick-drift-kick.

A spherical top (three equal principal moments, as the seeds' cubic 7-sphere coke; the
templates set moments equal to within their quadrature's accuracy to their mean, see
:mod:`granflow.geometry.mass_properties`) needs no splitting: its angular velocity
``L / I`` is constant between kicks, so the free step is exactly one turn about ``L`` by
``|L| dt / I`` -- one sine and cosine instead of five of each, and no splitting error.

The sines and cosines of the half angles come from their Taylor series where the angle
is small (``|x| < 1/16``, where the truncation error is below 1e-18 relative: every DEM
step turns a body by far less), from ``math.sin``/``math.cos`` elsewhere.
"""

from __future__ import annotations

import math

import numba
import numpy as np

# ----------------------------------------------------------------------------- quaternions


@numba.njit(cache=True, inline="always")
def _rot(q0, q1, q2, q3, x, y, z):
    """R(q) (x, y, z) for a unit quaternion."""
    # t = 2 q_v x v ; v' = v + q0 t + q_v x t
    tx = 2.0 * (q2 * z - q3 * y)
    ty = 2.0 * (q3 * x - q1 * z)
    tz = 2.0 * (q1 * y - q2 * x)
    return (x + q0 * tx + (q2 * tz - q3 * ty),
            y + q0 * ty + (q3 * tx - q1 * tz),
            z + q0 * tz + (q1 * ty - q2 * tx))


@numba.njit(cache=True, inline="always")
def _rot_t(q0, q1, q2, q3, x, y, z):
    """R(q)^T (x, y, z): the rotation by the conjugate quaternion."""
    return _rot(q0, -q1, -q2, -q3, x, y, z)


@numba.njit(cache=True)
def quat_to_matrix(q, out):
    """Rotation matrix (3, 3) of the unit quaternion ``q`` (Natsui Eq. (10))."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    out[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    out[0, 1] = 2.0 * (x * y - w * z)
    out[0, 2] = 2.0 * (x * z + w * y)
    out[1, 0] = 2.0 * (x * y + w * z)
    out[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    out[1, 2] = 2.0 * (y * z - w * x)
    out[2, 0] = 2.0 * (x * z - w * y)
    out[2, 1] = 2.0 * (y * z + w * x)
    out[2, 2] = 1.0 - 2.0 * (x * x + y * y)


#: below this |x| the half-angle sine and cosine come from their Taylor series
SMALL_HALF_ANGLE = 0.0625


@numba.njit(cache=True, inline="always")
def _sinc_cos(x):
    """(sin(x) / x, cos(x)); the series to x^8 below SMALL_HALF_ANGLE (truncation
    x^10 / 11! and x^10 / 10! < 3e-19 there), math.sin / math.cos above."""
    if abs(x) < SMALL_HALF_ANGLE:
        x2 = x * x
        sinc = 1.0 - x2 * (1.0 / 6.0 - x2 * (1.0 / 120.0 - x2 * (1.0 / 5040.0
                                                                - x2 * (1.0 / 362880.0))))
        cos = 1.0 - x2 * (0.5 - x2 * (1.0 / 24.0 - x2 * (1.0 / 720.0 - x2 * (1.0 / 40320.0))))
        return sinc, cos
    return math.sin(x) / x, math.cos(x)


@numba.njit(cache=True, inline="always")
def _sin_cos(x):
    """(sin x, cos x) by :func:`_sinc_cos`."""
    sinc, cos = _sinc_cos(x)
    return x * sinc, cos


@numba.njit(cache=True, inline="always")
def _axis_turn(q0, q1, q2, q3, p0, p1, p2, inertia, axis, tau):
    """One exact free rotation about body axis ``axis`` for time ``tau``.

    Turns the body by ``theta = tau Pi_axis / I_axis`` about its own axis: the quaternion
    is post-multiplied by (cos theta/2, sin theta/2 e_axis) and the body-frame angular
    momentum is turned by -theta (so that L = R Pi is unchanged)."""
    if axis == 0:
        theta = tau * p0 / inertia[0]
    elif axis == 1:
        theta = tau * p1 / inertia[1]
    else:
        theta = tau * p2 / inertia[2]
    sh, ch = _sin_cos(0.5 * theta)
    c = ch * ch - sh * sh
    s = 2.0 * sh * ch
    if axis == 0:
        # q * (ch, sh, 0, 0)
        r0 = q0 * ch - q1 * sh
        r1 = q1 * ch + q0 * sh
        r2 = q2 * ch + q3 * sh
        r3 = q3 * ch - q2 * sh
        n1 = c * p1 + s * p2
        n2 = -s * p1 + c * p2
        return r0, r1, r2, r3, p0, n1, n2
    elif axis == 1:
        # q * (ch, 0, sh, 0)
        r0 = q0 * ch - q2 * sh
        r1 = q1 * ch - q3 * sh
        r2 = q2 * ch + q0 * sh
        r3 = q3 * ch + q1 * sh
        n2 = c * p2 + s * p0
        n0 = -s * p2 + c * p0
        return r0, r1, r2, r3, n0, p1, n2
    else:
        # q * (ch, 0, 0, sh)
        r0 = q0 * ch - q3 * sh
        r1 = q1 * ch + q2 * sh
        r2 = q2 * ch - q1 * sh
        r3 = q3 * ch + q0 * sh
        n0 = c * p0 + s * p1
        n1 = -s * p0 + c * p1
        return r0, r1, r2, r3, n0, n1, p2


@numba.njit(cache=True, inline="always")
def _spherical(inertia):
    """A spherical top: three equal principal moments."""
    return inertia[0] == inertia[1] and inertia[1] == inertia[2]


@numba.njit(cache=True, inline="always")
def _spherical_turn(q0, q1, q2, q3, lx, ly, lz, inertia, dt):
    """Exact free step of a spherical top of moment ``inertia``: the world-frame turn
    by ``theta = |L| dt / I`` about L, ``q' = (cos theta/2, sin theta/2 L/|L|) q``."""
    ln = math.sqrt(lx * lx + ly * ly + lz * lz)
    h = 0.5 * dt / inertia
    sinc, ch = _sinc_cos(h * ln)
    a = h * sinc  # sin(theta/2) / |L|
    ax = a * lx
    ay = a * ly
    az = a * lz
    r0 = ch * q0 - ax * q1 - ay * q2 - az * q3
    r1 = ch * q1 + ax * q0 + ay * q3 - az * q2
    r2 = ch * q2 - ax * q3 + ay * q0 + az * q1
    r3 = ch * q3 + ax * q2 - ay * q1 + az * q0
    norm = 1.0 / math.sqrt(r0 * r0 + r1 * r1 + r2 * r2 + r3 * r3)
    return r0 * norm, r1 * norm, r2 * norm, r3 * norm


@numba.njit(cache=True, inline="always")
def _free_rotation(q0, q1, q2, q3, lx, ly, lz, inertia, dt):
    """Orientation after a torque-free step ``dt`` at world angular momentum L: exact
    for a spherical top, DLM otherwise."""
    if _spherical(inertia):
        return _spherical_turn(q0, q1, q2, q3, lx, ly, lz, inertia[0], dt)
    p0, p1, p2 = _rot_t(q0, q1, q2, q3, lx, ly, lz)
    h = 0.5 * dt
    q0, q1, q2, q3, p0, p1, p2 = _axis_turn(q0, q1, q2, q3, p0, p1, p2, inertia, 0, h)
    q0, q1, q2, q3, p0, p1, p2 = _axis_turn(q0, q1, q2, q3, p0, p1, p2, inertia, 1, h)
    q0, q1, q2, q3, p0, p1, p2 = _axis_turn(q0, q1, q2, q3, p0, p1, p2, inertia, 2, dt)
    q0, q1, q2, q3, p0, p1, p2 = _axis_turn(q0, q1, q2, q3, p0, p1, p2, inertia, 1, h)
    q0, q1, q2, q3, p0, p1, p2 = _axis_turn(q0, q1, q2, q3, p0, p1, p2, inertia, 0, h)
    norm = 1.0 / math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    return q0 * norm, q1 * norm, q2 * norm, q3 * norm


@numba.njit(cache=True, inline="always")
def _omega(q0, q1, q2, q3, lx, ly, lz, inertia):
    """World angular velocity R diag(1/I) R^T L (L / I for a spherical top)."""
    if _spherical(inertia):
        a = 1.0 / inertia[0]
        return a * lx, a * ly, a * lz
    p0, p1, p2 = _rot_t(q0, q1, q2, q3, lx, ly, lz)
    return _rot(q0, q1, q2, q3, p0 / inertia[0], p1 / inertia[1], p2 / inertia[2])


@numba.njit(cache=True)
def half_angle_sin_cos(x):
    """Python-callable (sin x, cos x) as the rotation kernels compute them."""
    return _sin_cos(x)


@numba.njit(cache=True)
def free_rotation(q, angmom, inertia, dt):
    """Python-callable DLM step of one body: returns the new quaternion (4,)."""
    out = np.empty(4)
    out[0], out[1], out[2], out[3] = _free_rotation(q[0], q[1], q[2], q[3], angmom[0],
                                                    angmom[1], angmom[2], inertia, dt)
    return out


# ----------------------------------------------------------------------------- body phases


@numba.njit(cache=True, inline="always")
def _gather(b, pos, force, torque, b_pos, b_quat, b_mass, b_gmom, b_start, b_count, gravity):
    """Total force and torque about the centre of mass on body b from its members.

    The members' weights (m_i g at their centres, m_i the members' shares of the body
    mass) sum to the body's weight, but their moment about the centre of mass is
    M (R s) x g with s the members' mass-weighted mean offset, which is not zero in
    general: it is taken out, so that gravity acts at the true centre of mass."""
    fx = 0.0
    fy = 0.0
    fz = 0.0
    tx = 0.0
    ty = 0.0
    tz = 0.0
    cx = b_pos[b, 0]
    cy = b_pos[b, 1]
    cz = b_pos[b, 2]
    s = b_start[b]
    for i in range(s, s + b_count[b]):
        rx = pos[i, 0] - cx
        ry = pos[i, 1] - cy
        rz = pos[i, 2] - cz
        f0 = force[i, 0]
        f1 = force[i, 1]
        f2 = force[i, 2]
        fx += f0
        fy += f1
        fz += f2
        tx += ry * f2 - rz * f1 + torque[i, 0]
        ty += rz * f0 - rx * f2 + torque[i, 1]
        tz += rx * f1 - ry * f0 + torque[i, 2]
    q0 = b_quat[b, 0]
    q1 = b_quat[b, 1]
    q2 = b_quat[b, 2]
    q3 = b_quat[b, 3]
    m = b_mass[b]
    sx, sy, sz = _rot(q0, q1, q2, q3, b_gmom[b, 0], b_gmom[b, 1], b_gmom[b, 2])
    tx -= m * (sy * gravity[2] - sz * gravity[1])
    ty -= m * (sz * gravity[0] - sx * gravity[2])
    tz -= m * (sx * gravity[1] - sy * gravity[0])
    return fx, fy, fz, tx, ty, tz


@numba.njit(cache=True, inline="always")
def _place_members(b, pos, vel, omega, b_pos, b_quat, b_vel, b_omega, b_start, b_count,
                   b_ostart, offset):
    """Member positions X + R q_i and velocities v + omega x r (velocities alone:
    :func:`_member_velocities`)."""
    q0 = b_quat[b, 0]
    q1 = b_quat[b, 1]
    q2 = b_quat[b, 2]
    q3 = b_quat[b, 3]
    wx = b_omega[b, 0]
    wy = b_omega[b, 1]
    wz = b_omega[b, 2]
    s = b_start[b]
    o = b_ostart[b]
    for k in range(b_count[b]):
        i = s + k
        rx, ry, rz = _rot(q0, q1, q2, q3, offset[o + k, 0], offset[o + k, 1],
                          offset[o + k, 2])
        pos[i, 0] = b_pos[b, 0] + rx
        pos[i, 1] = b_pos[b, 1] + ry
        pos[i, 2] = b_pos[b, 2] + rz
        vel[i, 0] = b_vel[b, 0] + wy * rz - wz * ry
        vel[i, 1] = b_vel[b, 1] + wz * rx - wx * rz
        vel[i, 2] = b_vel[b, 2] + wx * ry - wy * rx
        omega[i, 0] = wx
        omega[i, 1] = wy
        omega[i, 2] = wz


@numba.njit(cache=True)
def place_members(nb, pos, vel, omega, b_pos, b_quat, b_vel, b_omega, b_start, b_count,
                  b_ostart, offset):
    """Put every member at X + R q_i with velocity v + omega x r and spin omega."""
    for b in range(nb):
        _place_members(b, pos, vel, omega, b_pos, b_quat, b_vel, b_omega, b_start, b_count,
                       b_ostart, offset)


@numba.njit(inline="always")
def _half_kick(b, h, fx, fy, fz, tx, ty, tz, b_vel, b_angmom, b_mass, b_force, b_torque):
    """Body b's gathered force and torque into ``b_force``/``b_torque``, then
    ``v += h F/M`` and ``L += h T``."""
    b_force[b, 0] = fx
    b_force[b, 1] = fy
    b_force[b, 2] = fz
    b_torque[b, 0] = tx
    b_torque[b, 1] = ty
    b_torque[b, 2] = tz
    a = h / b_mass[b]
    b_vel[b, 0] += a * fx
    b_vel[b, 1] += a * fy
    b_vel[b, 2] += a * fz
    b_angmom[b, 0] += h * tx
    b_angmom[b, 1] += h * ty
    b_angmom[b, 2] += h * tz


@numba.njit(cache=True, parallel=True)
def bodies_drift(nb, dt, gravity, pos, vel, omega, force, torque, flags, b_pos, b_quat,
                 b_vel, b_angmom, b_omega, b_mass, b_inertia, b_gmom, b_start, b_count,
                 b_ostart, offset, b_force, b_torque):
    """First half kick and drift of every body, then its members are placed.

    ``v += dt/2 F/M; L += dt/2 T`` with F, T gathered from the members' forces at t;
    ``X += dt v``; the orientation takes one DLM free-rotation step at the new L; then
    ``omega = R I^-1 R^T L`` and the members get X + R q_i, v + omega x r, omega.
    A body whose first member is frozen (flag FIXED) stays where it is, at rest.
    ``b_force`` / ``b_torque`` receive the gathered F(t), T(t)."""
    h = 0.5 * dt
    for b in numba.prange(nb):
        if flags[b_start[b]] & 1:
            for c in range(3):
                b_vel[b, c] = 0.0
                b_angmom[b, c] = 0.0
                b_omega[b, c] = 0.0
            continue
        fx, fy, fz, tx, ty, tz = _gather(b, pos, force, torque, b_pos, b_quat, b_mass,
                                         b_gmom, b_start, b_count, gravity)
        _half_kick(b, h, fx, fy, fz, tx, ty, tz, b_vel, b_angmom, b_mass, b_force, b_torque)
        for c in range(3):
            b_pos[b, c] += dt * b_vel[b, c]
        lx = b_angmom[b, 0]
        ly = b_angmom[b, 1]
        lz = b_angmom[b, 2]
        inertia = b_inertia[b]
        q0, q1, q2, q3 = _free_rotation(b_quat[b, 0], b_quat[b, 1], b_quat[b, 2],
                                        b_quat[b, 3], lx, ly, lz, inertia, dt)
        b_quat[b, 0] = q0
        b_quat[b, 1] = q1
        b_quat[b, 2] = q2
        b_quat[b, 3] = q3
        wx, wy, wz = _omega(q0, q1, q2, q3, lx, ly, lz, inertia)
        b_omega[b, 0] = wx
        b_omega[b, 1] = wy
        b_omega[b, 2] = wz
        _place_members(b, pos, vel, omega, b_pos, b_quat, b_vel, b_omega, b_start, b_count,
                       b_ostart, offset)


@numba.njit(cache=True, inline="always")
def _member_velocities(b, pos, vel, omega, b_pos, b_vel, b_omega, b_start, b_count):
    """Members' velocities v + omega x r and spin omega, with the lever arms r = x_i - X
    of the members where the drift placed them (X + R q_i: the same arms to rounding,
    without turning the offsets again); returns the largest member speed^2 and its
    particle index."""
    wx = b_omega[b, 0]
    wy = b_omega[b, 1]
    wz = b_omega[b, 2]
    cx = b_pos[b, 0]
    cy = b_pos[b, 1]
    cz = b_pos[b, 2]
    s = b_start[b]
    vmax2 = -1.0
    imax = s
    for i in range(s, s + b_count[b]):
        rx = pos[i, 0] - cx
        ry = pos[i, 1] - cy
        rz = pos[i, 2] - cz
        vx = b_vel[b, 0] + wy * rz - wz * ry
        vy = b_vel[b, 1] + wz * rx - wx * rz
        vz = b_vel[b, 2] + wx * ry - wy * rx
        vel[i, 0] = vx
        vel[i, 1] = vy
        vel[i, 2] = vz
        omega[i, 0] = wx
        omega[i, 1] = wy
        omega[i, 2] = wz
        v2 = vx * vx + vy * vy + vz * vz
        if v2 > vmax2:
            vmax2 = v2
            imax = i
    return vmax2, imax


@numba.njit(cache=True, parallel=True)
def bodies_kick(nb, dt, gravity, pos, vel, omega, force, torque, flags, b_pos, b_quat, b_vel,
                b_angmom, b_omega, b_mass, b_inertia, b_gmom, b_start, b_count, b_force,
                b_torque, stats):
    """Second half kick of every body from its members' forces at t + dt; members get
    the new velocities.

    The sphere kick leaves the members out (granflow.engine.integrate_kernels), so the
    step's energies of the bodies come from here: ``stats[b]`` receives [``M V^2/2``,
    ``omega.L/2``, ``-M g.X``, the largest member speed^2, its particle index]. Two
    passes over a body's members: gathering, then their new velocities (with the
    largest speed)."""
    h = 0.5 * dt
    for b in numba.prange(nb):
        s = b_start[b]
        if not (flags[s] & 1):
            fx, fy, fz, tx, ty, tz = _gather(b, pos, force, torque, b_pos, b_quat, b_mass,
                                             b_gmom, b_start, b_count, gravity)
            _half_kick(b, h, fx, fy, fz, tx, ty, tz, b_vel, b_angmom, b_mass, b_force,
                       b_torque)
            wx, wy, wz = _omega(b_quat[b, 0], b_quat[b, 1], b_quat[b, 2], b_quat[b, 3],
                                b_angmom[b, 0], b_angmom[b, 1], b_angmom[b, 2],
                                b_inertia[b])
            b_omega[b, 0] = wx
            b_omega[b, 1] = wy
            b_omega[b, 2] = wz
            vmax2, imax = _member_velocities(b, pos, vel, omega, b_pos, b_vel, b_omega,
                                             b_start, b_count)
        else:  # frozen: the members keep their velocities (zero)
            vmax2 = -1.0
            imax = s
            for i in range(s, s + b_count[b]):
                v2 = vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2
                if v2 > vmax2:
                    vmax2 = v2
                    imax = i
        m = b_mass[b]
        stats[b, 0] = 0.5 * m * (b_vel[b, 0] ** 2 + b_vel[b, 1] ** 2 + b_vel[b, 2] ** 2)
        stats[b, 1] = 0.5 * (b_omega[b, 0] * b_angmom[b, 0] + b_omega[b, 1] * b_angmom[b, 1]
                             + b_omega[b, 2] * b_angmom[b, 2])
        stats[b, 2] = -m * (gravity[0] * b_pos[b, 0] + gravity[1] * b_pos[b, 1]
                            + gravity[2] * b_pos[b, 2])
        stats[b, 3] = vmax2
        stats[b, 4] = imax
