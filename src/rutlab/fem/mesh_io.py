"""Import of a user hexahedral mesh (Abaqus ``.inp``, Gmsh ``.msh`` or any format meshio reads).

What is read (through meshio, plus a small parser for Abaqus ``*SURFACE``, which meshio skips):

* nodes and 8-node hexahedra (``hexahedron``: Abaqus C3D8/C3D8R/C3D8H..., Gmsh type 5), in the
  node ordering of :mod:`rutlab.fem.mesh` (identical to Abaqus and Gmsh);
* element sets: meshio ``cell_sets`` (Abaqus ``*ELSET`` and ``ELSET=`` on ``*ELEMENT``) and Gmsh
  physical groups of dimension 3 (``gmsh:physical`` + ``field_data`` names);
* node sets: meshio ``point_sets`` (Abaqus ``*NSET``), Gmsh physical groups of vertices, and
  one node set per surface (its nodes) unless a node set of that name already exists;
* surfaces: Gmsh physical groups of quadrilaterals, meshio cell sets made of quads, and Abaqus
  element-based ``*SURFACE`` (``elset_or_element, S1..S6``).  Every face is matched to the hex
  that owns it and stored with its outward right-hand normal (mesh.py convention).

Errors (:class:`rutlab.core.errors.InputError`): missing file, unreadable file, volume cells that
are not 8-node hexahedra, no hexahedra, inverted or degenerate elements (``invalid_elements``,
named by their file ids), a surface face that is not a hex face, an unknown set name in a material
mapping, elements left without (or with two) materials.  Lower-dimensional cells that are in no set (Gmsh writes
boundary lines and faces of every entity) are ignored; nodes used by no hexahedron are dropped
and the rest renumbered.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from rutlab.core.errors import InputError
from rutlab.fem.abaqus_text import keyword_lines
from rutlab.fem.mesh import HEX_FACES, HexMesh
from rutlab.fem.mesh_orientation import FIELDS, orientation_keywords

_VOLUME_TYPES = {"tetra", "tetra10", "wedge", "wedge15", "pyramid", "pyramid13", "hexahedron20",
                 "hexahedron27", "wedge18", "pyramid14", "hexahedron24"}
# natural coordinates of the 8 hex nodes (mesh.py ordering)
_XI = np.array([-1, 1, 1, -1, -1, 1, 1, -1], dtype=np.float64)
_ETA = np.array([-1, -1, 1, 1, -1, -1, 1, 1], dtype=np.float64)
_ZETA = np.array([-1, -1, -1, -1, 1, 1, 1, 1], dtype=np.float64)
_EDGES = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [4, 5], [5, 6], [6, 7], [7, 4], [0, 4], [1, 5], [2, 6], [3, 7]])
_CELL_DIM = {"vertex": 0, "line": 1, "line3": 1, "triangle": 2, "triangle6": 2, "quad": 2,
             "quad8": 2, "quad9": 2, "hexahedron": 3}

# Abaqus C3D8 face S1..S6 -> row of HEX_FACES (same face, outward order)
# S1 = 1-2-3-4 (zeta -1), S2 = 5-8-7-6 (zeta +1), S3 = 1-5-6-2 (eta -1), S4 = 2-6-7-3 (xi +1),
# S5 = 3-7-8-4 (eta +1), S6 = 4-8-5-1 (xi -1)   (Abaqus Analysis User's Guide, C3D8 faces)
_ABAQUS_FACE_TO_HEX_FACE = {1: 0, 2: 1, 3: 2, 4: 5, 5: 3, 6: 4}


def element_jacobians(node_position: np.ndarray, element_nodes: np.ndarray) -> np.ndarray:
    """det(dx/dxi) at the 2x2x2 Gauss points, (element_count, 8); positive for a valid hex."""
    g = 1.0 / np.sqrt(3.0)
    gp = np.array([[a, b, c] for c in (-g, g) for b in (-g, g) for a in (-g, g)])
    x = node_position[element_nodes]  # (e, 8, 3)
    out = np.empty((element_nodes.shape[0], 8))
    for q, (a, b, c) in enumerate(gp):  # 8 Gauss points, vectorised over elements
        dxi = 0.125 * _XI * (1 + _ETA * b) * (1 + _ZETA * c)
        deta = 0.125 * _ETA * (1 + _XI * a) * (1 + _ZETA * c)
        dzeta = 0.125 * _ZETA * (1 + _XI * a) * (1 + _ETA * b)
        jac = np.stack([np.einsum("n,enc->ec", dxi, x), np.einsum("n,enc->ec", deta, x),
                        np.einsum("n,enc->ec", dzeta, x)], axis=1)
        out[:, q] = np.linalg.det(jac)
    return out


def element_volume(node_position: np.ndarray, element_nodes: np.ndarray) -> np.ndarray:
    """Element volumes by 2x2x2 Gauss quadrature (exact for trilinear hexes), m^3."""
    return element_jacobians(node_position, element_nodes).sum(axis=1)



def read_hex_mesh(path: str | os.PathLike, file_format: str | None = None) -> HexMesh:
    """Read a hexahedral mesh with its element sets, node sets and surfaces (module docstring)."""
    return read_hex_mesh_ids(path, file_format)[0]


def read_hex_mesh_ids(path: str | os.PathLike, file_format: str | None = None) -> tuple[HexMesh, np.ndarray, np.ndarray]:
    """:func:`read_hex_mesh` and the file ids of the mesh's nodes and elements, (node_count,) and
    (element_count,) int64: the Abaqus ``*NODE`` / ``*ELEMENT`` numbers of an ``.inp`` file, else
    the 1-based position of the node and of the hexahedron in the file.  Error messages name
    elements by these ids."""
    import meshio

    p = Path(path)
    if not p.is_file():
        raise InputError("mesh.path", str(path), "an existing mesh file (.inp, .msh, ...)")
    try:
        raw = meshio.read(str(p), file_format=file_format)
    except Exception as exc:  # meshio raises many types; report one clear message
        raise InputError("mesh.path", str(path), f"a file meshio can read ({type(exc).__name__}: {exc})") from None

    bad = sorted({b.type for b in raw.cells if b.type in _VOLUME_TYPES})
    if bad:
        raise InputError("mesh.cells", bad, "8-node hexahedra only (C3D8 / Gmsh type 5)")
    hex_blocks = [k for k, b in enumerate(raw.cells) if b.type == "hexahedron"]
    if not hex_blocks:
        raise InputError("mesh.cells", sorted({b.type for b in raw.cells}), "at least one 8-node hexahedron")
    offsets = {}
    count = 0
    for k in hex_blocks:
        offsets[k] = count
        count += len(raw.cells[k].data)
    element_nodes = np.vstack([raw.cells[k].data for k in hex_blocks]).astype(np.int64)

    element_sets: dict[str, list[np.ndarray]] = {}
    surface_cells: dict[str, list[np.ndarray]] = {}
    node_sets: dict[str, list[np.ndarray]] = {}

    def add_cells(name: str, block: int, idx: np.ndarray) -> None:
        if idx.size == 0:
            return
        kind = raw.cells[block].type
        if kind == "hexahedron":
            element_sets.setdefault(name, []).append(offsets[block] + idx.astype(np.int64))
        elif kind == "quad":
            surface_cells.setdefault(name, []).append(raw.cells[block].data[idx].astype(np.int64))
        elif kind == "vertex":
            node_sets.setdefault(name, []).append(raw.cells[block].data[idx].ravel().astype(np.int64))
        else:
            raise InputError(f"mesh.set[{name}]", kind, "sets of hexahedra, quadrilaterals or vertices")

    for name, per_block in raw.cell_sets.items():
        if name.startswith("gmsh:"):
            continue
        for block, idx in enumerate(per_block):
            add_cells(name, block, np.asarray(idx, dtype=np.int64))
    phys = raw.cell_data.get("gmsh:physical")
    if phys is not None and raw.field_data:
        for name, (tag, dim) in ((n, v[:2]) for n, v in raw.field_data.items()):
            if name in raw.cell_sets:
                continue
            for block, tags in enumerate(phys):
                if _CELL_DIM.get(raw.cells[block].type, -1) == int(dim):
                    add_cells(name, block, np.flatnonzero(np.asarray(tags) == int(tag)))
    for name, idx in raw.point_sets.items():
        node_sets.setdefault(name, []).append(np.asarray(idx, dtype=np.int64))

    if p.suffix.lower() == ".inp":
        for name, faces in _abaqus_surfaces(p, element_sets, element_nodes).items():
            surface_cells.setdefault(name, []).append(faces)

    # drop nodes that belong to no hexahedron and renumber
    used = np.unique(element_nodes)
    new_id = np.full(raw.points.shape[0], -1, dtype=np.int64)
    new_id[used] = np.arange(used.size)
    node_position = np.asarray(raw.points, dtype=np.float64)[used]
    if node_position.shape[1] == 2:
        raise InputError("mesh.points", "2-D coordinates", "3-D node coordinates")
    element_nodes = new_id[element_nodes]

    node_id, element_id = _file_ids(p, raw.points.shape[0], element_nodes.shape[0])
    node_id = node_id[used]
    bad = invalid_elements(node_position, element_nodes)
    if bad.size:
        detj = element_jacobians(node_position, element_nodes[bad]).min(axis=1)
        raise InputError(f"mesh.element {_ids(element_id[bad])}", f"{bad.size} inverted or degenerate "
                         f"(smallest Jacobian {detj.min():.3e})",
                         "positive-volume hexahedra in C3D8 node order (nodes 1-4 counter-clockwise "
                         "seen from nodes 5-8), no repeated node, no edge of zero length")

    surfaces = {}
    face_index = _face_lookup(element_nodes)
    for name, parts in surface_cells.items():
        quads = new_id[np.vstack(parts)]
        if (quads < 0).any():
            raise InputError(f"mesh.surface[{name}]", "nodes outside every hexahedron", "faces of hexahedra")
        surfaces[name] = _orient_faces(name, quads, face_index, element_nodes)
    out_node_sets = {}
    for name, parts in node_sets.items():
        ids = new_id[np.unique(np.concatenate(parts))]
        if (ids < 0).any():
            raise InputError(f"mesh.node_set[{name}]", "nodes not attached to any hexahedron",
                             "nodes of hexahedra")
        out_node_sets[name] = ids
    for name, faces in surfaces.items():
        out_node_sets.setdefault(name, np.unique(faces))
    mesh = HexMesh(node_position, element_nodes,
                   element_sets={n: np.unique(np.concatenate(v)) for n, v in element_sets.items()},
                   node_sets=out_node_sets, surfaces=surfaces)
    return mesh, node_id, element_id


def invalid_elements(node_position: np.ndarray, element_nodes: np.ndarray) -> np.ndarray:
    """Indices of the inverted or degenerate hexahedra: a Jacobian det(dx/dxi) <= 1e-6 x V/8 at a
    2x2x2 Gauss point (V the element volume; inverted or collapsed), a repeated node, or an edge
    shorter than 1e-6 x the element's longest (the criteria of ``FemModelBuilder``)."""
    detj = element_jacobians(node_position, element_nodes)
    vol = detj.sum(axis=1)
    ordered = np.sort(element_nodes, axis=1)
    repeated = np.any(ordered[:, 1:] == ordered[:, :-1], axis=1)
    x = node_position[element_nodes]
    elen = np.linalg.norm(x[:, _EDGES[:, 1]] - x[:, _EDGES[:, 0]], axis=2)
    short = elen.min(axis=1) <= 1e-6 * elen.max(axis=1)
    return np.flatnonzero(~(vol > 0.0) | ~(detj.min(axis=1) > 1e-6 * np.abs(vol) / 8.0) | repeated | short)


