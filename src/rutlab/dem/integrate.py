"""Rigid-body time integration of clumps: velocity Verlet + NO_SQUISH free rotation.

Translation (velocity Verlet, second order):
    v(n+1/2) = v(n) + dt/2 F(n)/m;   x(n+1) = x(n) + dt v(n+1/2);   v(n+1) = v(n+1/2) + dt/2 F(n+1)/m
Rotation: the state is the world-frame angular momentum L and the orientation quaternion q.
    L(n+1/2) = L(n) + dt/2 T(n);   q(n+1) = free rotor(q(n), L(n+1/2), dt);   L(n+1) = L(n+1/2) + dt/2 T(n+1)
The free rotor is the symmetric splitting of the rigid-body Hamiltonian into rotations about the
principal axes, R3(dt/2) R2(dt/2) R1(dt) R2(dt/2) R3(dt/2) (NO_SQUISH, Miller, Eleftheriou,
Pattnaik, Ndirango, Newns, Martyna, J. Chem. Phys. 116 (2002) 8649; the scheme of LAMMPS
``fix rigid``).  Each sub-rotation is exact, so |q| = 1 to round-off (renormalised), the scheme is
second-order and symplectic, and with zero torque L is not changed at all (conserved exactly).
For an isotropic body (a sphere, cubic symmetry) the exact rotation about the fixed axis
omega = L/I is used instead.  Gravity acts on the clump's centre of mass, not per member.
The angular velocity used by the contacts is omega = R diag(1/I) R^T L.
"""

from __future__ import annotations

import math

from numba import njit, prange

from rutlab.core.threads import FASTMATH
from rutlab.dem.quaternion import multiply, renormalise, rotate, rotate_inverse


@njit(cache=True, inline="always")
def _half_angle(x):
    """(cos x, sin x); for |x| < 1e-2 by Taylor series, exact to round-off (next terms below
    x^8/40320 and x^7/5040 < 1e-19 relative), much cheaper than the library calls."""
    if abs(x) < 1e-2:
        x2 = x * x
        return (1.0 - 0.5 * x2 * (1.0 - x2 / 12.0 * (1.0 - x2 / 30.0)),
                x * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0))))
    return math.cos(x), math.sin(x)


@njit(cache=True, inline="always")
def _half_angle_sinc(x2):
    """(cos x, sin(x) / x) from x^2; for x^2 < 1e-4 by Taylor series, exact to round-off as in
    :func:`_half_angle`, with no square root or division."""
    if x2 < 1e-4:
        return (1.0 - 0.5 * x2 * (1.0 - x2 / 12.0 * (1.0 - x2 / 30.0)),
                1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0)))
    x = math.sqrt(x2)
    return math.cos(x), math.sin(x) / x


@njit(cache=True, inline="always")
def _axis_rotation(q0, q1, q2, q3, p0, p1, p2, k, h, inertia_k):
    """Rotate the body about its principal axis k by phi = h p_k / I_k.

    q (body -> world) becomes q (cos(phi/2), sin(phi/2) e_k); the body-frame angular momentum p
    becomes R_k(-phi) p, so that the world-frame L = R(q) p is unchanged.
    """
    if k == 0:
        phi = h * p0 / inertia_k
    elif k == 1:
        phi = h * p1 / inertia_k
    else:
        phi = h * p2 / inertia_k
    c, s = _half_angle(0.5 * phi)
    cp = 1.0 - 2.0 * s * s  # cos(phi), sin(phi) from the half angle
    sp = 2.0 * s * c
    if k == 0:
        q0, q1, q2, q3 = multiply(q0, q1, q2, q3, c, s, 0.0, 0.0)
        p1, p2 = cp * p1 + sp * p2, -sp * p1 + cp * p2
    elif k == 1:
        q0, q1, q2, q3 = multiply(q0, q1, q2, q3, c, 0.0, s, 0.0)
        p2, p0 = cp * p2 + sp * p0, -sp * p2 + cp * p0
    else:
        q0, q1, q2, q3 = multiply(q0, q1, q2, q3, c, 0.0, 0.0, s)
        p0, p1 = cp * p0 + sp * p1, -sp * p0 + cp * p1
    return q0, q1, q2, q3, p0, p1, p2


