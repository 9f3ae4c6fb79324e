"""Topology of the contact surface: segments, their global edges, and the feature ids.

A contact is identified by the feature of the surface it touches, so that the same physical
contact reported by two segments (a shared edge) or four (a shared node) is one contact:

    key = 3 * id + kind,   kind FACET (id = segment), EDGE (id = global edge), NODE (id = FE node)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rutlab.core.errors import InputError


@dataclass(frozen=True)
class SurfaceTopology:
    """segment_nodes (f, 4) FE node ids (CCW from outside); segment_edges (f, 4) global edge id
    of edge k (node k -> k+1); edge_nodes (e, 2) sorted node pair of each edge; node_ids (m,)
    sorted FE nodes of the surface."""

    segment_nodes: np.ndarray
    segment_edges: np.ndarray
    edge_nodes: np.ndarray
    node_ids: np.ndarray

    @property
    def segment_count(self) -> int:
        return int(self.segment_nodes.shape[0])

    @property
    def edge_count(self) -> int:
        return int(self.edge_nodes.shape[0])

    @staticmethod
    def build(segment_nodes: np.ndarray, node_count: int) -> "SurfaceTopology":
        seg = np.array(segment_nodes, dtype=np.int64, order="C", copy=True)
        if seg.ndim != 2 or seg.shape[1] != 4 or seg.shape[0] == 0:
            raise InputError("surface", seg.shape, "a non-empty (f, 4) array of quadrilateral segments")
        if seg.min() < 0 or seg.max() >= node_count:
            raise InputError("surface", "node index out of range", f"node ids in [0, {node_count})")
        if np.any(np.sort(seg, axis=1)[:, 1:] == np.sort(seg, axis=1)[:, :-1]):
            bad = int(np.flatnonzero(np.any(np.diff(np.sort(seg, axis=1), axis=1) == 0, axis=1))[0])
            raise InputError(f"surface segment {bad}", seg[bad].tolist(), "four distinct nodes")
        a = seg.reshape(-1)
        b = np.roll(seg, -1, axis=1).reshape(-1)
        pairs = np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1)
        edges, inverse, counts = np.unique(pairs, axis=0, return_inverse=True, return_counts=True)
        if counts.max() > 2:
            e = int(np.argmax(counts))
            raise InputError("surface", f"edge {edges[e].tolist()} shared by {int(counts[e])} segments",
                             "a manifold surface (each edge in at most two segments)")
        for arr in (seg, edges):
            arr.setflags(write=False)
        seg_edges = np.ascontiguousarray(inverse.reshape(-1, 4), dtype=np.int64)
        seg_edges.setflags(write=False)
        nodes = np.unique(seg)
        nodes.setflags(write=False)
        return SurfaceTopology(seg, seg_edges, np.ascontiguousarray(edges, dtype=np.int64), nodes)
