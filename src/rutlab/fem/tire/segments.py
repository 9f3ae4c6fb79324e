"""Contact segments of the tire surface: unit normals, centroids and areas of its quadrilaterals."""

from __future__ import annotations

import numpy as np
from numba import njit

from rutlab.core.errors import InputError
from rutlab.core.quad import diagonal_cross
from rutlab.fem.mesh import HexMesh


@njit(cache=True)
def segment_normals_kernel(node_position, segment_nodes, normal, centre, area):
    """Unit normal, centroid and area of bilinear quadrilateral segments.

    n = (x2 - x0) x (x3 - x1) / |.|  (the bilinear surface normal at the segment centre; for a
    planar quad it equals the right-hand normal (x1 - x0) x (x3 - x0) direction), area =
    |(x2 - x0) x (x3 - x1)|/2 (exact for planar quads).  Outputs (f, 3), (f, 3), (f,).
    """
    for f in range(segment_nodes.shape[0]):
        a = segment_nodes[f, 0]
        b = segment_nodes[f, 1]
        c = segment_nodes[f, 2]
        d = segment_nodes[f, 3]
        nx, ny, nz = diagonal_cross(node_position, a, b, c, d)
        norm = np.sqrt(nx * nx + ny * ny + nz * nz)
        area[f] = 0.5 * norm
        normal[f, 0] = nx / norm
        normal[f, 1] = ny / norm
        normal[f, 2] = nz / norm
        for q in range(3):
            centre[f, q] = 0.25 * (node_position[a, q] + node_position[b, q]
                                   + node_position[c, q] + node_position[d, q])


def segment_geometry(node_position: np.ndarray, segment_nodes: np.ndarray):
    """Unit normals (f, 3), centroids (f, 3) and areas (f,) of the segments (``segment_normals_kernel``)."""
    normal = np.empty((segment_nodes.shape[0], 3))
    centre = np.empty((segment_nodes.shape[0], 3))
    area = np.empty(segment_nodes.shape[0])
    segment_normals_kernel(np.ascontiguousarray(node_position, dtype=np.float64),
                           np.ascontiguousarray(segment_nodes, dtype=np.int64), normal, centre, area)
    return normal, centre, area


def outer_segments(mesh: HexMesh, node_position: np.ndarray | None = None,
                   surface: str = "outer") -> tuple[np.ndarray, np.ndarray]:
    """Contact segments of ``surface``: node indices (f, 4) and unit outward normals (f, 3) from
    the current coordinates ``node_position`` (default: reference coordinates)."""
    if surface not in mesh.surfaces:
        raise InputError("surface", surface, f"one of {sorted(mesh.surfaces)}")
    seg = mesh.surfaces[surface]
    normal, _, _ = segment_geometry(mesh.node_position if node_position is None else node_position, seg)
    return seg, normal