@njit(cache=True, inline="always")
def angular_velocity(q0, q1, q2, q3, lx, ly, lz, i1, i2, i3):
    """omega = R diag(1/I) R^T L (rad/s)."""
    bx, by, bz = rotate_inverse(q0, q1, q2, q3, lx, ly, lz)
    return rotate(q0, q1, q2, q3, bx / i1, by / i2, bz / i3)


@njit(cache=True, inline="always")
def _kick_body(b, body_velocity, body_angular_momentum, body_angular_velocity, body_force,
               body_torque, body_mass, body_inertia, body_isotropic, body_quaternion, h):
    """v += h F/m, L += h T, then omega from L."""
    inv_m = h / body_mass[b]
    for d in range(3):
        body_velocity[b, d] += inv_m * body_force[b, d]
        body_angular_momentum[b, d] += h * body_torque[b, d]
    if body_isotropic[b]:
        inv_i = 1.0 / body_inertia[b, 0]
        wx = body_angular_momentum[b, 0] * inv_i
        wy = body_angular_momentum[b, 1] * inv_i
        wz = body_angular_momentum[b, 2] * inv_i
    else:
        q = body_quaternion[b]
        wx, wy, wz = angular_velocity(q[0], q[1], q[2], q[3], body_angular_momentum[b, 0],
                                      body_angular_momentum[b, 1], body_angular_momentum[b, 2],
                                      body_inertia[b, 0], body_inertia[b, 1], body_inertia[b, 2])
    body_angular_velocity[b, 0] = wx
    body_angular_velocity[b, 1] = wy
    body_angular_velocity[b, 2] = wz


@njit(cache=True, inline="always")
def _drift_body(b, body_position, body_quaternion, body_velocity, body_angular_momentum,
                body_angular_velocity, body_inertia, body_isotropic, dt):
    """x += dt v; q <- free rotation over dt (NO_SQUISH, exact for isotropic bodies)."""
    half = 0.5 * dt
    for d in range(3):
        body_position[b, d] += dt * body_velocity[b, d]
    lx = body_angular_momentum[b, 0]
    ly = body_angular_momentum[b, 1]
    lz = body_angular_momentum[b, 2]
    if lx == 0.0 and ly == 0.0 and lz == 0.0:
        return
    i1 = body_inertia[b, 0]
    i2 = body_inertia[b, 1]
    i3 = body_inertia[b, 2]
    q0 = body_quaternion[b, 0]
    q1 = body_quaternion[b, 1]
    q2 = body_quaternion[b, 2]
    q3 = body_quaternion[b, 3]
    if body_isotropic[b]:
        # rotation by |omega| dt about omega: (cos x, sin(x) omega/|omega|), x = |omega| dt/2
        inv_i = 1.0 / i1
        wx = lx * inv_i
        wy = ly * inv_i
        wz = lz * inv_i
        c, sinc = _half_angle_sinc(half * half * (wx * wx + wy * wy + wz * wz))
        s = half * sinc
        q0, q1, q2, q3 = multiply(c, s * wx, s * wy, s * wz, q0, q1, q2, q3)
        q0, q1, q2, q3 = renormalise(q0, q1, q2, q3)
        body_quaternion[b, 0] = q0
        body_quaternion[b, 1] = q1
        body_quaternion[b, 2] = q2
        body_quaternion[b, 3] = q3
        return  # omega = L / I does not change with the orientation
    else:
        p0, p1, p2 = rotate_inverse(q0, q1, q2, q3, lx, ly, lz)
        q0, q1, q2, q3, p0, p1, p2 = _axis_rotation(q0, q1, q2, q3, p0, p1, p2, 2, half, i3)
        q0, q1, q2, q3, p0, p1, p2 = _axis_rotation(q0, q1, q2, q3, p0, p1, p2, 1, half, i2)
        q0, q1, q2, q3, p0, p1, p2 = _axis_rotation(q0, q1, q2, q3, p0, p1, p2, 0, dt, i1)
        q0, q1, q2, q3, p0, p1, p2 = _axis_rotation(q0, q1, q2, q3, p0, p1, p2, 1, half, i2)
        q0, q1, q2, q3, p0, p1, p2 = _axis_rotation(q0, q1, q2, q3, p0, p1, p2, 2, half, i3)
    q0, q1, q2, q3 = renormalise(q0, q1, q2, q3)
    body_quaternion[b, 0] = q0
    body_quaternion[b, 1] = q1
    body_quaternion[b, 2] = q2
    body_quaternion[b, 3] = q3
    wx, wy, wz = angular_velocity(q0, q1, q2, q3, lx, ly, lz, i1, i2, i3)
    body_angular_velocity[b, 0] = wx
    body_angular_velocity[b, 1] = wy
    body_angular_velocity[b, 2] = wz


