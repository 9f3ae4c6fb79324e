"""Isotropic small-strain linear elasticity (NOT objective: small rotations only).

eps = (F + F^T)/2 - I,  sigma = lambda tr(eps) I + 2 mu eps,  W = sigma:eps / 2.
Since W depends on F only through eps, P = dW/dF = sigma (symmetric).  Used for the
MacNeal-Harder patch test and the small-strain Lame check, where it is the exact linear theory.
For anything that rotates use :class:`rutlab.fem.materials.svk.StVenantKirchhoff`.
"""

from __future__ import annotations

from dataclasses import dataclass

from numba import njit

from rutlab.fem.materials.isotropic import IsotropicConstants

KIND = 0


@njit(cache=True)
def linear_elastic_pk1(F, lam, mu, P):
    """``P`` (3, 3) = sigma(eps(F)) [Pa] in place; returns W [J/m^3]."""
    e00 = F[0, 0] - 1.0
    e11 = F[1, 1] - 1.0
    e22 = F[2, 2] - 1.0
    e01 = 0.5 * (F[0, 1] + F[1, 0])
    e02 = 0.5 * (F[0, 2] + F[2, 0])
    e12 = 0.5 * (F[1, 2] + F[2, 1])
    tr = e00 + e11 + e22
    P[0, 0] = lam * tr + 2.0 * mu * e00
    P[1, 1] = lam * tr + 2.0 * mu * e11
    P[2, 2] = lam * tr + 2.0 * mu * e22
    P[0, 1] = P[1, 0] = 2.0 * mu * e01
    P[0, 2] = P[2, 0] = 2.0 * mu * e02
    P[1, 2] = P[2, 1] = 2.0 * mu * e12
    return 0.5 * lam * tr * tr + mu * (e00 * e00 + e11 * e11 + e22 * e22 + 2.0 * (e01 * e01 + e02 * e02 + e12 * e12))


@dataclass(frozen=True)
class LinearElastic(IsotropicConstants):
    """Small-strain isotropic elasticity (see :class:`IsotropicConstants` for the constants)."""

    kind = KIND
