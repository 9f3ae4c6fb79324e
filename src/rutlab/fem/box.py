"""Structured box meshes for verification tests and examples.

``box_mesh(shape, size, origin)`` returns a HexMesh of nx x ny x nz hexahedra with node sets
"x0", "x1", "y0", "y1", "z0", "z1" (nodes on each face of the box), element set "all" and
surfaces of the same names (outward normals).  ``ring_mesh`` makes a sector of a thick-walled
cylinder (one element thick in z, or a tube with ``n_axial``), or with ``closed=True`` the full
ring without a seam.
"""

from __future__ import annotations

import numpy as np

from rutlab.core.errors import InputError
from rutlab.fem.mesh import HexMesh


def _structured(node_position: np.ndarray, nx: int, ny: int, nz: int) -> HexMesh:
    def nid(i, j, k):
        return (k * (ny + 1) + j) * (nx + 1) + i

    i, j, k = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij")
    i, j, k = i.ravel(), j.ravel(), k.ravel()
    order = np.lexsort((i, j, k))
    i, j, k = i[order], j[order], k[order]
    elems = np.stack([nid(i, j, k), nid(i + 1, j, k), nid(i + 1, j + 1, k), nid(i, j + 1, k),
                      nid(i, j, k + 1), nid(i + 1, j, k + 1), nid(i + 1, j + 1, k + 1), nid(i, j + 1, k + 1)], axis=1)
    ii, jj, kk = np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), np.arange(nz + 1), indexing="ij")
    ii, jj, kk = ii.ravel(), jj.ravel(), kk.ravel()
    node_sets = {}
    for name, mask in (("x0", ii == 0), ("x1", ii == nx), ("y0", jj == 0), ("y1", jj == ny),
                       ("z0", kk == 0), ("z1", kk == nz)):
        node_sets[name] = np.sort(nid(ii[mask], jj[mask], kk[mask]))
    from rutlab.fem.mesh import HEX_FACES
    surfaces = {}
    for name, local, sel in (("z0", 0, k == 0), ("z1", 1, k == nz - 1), ("y0", 2, j == 0), ("y1", 3, j == ny - 1),
                             ("x0", 4, i == 0), ("x1", 5, i == nx - 1)):
        surfaces[name] = elems[sel][:, HEX_FACES[local]]
    return HexMesh(node_position, elems, {"all": np.arange(elems.shape[0])}, node_sets, surfaces)


def box_mesh(shape=(1, 1, 1), size=(1.0, 1.0, 1.0), origin=(0.0, 0.0, 0.0)) -> HexMesh:
    """Box [origin, origin + size] (m) split into shape = (nx, ny, nz) equal hexahedra."""
    nx, ny, nz = shape
    xs = [np.linspace(origin[d], origin[d] + size[d], shape[d] + 1) for d in range(3)]
    X, Y, Z = np.meshgrid(*xs, indexing="ij")
    # node id = (k (ny+1) + j)(nx+1) + i
    pos = np.stack([X.transpose(2, 1, 0).ravel(), Y.transpose(2, 1, 0).ravel(), Z.transpose(2, 1, 0).ravel()], axis=1)
    return _structured(pos, nx, ny, nz)


def ring_mesh(inner_radius: float, outer_radius: float, angle: float, n_radial: int, n_angular: int,
              thickness: float, *, closed: bool = False, n_axial: int = 1) -> HexMesh:
    """Sector 0 <= theta <= angle of a thick-walled cylinder, A <= r <= B, 0 <= z <= thickness,
    n_radial x n_angular x n_axial elements (one element thick in z by default: a plane ring;
    more make a tube).  Node sets: "x0" = r = A ("inner"), "x1" = r = B ("outer"), "y0" =
    theta = 0, "y1" = theta = angle, "z0", "z1"; surface "x0" is the inner surface (outward
    normal towards the axis).

    closed: a full ring (``angle`` must be 2 pi): the nodes at theta = 2 pi are the nodes at
    theta = 0, so the last element column shares them with the first (no seam), and there are
    no "y0" / "y1" node sets or surfaces."""
    if closed and not np.isclose(angle, 2.0 * np.pi, rtol=0.0, atol=1e-12):
        raise InputError("ring_mesh.angle", angle, "2 pi for a closed ring")
    r = np.linspace(inner_radius, outer_radius, n_radial + 1)
    th = np.linspace(0.0, angle, n_angular + 1)
    z = np.linspace(0.0, thickness, n_axial + 1)
    R, T, Z = np.meshgrid(r, th, z, indexing="ij")
    R, T, Z = R.transpose(2, 1, 0).ravel(), T.transpose(2, 1, 0).ravel(), Z.transpose(2, 1, 0).ravel()
    pos = np.stack([R * np.cos(T), R * np.sin(T), Z], axis=1)
    mesh = _structured(pos, n_radial, n_angular, n_axial)
    return _closed(mesh, n_radial, n_angular, n_axial) if closed else mesh


def _closed(mesh: HexMesh, nx: int, ny: int, nz: int) -> HexMesh:
    """Merge the nodes of the structured mesh's face j = ny into those of j = 0 (a ring closed
    in its second index) and number the remaining nodes consecutively."""
    i, k = np.meshgrid(np.arange(nx + 1), np.arange(nz + 1), indexing="ij")
    last = (k * (ny + 1) + ny) * (nx + 1) + i
    first = (k * (ny + 1)) * (nx + 1) + i
    merged = np.arange(mesh.node_count)
    merged[last.ravel()] = first.ravel()
    keep = np.setdiff1d(np.arange(mesh.node_count), last.ravel())
    new_id = np.full(mesh.node_count, -1, dtype=np.int64)
    new_id[keep] = np.arange(keep.size)
    renumber = new_id[merged]
    node_sets = {name: np.unique(renumber[nodes]) for name, nodes in mesh.node_sets.items() if name not in ("y0", "y1")}
    surfaces = {name: renumber[f] for name, f in mesh.surfaces.items() if name not in ("y0", "y1")}
    return HexMesh(mesh.node_position[keep], renumber[mesh.element_nodes], dict(mesh.element_sets), node_sets, surfaces)
