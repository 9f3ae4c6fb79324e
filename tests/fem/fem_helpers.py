"""Shared closed forms and meshes for the fem verification tests.

Closed forms (reference/verification.md 5.1): principal Cauchy stresses of the decoupled
Mooney-Rivlin law written in principal stretches (Holzapfel, Nonlinear Solid Mechanics, 6.5),
independent of the tensor code in rutlab.fem.materials::

    J = l1 l2 l3,  bb_i = J^(-2/3) l_i^2,  I1b = sum bb_i,  I2b = bb1 bb2 + bb2 bb3 + bb3 bb1
    sigma_i = (2/J) [(C10 + C01 I1b) bb_i - C01 bb_i^2 - (C10 I1b + 2 C01 I2b)/3] + K (J - 1)
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from rutlab.fem.mesh import HexMesh
from rutlab.fem.tire import TireParameters

SMALL_TIRE = TireParameters(circumferential_elements=16, crown_elements=1, shoulder_elements=1,
                            lower_sidewall_elements=2)
"""A small generated tire (16 around, one crown and shoulder element) for the file tests."""


def mr_principal_cauchy(l1, l2, l3, c10, c01, bulk):
    J = l1 * l2 * l3
    bb = np.array([l1, l2, l3]) ** 2 * J ** (-2.0 / 3.0)
    i1 = bb.sum()
    i2 = bb[0] * bb[1] + bb[1] * bb[2] + bb[2] * bb[0]
    return (2.0 / J) * ((c10 + c01 * i1) * bb - c01 * bb**2 - (c10 * i1 + 2.0 * c01 * i2) / 3.0) + bulk * (J - 1.0)


def mr_uniaxial(lam, c10, c01, bulk):
    """Compressible uniaxial tension/compression: lateral stretch s with sigma_2 = sigma_3 = 0.
    Returns (nominal stress P = sigma_1 s^2 [Pa], s)."""
    s = brentq(lambda s: mr_principal_cauchy(lam, s, s, c10, c01, bulk)[1], 0.2 / np.sqrt(lam), 3.0 / np.sqrt(lam), xtol=1e-15)
    return mr_principal_cauchy(lam, s, s, c10, c01, bulk)[0] * s * s, s


def mr_equibiaxial(lam, c10, c01, bulk):
    """Compressible equibiaxial: l1 = l2 = lam, l3 = s with sigma_3 = 0.  Returns (P = sigma_1 lam s, s)."""
    s = brentq(lambda s: mr_principal_cauchy(lam, lam, s, c10, c01, bulk)[2], 0.05 / lam**2, 3.0 / lam**2, xtol=1e-15)
    return mr_principal_cauchy(lam, lam, s, c10, c01, bulk)[0] * lam * s, s


def mr_pure_shear(lam, c10, c01, bulk):
    """Compressible pure (planar) shear: l1 = lam, l2 = 1 (held), l3 = s with sigma_3 = 0.
    Returns (P = sigma_1 s, s) (the incompressible limit is 2 (lam - lam^-3)(C10 + C01),
    verification.md 5.1)."""
    s = brentq(lambda s: mr_principal_cauchy(lam, 1.0, s, c10, c01, bulk)[2], 0.05 / lam, 3.0 / lam, xtol=1e-15)
    return mr_principal_cauchy(lam, 1.0, s, c10, c01, bulk)[0] * s, s


MACNEAL_HARDER_INTERIOR = np.array([
    [0.249, 0.342, 0.192], [0.826, 0.288, 0.288], [0.850, 0.649, 0.263], [0.273, 0.750, 0.230],
    [0.320, 0.186, 0.643], [0.677, 0.305, 0.683], [0.788, 0.693, 0.644], [0.165, 0.745, 0.702]])
"""verification.md 5.2 [R Altair OptiStruct; Schwer et al. 2005]: interior nodes of the 7-element patch."""


def macneal_harder_patch() -> HexMesh:
    """Unit cube, 8 corner nodes (0..7, hex ordering) + 8 interior nodes (8..15), 7 distorted hexes:
    the inner hex and one hex between each face of it and the matching cube face."""
    corners = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
    pos = np.vstack([corners, MACNEAL_HARDER_INTERIOR])
    inner = [8, 9, 10, 11, 12, 13, 14, 15]
    faces = [[0, 1, 2, 3], [4, 5, 6, 7], [0, 1, 5, 4], [3, 2, 6, 7], [0, 3, 7, 4], [1, 2, 6, 5]]
    elems = [inner]
    for f in faces:
        outer = f
        inn = [c + 8 for c in f]
        e = outer + inn
        elems.append(e)
    elems = np.array(elems)
    # orient every element positively (swap the two quads if needed)
    from rutlab.fem.hex8 import compute_reference_geometry
    vol = compute_reference_geometry(pos, elems)["volume"]
    for k in range(len(elems)):
        if vol[k] < 0:
            elems[k] = np.concatenate([elems[k][4:], elems[k][:4]])
    return HexMesh(pos, elems, {"all": np.arange(7)}, {"corners": np.arange(8), "interior": np.arange(8, 16)})


def distorted_hex(rng, amplitude=0.2, size=1.0) -> np.ndarray:
    """(8, 3) corner coordinates of a randomly distorted (but valid) hex of edge ~size."""
    from rutlab.fem.hex8 import NODE_NATURAL
    return size * (0.5 * NODE_NATURAL + amplitude * rng.uniform(-0.5, 0.5, (8, 3)))
