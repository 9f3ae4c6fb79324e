"""The rigid-body stage of the explicit FE step (stage 4 of :mod:`rutlab.fem.kernels`): every
rigid body (the rim) advanced one central-difference step, its tied nodes placed exactly on it.

Translation M a = F + F_applied; rotation (spatial) I w' = M + M_applied - w x I w with
I = R I0 R^T, prescribed velocity components taken from their tables and their constraint
force/moment reported; R_{n+1} = exp(dt [w_{n+1/2}]x) R_n (Rodrigues), tied node
x_{n+1} = c_{n+1} + R_{n+1} r0, v_{n+1/2} = (x_{n+1} - x_n)/dt.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rutlab.fem.tables import table_value


@njit(cache=True)
def _rodrigues(wx, wy, wz, R):
    """Rotation matrix exp([w]x) of the rotation vector w (rad) into R (3, 3)."""
    th = np.sqrt(wx * wx + wy * wy + wz * wz)
    if th < 1e-300:
        a = 1.0; bb = 0.0; cc = 0.0
    else:
        a = np.cos(th)
        bb = np.sin(th) / th
        cc = (1.0 - a) / (th * th)
    R[0, 0] = a + cc * wx * wx; R[0, 1] = cc * wx * wy - bb * wz; R[0, 2] = cc * wx * wz + bb * wy
    R[1, 0] = cc * wy * wx + bb * wz; R[1, 1] = a + cc * wy * wy; R[1, 2] = cc * wy * wz - bb * wx
    R[2, 0] = cc * wz * wx - bb * wy; R[2, 1] = cc * wz * wy + bb * wx; R[2, 2] = a + cc * wz * wz


@njit(cache=True)
def _solve3(A, r, out):
    """Solve the 3 x 3 system A out = r by Cramer's rule."""
    det = (A[0, 0] * (A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1]) - A[0, 1] * (A[1, 0] * A[2, 2] - A[1, 2] * A[2, 0])
           + A[0, 2] * (A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]))
    for k in range(3):
        M = A.copy()
        for i in range(3):
            M[i, k] = r[i]
        dk = (M[0, 0] * (M[1, 1] * M[2, 2] - M[1, 2] * M[2, 1]) - M[0, 1] * (M[1, 0] * M[2, 2] - M[1, 2] * M[2, 0])
              + M[0, 2] * (M[1, 0] * M[2, 1] - M[1, 1] * M[2, 0]))
        out[k] = dk / det


