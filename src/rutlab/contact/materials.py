"""Contact materials and the pair-property table.

A :class:`Material` is the elastic and frictional description of one particle type or wall.
Pair properties (E*, G*, damping factor b, friction mu, rolling friction mu_r) are combined
once per material pair when the model is built (``PairTable``), never per contact per step.

Mixing of pair coefficients not given explicitly: friction, rolling friction and restitution
of a pair default to the geometric mean of the two materials' values (the LAMMPS ``pair
granular`` mixing rule); ``PairTable.build(..., overrides=...)`` sets any pair explicitly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from rutlab.contact.effective import effective_shear, effective_young, shear_modulus
from rutlab.contact.restitution import damping_factor
from rutlab.core.errors import InputError, require


@dataclass(frozen=True)
class Material:
    """Contact material (SI units).

    young : Young's modulus E, Pa (> 0; ``math.inf`` for a rigid wall)
    poisson : Poisson ratio nu, in (-1, 0.5)
    density : kg/m^3 (> 0; ignored for walls)
    friction : Coulomb friction coefficient mu >= 0
    restitution : coefficient of restitution e in (0, 1]
    rolling_friction : EPSD2 rolling-resistance coefficient mu_r >= 0 (0 = off)
    """

    name: str
    young: float
    poisson: float
    density: float = 2600.0
    friction: float = 0.5
    restitution: float = 0.5
    rolling_friction: float = 0.0

    def __post_init__(self) -> None:
        f = f"material[{self.name!r}]"
        for key in ("young", "poisson", "density", "friction", "restitution", "rolling_friction"):
            val = getattr(self, key)
            if isinstance(val, bool) or not isinstance(val, (int, float, np.floating, np.integer)):
                raise InputError(f"{f}.{key}", val, "a real number")
        require(self.young > 0 and not math.isnan(self.young), f"{f}.young", self.young,
                "E > 0 Pa (inf for a rigid wall)")
        require(-1.0 < self.poisson < 0.5, f"{f}.poisson", self.poisson, "-1 < nu < 0.5")
        require(self.density > 0 and math.isfinite(self.density), f"{f}.density", self.density,
                "density > 0 kg/m^3")
        require(self.friction >= 0 and math.isfinite(self.friction), f"{f}.friction", self.friction,
                "friction >= 0")
        require(0.0 < self.restitution <= 1.0, f"{f}.restitution", self.restitution,
                "0 < e <= 1")
        require(self.rolling_friction >= 0 and math.isfinite(self.rolling_friction),
                f"{f}.rolling_friction", self.rolling_friction, "rolling_friction >= 0")

    @property
    def shear(self) -> float:
        """G = E / (2 (1 + nu)), Pa."""
        return shear_modulus(self.young, self.poisson)


@dataclass(frozen=True)
class PairOverride:
    """Explicit pair coefficients for materials ``a`` and ``b`` (``None`` keeps the mixed value)."""

    a: str
    b: str
    friction: float | None = None
    restitution: float | None = None
    rolling_friction: float | None = None


class PairCoefficients(NamedTuple):
    """The pair table as the contact kernels take it (a flat record of arrays named as in
    :class:`PairTable`): (nm, nm) arrays for particle pairs, or (nm,) rows against one surface
    material."""

    e_star: np.ndarray
    g_star: np.ndarray
    damping: np.ndarray
    friction: np.ndarray
    rolling_friction: np.ndarray


@dataclass(frozen=True)
class PairTable:
    """Symmetric (material_count, material_count) arrays of pair properties.

    e_star, g_star : Pa;  damping : b (dimensionless, clipped-law mapping);
    friction, rolling_friction : dimensionless;  restitution : requested e.
    """

    names: tuple[str, ...]
    e_star: np.ndarray
    g_star: np.ndarray
    damping: np.ndarray
    friction: np.ndarray
    rolling_friction: np.ndarray
    restitution: np.ndarray

    @property
    def rolling_enabled(self) -> bool:
        return bool((self.rolling_friction > 0.0).any())

    def coefficients(self, against: int | None = None) -> PairCoefficients:
        """The kernel record: all pairs, or the row of every material ``against`` one material."""
        arrays = (self.e_star, self.g_star, self.damping, self.friction, self.rolling_friction)
        if against is None:
            return PairCoefficients(*arrays)
        return PairCoefficients(*(np.ascontiguousarray(a[:, against]) for a in arrays))

    @staticmethod
    def build(materials: list[Material], overrides: list[PairOverride] = ()) -> "PairTable":
        n = len(materials)
        names = tuple(m.name for m in materials)
        if len(set(names)) != n:
            raise InputError("materials", names, "unique material names")
        shape = (n, n)
        e_star = np.zeros(shape)
        g_star = np.zeros(shape)
        mu = np.zeros(shape)
        mur = np.zeros(shape)
        e = np.ones(shape)
        for i, a in enumerate(materials):
            for j, b in enumerate(materials):
                rigid = not (math.isfinite(a.young) or math.isfinite(b.young))
                e_star[i, j] = math.inf if rigid else effective_young(a.young, a.poisson, b.young, b.poisson)
                g_star[i, j] = math.inf if rigid else effective_shear(a.young, a.poisson, b.young, b.poisson)
                mu[i, j] = math.sqrt(a.friction * b.friction)
                mur[i, j] = math.sqrt(a.rolling_friction * b.rolling_friction)
                e[i, j] = math.sqrt(a.restitution * b.restitution)
        index = {nm: k for k, nm in enumerate(names)}
        for o in overrides:
            for key in (o.a, o.b):
                if key not in index:
                    raise InputError("pair material", key, f"one of {list(names)}")
            i, j = index[o.a], index[o.b]
            if o.friction is not None:
                require(o.friction >= 0, f"pair[{o.a},{o.b}].friction", o.friction, ">= 0")
                mu[i, j] = mu[j, i] = o.friction
            if o.rolling_friction is not None:
                require(o.rolling_friction >= 0, f"pair[{o.a},{o.b}].rolling_friction",
                        o.rolling_friction, ">= 0")
                mur[i, j] = mur[j, i] = o.rolling_friction
            if o.restitution is not None:
                require(0 < o.restitution <= 1, f"pair[{o.a},{o.b}].restitution", o.restitution,
                        "0 < e <= 1")
                e[i, j] = e[j, i] = o.restitution
        damping = np.vectorize(damping_factor, otypes=[float])(e)
        return PairTable(names, e_star, g_star, damping, mu, mur, e)