def _ids(ids: np.ndarray, most: int = 10) -> str:
    """'[3, 17, ...]': the first ``most`` file ids, and how many more."""
    shown = ", ".join(str(int(i)) for i in ids[:most])
    return f"[{shown}{', ... (' + str(ids.size - most) + ' more)' if ids.size > most else ''}]"


def _file_ids(path: Path, point_count: int, hex_count: int) -> tuple[np.ndarray, np.ndarray]:
    """File ids of the points and of the hexahedra (``read_hex_mesh_ids``)."""
    if path.suffix.lower() != ".inp":
        return np.arange(1, point_count + 1), np.arange(1, hex_count + 1)
    nodes, elements, mode = [], [], None
    for kw, opts, line in keyword_lines(path):
        if kw is not None:
            mode = ("node" if kw == "*NODE" else "element" if kw == "*ELEMENT"
                    and opts.get("TYPE", "").upper().startswith("C3D8") else None)
            pending = []
            continue
        if mode == "node":
            nodes.append(int(line.split(",")[0]))
        elif mode == "element":
            pending += [int(v) for v in line.split(",") if v.strip()]
            while len(pending) >= 9:
                elements.append(pending[0])
                pending = pending[9:]
    if len(nodes) != point_count or len(elements) != hex_count:   # meshio read it otherwise: positions
        return np.arange(1, point_count + 1), np.arange(1, hex_count + 1)
    return np.asarray(nodes, dtype=np.int64), np.asarray(elements, dtype=np.int64)


