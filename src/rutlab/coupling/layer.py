"""Thickness of the soft layer under each contact segment (``rutlab.contact.laws.bonded_layer``).

The tread and sidewall rubber lie on the cord layers (carcass, belts), whose in-plane stiffness
is about a thousand times the rubber's: for a gravel dent they are the bonded substrate.  The
layer thickness under a segment is the distance from its centroid (reference configuration) to
the nearest face of an element of the substrate sets, the closest point found by the
inside-outside search (``rutlab.coupling.inside_outside.closest_point``: facet, edge or node)
on the faces whose outer side faces the centroid.  A segment with no substrate element within
``reach`` gets an infinite thickness (half-space Hertz).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from rutlab.core.errors import InputError
from rutlab.coupling.inside_outside import FACET, NO_CONTACT, closest_point
from rutlab.fem.mesh import HEX_FACES

NEAREST_FACES = 24
"""Substrate faces (nearest by centroid) searched exactly for each segment."""


@njit(cache=True)
def _distances(x, faces, points, candidates):
    out = np.full(points.shape[0], np.inf)
    for s in range(points.shape[0]):
        px, py, pz = points[s, 0], points[s, 1], points[s, 2]
        for c in range(candidates.shape[1]):
            f = candidates[s, c]
            if f < 0:
                continue
            kind, _, _, _, qx, qy, qz, _, _, _, d = closest_point(x, faces[f, 0], faces[f, 1], faces[f, 2],
                                                                 faces[f, 3], px, py, pz)
            if kind == NO_CONTACT or (kind != FACET and d < 0.0):    # an edge or node facing away
                continue
            out[s] = min(out[s], np.sqrt((px - qx) ** 2 + (py - qy) ** 2 + (pz - qz) ** 2))
    return out


def segment_layer_thickness(mesh, segment_nodes: np.ndarray, substrate_sets, reach: float = np.inf) -> np.ndarray:
    """(f,) layer thickness (m) under each segment of ``segment_nodes`` (f, 4): distance from its
    centroid to the nearest face of the elements of ``substrate_sets`` (names of
    ``mesh.element_sets``), inf where none is within ``reach`` (m)."""
    names = list(substrate_sets)
    missing = [n for n in names if n not in mesh.element_sets]
    if not names or missing:
        raise InputError("coupling.layer_substrate", missing or names,
                         f"names of element sets of the mesh, of {sorted(mesh.element_sets)}")
    x = np.ascontiguousarray(mesh.node_position, dtype=np.float64)
    elements = np.unique(np.concatenate([mesh.element_sets[n] for n in names]))
    faces = np.ascontiguousarray(mesh.element_nodes[elements][:, HEX_FACES].reshape(-1, 4), dtype=np.int64)
    seg = np.asarray(segment_nodes, dtype=np.int64)
    centroid = x[seg].mean(axis=1)
    k = min(NEAREST_FACES, faces.shape[0])
    dist, cand = cKDTree(x[faces].mean(axis=1)).query(centroid, k=k)
    cand = np.where(np.isfinite(dist), cand, -1).reshape(seg.shape[0], k).astype(np.int64)
    h = _distances(x, faces, np.ascontiguousarray(centroid), np.ascontiguousarray(cand))
    h[h > reach] = np.inf
    return h
