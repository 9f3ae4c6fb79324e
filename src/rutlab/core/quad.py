"""The one quadrilateral formula the layers share: the cross product of a quad's diagonals.

For a (bilinear) quad with corners x0..x3 in order, c = (x2 - x0) x (x3 - x1) is twice its vector
area: |c| / 2 is the area (exact for a planar quad), c / |c| the normal of the bilinear surface at
its centre (for a planar quad the right-hand normal (x1 - x0) x (x3 - x0)), and n . c / 2 the area
projected on a plane of normal n.  Used for element face areas (``fem.hex8``), tire segment
normals (``fem.tire.segments``), the coupling's slab reject (``coupling.forces``), the flat
ground's tributary areas (``rigs.ground_contact``) and the soil-bin node areas.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def diagonal_cross(x, n0, n1, n2, n3):
    """(x[n2] - x[n0]) x (x[n3] - x[n1]) of the quad (n0, n1, n2, n3) of the (N, 3) points x."""
    d1x = x[n2, 0] - x[n0, 0]
    d1y = x[n2, 1] - x[n0, 1]
    d1z = x[n2, 2] - x[n0, 2]
    d2x = x[n3, 0] - x[n1, 0]
    d2y = x[n3, 1] - x[n1, 1]
    d2z = x[n3, 2] - x[n1, 2]
    return d1y * d2z - d1z * d2y, d1z * d2x - d1x * d2z, d1x * d2y - d1y * d2x


def diagonal_crosses(x: np.ndarray, quads: np.ndarray) -> np.ndarray:
    """(q, 3) diagonal cross products of the quads (q, 4) of the points x (N, 3) (NumPy)."""
    return np.cross(x[quads[:, 2]] - x[quads[:, 0]], x[quads[:, 3]] - x[quads[:, 1]])
