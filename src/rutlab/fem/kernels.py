"""Numba loop kernels of the explicit FE step (outputs last, run-time parameters as arguments).

Stages of :func:`rutlab.fem.solver.step` and the kernel each one calls:

1. element forces   :func:`element_forces`   prange over element chunks -> (E, 8, 3) buffer
2. pressure         :func:`pressure_forces`  prange over faces -> (F, 4, 3) buffer
3. assemble         :func:`assemble_forces`  prange over nodes, GATHER through node->element and
                                             node->face CSR incidence (fixed order: deterministic,
                                             bit-identical for any thread count)
4. rigid bodies     :func:`rutlab.fem.rigid_bodies.rigid_body_update` serial over the tied nodes of each body
5. integrate        :func:`integrate_nodes`  prange over node blocks, central difference, BCs
6. energies         serial / fixed-block reductions (deterministic)

Element formulation (see :mod:`rutlab.fem.hex8`): total Lagrangian one-point hexahedron with the
Flanagan-Belytschko uniform gradient b0 (E, 8, 3) and exact volume V0::

    F      = (1/V0) sum_a x_a (x) b0_a                      (mean deformation gradient)
    f_a    = - P(F) b0_a                                    (internal nodal force, N)
    q_al   = sum_a gamma_al,a x_a   (3-vector per hourglass mode al = 1..4, m)
    f_a   += - k_hg sum_al gamma_al,a q_al,   E_hg = k_hg/2 sum_al |q_al|^2      (stiffness form)

The stiffness-form force is linear in x with a scalar (isotropic) operator, so it vanishes for any
linear field (rigid motion, constant strain: the patch test) and is objective: a rigid rotation
of a deformed element rotates f_hg and leaves E_hg unchanged.  It is conservative (stiffness
type, FB 1981 / LS-DYNA type 5 evaluated in total form), so no hourglass history is needed.
Elements flagged ``element_hourglass_bending`` use the bending form instead (the modes resolved
in the co-rotated natural frame with their exact elastic bending stiffness,
:mod:`rutlab.fem.hourglass`).

Bulk viscosity (LS-DYNA / Wilkins form), for volumetric strain rate d = tr(D) = tr(Fdot F^-1)::

    q = rho L (C_quad L d^2 - C_lin c d)  if d < 0,  else 0     (Pa, added as -q I to Cauchy)

with rho = rho0/J, L = J V0 / A_max (current), c = sqrt(M/rho0) / phi (M = P-wave modulus, phi the
element's step factor: the eigenvalue bound of anisotropic elements, 1 for isotropic ones;
:mod:`rutlab.fem.wave_speed`).  Element stable step: dt_e = L / (Q + sqrt(Q^2 + c^2)),
Q = C_lin c + C_quad L |d| (d < 0), else 0: the step of central differences for a mode of
frequency 2 c / L with the viscosity's damping.  For an isotropic element c is the dilatational
speed (LS-DYNA's form).  For an anisotropic one, c = L / dt_eig is the speed of the element's
highest mode: the speed of its stiffest direction (cords, E1) paired with its smallest height
(the layer's thickness) would give the linear term a damping rate C_lin sqrt(E1/rho) / L, up to
phi times the element's highest frequency, and explicit steps of the eigenvalue bound then grow
without limit (a thin cord layer whose through-thickness mode is soft:
``tests/fem/test_netting_tube.py``).  With c / phi the linear term damps the highest mode at the
fraction C_lin of critical, as for isotropic elements, and the step accounts for it.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from rutlab.fem.hex8 import max_face_area
from rutlab.fem.hourglass import polar_rotation
from rutlab.fem.materials import LINEAR_ELASTIC, material_pk1
from rutlab.fem.tables import table_value

ELEMENT_CHUNK = 32
NODE_BLOCK = 256
NODE_ENERGY_TERMS = 9
"""Per-block node energy partial sums: kinetic, then (backward, forward) half-interval work of
external force, pressure, Rayleigh damping force and prescribed-DOF reactions."""


@njit(cache=True, parallel=True)
def element_forces(x, v, geom, mat, visc, out):
    """Internal + hourglass + bulk-viscosity nodal forces of every element.

    x, v : (N, 3) node positions (m) and velocities (m/s); records (``rutlab.fem.records``):
    geom ``ElementGeometry``, mat ``ElementMaterials``, visc ``Viscosity``, out ``ElementOutputs``
    (written).
    """
    element_nodes = geom.element_nodes
    b0 = geom.element_b0
    volume = geom.element_volume
    gamma = geom.element_gamma
    hg_k = geom.element_hourglass_stiffness
    hg_bending = geom.element_hourglass_bending
    hg_frame = geom.element_hourglass_frame
    hg_modes = geom.element_hourglass_modes
    element_material = mat.element_material
    material_kind = mat.material_kind
    material_param = mat.material_param
    element_frame = mat.element_frame
    density = mat.element_density
    wave_modulus = mat.element_wave_modulus
    step_factor = mat.element_step_factor
    c_quad = visc.bulk_viscosity_quadratic
    c_lin = visc.bulk_viscosity_linear
    force = out.element_force
    energy = out.element_internal_energy
    hg_energy = out.element_hourglass_energy
    visc_power = out.element_viscous_power
    dt_out = out.element_time_step
    jac_out = out.element_jacobian
    ne = element_nodes.shape[0]
    nchunk = (ne + ELEMENT_CHUNK - 1) // ELEMENT_CHUNK
    for c in prange(nchunk):
        xe = np.empty((8, 3))
        ve = np.empty((8, 3))
        F = np.empty((3, 3))
        P = np.empty((3, 3))
        R = np.empty((3, 3))
        Q = np.empty((4, 3))
        G = np.empty((4, 3))
        lo = c * ELEMENT_CHUNK
        hi = min(ne, lo + ELEMENT_CHUNK)
        for e in range(lo, hi):
            for a in range(8):
                n = element_nodes[e, a]
                for i in range(3):
                    xe[a, i] = x[n, i]
                    ve[a, i] = v[n, i]
            inv_v0 = 1.0 / volume[e]
            # F and Fdot
            d00 = 0.0; d01 = 0.0; d02 = 0.0; d10 = 0.0; d11 = 0.0; d12 = 0.0; d20 = 0.0; d21 = 0.0; d22 = 0.0
            for i in range(3):
                for j in range(3):
                    F[i, j] = 0.0
            for a in range(8):
                bx = b0[e, a, 0] * inv_v0; by = b0[e, a, 1] * inv_v0; bz = b0[e, a, 2] * inv_v0
                for i in range(3):
                    xi = xe[a, i]
                    F[i, 0] += xi * bx; F[i, 1] += xi * by; F[i, 2] += xi * bz
                d00 += ve[a, 0] * bx; d01 += ve[a, 0] * by; d02 += ve[a, 0] * bz
                d10 += ve[a, 1] * bx; d11 += ve[a, 1] * by; d12 += ve[a, 1] * bz
                d20 += ve[a, 2] * bx; d21 += ve[a, 2] * by; d22 += ve[a, 2] * bz
            k00 = F[1, 1] * F[2, 2] - F[1, 2] * F[2, 1]
            k01 = F[1, 2] * F[2, 0] - F[1, 0] * F[2, 2]
            k02 = F[1, 0] * F[2, 1] - F[1, 1] * F[2, 0]
            k10 = F[0, 2] * F[2, 1] - F[0, 1] * F[2, 2]
            k11 = F[0, 0] * F[2, 2] - F[0, 2] * F[2, 0]
            k12 = F[0, 1] * F[2, 0] - F[0, 0] * F[2, 1]
            k20 = F[0, 1] * F[1, 2] - F[0, 2] * F[1, 1]
            k21 = F[0, 2] * F[1, 0] - F[0, 0] * F[1, 2]
            k22 = F[0, 0] * F[1, 1] - F[0, 1] * F[1, 0]
            J = F[0, 0] * k00 + F[0, 1] * k01 + F[0, 2] * k02
            jac_out[e] = J
            if not (J > 0.0):
                # inverted / NaN element: reported by the driver, forces zeroed
                for a in range(8):
                    for i in range(3):
                        force[e, a, i] = 0.0
                energy[e] = 0.0
                hg_energy[e] = 0.0
                visc_power[e] = 0.0
                dt_out[e] = 0.0
                continue
            mid = element_material[e]
            w = material_pk1(material_kind[mid], material_param[mid], element_frame[e], F, P)
            # volumetric strain rate tr(Fdot F^-1) = Fdot : cof / J
            trd = (d00 * k00 + d01 * k01 + d02 * k02 + d10 * k10 + d11 * k11 + d12 * k12
                   + d20 * k20 + d21 * k21 + d22 * k22) / J
            length = J * volume[e] / max_face_area(xe)
            rho0 = density[e]
            cw = np.sqrt(wave_modulus[e] / rho0) / step_factor[e]      # c / phi: exact for phi = 1
            q = 0.0
            qdt = 0.0
            if trd < 0.0:
                q = (rho0 / J) * length * (c_quad * length * trd * trd - c_lin * cw * trd)
                qdt = c_lin * cw - c_quad * length * trd
            dt_out[e] = length / (qdt + np.sqrt(qdt * qdt + cw * cw))
            visc_power[e] = -q * J * trd * volume[e]
            # P_total = P - q cof
            P[0, 0] -= q * k00; P[0, 1] -= q * k01; P[0, 2] -= q * k02
            P[1, 0] -= q * k10; P[1, 1] -= q * k11; P[1, 2] -= q * k12
            P[2, 0] -= q * k20; P[2, 1] -= q * k21; P[2, 2] -= q * k22
            energy[e] = w * volume[e]
            # hourglass: q_al = sum_a gamma_al,a x_a (rows of Q); generalized forces k G_al
            for al in range(4):
                for i in range(3):
                    Q[al, i] = 0.0
            for a in range(8):
                for al in range(4):
                    g = gamma[e, al, a]
                    Q[al, 0] += g * xe[a, 0]; Q[al, 1] += g * xe[a, 1]; Q[al, 2] += g * xe[a, 2]
            ehg = 0.0
            if hg_bending[e]:
                # bending form (rutlab.fem.hourglass): modes in the co-rotated natural frame R E_m,
                # E_hg = 1/2 sum K l^2, l = E_m . p, p = R^T q; G = R sum_m K l E_m, and the
                # rotation's share of the gradient, dE/dF = -R [A^-1 T]x, as a stress
                polar_rotation(F[0, 0], F[0, 1], F[0, 2], F[1, 0], F[1, 1], F[1, 2], F[2, 0], F[2, 1], F[2, 2], R)
                t0 = 0.0; t1 = 0.0; t2 = 0.0            # T = sum K l (p x E_m)
                for al in range(4):
                    p0 = R[0, 0] * Q[al, 0] + R[1, 0] * Q[al, 1] + R[2, 0] * Q[al, 2]
                    p1 = R[0, 1] * Q[al, 0] + R[1, 1] * Q[al, 1] + R[2, 1] * Q[al, 2]
                    p2 = R[0, 2] * Q[al, 0] + R[1, 2] * Q[al, 1] + R[2, 2] * Q[al, 2]
                    s0 = 0.0; s1 = 0.0; s2 = 0.0        # sum_m K l E_m (reference frame)
                    for m in range(3):
                        e0 = hg_frame[e, m, 0]; e1 = hg_frame[e, m, 1]; e2 = hg_frame[e, m, 2]
                        lm = e0 * p0 + e1 * p1 + e2 * p2
                        kl = hg_modes[e, al, m] * lm
                        ehg += 0.5 * kl * lm
                        s0 += kl * e0; s1 += kl * e1; s2 += kl * e2
                    t0 += p1 * s2 - p2 * s1; t1 += p2 * s0 - p0 * s2; t2 += p0 * s1 - p1 * s0
                    G[al, 0] = R[0, 0] * s0 + R[0, 1] * s1 + R[0, 2] * s2
                    G[al, 1] = R[1, 0] * s0 + R[1, 1] * s1 + R[1, 2] * s2
                    G[al, 2] = R[2, 0] * s0 + R[2, 1] * s1 + R[2, 2] * s2
                # U = R^T F, A = tr(U) I - U, w = A^-1 T
                u00 = R[0, 0] * F[0, 0] + R[1, 0] * F[1, 0] + R[2, 0] * F[2, 0]
                u01 = R[0, 0] * F[0, 1] + R[1, 0] * F[1, 1] + R[2, 0] * F[2, 1]
                u02 = R[0, 0] * F[0, 2] + R[1, 0] * F[1, 2] + R[2, 0] * F[2, 2]
                u11 = R[0, 1] * F[0, 1] + R[1, 1] * F[1, 1] + R[2, 1] * F[2, 1]
                u12 = R[0, 1] * F[0, 2] + R[1, 1] * F[1, 2] + R[2, 1] * F[2, 2]
                u22 = R[0, 2] * F[0, 2] + R[1, 2] * F[1, 2] + R[2, 2] * F[2, 2]
                tr = u00 + u11 + u22
                a00 = tr - u00; a11 = tr - u11; a22 = tr - u22
                a01 = -u01; a02 = -u02; a12 = -u12
                c00 = a11 * a22 - a12 * a12; c01 = a02 * a12 - a01 * a22; c02 = a01 * a12 - a02 * a11
                c11 = a00 * a22 - a02 * a02; c12 = a01 * a02 - a00 * a12; c22 = a00 * a11 - a01 * a01
                det_a = a00 * c00 + a01 * c01 + a02 * c02
                w0 = (c00 * t0 + c01 * t1 + c02 * t2) / det_a
                w1 = (c01 * t0 + c11 * t1 + c12 * t2) / det_a
                w2 = (c02 * t0 + c12 * t1 + c22 * t2) / det_a
                # P -= (1/V0) R [w]x  ([w]x = [[0, -w2, w1], [w2, 0, -w0], [-w1, w0, 0]])
                for i in range(3):
                    ri0 = R[i, 0] * inv_v0; ri1 = R[i, 1] * inv_v0; ri2 = R[i, 2] * inv_v0
                    P[i, 0] -= ri1 * w2 - ri2 * w1
                    P[i, 1] -= ri2 * w0 - ri0 * w2
                    P[i, 2] -= ri0 * w1 - ri1 * w0
                k = 1.0
            else:                                     # stiffness form: G = k Q
                k = hg_k[e]
                sq = 0.0
                for al in range(4):
                    for i in range(3):
                        G[al, i] = Q[al, i]
                        sq += Q[al, i] * Q[al, i]
                ehg = 0.5 * k * sq
            hg_energy[e] = ehg
            for a in range(8):
                bx = b0[e, a, 0]; by = b0[e, a, 1]; bz = b0[e, a, 2]
                g0 = gamma[e, 0, a]; g1 = gamma[e, 1, a]; g2 = gamma[e, 2, a]; g3 = gamma[e, 3, a]
                force[e, a, 0] = -(P[0, 0] * bx + P[0, 1] * by + P[0, 2] * bz) - k * (g0 * G[0, 0] + g1 * G[1, 0] + g2 * G[2, 0] + g3 * G[3, 0])
                force[e, a, 1] = -(P[1, 0] * bx + P[1, 1] * by + P[1, 2] * bz) - k * (g0 * G[0, 1] + g1 * G[1, 1] + g2 * G[2, 1] + g3 * G[3, 1])
                force[e, a, 2] = -(P[2, 0] * bx + P[2, 1] * by + P[2, 2] * bz) - k * (g0 * G[0, 2] + g1 * G[1, 2] + g2 * G[2, 2] + g3 * G[3, 2])


@njit(cache=True, parallel=True)
def pressure_forces(x, face_nodes, face_table, face_scale, t, tables, face_force):
    """Follower-pressure nodal forces of every quad face, consistent (exact) distribution.

    f_a = -p(t) integral N_a (x_xi x x_eta) dxi deta over the bilinear face, evaluated exactly by
    2 x 2 Gauss quadrature (the integrand is at most quadratic in each natural coordinate).
    The sum over the four nodes is -p times the face vector area (d1 x d2)/2, d1 = x2 - x0,
    d2 = x3 - x1, so the resultant over a closed surface vanishes to round-off.  Normals are the
    right-hand normals (x1 - x0) x (x3 - x0) (out of the body): positive p pushes into the body.

    x (N, 3) m; face_nodes (F, 4); face_table (F,) table id; face_scale (F,) multiplier;
    t s; tables the ``Tables`` record; face_force (F, 4, 3) N (output).
    """
    offset = tables.table_offset
    ttime = tables.table_time
    tvalue = tables.table_value
    g = 1.0 / np.sqrt(3.0)
    nf = face_nodes.shape[0]
    for f in prange(nf):
        p = face_scale[f] * table_value(face_table[f], t, offset, ttime, tvalue)
        n0 = face_nodes[f, 0]; n1 = face_nodes[f, 1]; n2 = face_nodes[f, 2]; n3 = face_nodes[f, 3]
        for a in range(4):
            for i in range(3):
                face_force[f, a, i] = 0.0
        for gp in range(4):
            s = -g if (gp == 0 or gp == 3) else g
            r = -g if gp < 2 else g
            # N_a = (1 + s_a s)(1 + r_a r)/4 with corners (-,-), (+,-), (+,+), (-,+)
            xs0 = 0.25 * ((1.0 - r) * (x[n1, 0] - x[n0, 0]) + (1.0 + r) * (x[n2, 0] - x[n3, 0]))
            xs1 = 0.25 * ((1.0 - r) * (x[n1, 1] - x[n0, 1]) + (1.0 + r) * (x[n2, 1] - x[n3, 1]))
            xs2 = 0.25 * ((1.0 - r) * (x[n1, 2] - x[n0, 2]) + (1.0 + r) * (x[n2, 2] - x[n3, 2]))
            xr0 = 0.25 * ((1.0 - s) * (x[n3, 0] - x[n0, 0]) + (1.0 + s) * (x[n2, 0] - x[n1, 0]))
            xr1 = 0.25 * ((1.0 - s) * (x[n3, 1] - x[n0, 1]) + (1.0 + s) * (x[n2, 1] - x[n1, 1]))
            xr2 = 0.25 * ((1.0 - s) * (x[n3, 2] - x[n0, 2]) + (1.0 + s) * (x[n2, 2] - x[n1, 2]))
            nx = xs1 * xr2 - xs2 * xr1
            ny = xs2 * xr0 - xs0 * xr2
            nz = xs0 * xr1 - xs1 * xr0
            w0 = 0.25 * (1.0 - s) * (1.0 - r)
            w1 = 0.25 * (1.0 + s) * (1.0 - r)
            w2 = 0.25 * (1.0 + s) * (1.0 + r)
            w3 = 0.25 * (1.0 - s) * (1.0 + r)
            face_force[f, 0, 0] -= p * w0 * nx; face_force[f, 0, 1] -= p * w0 * ny; face_force[f, 0, 2] -= p * w0 * nz
            face_force[f, 1, 0] -= p * w1 * nx; face_force[f, 1, 1] -= p * w1 * ny; face_force[f, 1, 2] -= p * w1 * nz
            face_force[f, 2, 0] -= p * w2 * nx; face_force[f, 2, 1] -= p * w2 * ny; face_force[f, 2, 2] -= p * w2 * nz
            face_force[f, 3, 0] -= p * w3 * nx; face_force[f, 3, 1] -= p * w3 * ny; face_force[f, 3, 2] -= p * w3 * nz


@njit(cache=True, parallel=True)
def assemble_forces(assembly, loads):
    """Gather the total nodal force (N) of every node in a fixed order (deterministic).

    assembly : ``rutlab.fem.records.Assembly`` (element and face forces flattened, their CSR
    node incidences sorted, node masses, half-step velocities v; writes node_force = internal +
    hourglass + viscosity + pressure + external + damping, and node_pressure_force);
    loads : ``Loads`` (external (N, 3) unless has_external is False; Rayleigh damping force
    -alpha m v with alpha = mass_damping 1/s).
    """
    element_force = assembly.element_force
    eptr = assembly.node_elem_ptr
    eent = assembly.node_elem_entry
    face_force = assembly.face_force
    fptr = assembly.node_face_ptr
    fent = assembly.node_face_entry
    mass = assembly.node_mass
    v = assembly.v
    node_force = assembly.node_force
    node_pressure_force = assembly.node_pressure_force
    external = loads.external
    has_external = loads.has_external
    mass_damping = loads.mass_damping
    nn = mass.shape[0]
    for n in prange(nn):
        f0 = 0.0; f1 = 0.0; f2 = 0.0
        for k in range(eptr[n], eptr[n + 1]):
            s = eent[k]
            f0 += element_force[s, 0]; f1 += element_force[s, 1]; f2 += element_force[s, 2]
        p0 = 0.0; p1 = 0.0; p2 = 0.0
        for k in range(fptr[n], fptr[n + 1]):
            s = fent[k]
            p0 += face_force[s, 0]; p1 += face_force[s, 1]; p2 += face_force[s, 2]
        node_pressure_force[n, 0] = p0; node_pressure_force[n, 1] = p1; node_pressure_force[n, 2] = p2
        f0 += p0; f1 += p1; f2 += p2
        if has_external:
            f0 += external[n, 0]; f1 += external[n, 1]; f2 += external[n, 2]
        am = mass_damping * mass[n]
        node_force[n, 0] = f0 - am * v[n, 0]
        node_force[n, 1] = f1 - am * v[n, 1]
        node_force[n, 2] = f2 - am * v[n, 2]


@njit(cache=True, parallel=True)
def integrate_nodes(nodes, loads, tables, t, dt, dt_prev):
    """Central-difference update of every node (in place) and node energy partial sums
    (records ``NodeUpdate``, ``Loads``, ``Tables`` of ``rutlab.fem.records``).

        v_{n+1/2} = v_{n-1/2} + dtbar f_n / m,  dtbar = (dt_prev + dt)/2
        x_{n+1}   = x_n + dt v_{n+1/2}

    A prescribed component (node_dof_table >= 0) takes v_{n+1/2} = table(t + dt/2) and its
    reaction m (v_{n+1/2} - v_{n-1/2})/dtbar - f_n is written to node_reaction (0 elsewhere).
    Nodes tied to a rigid body (node_slot >= 0) take slot_x / slot_v computed by the body stage.
    Work of a force over [t_{n-1}, t_n] is trapezoidal; this step adds the half-interval pieces
    f_n . (x_n - x_{n-1})/2 ("backward") and f_n . (x_{n+1} - x_n)/2 ("forward") per block of
    NODE_BLOCK nodes into block_sums (nblock, NODE_ENERGY_TERMS), with the kinetic energy at t_n
    from v_n = v_{n-1/2} + dt_prev/2 a_n (tied nodes excluded: the body carries their energy).
    """
    x = nodes.x
    v = nodes.v
    mass = nodes.node_mass
    node_force = nodes.node_force
    node_pressure_force = nodes.node_pressure_force
    node_dof_table = nodes.node_dof_table
    node_slot = nodes.node_slot
    slot_x = nodes.slot_x
    slot_v = nodes.slot_v
    node_reaction = nodes.node_reaction
    block_sums = nodes.node_block_sums
    external = loads.external
    has_external = loads.has_external
    mass_damping = loads.mass_damping
    offset = tables.table_offset
    ttime = tables.table_time
    tvalue = tables.table_value
    nn = mass.shape[0]
    nblock = (nn + NODE_BLOCK - 1) // NODE_BLOCK
    dtbar = 0.5 * (dt_prev + dt)
    th = t + 0.5 * dt
    for b in prange(nblock):
        kin = 0.0
        eb = 0.0; ef = 0.0; pb = 0.0; pf = 0.0; db = 0.0; df = 0.0; rb = 0.0; rf = 0.0
        for n in range(b * NODE_BLOCK, min(nn, (b + 1) * NODE_BLOCK)):
            m = mass[n]
            slot = node_slot[n]
            for i in range(3):
                vo = v[n, i]
                f = node_force[n, i]
                if slot >= 0:
                    vn = slot_v[slot, i]
                    dxf = slot_x[slot, i] - x[n, i]
                    x[n, i] = slot_x[slot, i]
                    node_reaction[n, i] = 0.0
                else:
                    tid = node_dof_table[n, i]
                    if tid >= 0:
                        vn = table_value(tid, th, offset, ttime, tvalue)
                        r = m * (vn - vo) / dtbar - f
                        node_reaction[n, i] = r
                    else:
                        vn = vo + dtbar * f / m
                        r = 0.0
                        node_reaction[n, i] = 0.0
                    dxf = dt * vn
                    x[n, i] += dxf
                    vbar = vo + 0.5 * dt_prev * (vn - vo) / dtbar
                    kin += 0.5 * m * vbar * vbar
                    rb += 0.5 * r * dt_prev * vo
                    rf += 0.5 * r * dxf
                dxb = dt_prev * vo
                v[n, i] = vn
                pp = node_pressure_force[n, i]
                pb += 0.5 * pp * dxb
                pf += 0.5 * pp * dxf
                if has_external:
                    fe = external[n, i]
                    eb += 0.5 * fe * dxb
                    ef += 0.5 * fe * dxf
                fd = -mass_damping * m * vo
                db += 0.5 * fd * dxb
                df += 0.5 * fd * dxf
        block_sums[b, 0] = kin
        block_sums[b, 1] = eb; block_sums[b, 2] = ef
        block_sums[b, 3] = pb; block_sums[b, 4] = pf
        block_sums[b, 5] = db; block_sums[b, 6] = df
        block_sums[b, 7] = rb; block_sums[b, 8] = rf


@njit(cache=True)
def reduce_elements(energy, hg_energy, visc_power, dt_e, jac, rigid):
    """Serial (deterministic) sums and minima over elements; the stable-step minimum leaves out
    the elements that move rigidly (``rigid`` (E,) bool: all nodes held by one rigid body).

    Returns (internal energy J, hourglass energy J, viscous power W, min dt s, argmin dt,
    min J, argmin J)."""
    u = 0.0; h = 0.0; pw = 0.0
    dmin = np.inf; idt = -1
    jmin = np.inf; ij = -1
    for e in range(energy.shape[0]):
        u += energy[e]; h += hg_energy[e]; pw += visc_power[e]
        if dt_e[e] < dmin and not rigid[e]:
            dmin = dt_e[e]; idt = e
        if not (jac[e] >= jmin):
            jmin = jac[e]; ij = e
    return u, h, pw, dmin, idt, jmin, ij


@njit(cache=True, parallel=True)
def element_stress(x, geom, mat, sigma, deformation_gradient):
    """Cauchy stress sigma = P F^T / J (E, 3, 3) Pa and F (E, 3, 3) of every element (no
    viscosity, not in the time step).  For the small-strain linear law (kind 0) sigma = P, the
    linear-theory stress."""
    element_nodes = geom.element_nodes
    b0 = geom.element_b0
    volume = geom.element_volume
    element_material = mat.element_material
    material_kind = mat.material_kind
    material_param = mat.material_param
    element_frame = mat.element_frame
    ne = element_nodes.shape[0]
    for e in prange(ne):
        F = np.zeros((3, 3))
        P = np.empty((3, 3))
        for a in range(8):
            n = element_nodes[e, a]
            for i in range(3):
                for j in range(3):
                    F[i, j] += x[n, i] * b0[e, a, j] / volume[e]
        mid = element_material[e]
        material_pk1(material_kind[mid], material_param[mid], element_frame[e], F, P)
        J = np.linalg.det(F)
        linear = material_kind[mid] == LINEAR_ELASTIC
        for i in range(3):
            for j in range(3):
                s = 0.0
                for k in range(3):
                    s += P[i, k] * F[j, k]
                sigma[e, i, j] = P[i, j] if linear else s / J
                deformation_gradient[e, i, j] = F[i, j]
