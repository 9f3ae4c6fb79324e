"""Decoupled, nearly incompressible Mooney-Rivlin rubber (total Lagrangian, first Piola stress).

Strain energy per unit reference volume (J/m^3)::

    W = C10 (I1bar - 3) + C01 (I2bar - 3) + K/2 (J - 1)^2
    J = det F,  C = F^T F,  I1 = tr C,  I2 = (I1^2 - tr(C^2)) / 2,
    I1bar = J^(-2/3) I1,  I2bar = J^(-4/3) I2

(the deviatoric/volumetric split of e.g. FEBio "Mooney-Rivlin", Abaqus MOONEY-RIVLIN with
D1 = 2/K; NOT LS-DYNA *MAT_027, see reference/verification.md 5.1).  Small-strain shear modulus
mu = 2 (C10 + C01), bulk modulus K.

First Piola stress P = dW/dF (Pa), using dI1/dF = 2F, dI2/dF = 2 (I1 F - F C),
dJ/dF = J F^-T::

    P = C10 J^(-2/3) (2F - 2/3 I1 F^-T) + C01 J^(-4/3) (2 (I1 F - B F) - 4/3 I2 F^-T)
        + K (J - 1) J F^-T,        B = F F^T, F C = B F.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from rutlab.core.errors import require

KIND = 2
"""Material kind id of this law in :mod:`rutlab.fem.materials`."""


@njit(cache=True, fastmath=False)
def mooney_rivlin_pk1(F, c10, c01, bulk, P):
    """First Piola stress ``P`` (3, 3) [Pa] written in place for deformation gradient ``F`` (3, 3).

    Returns the strain energy density W [J/m^3] (formula in the module docstring) and J.
    No allocation: all temporaries are scalars.
    """
    f00 = F[0, 0]; f01 = F[0, 1]; f02 = F[0, 2]
    f10 = F[1, 0]; f11 = F[1, 1]; f12 = F[1, 2]
    f20 = F[2, 0]; f21 = F[2, 1]; f22 = F[2, 2]
    # cofactor matrix cof = J F^-T
    k00 = f11 * f22 - f12 * f21
    k01 = f12 * f20 - f10 * f22
    k02 = f10 * f21 - f11 * f20
    k10 = f02 * f21 - f01 * f22
    k11 = f00 * f22 - f02 * f20
    k12 = f01 * f20 - f00 * f21
    k20 = f01 * f12 - f02 * f11
    k21 = f02 * f10 - f00 * f12
    k22 = f00 * f11 - f01 * f10
    J = f00 * k00 + f01 * k01 + f02 * k02
    # left Cauchy-Green B = F F^T (symmetric)
    b00 = f00 * f00 + f01 * f01 + f02 * f02
    b11 = f10 * f10 + f11 * f11 + f12 * f12
    b22 = f20 * f20 + f21 * f21 + f22 * f22
    b01 = f00 * f10 + f01 * f11 + f02 * f12
    b02 = f00 * f20 + f01 * f21 + f02 * f22
    b12 = f10 * f20 + f11 * f21 + f12 * f22
    I1 = b00 + b11 + b22
    trB2 = b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * (b01 * b01 + b02 * b02 + b12 * b12)
    I2 = 0.5 * (I1 * I1 - trB2)
    jm23 = J ** (-2.0 / 3.0)
    jm43 = jm23 * jm23
    inv_j = 1.0 / J
    a_f = 2.0 * c10 * jm23 + 2.0 * c01 * jm43 * I1  # coefficient of F
    a_bf = -2.0 * c01 * jm43  # coefficient of B F
    a_cof = (-(2.0 / 3.0) * c10 * jm23 * I1 - (4.0 / 3.0) * c01 * jm43 * I2) * inv_j + bulk * (J - 1.0)
    # P = a_f F + a_bf B F + a_cof cof
    P[0, 0] = a_f * f00 + a_bf * (b00 * f00 + b01 * f10 + b02 * f20) + a_cof * k00
    P[0, 1] = a_f * f01 + a_bf * (b00 * f01 + b01 * f11 + b02 * f21) + a_cof * k01
    P[0, 2] = a_f * f02 + a_bf * (b00 * f02 + b01 * f12 + b02 * f22) + a_cof * k02
    P[1, 0] = a_f * f10 + a_bf * (b01 * f00 + b11 * f10 + b12 * f20) + a_cof * k10
    P[1, 1] = a_f * f11 + a_bf * (b01 * f01 + b11 * f11 + b12 * f21) + a_cof * k11
    P[1, 2] = a_f * f12 + a_bf * (b01 * f02 + b11 * f12 + b12 * f22) + a_cof * k12
    P[2, 0] = a_f * f20 + a_bf * (b02 * f00 + b12 * f10 + b22 * f20) + a_cof * k20
    P[2, 1] = a_f * f21 + a_bf * (b02 * f01 + b12 * f11 + b22 * f21) + a_cof * k21
    P[2, 2] = a_f * f22 + a_bf * (b02 * f02 + b12 * f12 + b22 * f22) + a_cof * k22
    return c10 * (jm23 * I1 - 3.0) + c01 * (jm43 * I2 - 3.0) + 0.5 * bulk * (J - 1.0) ** 2


@dataclass(frozen=True)
class MooneyRivlin:
    """Decoupled Mooney-Rivlin rubber (module docstring).

    c10, c01 : Pa, with c10 + c01 > 0 (small-strain shear modulus 2 (c10 + c01) > 0).
    bulk : Pa, bulk modulus K > 0 (K = 2 mu (1 + nu) / (3 (1 - 2 nu))).
    density : kg/m^3 > 0.
    """

    c10: float
    c01: float
    bulk: float
    density: float

    kind = KIND

    def __post_init__(self) -> None:
        for name in ("c10", "c01", "bulk", "density"):
            v = getattr(self, name)
            require(bool(np.isfinite(v)), f"material.{name}", v, "a finite number")
        require(self.c10 + self.c01 > 0.0, "material.c10+c01", self.c10 + self.c01, "> 0 (shear modulus 2(C10+C01) > 0)")
        require(self.bulk > 0.0, "material.bulk", self.bulk, "> 0")
        require(self.density > 0.0, "material.density", self.density, "> 0")

    @property
    def shear_modulus(self) -> float:
        """Small-strain shear modulus mu = 2 (c10 + c01), Pa."""
        return 2.0 * (self.c10 + self.c01)

    @property
    def wave_modulus(self) -> float:
        """P-wave (dilatational) modulus K + 4 mu / 3, Pa: c = sqrt(wave_modulus / density)."""
        return self.bulk + 4.0 * self.shear_modulus / 3.0

    def params(self) -> np.ndarray:
        """Parameter vector read by :func:`rutlab.fem.materials.material_pk1`: (c10, c01, K)."""
        return np.array([self.c10, self.c01, self.bulk], dtype=np.float64)
