"""Contact materials and the pair-property table.

A :class:`Material` is the elastic and frictional description of one particle type or wall,
with the contact law its contacts use (``rutlab.contact.laws.PAIR_LAWS``).  Pair properties
(law, E*, G*, k_n, k_t, damping, friction mu, rolling friction mu_r) are combined once per
material pair when the model is built (``PairTable``), never per contact per step.

Mixing of pair coefficients not given explicitly:

* friction, rolling friction and restitution: the geometric mean of the two materials' values
  (the LAMMPS ``pair granular`` mixing rule);
* the law: the materials' common law; a rigid material (``young = inf``, a wall) takes its
  partner's; two deformable materials of different laws need an explicit pair law;
* the linear law's stiffnesses: a material's ``normal_stiffness`` k is that of a contact with a
  like body, two equal half-springs 2 k in series, so a pair is the series of the two half-springs,
  k_ab = 1 / (1/(2 k_a) + 1/(2 k_b)), and a body on a rigid wall (or on a material of
  ``normal_stiffness = inf``) has 2 k (as E* doubles against a rigid wall in Hertz's law); the
  tangential k_t the same with the half-springs 2 kappa k, kappa = ``tangential_stiffness_ratio``.

``PairTable.build(..., overrides=...)`` sets any pair coefficient explicitly (the LAMMPS
``pair_coeff i j`` way).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from rutlab.contact.effective import effective_shear, effective_young, shear_modulus
from rutlab.contact.laws import HERTZ_MINDLIN, PAIR_LAW_BY_KIND, PairLaw, pair_law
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
    contact_law : the law of its contacts, a name of ``rutlab.contact.laws.PAIR_LAWS``
    normal_stiffness : k_n of a contact with a like body, N/m (> 0, the linear law's spring;
        ``inf``: rigid, the partner's half-spring alone)
    tangential_stiffness_ratio : k_t / k_n of the linear law (> 0; default 2/7, the ratio that
        gives equal normal and tangential periods of a sphere, Silbert et al., Phys. Rev. E 64
        (2001) 051302, the LAMMPS ``pair gran`` default)
    """

    name: str
    young: float
    poisson: float
    density: float = 2600.0
    friction: float = 0.5
    restitution: float = 0.5
    rolling_friction: float = 0.0
    contact_law: str = "hertz_mindlin"
    normal_stiffness: float = math.inf
    tangential_stiffness_ratio: float = 2.0 / 7.0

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
        pair_law(self.contact_law, f"{f}.contact_law")
        for key in ("normal_stiffness", "tangential_stiffness_ratio"):
            val = getattr(self, key)
            if isinstance(val, bool) or not isinstance(val, (int, float, np.floating, np.integer)):
                raise InputError(f"{f}.{key}", val, "a real number")
        require(self.normal_stiffness > 0, f"{f}.normal_stiffness", self.normal_stiffness,
                "k_n > 0 N/m (inf: rigid)")
        require(0 < self.tangential_stiffness_ratio < math.inf, f"{f}.tangential_stiffness_ratio",
                self.tangential_stiffness_ratio, "0 < k_t/k_n < inf")

    @property
    def shear(self) -> float:
        """G = E / (2 (1 + nu)), Pa."""
        return shear_modulus(self.young, self.poisson)


@dataclass(frozen=True)
class PairOverride:
    """Explicit pair coefficients for materials ``a`` and ``b`` (``None`` keeps the mixed value):
    ``contact_law`` a name of ``PAIR_LAWS``, ``normal_stiffness`` and ``tangential_stiffness``
    the pair's k_n and k_t (N/m) under the linear law."""

    a: str
    b: str
    friction: float | None = None
    restitution: float | None = None
    rolling_friction: float | None = None
    contact_law: str | None = None
    normal_stiffness: float | None = None
    tangential_stiffness: float | None = None


class PairCoefficients(NamedTuple):
    """The pair table as the contact kernels take it (a flat record of arrays named as in
    :class:`PairTable`): (nm, nm) arrays for particle pairs, or (nm,) rows against one surface
    material."""

    contact_law: np.ndarray
    e_star: np.ndarray
    g_star: np.ndarray
    normal_stiffness: np.ndarray
    tangential_stiffness: np.ndarray
    damping: np.ndarray
    friction: np.ndarray
    rolling_friction: np.ndarray


