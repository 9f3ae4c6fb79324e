"""Material laws of the FE solver, one file per law, each a Numba scalar function
``<law>_pk1(F, ..., P) -> W`` (first Piola stress in place, strain energy density returned) and a
frozen, validated parameter class.

==========  ====================  ==============================================
kind        class                 law
==========  ====================  ==============================================
0           LinearElastic         small-strain isotropic (patch tests only)
1           StVenantKirchhoff     isotropic SVK, S = lambda tr(E) I + 2 mu E
2           MooneyRivlin          decoupled Mooney-Rivlin + K/2 (J-1)^2
3           Orthotropic           SVK in a per-element fibre frame, 9 constants
==========  ====================  ==============================================

:func:`material_pk1` dispatches on the kind; the element kernel calls it per element with the
material's parameter row (``params()``, padded to :data:`PARAM_WIDTH`) and the element's fibre frame.
"""

from __future__ import annotations

from typing import Union

import numpy as np
from numba import njit

from rutlab.fem.materials.linear_elastic import KIND as LINEAR_ELASTIC
from rutlab.fem.materials.linear_elastic import LinearElastic, linear_elastic_pk1
from rutlab.fem.materials.mooney_rivlin import KIND as MOONEY_RIVLIN
from rutlab.fem.materials.mooney_rivlin import MooneyRivlin, mooney_rivlin_pk1
from rutlab.fem.materials.orthotropic import KIND as ORTHOTROPIC
from rutlab.fem.materials.orthotropic import Orthotropic, fibre_frames, orthotropic_pk1
from rutlab.fem.materials.svk import KIND as SVK
from rutlab.fem.materials.svk import StVenantKirchhoff, svk_pk1

PARAM_WIDTH = 36
"""Width of a material parameter row (the orthotropic 6 x 6 stiffness is the longest)."""

Material = Union[LinearElastic, StVenantKirchhoff, MooneyRivlin, Orthotropic]


@njit(cache=True)
def material_pk1(kind, param, frame, F, P):
    """First Piola stress ``P`` (3, 3) [Pa] in place for ``F`` (3, 3) and material ``kind``
    with parameter row ``param`` (PARAM_WIDTH,), fibre frame ``frame`` (3, 3) (rows).
    Returns the strain energy density W [J/m^3]."""
    if kind == MOONEY_RIVLIN:
        return mooney_rivlin_pk1(F, param[0], param[1], param[2], P)
    elif kind == ORTHOTROPIC:
        return orthotropic_pk1(F, param, frame, P)
    elif kind == SVK:
        return svk_pk1(F, param[0], param[1], P)
    else:
        return linear_elastic_pk1(F, param[0], param[1], P)


def param_row(material: Material) -> np.ndarray:
    """The material's parameters padded to PARAM_WIDTH."""
    row = np.zeros(PARAM_WIDTH)
    p = material.params()
    row[: p.size] = p
    return row


__all__ = ["LinearElastic", "StVenantKirchhoff", "MooneyRivlin", "Orthotropic", "Material",
           "LINEAR_ELASTIC", "SVK", "MOONEY_RIVLIN", "ORTHOTROPIC", "PARAM_WIDTH", "material_pk1", "param_row", "fibre_frames",
           "linear_elastic_pk1", "svk_pk1", "mooney_rivlin_pk1", "orthotropic_pk1"]
