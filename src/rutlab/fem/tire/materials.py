"""Default material constants of the 37x12.5R16.5 off-road tire, each with its source.

The target paper (Guo et al., see ``reference/seed-paper.md``) says only "Mooney-Rivlin rubber,
orthotropic carcass and belt, rigid rim"; its constants were not found (``paper-data.md`` §2,
status NF).  Every number below is therefore either taken from a named public model of the same
tire size (Chrono's HMMWV shell tires, ``projectchrono/chrono``
``src/chrono_models/vehicle/hmmwv/tire/HMMWV_ANCFTire.cpp``, quoted in ``paper-data.md`` §3.2),
computed from textbook composite formulas (rule of mixtures / Halpin-Tsai), or an explicit
assumption ([I]).  Tags follow ``paper-data.md``: [T] typical value from another model or code,
[I] our assumption or arithmetic.

Rubber: decoupled Mooney-Rivlin ``W = C10 (I1bar-3) + C01 (I2bar-3) + K/2 (J-1)^2``.
    Initial shear modulus mu = 2 (C10 + C01); E0 = 3 mu.
    * [I] ``paper-data.md`` §3.2 rule of thumb: tire compounds have 2(C10 + C01) ~ 1-2 MPa.
      We take mu = 1.5 MPa for the tread (E0 = 4.5 MPa, a Shore-A ~ 60-65 tread compound) and
      mu = 1.0 MPa for the sidewall (softer, fatigue-resistant compound).
    * [I] ratio C01/C10 = 0.25, as in the example compound of ``verification.md`` §5.1/§5.5
      (C10 = 0.5, C01 = 0.1 MPa has C01/C10 = 0.2; 0.25 is within the usual 0.1-0.3 range for
      filled rubber).
    * [I] bead region (apex filler + smeared bead wire, all held by the rigid rim at its base):
      hard apex compound, mu = 5 MPa.  Only the stiffness ratio to the sidewall matters here.
    * [I] bulk modulus K = 100 mu (nu = 0.495), the usual explicit-dynamics choice (LS-DYNA users'
      nu = 0.495); ``verification.md`` §5.1 table: error of the incompressible formula in uniaxial
      tension is -0.5 % at stretch 1.5 for K/mu = 100.  True rubber (K ~ 2 GPa) would cut the
      rubber time step by ~4 for no benefit in this problem (the cord layers set the step).
    * [T] density 1100 kg/m^3 (Chrono HMMWV ANCF "rubber", material 2); filled tread compounds are
      1100-1200 kg/m^3.

Cord layers: smeared orthotropic elastic (cords + rubber skim) in the local fibre frame
(axis 1 = cord direction, 2 = in-plane normal to the cords, 3 = through the thickness).
    * E1: rule of mixtures E1 = Vf Ec + (1 - Vf) Em.
    * E2 = E3: Halpin-Tsai with xi = 2, E2 = Em (1 + 2 eta Vf) / (1 - eta Vf),
      eta = (Ec/Em - 1)/(Ec/Em + 2) ~ 1.
    * G12 = G13 = G23: Halpin-Tsai with xi = 1, G = Gm (1 + eta Vf)/(1 - eta Vf), eta ~ 1.
    * nu12 = nu13: rule of mixtures Vf nu_c + (1 - Vf) nu_m; nu23 = 0.45 [T] (Chrono uses nu = 0.45
      for all its tire layers).
    * density: rule of mixtures.
    Carcass: one radial polyester ply (smeared 2 mm layer including skim and liner).
      [T] Chrono HMMWV ANCF carcass ply E1 = 7.56 GPa over 0.5 mm, membrane stiffness
      E1 t = 3.78 MN/m.  Our smeared 2 mm layer keeps that membrane stiffness: E1 = 1.89 GPa,
      equivalent to Vf = 0.25 of cords with Ec = 7.5 GPa (dipped polyester, [I]).  No moderation.
    Belts: two steel-cord plies at +/- 20 deg to the circumferential direction ([T] Chrono
      HMMWV ANCF tread layup: belts at -20 / +20 deg).  Rule of mixtures with steel cord
      Ec = 180 GPa ([T] Chrono belt material E1) and Vf = 0.2 ([I]) gives E1 = 36 GPa and a
      dilatational wave speed of 3.8 km/s, i.e. a 0.4 us step for a 1.5 mm layer.
      MODERATION [I]: we use E1 = 10 GPa (factor 3.6 softer), chosen when the explicit step of a
      2 mm belt was estimated from its thickness (~1 us).  Since the cord layers get the element
      eigenvalue bound (:mod:`rutlab.fem.wave_speed`, 32.6 us at 10 GPa, about 17 us at 36 GPa),
      the moderation no longer buys time step; it is kept so that results stay comparable.  The
      belt hoop stiffness then stays >40x the sidewall's, so the vertical stiffness (set mainly
      by inflation pressure and sidewall) is little affected; the crown's
      inflation growth is larger than for a real steel belt (reported by the tire test).
"""

from __future__ import annotations

from dataclasses import dataclass

from rutlab.contact.effective import shear_modulus
from rutlab.core.errors import require
from rutlab.fem.materials import MooneyRivlin, Orthotropic


