"""Isotropic St Venant-Kirchhoff material (large rotation, small strain), total Lagrangian.

W = lambda/2 (tr E)^2 + mu E:E,  E = (F^T F - I)/2 (Green-Lagrange strain),
S = lambda tr(E) I + 2 mu E (second Piola), P = F S (first Piola, Pa).
lambda = E nu / ((1 + nu)(1 - 2 nu)), mu = E / (2 (1 + nu)).
Objective (frame-indifferent): used for patch tests and small-strain verification.
"""

from __future__ import annotations

from dataclasses import dataclass

from numba import njit

from rutlab.fem.materials.isotropic import IsotropicConstants

KIND = 1


@njit(cache=True)
def svk_pk1(F, lam, mu, P):
    """First Piola stress ``P`` (3, 3) [Pa] in place for ``F`` (3, 3); returns W [J/m^3]."""
    e00 = 0.5 * (F[0, 0] * F[0, 0] + F[1, 0] * F[1, 0] + F[2, 0] * F[2, 0] - 1.0)
    e11 = 0.5 * (F[0, 1] * F[0, 1] + F[1, 1] * F[1, 1] + F[2, 1] * F[2, 1] - 1.0)
    e22 = 0.5 * (F[0, 2] * F[0, 2] + F[1, 2] * F[1, 2] + F[2, 2] * F[2, 2] - 1.0)
    e01 = 0.5 * (F[0, 0] * F[0, 1] + F[1, 0] * F[1, 1] + F[2, 0] * F[2, 1])
    e02 = 0.5 * (F[0, 0] * F[0, 2] + F[1, 0] * F[1, 2] + F[2, 0] * F[2, 2])
    e12 = 0.5 * (F[0, 1] * F[0, 2] + F[1, 1] * F[1, 2] + F[2, 1] * F[2, 2])
    tr = e00 + e11 + e22
    s00 = lam * tr + 2.0 * mu * e00
    s11 = lam * tr + 2.0 * mu * e11
    s22 = lam * tr + 2.0 * mu * e22
    s01 = 2.0 * mu * e01
    s02 = 2.0 * mu * e02
    s12 = 2.0 * mu * e12
    for i in range(3):
        fi0 = F[i, 0]; fi1 = F[i, 1]; fi2 = F[i, 2]
        P[i, 0] = fi0 * s00 + fi1 * s01 + fi2 * s02
        P[i, 1] = fi0 * s01 + fi1 * s11 + fi2 * s12
        P[i, 2] = fi0 * s02 + fi1 * s12 + fi2 * s22
    return 0.5 * lam * tr * tr + mu * (e00 * e00 + e11 * e11 + e22 * e22 + 2.0 * (e01 * e01 + e02 * e02 + e12 * e12))


@dataclass(frozen=True)
class StVenantKirchhoff(IsotropicConstants):
    """Isotropic St Venant-Kirchhoff (see :class:`IsotropicConstants` for the constants)."""

    kind = KIND