def _face_lookup(element_nodes: np.ndarray) -> dict[tuple, tuple[int, int]]:
    """sorted node tuple of every hex face -> (element, HEX_FACES row)."""
    faces = element_nodes[:, HEX_FACES]  # (e, 6, 4)
    keys = np.sort(faces, axis=2).reshape(-1, 4)
    owner = np.repeat(np.arange(element_nodes.shape[0]), 6)
    row = np.tile(np.arange(6), element_nodes.shape[0])
    return {tuple(k): (int(e), int(r)) for k, e, r in zip(keys.tolist(), owner, row)}


def _orient_faces(name: str, quads: np.ndarray, lookup: dict, element_nodes: np.ndarray) -> np.ndarray:
    out = np.empty_like(quads)
    for f, q in enumerate(quads):  # import-time only, not in a time step
        hit = lookup.get(tuple(sorted(q.tolist())))
        if hit is None:
            raise InputError(f"mesh.surface[{name}]", q.tolist(), "quadrilaterals that are faces of hexahedra")
        e, r = hit
        out[f] = element_nodes[e, HEX_FACES[r]]
    return out


def _abaqus_surfaces(path: Path, element_sets: dict, element_nodes: np.ndarray) -> dict[str, np.ndarray]:
    """Element-based ``*SURFACE`` blocks of an Abaqus input file: name -> (f, 4) faces."""
    element_id: dict[int, int] = {}
    surfaces: dict[str, list[tuple[str, int]]] = {}
    mode = None
    current = None
    pending: list[int] = []
    n_hex = 0
    for kw, opts, line in keyword_lines(path):
        if kw is not None:
            mode = None
            if kw == "*ELEMENT":
                mode = "element" if opts.get("TYPE", "").upper().startswith("C3D8") else "skip"
                pending = []
            elif kw == "*SURFACE":
                if opts.get("TYPE", "ELEMENT").upper() != "ELEMENT":
                    raise InputError("mesh.surface", opts.get("NAME"), "element-based *SURFACE (TYPE=ELEMENT)")
                current = opts.get("NAME")
                if current is None:
                    raise InputError("mesh.surface", line, "*SURFACE with NAME=")
                surfaces.setdefault(current, [])
                mode = "surface"
            continue
        if mode == "element":
            pending += [int(v) for v in line.split(",") if v.strip()]
            while len(pending) >= 9:
                element_id[pending[0]] = n_hex
                n_hex += 1
                pending = pending[9:]
        elif mode == "surface":
            parts = [v.strip() for v in line.split(",")]
            if len(parts) < 2 or not re.fullmatch(r"[Ss][1-6]", parts[1]):
                raise InputError(f"mesh.surface[{current}]", line, "lines 'elset_or_element, S1..S6'")
            surfaces[current].append((parts[0], int(parts[1][1])))
    out = {}
    for name, items in surfaces.items():
        faces = []
        for ref, face in items:
            if ref.isdigit():
                if int(ref) not in element_id:
                    raise InputError(f"mesh.surface[{name}]", ref, "an existing C3D8 element id")
                elems = np.array([element_id[int(ref)]])
            else:
                match = [k for k in element_sets if k.upper() == ref.upper()]
                if not match:
                    raise InputError(f"mesh.surface[{name}]", ref, f"one of the element sets {sorted(element_sets)}")
                elems = np.concatenate(element_sets[match[0]])
            faces.append(element_nodes[elems][:, HEX_FACES[_ABAQUS_FACE_TO_HEX_FACE[face]]])
        out[name] = np.vstack(faces)
    return out


