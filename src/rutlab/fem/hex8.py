"""Reference geometry of the 8-node hexahedron (trilinear), node ordering of :mod:`rutlab.fem.mesh`.

One-point, total-Lagrangian element with the Flanagan-Belytschko (1981, IJNME 17:679) uniform
gradient::

    b_iI = integral over V0 of dN_I/dX_i dV  (= dV/dX_iI, exact volume derivative)
    V0   = (1/3) sum_iI b_iI X_iI              (exact volume of the trilinear hex)

b is integrated exactly by 2 x 2 x 2 Gauss quadrature (the integrand cof(J) dN/dxi is of degree
<= 2 in each natural coordinate).  With it the mean deformation gradient
F = (1/V0) sum_I x_I (x) b_I is exact for every linear displacement field on any distorted
element and sum_elements b_I = 0 at an interior node, which is what makes the distorted-mesh
patch test pass (LS-DYNA hourglass types 3/5 "exact volume integration"; the centroid gradient of
plain one-point integration does not have this property).

Hourglass base vectors h_alpha (verification.md 5.3) and FB gamma vectors::

    gamma_alpha = (1/8) [h_alpha - (h_alpha . X_j) b_j / V0],   alpha = 1..4

satisfy gamma_alpha . X_j = 0 and gamma_alpha . 1 = 0, so hourglass "displacements"
q_alpha = gamma_alpha . x vanish for every linear field (rigid motion, constant strain).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from rutlab.core.quad import diagonal_cross

NODE_XI = np.array([-1.0, 1.0, 1.0, -1.0, -1.0, 1.0, 1.0, -1.0])
NODE_ETA = np.array([-1.0, -1.0, 1.0, 1.0, -1.0, -1.0, 1.0, 1.0])
NODE_ZETA = np.array([-1.0, -1.0, -1.0, -1.0, 1.0, 1.0, 1.0, 1.0])
NODE_NATURAL = np.ascontiguousarray(np.stack([NODE_XI, NODE_ETA, NODE_ZETA], axis=1))
"""(8, 3) natural coordinates of the nodes."""

HOURGLASS_BASE = np.array(
    [
        [1, 1, -1, -1, -1, -1, 1, 1],  # h1 = eta zeta
        [1, -1, -1, 1, -1, 1, 1, -1],  # h2 = zeta xi
        [1, -1, 1, -1, 1, -1, 1, -1],  # h3 = xi eta
        [-1, 1, -1, 1, 1, -1, 1, -1],  # h4 = xi eta zeta
    ],
    dtype=np.float64,
)
"""(4, 8) Flanagan-Belytschko hourglass base vectors."""

@njit(cache=True)
def _shape_derivatives(xi, eta, zeta, nat, dn):
    """dN_I/d(xi, eta, zeta) at a point into dn (8, 3)."""
    for a in range(8):
        xa = nat[a, 0]; ea = nat[a, 1]; za = nat[a, 2]
        dn[a, 0] = 0.125 * xa * (1.0 + ea * eta) * (1.0 + za * zeta)
        dn[a, 1] = 0.125 * ea * (1.0 + xa * xi) * (1.0 + za * zeta)
        dn[a, 2] = 0.125 * za * (1.0 + xa * xi) * (1.0 + ea * eta)


@njit(cache=True, parallel=True)
def reference_geometry(node_position, element_nodes, nat, hg_base, b0, volume, node_volume,
                       corner_jacobian, gauss_jacobian, gamma, char_length):
    """Per-element reference quantities (outputs last, all written in place).

    node_position (n, 3) m; element_nodes (E, 8).
    b0 (E, 8, 3) m^2 uniform gradient; volume (E,) m^3 exact volume;
    node_volume (E, 8) m^3 = integral of N_I dV (row-sum lumped mass / density);
    corner_jacobian (E, 8) m^3 = det(dx/dxi) at each corner node (sign = orientation);
    gauss_jacobian (E, 8) m^3 = det(dx/dxi) at the 2 x 2 x 2 Gauss points;
    gamma (E, 4, 8) FB gamma vectors; char_length (E,) m = V / (largest face area).
    """
    g = 1.0 / np.sqrt(3.0)
    ne = element_nodes.shape[0]
    for e in prange(ne):
        X = np.empty((8, 3))
        for a in range(8):
            for i in range(3):
                X[a, i] = node_position[element_nodes[e, a], i]
        dn = np.empty((8, 3))
        for a in range(8):
            for i in range(3):
                b0[e, a, i] = 0.0
            node_volume[e, a] = 0.0
        vol = 0.0
        for gp in range(8):
            xi = g * nat[gp, 0]; eta = g * nat[gp, 1]; zeta = g * nat[gp, 2]
            _shape_derivatives(xi, eta, zeta, nat, dn)
            # J_ij = sum_a X_ai dN_a/dxi_j
            J = np.zeros((3, 3))
            for a in range(8):
                for i in range(3):
                    for j in range(3):
                        J[i, j] += X[a, i] * dn[a, j]
            # cofactor of J: cof_ij = dJ/dJ_ij, detJ = sum_j J_0j cof_0j
            c00 = J[1, 1] * J[2, 2] - J[1, 2] * J[2, 1]
            c01 = J[1, 2] * J[2, 0] - J[1, 0] * J[2, 2]
            c02 = J[1, 0] * J[2, 1] - J[1, 1] * J[2, 0]
            c10 = J[0, 2] * J[2, 1] - J[0, 1] * J[2, 2]
            c11 = J[0, 0] * J[2, 2] - J[0, 2] * J[2, 0]
            c12 = J[0, 1] * J[2, 0] - J[0, 0] * J[2, 1]
            c20 = J[0, 1] * J[1, 2] - J[0, 2] * J[1, 1]
            c21 = J[0, 2] * J[1, 0] - J[0, 0] * J[1, 2]
            c22 = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
            det = J[0, 0] * c00 + J[0, 1] * c01 + J[0, 2] * c02
            gauss_jacobian[e, gp] = det
            vol += det
            for a in range(8):
                # dN/dX_i * det = sum_j cof_ij dN/dxi_j  (J^-T = cof / det)
                b0[e, a, 0] += c00 * dn[a, 0] + c01 * dn[a, 1] + c02 * dn[a, 2]
                b0[e, a, 1] += c10 * dn[a, 0] + c11 * dn[a, 1] + c12 * dn[a, 2]
                b0[e, a, 2] += c20 * dn[a, 0] + c21 * dn[a, 1] + c22 * dn[a, 2]
                na = 0.125 * (1.0 + nat[a, 0] * xi) * (1.0 + nat[a, 1] * eta) * (1.0 + nat[a, 2] * zeta)
                node_volume[e, a] += na * det
        volume[e] = vol
        # corner Jacobians: at corner a the natural axes run to the neighbours along xi, eta, zeta
        for a in range(8):
            _shape_derivatives(nat[a, 0], nat[a, 1], nat[a, 2], nat, dn)
            J = np.zeros((3, 3))
            for b in range(8):
                for i in range(3):
                    for j in range(3):
                        J[i, j] += X[b, i] * dn[b, j]
            corner_jacobian[e, a] = (J[0, 0] * (J[1, 1] * J[2, 2] - J[1, 2] * J[2, 1])
                                     - J[0, 1] * (J[1, 0] * J[2, 2] - J[1, 2] * J[2, 0])
                                     + J[0, 2] * (J[1, 0] * J[2, 1] - J[1, 1] * J[2, 0]))
        for al in range(4):
            hx0 = 0.0; hx1 = 0.0; hx2 = 0.0
            for a in range(8):
                hx0 += hg_base[al, a] * X[a, 0]
                hx1 += hg_base[al, a] * X[a, 1]
                hx2 += hg_base[al, a] * X[a, 2]
            for a in range(8):
                gamma[e, al, a] = 0.125 * (hg_base[al, a]
                                           - (hx0 * b0[e, a, 0] + hx1 * b0[e, a, 1] + hx2 * b0[e, a, 2]) / vol)
        char_length[e] = vol / max_face_area(X)


@njit(cache=True, inline="always")
def _face_area(x, n0, n1, n2, n3):
    """Magnitude of the vector area (d1 x d2)/2 of quad (n0..n3) of the (8, 3) coordinates x."""
    cx, cy, cz = diagonal_cross(x, n0, n1, n2, n3)
    return 0.5 * np.sqrt(cx * cx + cy * cy + cz * cz)


@njit(cache=True)
def max_face_area(x):
    """Largest of the six face areas of the (8, 3) coordinates x (m^2)."""
    a = _face_area(x, 0, 3, 2, 1)
    a = max(a, _face_area(x, 4, 5, 6, 7))
    a = max(a, _face_area(x, 0, 1, 5, 4))
    a = max(a, _face_area(x, 2, 3, 7, 6))
    a = max(a, _face_area(x, 0, 4, 7, 3))
    a = max(a, _face_area(x, 1, 2, 6, 5))
    return a


def compute_reference_geometry(node_position: np.ndarray, element_nodes: np.ndarray) -> dict[str, np.ndarray]:
    """Wrapper of :func:`reference_geometry`; returns a dict of the output arrays."""
    ne = element_nodes.shape[0]
    out = dict(
        b0=np.empty((ne, 8, 3)), volume=np.empty(ne), node_volume=np.empty((ne, 8)),
        corner_jacobian=np.empty((ne, 8)), gauss_jacobian=np.empty((ne, 8)), gamma=np.empty((ne, 4, 8)), char_length=np.empty(ne),
    )
    reference_geometry(np.ascontiguousarray(node_position, dtype=np.float64),
                       np.ascontiguousarray(element_nodes, dtype=np.int64), NODE_NATURAL, HOURGLASS_BASE,
                       out["b0"], out["volume"], out["node_volume"], out["corner_jacobian"], out["gauss_jacobian"], out["gamma"],
                       out["char_length"])
    return out