@dataclass(frozen=True)
class PairTable:
    """Symmetric (material_count, material_count) arrays of pair properties.

    contact_law : law kind (``rutlab.contact.laws``, int64);  e_star, g_star : Pa (Hertz-Mindlin);
    normal_stiffness, tangential_stiffness : k_n, k_t in N/m (linear law; 0 for other laws);
    damping : the law's damping parameter (Hertz b, linear zeta; clipped-law mappings);
    friction, rolling_friction : dimensionless;  restitution : requested e.
    Tables written before laws were chosen per pair have ``contact_law = None`` (all Hertz-Mindlin).
    """

    names: tuple[str, ...]
    e_star: np.ndarray
    g_star: np.ndarray
    damping: np.ndarray
    friction: np.ndarray
    rolling_friction: np.ndarray
    restitution: np.ndarray
    contact_law: np.ndarray | None = None
    normal_stiffness: np.ndarray | None = None
    tangential_stiffness: np.ndarray | None = None

    @property
    def rolling_enabled(self) -> bool:
        return bool((self.rolling_friction > 0.0).any())

    def law_of(self, i: int, j: int) -> PairLaw:
        """The law of the pair of materials i and j."""
        return PAIR_LAW_BY_KIND[HERTZ_MINDLIN if self.contact_law is None else int(self.contact_law[i, j])]

    def coefficients(self, against: int | None = None) -> PairCoefficients:
        """The kernel record: all pairs, or the row of every material ``against`` one material."""
        zero = np.zeros_like(self.e_star)
        arrays = (np.zeros(self.e_star.shape, np.int64) if self.contact_law is None else self.contact_law,
                  self.e_star, self.g_star,
                  zero if self.normal_stiffness is None else self.normal_stiffness,
                  zero if self.tangential_stiffness is None else self.tangential_stiffness,
                  self.damping, self.friction, self.rolling_friction)
        if against is None:
            return PairCoefficients(*arrays)
        return PairCoefficients(*(np.ascontiguousarray(a[:, against]) for a in arrays))

    @staticmethod
    def build(materials: list[Material], overrides: list[PairOverride] = (),
              contacts: set[tuple[int, int]] | None = None) -> "PairTable":
        """The table of ``materials`` (module docstring for the mixing), ``overrides`` applied.
        ``contacts``: the pairs (i, j) that can touch (default: all); a linear-law pair among
        them must have finite springs (two rigid springs, ``normal_stiffness = inf`` on both
        sides, need an explicit pair stiffness), others keep ``inf``."""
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
        k_n = np.zeros(shape)
        k_t = np.zeros(shape)
        law: list[list[str | None]] = [[None] * n for _ in range(n)]
        for i, a in enumerate(materials):
            for j, b in enumerate(materials):
                rigid = not (math.isfinite(a.young) or math.isfinite(b.young))
                e_star[i, j] = math.inf if rigid else effective_young(a.young, a.poisson, b.young, b.poisson)
                g_star[i, j] = math.inf if rigid else effective_shear(a.young, a.poisson, b.young, b.poisson)
                mu[i, j] = math.sqrt(a.friction * b.friction)
                mur[i, j] = math.sqrt(a.rolling_friction * b.rolling_friction)
                e[i, j] = math.sqrt(a.restitution * b.restitution)
                law[i][j] = _mixed_law(a, b)
                k_n[i, j] = _series(2.0 * _spring(a), 2.0 * _spring(b))
                k_t[i, j] = _series(2.0 * a.tangential_stiffness_ratio * _spring(a),
                                    2.0 * b.tangential_stiffness_ratio * _spring(b))
        index = {nm: k for k, nm in enumerate(names)}
        for o in overrides:
            for key in (o.a, o.b):
                if key not in index:
                    raise InputError("pair material", key, f"one of {list(names)}")
            i, j = index[o.a], index[o.b]
            f = f"pair[{o.a},{o.b}]"
            if o.friction is not None:
                require(o.friction >= 0, f"{f}.friction", o.friction, ">= 0")
                mu[i, j] = mu[j, i] = o.friction
            if o.rolling_friction is not None:
                require(o.rolling_friction >= 0, f"{f}.rolling_friction", o.rolling_friction, ">= 0")
                mur[i, j] = mur[j, i] = o.rolling_friction
            if o.restitution is not None:
                require(0 < o.restitution <= 1, f"{f}.restitution", o.restitution, "0 < e <= 1")
                e[i, j] = e[j, i] = o.restitution
            if o.contact_law is not None:
                pair_law(o.contact_law, f"{f}.contact_law")
                law[i][j] = law[j][i] = o.contact_law
            for key, table in (("normal_stiffness", k_n), ("tangential_stiffness", k_t)):
                val = getattr(o, key)
                if val is not None:
                    require(0 < val < math.inf, f"{f}.{key}", val, "0 < k < inf N/m")
                    table[i, j] = table[j, i] = val
        kind = np.zeros(shape, np.int64)
        damping = np.zeros(shape)
        for i in range(n):
            for j in range(n):
                f = f"pair[{names[i]},{names[j]}]"
                if law[i][j] is None:
                    raise InputError(f"{f}.contact_law", (materials[i].contact_law, materials[j].contact_law),
                                     "one law for the pair: the materials' laws differ, set it with a "
                                     "pair override")
                pl = pair_law(law[i][j], f"{f}.contact_law")
                kind[i, j] = pl.kind
                damping[i, j] = pl.damping(float(e[i, j]))
                if not pl.uses_stiffness:
                    k_n[i, j] = k_t[i, j] = 0.0
                elif not (math.isfinite(k_n[i, j]) and math.isfinite(k_t[i, j])) and (
                        contacts is None or (i, j) in contacts or (j, i) in contacts):
                    raise InputError(f"{f}.normal_stiffness", k_n[i, j],
                                     "a finite pair stiffness: both materials are rigid springs, "
                                     "set the pair's normal_stiffness and tangential_stiffness")
        return PairTable(names, e_star, g_star, damping, mu, mur, e, kind, k_n, k_t)


def _mixed_law(a: Material, b: Material) -> str | None:
    """The law of a pair not set explicitly (module docstring); None when it cannot be mixed."""
    if a.contact_law == b.contact_law:
        return a.contact_law
    if not math.isfinite(a.young):
        return b.contact_law
    if not math.isfinite(b.young):
        return a.contact_law
    return None


def _spring(m: Material) -> float:
    """A material's like-on-like spring k_n (N/m); inf for a rigid material."""
    return m.normal_stiffness if math.isfinite(m.young) else math.inf


def _series(ha: float, hb: float) -> float:
    """Two springs in series, 1/(1/ha + 1/hb); inf only when both are inf."""
    compliance = 1.0 / ha + 1.0 / hb
    return math.inf if compliance == 0.0 else 1.0 / compliance