def map_materials(mesh: HexMesh, mapping: Mapping[str, object], element_id: np.ndarray | None = None,
                  key: str = "materials") -> dict[str, np.ndarray]:
    """Check a mapping element-set name -> material and return set name -> element indices.

    Every name must be an element set of ``mesh``; together the sets must cover every element
    exactly once.  Offending elements are named by ``element_id`` (their file ids; default the
    0-based indices), errors by ``key``."""
    ids = np.arange(mesh.element_count) if element_id is None else np.asarray(element_id)
    for name in mapping:
        if name not in mesh.element_sets:
            raise InputError(key, name, f"an element set of the mesh: {sorted(mesh.element_sets)}")
    hits = np.zeros(mesh.element_count, dtype=np.int64)
    for name in mapping:
        np.add.at(hits, mesh.element_sets[name], 1)
    if (hits == 0).any():
        missing = np.flatnonzero(hits == 0)
        raise InputError(key, f"{missing.size} elements without a material",
                         f"element sets covering every element (elements {_ids(ids[missing])} are in none of "
                         f"{sorted(mapping)})")
    if (hits > 1).any():
        twice = np.flatnonzero(hits > 1)
        owners = [n for n in mapping if twice[0] in set(mesh.element_sets[n].tolist())]
        raise InputError(key, f"{twice.size} elements in two mapped sets",
                         f"disjoint element sets, one material per element (elements {_ids(ids[twice])}; "
                         f"element {int(ids[twice[0]])} is in {owners})")
    return {name: mesh.element_sets[name] for name in mapping}


