"""Orthotropic elastic cord-rubber layer: St Venant-Kirchhoff form in a material fibre frame.

Fibre frame: three orthonormal reference-configuration directions a1 (cord), a2 (in-plane,
normal to the cords), a3 (through the thickness), stored per element as the ROWS of a (3, 3)
array A (A[k] = a_k).  Because the frame lives in the reference configuration and the strain is
the Green-Lagrange strain E = (F^T F - I)/2, the law is objective for any rigid rotation (total
Lagrangian): the fibres are convected with the material (the current fibre is F a1).

    E'_kl = a_k . E a_l                         (strain in the fibre frame)
    e'    = (E'11, E'22, E'33, 2E'23, 2E'13, 2E'12)    (Voigt, engineering shear)
    s'    = D e',  D = S^-1                     (6 x 6 stiffness, Pa)
    S     = sum_kl s'_kl a_k (x) a_l,  P = F S,  W = e'.D e' / 2

Compliance (reference/verification.md 5.6, standard orthotropic engineering constants)::

    S = [[ 1/E1,    -nu21/E2, -nu31/E3, 0, 0, 0],
         [-nu12/E1,  1/E2,    -nu32/E3, 0, 0, 0],
         [-nu13/E1, -nu23/E2,  1/E3,    0, 0, 0],
         [0, 0, 0, 1/G23, 0, 0], [0, 0, 0, 0, 1/G13, 0], [0, 0, 0, 0, 0, 1/G12]]

with nu21/E2 = nu12/E1, nu31/E3 = nu13/E1, nu32/E3 = nu23/E2 (symmetry).  Input is validated:
all moduli > 0 and S positive definite (equivalently |nu12| < sqrt(E1/E2), ... and
1 - nu12 nu21 - nu23 nu32 - nu13 nu31 - 2 nu21 nu32 nu13 > 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from rutlab.core.errors import InputError, require

KIND = 3



@njit(cache=True, inline="always")
def _sym_form(a0, a1, a2, b0, b1, b2, g00, g11, g22, g01, g02, g12):
    """a . G b for the symmetric G given by its six components."""
    return (a0 * (g00 * b0 + g01 * b1 + g02 * b2)
            + a1 * (g01 * b0 + g11 * b1 + g12 * b2)
            + a2 * (g02 * b0 + g12 * b1 + g22 * b2))


@njit(cache=True)
def orthotropic_pk1(F, D, A, P):
    """First Piola stress ``P`` (3, 3) [Pa] in place.

    F : (3, 3) deformation gradient.  D : (36,) row-major 6 x 6 stiffness in the fibre frame, Pa.
    A : (3, 3) fibre frame, rows a1, a2, a3 (reference configuration).  Returns W [J/m^3].
    No allocation (scalars only).
    """
    g00 = 0.5 * (F[0, 0] * F[0, 0] + F[1, 0] * F[1, 0] + F[2, 0] * F[2, 0] - 1.0)
    g11 = 0.5 * (F[0, 1] * F[0, 1] + F[1, 1] * F[1, 1] + F[2, 1] * F[2, 1] - 1.0)
    g22 = 0.5 * (F[0, 2] * F[0, 2] + F[1, 2] * F[1, 2] + F[2, 2] * F[2, 2] - 1.0)
    g01 = 0.5 * (F[0, 0] * F[0, 1] + F[1, 0] * F[1, 1] + F[2, 0] * F[2, 1])
    g02 = 0.5 * (F[0, 0] * F[0, 2] + F[1, 0] * F[1, 2] + F[2, 0] * F[2, 2])
    g12 = 0.5 * (F[0, 1] * F[0, 2] + F[1, 1] * F[1, 2] + F[2, 1] * F[2, 2])
    a00 = A[0, 0]; a01 = A[0, 1]; a02 = A[0, 2]
    a10 = A[1, 0]; a11 = A[1, 1]; a12 = A[1, 2]
    a20 = A[2, 0]; a21 = A[2, 1]; a22 = A[2, 2]
    # strain in the fibre frame, Voigt with engineering shear
    v0 = _sym_form(a00, a01, a02, a00, a01, a02, g00, g11, g22, g01, g02, g12)
    v1 = _sym_form(a10, a11, a12, a10, a11, a12, g00, g11, g22, g01, g02, g12)
    v2 = _sym_form(a20, a21, a22, a20, a21, a22, g00, g11, g22, g01, g02, g12)
    v3 = 2.0 * _sym_form(a10, a11, a12, a20, a21, a22, g00, g11, g22, g01, g02, g12)
    v4 = 2.0 * _sym_form(a00, a01, a02, a20, a21, a22, g00, g11, g22, g01, g02, g12)
    v5 = 2.0 * _sym_form(a00, a01, a02, a10, a11, a12, g00, g11, g22, g01, g02, g12)
    s0 = D[0] * v0 + D[1] * v1 + D[2] * v2 + D[3] * v3 + D[4] * v4 + D[5] * v5
    s1 = D[6] * v0 + D[7] * v1 + D[8] * v2 + D[9] * v3 + D[10] * v4 + D[11] * v5
    s2 = D[12] * v0 + D[13] * v1 + D[14] * v2 + D[15] * v3 + D[16] * v4 + D[17] * v5
    s3 = D[18] * v0 + D[19] * v1 + D[20] * v2 + D[21] * v3 + D[22] * v4 + D[23] * v5
    s4 = D[24] * v0 + D[25] * v1 + D[26] * v2 + D[27] * v3 + D[28] * v4 + D[29] * v5
    s5 = D[30] * v0 + D[31] * v1 + D[32] * v2 + D[33] * v3 + D[34] * v4 + D[35] * v5
    w = 0.5 * (s0 * v0 + s1 * v1 + s2 * v2 + s3 * v3 + s4 * v4 + s5 * v5)
    # S = A^T S' A with S' = [[s0, s5, s4], [s5, s1, s3], [s4, s3, s2]]
    # S_ij = sum_kl A_ki S'_kl A_lj
    t00 = s0 * a00 + s5 * a10 + s4 * a20  # (S' A)_0j
    t01 = s0 * a01 + s5 * a11 + s4 * a21
    t02 = s0 * a02 + s5 * a12 + s4 * a22
    t10 = s5 * a00 + s1 * a10 + s3 * a20
    t11 = s5 * a01 + s1 * a11 + s3 * a21
    t12 = s5 * a02 + s1 * a12 + s3 * a22
    t20 = s4 * a00 + s3 * a10 + s2 * a20
    t21 = s4 * a01 + s3 * a11 + s2 * a21
    t22 = s4 * a02 + s3 * a12 + s2 * a22
    S00 = a00 * t00 + a10 * t10 + a20 * t20
    S11 = a01 * t01 + a11 * t11 + a21 * t21
    S22 = a02 * t02 + a12 * t12 + a22 * t22
    S01 = a00 * t01 + a10 * t11 + a20 * t21
    S02 = a00 * t02 + a10 * t12 + a20 * t22
    S12 = a01 * t02 + a11 * t12 + a21 * t22
    for i in range(3):
        fi0 = F[i, 0]; fi1 = F[i, 1]; fi2 = F[i, 2]
        P[i, 0] = fi0 * S00 + fi1 * S01 + fi2 * S02
        P[i, 1] = fi0 * S01 + fi1 * S11 + fi2 * S12
        P[i, 2] = fi0 * S02 + fi1 * S12 + fi2 * S22
    return w


@dataclass(frozen=True)
class Orthotropic:
    """Orthotropic elastic layer, nine engineering constants in the fibre frame (Pa, -), and
    density (kg/m^3).  Axis 1 = cord direction, 2 = in-plane across the cords, 3 = thickness.
    ``nu_ij`` is the contraction along j for a stress along i (nu_ij / E_i = nu_ji / E_j)."""

    e1: float
    e2: float
    e3: float
    g12: float
    g13: float
    g23: float
    nu12: float
    nu13: float
    nu23: float
    density: float

    kind = KIND

    def __post_init__(self) -> None:
        for name in ("e1", "e2", "e3", "g12", "g13", "g23", "density"):
            v = getattr(self, name)
            require(bool(np.isfinite(v)) and v > 0.0, f"material.{name}", v, "> 0")
        for name, ei, ej in (("nu12", self.e1, self.e2), ("nu13", self.e1, self.e3), ("nu23", self.e2, self.e3)):
            v = getattr(self, name)
            bound = float(np.sqrt(ei / ej))
            require(bool(np.isfinite(v)) and abs(v) < bound, f"material.{name}", v,
                    f"|{name}| < sqrt(E{name[2]}/E{name[3]}) = {bound:.6g} (positive-definite compliance)")
        eig = np.linalg.eigvalsh(self.compliance())
        if not eig.min() > 1e-12 * eig.max():
            raise InputError("material.nu12,nu13,nu23", (self.nu12, self.nu13, self.nu23),
                             "Poisson ratios that make the orthotropic compliance positive definite "
                             "(1 - nu12 nu21 - nu23 nu32 - nu13 nu31 - 2 nu21 nu32 nu13 > 0)")

    def compliance(self) -> np.ndarray:
        """6 x 6 compliance in the fibre frame (Voigt 11, 22, 33, 23, 13, 12; engineering shear), 1/Pa."""
        s = np.zeros((6, 6))
        s[0, 0] = 1.0 / self.e1
        s[1, 1] = 1.0 / self.e2
        s[2, 2] = 1.0 / self.e3
        s[0, 1] = s[1, 0] = -self.nu12 / self.e1
        s[0, 2] = s[2, 0] = -self.nu13 / self.e1
        s[1, 2] = s[2, 1] = -self.nu23 / self.e2
        s[3, 3] = 1.0 / self.g23
        s[4, 4] = 1.0 / self.g13
        s[5, 5] = 1.0 / self.g12
        return s

    def stiffness(self) -> np.ndarray:
        """6 x 6 stiffness D = S^-1, Pa."""
        d = np.linalg.inv(self.compliance())
        return 0.5 * (d + d.T)

    @property
    def shear_modulus(self) -> float:
        """Largest shear modulus, Pa (scales the hourglass stiffness)."""
        return max(self.g12, self.g13, self.g23)

    @property
    def wave_modulus(self) -> float:
        """Upper bound of the P-wave modulus over all directions: largest eigenvalue of D, Pa."""
        return float(np.linalg.eigvalsh(self.stiffness()).max())

    def tensor(self) -> np.ndarray:
        """The stiffness as the fourth-order tensor C_ijkl (3, 3, 3, 3) in the fibre frame, Pa."""
        voigt = np.array([[0, 5, 4], [5, 1, 3], [4, 3, 2]])
        d = self.stiffness()
        return d[voigt[:, :, None, None], voigt[None, None, :, :]]

    def params(self) -> np.ndarray:
        return self.stiffness().ravel().copy()


def fibre_frames(tangent: np.ndarray, normal: np.ndarray, angle: float | np.ndarray) -> np.ndarray:
    """Per-element fibre frames (element_count, 3, 3), rows (a1, a2, a3).

    tangent : (n, 3) reference direction from which the cord angle is measured (for a tire the
        circumferential direction); normal : (n, 3) layer normal (through the thickness);
    angle : rad, scalar or (n,), rotation of the cord about the normal from ``tangent``
        (belts +/-angle, radial carcass pi/2 when ``tangent`` is circumferential).
    a3 = normal, a1 = cos(angle) t + sin(angle) (n x t), a2 = a3 x a1 (t is first made
    orthogonal to n).
    """
    t = np.asarray(tangent, dtype=np.float64).reshape(-1, 3)
    n = np.asarray(normal, dtype=np.float64).reshape(-1, 3)
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    t = t - np.sum(t * n, axis=1, keepdims=True) * n
    tn = np.linalg.norm(t, axis=1, keepdims=True)
    if np.any(tn < 1e-12):
        bad = int(np.argmin(tn[:, 0]))
        raise InputError("fibre_frames.tangent", f"element {bad}", "a tangent not parallel to the normal")
    t = t / tn
    ang = np.broadcast_to(np.asarray(angle, dtype=np.float64), (t.shape[0],))[:, None]
    s = np.cross(n, t)
    a1 = np.cos(ang) * t + np.sin(ang) * s
    a2 = np.cross(n, a1)
    return np.ascontiguousarray(np.stack([a1, a2, n], axis=1))
