"""Isotropic elastic constants shared by the small-strain and St Venant-Kirchhoff laws."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rutlab.contact.effective import shear_modulus
from rutlab.core.errors import require


@dataclass(frozen=True)
class IsotropicConstants:
    """Young's modulus ``youngs`` > 0 [Pa], Poisson ratio ``poisson`` in (-1, 0.5),
    ``density`` > 0 [kg/m^3]; Lame constants lambda = E nu / ((1 + nu)(1 - 2 nu)),
    mu = E / (2 (1 + nu))."""

    youngs: float
    poisson: float
    density: float

    def __post_init__(self) -> None:
        require(bool(np.isfinite(self.youngs)) and self.youngs > 0.0, "material.youngs", self.youngs, "> 0")
        require(bool(np.isfinite(self.poisson)) and -1.0 < self.poisson < 0.5, "material.poisson", self.poisson, "in (-1, 0.5)")
        require(bool(np.isfinite(self.density)) and self.density > 0.0, "material.density", self.density, "> 0")

    @property
    def lame_lambda(self) -> float:
        return self.youngs * self.poisson / ((1.0 + self.poisson) * (1.0 - 2.0 * self.poisson))

    @property
    def shear_modulus(self) -> float:
        return shear_modulus(self.youngs, self.poisson)

    @property
    def wave_modulus(self) -> float:
        """P-wave modulus lambda + 2 mu, Pa."""
        return self.lame_lambda + 2.0 * self.shear_modulus

    def params(self) -> np.ndarray:
        return np.array([self.lame_lambda, self.shear_modulus], dtype=np.float64)
