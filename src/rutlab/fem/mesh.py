"""Hexahedral mesh container shared by the FE solver, the tire generator and mesh import.

Node ordering of an 8-node hexahedron (Abaqus C3D8 / VTK_HEXAHEDRON convention): nodes 0-3 form
the face zeta = -1, ordered counter-clockwise when seen from the +zeta side; nodes 4-7 form the
face zeta = +1 in the same order, node 4 above node 0.  Natural coordinates of the nodes:
    xi   = (-1, +1, +1, -1, -1, +1, +1, -1)
    eta  = (-1, -1, +1, +1, -1, -1, +1, +1)
    zeta = (-1, -1, -1, -1, +1, +1, +1, +1)
A positive-volume element has a positive Jacobian determinant at every Gauss point.

Surfaces are lists of quadrilateral faces (4 node indices each), ordered so that the right-hand
normal (x1 - x0) x (x3 - x0) points out of the body.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rutlab.core.errors import InputError

HEX_FACES = np.array(
    [
        [0, 3, 2, 1],  # zeta = -1
        [4, 5, 6, 7],  # zeta = +1
        [0, 1, 5, 4],  # eta = -1
        [2, 3, 7, 6],  # eta = +1
        [0, 4, 7, 3],  # xi = -1
        [1, 2, 6, 5],  # xi = +1
    ],
    dtype=np.int64,
)
"""Local node indices of the six faces of a hex, each with its outward right-hand normal."""


@dataclass
class HexMesh:
    """A mesh of 8-node hexahedra.

    Attributes
    ----------
    node_position : (node_count, 3) float64, m
        Reference (undeformed) node coordinates.
    element_nodes : (element_count, 8) int64
        Node indices of each element in the ordering of this module's docstring.
    element_sets : dict name -> (k,) int64
        Named element sets (each maps to one material).
    node_sets : dict name -> (k,) int64
        Named node sets (e.g. ``"bead"`` for the rim, ``"fixed"``).
    surfaces : dict name -> (f, 4) int64
        Named quadrilateral surfaces (node indices), outward right-hand normals
        (e.g. ``"inner"`` for the inflation pressure, ``"outer"`` for the contact segments).
    """

    node_position: np.ndarray
    element_nodes: np.ndarray
    element_sets: dict[str, np.ndarray] = field(default_factory=dict)
    node_sets: dict[str, np.ndarray] = field(default_factory=dict)
    surfaces: dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.node_position = np.ascontiguousarray(self.node_position, dtype=np.float64)
        self.element_nodes = np.ascontiguousarray(self.element_nodes, dtype=np.int64)
        if self.node_position.ndim != 2 or self.node_position.shape[1] != 3:
            raise InputError("mesh.node_position", self.node_position.shape, "shape (node_count, 3)")
        if self.element_nodes.ndim != 2 or self.element_nodes.shape[1] != 8:
            raise InputError("mesh.element_nodes", self.element_nodes.shape, "shape (element_count, 8)")
        n = self.node_count
        if self.element_nodes.size and (self.element_nodes.min() < 0 or self.element_nodes.max() >= n):
            raise InputError("mesh.element_nodes", "out-of-range index", f"node indices in [0, {n})")
        self.element_sets = {k: np.asarray(v, dtype=np.int64) for k, v in self.element_sets.items()}
        self.node_sets = {k: np.asarray(v, dtype=np.int64) for k, v in self.node_sets.items()}
        self.surfaces = {k: np.asarray(v, dtype=np.int64).reshape(-1, 4) for k, v in self.surfaces.items()}

    @property
    def node_count(self) -> int:
        return int(self.node_position.shape[0])

    @property
    def element_count(self) -> int:
        return int(self.element_nodes.shape[0])