@njit(cache=True)
def rigid_body_update(body, state, node_force, x, tables, t, dt, dt_prev):
    """Advance every rigid body one central-difference step; write its tied nodes' new state.

    body : ``rutlab.fem.records.RigidBodies``: node_ptr (B+1,), node (k,), r0 (k, 3) m reference
            offsets from the body reference point (centre of mass of rim + tied nodes), mass (B,)
            kg, inertia0 (B, 3, 3) kg m^2 about that point in the reference orientation,
            dof_table (B, 6) prescribed-velocity table ids (-1 = free), load_table (B, 6) applied
            force/moment table ids (-1 = none).
    state : ``BodyState``: position (B, 3), rotation (B, 3, 3), velocity (B, 3), omega (B, 3),
           updated in place (velocity / omega are half-step values, spatial angular velocity,
           rad/s); force, moment (B, 3) = sum of the tied nodes' forces and their moment about
           the reference point at t_n (what the FE side applies to the rim, N and N m);
           constraint_force, constraint_moment (B, 3) = what the prescribed DOFs require (0 for
           free DOFs), and their impulses accumulated by F_c dtbar (the constraint force of a
           prescribed component is m (v_{n+1/2} - v_{n-1/2}) / dtbar - F, so the impulse between
           two steps telescopes to m dv - integral F dt); slot_x, slot_v the tied nodes' new
           state; energy (B, 5).
    Translation: M a = F + F_applied.  Rotation (spatial): I w' = M + M_applied - w x I w,
    I = R I0 R^T, free components solved with the prescribed ones' w' known.
    R_{n+1} = exp(dt [w_{n+1/2}]x) R_n; tied node x_{n+1} = c_{n+1} + R_{n+1} r0 exactly,
    v_{n+1/2} = (x_{n+1} - x_n)/dt.
    energy (B, 5): kinetic at t_n, constraint work (backward, forward), applied-load work
    (backward, forward), as in :func:`integrate_nodes`.
    """
    ptr = body.body_node_ptr
    nodes = body.body_node
    r0 = body.body_r0
    mass = body.body_mass
    inertia0 = body.body_inertia
    dof_table = body.body_dof_table
    load_table = body.body_load_table
    position = state.body_position
    rotation = state.body_rotation
    velocity = state.body_velocity
    omega = state.body_omega
    force_out = state.body_force
    moment_out = state.body_moment
    cforce_out = state.body_constraint_force
    cmoment_out = state.body_constraint_moment
    cimpulse = state.body_constraint_impulse
    cangular = state.body_constraint_angular_impulse
    slot_x = state.slot_x
    slot_v = state.slot_v
    energy = state.body_energy
    offset = tables.table_offset
    ttime = tables.table_time
    tvalue = tables.table_value
    dtbar = 0.5 * (dt_prev + dt)
    th = t + 0.5 * dt
    R = np.empty((3, 3))
    Rn = np.empty((3, 3))
    I = np.empty((3, 3))
    A = np.empty((3, 3))
    rhs = np.empty(3)
    wdot = np.empty(3)
    Iw = np.empty(3)
    for b in range(mass.shape[0]):
        c0 = position[b, 0]; c1 = position[b, 1]; c2 = position[b, 2]
        F0 = 0.0; F1 = 0.0; F2 = 0.0; M0 = 0.0; M1 = 0.0; M2 = 0.0
        for k in range(ptr[b], ptr[b + 1]):
            n = nodes[k]
            fx = node_force[n, 0]; fy = node_force[n, 1]; fz = node_force[n, 2]
            rx = x[n, 0] - c0; ry = x[n, 1] - c1; rz = x[n, 2] - c2
            F0 += fx; F1 += fy; F2 += fz
            M0 += ry * fz - rz * fy; M1 += rz * fx - rx * fz; M2 += rx * fy - ry * fx
        force_out[b, 0] = F0; force_out[b, 1] = F1; force_out[b, 2] = F2
        moment_out[b, 0] = M0; moment_out[b, 1] = M1; moment_out[b, 2] = M2
        app = np.zeros(6)
        for d in range(6):
            if load_table[b, d] >= 0:
                app[d] = table_value(load_table[b, d], t, offset, ttime, tvalue)
        m = mass[b]
        vold = velocity[b].copy()
        wold = omega[b].copy()
        ftot = np.array([F0 + app[0], F1 + app[1], F2 + app[2]])
        cf = np.zeros(3)
        for i in range(3):
            tid = dof_table[b, i]
            if tid >= 0:
                vn = table_value(tid, th, offset, ttime, tvalue)
                cf[i] = m * (vn - vold[i]) / dtbar - ftot[i]
                velocity[b, i] = vn
            else:
                velocity[b, i] = vold[i] + dtbar * ftot[i] / m
        # spatial inertia I = R I0 R^T
        for i in range(3):
            for j in range(3):
                R[i, j] = rotation[b, i, j]
        for i in range(3):
            for j in range(3):
                s = 0.0
                for k in range(3):
                    for l in range(3):
                        s += R[i, k] * inertia0[b, k, l] * R[j, l]
                I[i, j] = s
        for i in range(3):
            Iw[i] = I[i, 0] * wold[0] + I[i, 1] * wold[1] + I[i, 2] * wold[2]
        gyro = np.array([wold[1] * Iw[2] - wold[2] * Iw[1], wold[2] * Iw[0] - wold[0] * Iw[2],
                         wold[0] * Iw[1] - wold[1] * Iw[0]])
        mtot = np.array([M0 + app[3], M1 + app[4], M2 + app[5]])
        presc = np.zeros(3, dtype=np.bool_)
        wnew_p = np.zeros(3)
        for i in range(3):
            tid = dof_table[b, 3 + i]
            if tid >= 0:
                presc[i] = True
                wnew_p[i] = table_value(tid, th, offset, ttime, tvalue)
        for i in range(3):
            if presc[i]:
                for j in range(3):
                    A[i, j] = 1.0 if i == j else 0.0
                rhs[i] = (wnew_p[i] - wold[i]) / dtbar
            else:
                s = mtot[i] - gyro[i]
                for j in range(3):
                    if presc[j]:
                        A[i, j] = 0.0
                        s -= I[i, j] * (wnew_p[j] - wold[j]) / dtbar
                    else:
                        A[i, j] = I[i, j]
                rhs[i] = s
        _solve3(A, rhs, wdot)
        cm = np.zeros(3)
        for i in range(3):
            if presc[i]:
                cm[i] = I[i, 0] * wdot[0] + I[i, 1] * wdot[1] + I[i, 2] * wdot[2] + gyro[i] - mtot[i]
                omega[b, i] = wnew_p[i]
            else:
                omega[b, i] = wold[i] + dtbar * wdot[i]
        for i in range(3):
            cforce_out[b, i] = cf[i]
            cmoment_out[b, i] = cm[i]
            cimpulse[b, i] += cf[i] * dtbar
            cangular[b, i] += cm[i] * dtbar
        # energies at t_n
        kin = 0.0
        wbar = np.empty(3)
        for i in range(3):
            vb = vold[i] + 0.5 * dt_prev * (velocity[b, i] - vold[i]) / dtbar
            kin += 0.5 * m * vb * vb
            wbar[i] = wold[i] + 0.5 * dt_prev * (omega[b, i] - wold[i]) / dtbar
        for i in range(3):
            kin += 0.5 * wbar[i] * (I[i, 0] * wbar[0] + I[i, 1] * wbar[1] + I[i, 2] * wbar[2])
        cwb = 0.0; cwf = 0.0; awb = 0.0; awf = 0.0
        for i in range(3):
            cwb += 0.5 * (cf[i] * dt_prev * vold[i] + cm[i] * dt_prev * wold[i])
            cwf += 0.5 * (cf[i] * dt * velocity[b, i] + cm[i] * dt * omega[b, i])
            awb += 0.5 * (app[i] * dt_prev * vold[i] + app[3 + i] * dt_prev * wold[i])
            awf += 0.5 * (app[i] * dt * velocity[b, i] + app[3 + i] * dt * omega[b, i])
        energy[b, 0] = kin
        energy[b, 1] = cwb; energy[b, 2] = cwf
        energy[b, 3] = awb; energy[b, 4] = awf
        # pose update
        _rodrigues(dt * omega[b, 0], dt * omega[b, 1], dt * omega[b, 2], Rn)
        for i in range(3):
            for j in range(3):
                rotation[b, i, j] = Rn[i, 0] * R[0, j] + Rn[i, 1] * R[1, j] + Rn[i, 2] * R[2, j]
        for i in range(3):
            position[b, i] += dt * velocity[b, i]
        for k in range(ptr[b], ptr[b + 1]):
            n = nodes[k]
            for i in range(3):
                xn = position[b, i] + rotation[b, i, 0] * r0[k, 0] + rotation[b, i, 1] * r0[k, 1] + rotation[b, i, 2] * r0[k, 2]
                slot_x[k, i] = xn
                slot_v[k, i] = (xn - x[n, i]) / dt