def halpin_tsai(matrix_modulus: float, fibre_modulus: float, volume_fraction: float, xi: float) -> float:
    """Halpin-Tsai estimate M = Mm (1 + xi eta Vf)/(1 - eta Vf), eta = (Mf/Mm - 1)/(Mf/Mm + xi).

    Halpin & Kardos, Polym. Eng. Sci. 16 (1976) 344 (xi = 2 for E2, xi = 1 for G12 with round
    fibres).
    """
    ratio = fibre_modulus / matrix_modulus
    eta = (ratio - 1.0) / (ratio + xi)
    return matrix_modulus * (1.0 + xi * eta * volume_fraction) / (1.0 - eta * volume_fraction)


def smeared_cord_layer(
    cord_modulus: float,
    cord_density: float,
    cord_poisson: float,
    volume_fraction: float,
    rubber: MooneyRivlin,
    e1: float | None = None,
    nu23: float = 0.45,
) -> Orthotropic:
    """Smeared cord-rubber ply: E1 by the rule of mixtures (or ``e1`` if given, for moderation),
    E2 = E3 and G12 = G13 = G23 by Halpin-Tsai, nu12 = nu13 by the rule of mixtures (rubber
    nu = 0.5), density by the rule of mixtures.  The matrix modulus is the small-strain
    E = 3 mu of ``rubber`` (nearly incompressible)."""
    require(0.0 < volume_fraction < 1.0, "cord.volume_fraction", volume_fraction, "in (0, 1)")
    em = 3.0 * rubber.shear_modulus
    gm = rubber.shear_modulus
    gc = shear_modulus(cord_modulus, cord_poisson)
    e1_mix = volume_fraction * cord_modulus + (1.0 - volume_fraction) * em
    e2 = halpin_tsai(em, cord_modulus, volume_fraction, 2.0)
    g12 = halpin_tsai(gm, gc, volume_fraction, 1.0)
    nu12 = volume_fraction * cord_poisson + (1.0 - volume_fraction) * 0.5
    density = volume_fraction * cord_density + (1.0 - volume_fraction) * rubber.density
    return Orthotropic(e1=float(e1_mix if e1 is None else e1), e2=e2, e3=e2, g12=g12, g13=g12,
                       g23=g12, nu12=nu12, nu13=nu12, nu23=nu23, density=density)


def _rubber(mu: float) -> MooneyRivlin:
    # C01/C10 = 0.25 -> C10 = 0.4 mu, C01 = 0.1 mu; K = 100 mu; rho = 1100 (module docstring).
    return MooneyRivlin(c10=0.4 * mu, c01=0.1 * mu, bulk=100.0 * mu, density=1100.0)


TREAD = _rubber(1.5e6)
SIDEWALL = _rubber(1.0e6)
BEAD = _rubber(5.0e6)
SKIM = _rubber(1.0e6)
CARCASS = smeared_cord_layer(cord_modulus=7.5e9, cord_density=1380.0, cord_poisson=0.3,
                             volume_fraction=0.25, rubber=SKIM)
BELT = smeared_cord_layer(cord_modulus=180e9, cord_density=7850.0, cord_poisson=0.3,
                          volume_fraction=0.2, rubber=SKIM, e1=10e9)

SOURCES = {
    "tread": "[I] mu = 1.5 MPa (paper-data.md 3.2: 2(C10+C01) ~ 1-2 MPa), C01/C10 = 0.25, K = 100 mu, rho 1100 [T Chrono]",
    "sidewall": "[I] mu = 1.0 MPa (paper-data.md 3.2), C01/C10 = 0.25, K = 100 mu, rho 1100 [T Chrono]",
    "bead": "[I] hard apex filler mu = 5 MPa, C01/C10 = 0.25, K = 100 mu, rho 1100",
    "carcass": "[T] Chrono HMMWV ANCF carcass E1 t = 7.56 GPa x 0.5 mm smeared over 2 mm; [I] polyester "
               "Ec = 7.5 GPa, rho_c = 1380, Vf = 0.25 in mu = 1 MPa skim; Halpin-Tsai E2, G12",
    "belt1": "[T] Chrono HMMWV ANCF steel belt Ec = 180 GPa, +20 deg; [I] Vf = 0.2 (E1 = 36 GPa) "
             "moderated to E1 = 10 GPa for the explicit step; Halpin-Tsai E2, G12",
    "belt2": "as belt1, -20 deg",
}
"""Source / assumption of every default material (set name -> text)."""


@dataclass(frozen=True)
class TireMaterials:
    """Material of each element set of the generated tire (the solver's material classes)."""

    tread: MooneyRivlin = TREAD
    sidewall: MooneyRivlin = SIDEWALL
    bead: MooneyRivlin = BEAD
    carcass: Orthotropic = CARCASS
    belt1: Orthotropic = BELT
    belt2: Orthotropic = BELT

    def by_set(self) -> dict[str, MooneyRivlin | Orthotropic]:
        """Mapping element-set name -> material."""
        return {"tread": self.tread, "sidewall": self.sidewall, "bead": self.bead,
                "carcass": self.carcass, "belt1": self.belt1, "belt2": self.belt2}


DEFAULT_MATERIALS = TireMaterials()