def write_hex_mesh(path: str | os.PathLike, mesh: HexMesh, file_format: str | None = None,
                   element_frames: Mapping[str, np.ndarray] | None = None) -> None:
    """Write ``mesh`` (nodes, hexahedra, element and node sets) with meshio, e.g. to ``.inp``; an
    Abaqus file also gets every surface as an element-based ``*SURFACE`` (which meshio does not
    write), so that :func:`read_hex_mesh` reads the same mesh back.  ``element_frames`` (set name
    -> (n, 3, 3) material axes of its elements, rows e1, e2, e3): written per element, as
    ``*DISTRIBUTION`` / ``*ORIENTATION`` / ``*SOLID SECTION`` in Abaqus, else as the cell data
    ``fibre_a`` = e1 and ``fibre_b`` = e2 (zero for other elements); :mod:`rutlab.fem.mesh_orientation`
    reads them back."""
    import meshio

    abaqus = Path(path).suffix.lower() == ".inp" and file_format in (None, "abaqus")
    cell_sets = {n: [np.asarray(v)] for n, v in mesh.element_sets.items() if len(v)}  # empty sets: not representable
    cell_data = {}
    if element_frames and not abaqus:
        points = np.zeros((2, mesh.element_count, 3))
        for name, frames in element_frames.items():
            points[:, mesh.element_sets[name]] = np.moveaxis(np.asarray(frames)[:, :2], 1, 0)
        cell_data = {f: [points[k]] for k, f in enumerate(FIELDS)}
    out = meshio.Mesh(mesh.node_position, [("hexahedron", mesh.element_nodes)], cell_sets=cell_sets,
                      point_sets=dict(mesh.node_sets), cell_data=cell_data)
    out.write(str(path), file_format=file_format)
    if not abaqus:
        return
    lines = []
    if mesh.surfaces:
        lookup = _face_lookup(mesh.element_nodes)
        face_of_row = {row: face for face, row in _ABAQUS_FACE_TO_HEX_FACE.items()}
        for name, faces in mesh.surfaces.items():
            lines.append(f"*SURFACE, TYPE=ELEMENT, NAME={name}")
            for q in faces:     # meshio numbers the elements 1, 2, ... in order
                e, row = lookup[tuple(sorted(q.tolist()))]
                lines.append(f"{e + 1}, S{face_of_row[row]}")
    if element_frames:
        lines += orientation_keywords(mesh.element_sets, element_frames)
    if lines:
        with open(path, "a") as fh:
            fh.write("\n".join(lines) + "\n")


def read_hex_cell_data(path: str | os.PathLike, names: tuple[str, ...],
                       file_format: str | None = None) -> dict[str, np.ndarray]:
    """The cell data fields ``names`` that the file holds, over its hexahedra in file order
    (element_count, ...), for formats whose cell data meshio reads (not Abaqus)."""
    import meshio

    raw = meshio.read(str(path), file_format=file_format)
    blocks = [k for k, b in enumerate(raw.cells) if b.type == "hexahedron"]
    return {n: np.concatenate([np.asarray(raw.cell_data[n][k], dtype=np.float64) for k in blocks])
            for n in names if n in raw.cell_data}