@njit(cache=True, inline="always")
def _place_sphere(s, b, sphere_offset, body_position, body_quaternion, sphere_position,
                  sphere_build_position, displacement2):
    """x_s = X_b + R(q_b) o_s and the squared displacement since the last neighbour build."""
    ox = sphere_offset[s, 0]
    oy = sphere_offset[s, 1]
    oz = sphere_offset[s, 2]
    if ox == 0.0 and oy == 0.0 and oz == 0.0:
        rx = 0.0
        ry = 0.0
        rz = 0.0
    else:
        q = body_quaternion[b]
        rx, ry, rz = rotate(q[0], q[1], q[2], q[3], ox, oy, oz)
    x = body_position[b, 0] + rx
    y = body_position[b, 1] + ry
    z = body_position[b, 2] + rz
    sphere_position[s, 0] = x
    sphere_position[s, 1] = y
    sphere_position[s, 2] = z
    dx = x - sphere_build_position[s, 0]
    dy = y - sphere_build_position[s, 1]
    dz = z - sphere_build_position[s, 2]
    displacement2[s] = dx * dx + dy * dy + dz * dz


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def kick(clumps, h):
    """Half kick of all free, active bodies: v += h F/m, L += h T (``clumps`` a
    :class:`rutlab.dem.records.Clumps` record)."""
    q = clumps.body_quaternion
    v = clumps.body_velocity
    lm = clumps.body_angular_momentum
    w = clumps.body_angular_velocity
    f = clumps.body_force
    t = clumps.body_torque
    m = clumps.body_mass
    inertia = clumps.body_inertia
    iso = clumps.body_isotropic
    body_free = clumps.body_free
    active = clumps.body_active_list
    for k in prange(active.shape[0]):
        b = active[k]
        if body_free[b]:
            _kick_body(b, v, lm, w, f, t, m, inertia, iso, q, h)


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def kick_drift_place(clumps, placement, h, dt):
    """First half kick, drift and rotation of every free, active body, then the spheres' positions
    of every active body
    (records :class:`rutlab.dem.records.Clumps` and ``Placement``).  One pass over the clumps
    (one kernel launch) for stages 1-3 of the step.
    """
    x = clumps.body_position
    q = clumps.body_quaternion
    v = clumps.body_velocity
    lm = clumps.body_angular_momentum
    w = clumps.body_angular_velocity
    f = clumps.body_force
    t = clumps.body_torque
    m = clumps.body_mass
    inertia = clumps.body_inertia
    iso = clumps.body_isotropic
    body_free = clumps.body_free
    body_sphere_start = clumps.body_sphere_start
    off = placement.sphere_offset
    xs = placement.sphere_position
    xs0 = placement.sphere_build_position
    disp2 = placement.sphere_displacement2
    active = clumps.body_active_list
    for k in prange(active.shape[0]):
        b = active[k]                 # frozen clumps (rutlab.dem.active): at rest, spheres in place
        if body_free[b]:
            _kick_body(b, v, lm, w, f, t, m, inertia, iso, q, h)
            _drift_body(b, x, q, v, lm, w, inertia, iso, dt)
        for s in range(body_sphere_start[b], body_sphere_start[b + 1]):
            _place_sphere(s, b, off, x, q, xs, xs0, disp2)


@njit(cache=True, parallel=True)
def place_spheres(sphere_body, sphere_offset, body_position, body_quaternion, sphere_position,
                  sphere_build_position, displacement2):
    """Sphere positions from the clump poses (used when a State is created)."""
    for s in prange(sphere_body.shape[0]):
        _place_sphere(s, sphere_body[s], sphere_offset, body_position, body_quaternion,
                      sphere_position, sphere_build_position, displacement2)
