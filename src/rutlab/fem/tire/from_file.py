"""A tire read from a mesh file (issue 19 §1): any format :func:`rutlab.fem.mesh_io.read_hex_mesh`
reads (Abaqus ``.inp``, Gmsh ``.msh``, ...) that holds 8-node hexahedra and named sets.

    tire = read_tire("my_tire.inp", {"TREAD": SetMaterial(TREAD), "PLY": SetMaterial(CARCASS, np.pi / 2)},
                     scale=1e-3, bead_set="BEAD", inner_surface="CAVITY")
    model = build_tire_model(tire, pressure_table=[(0.0, 0.0), (0.01, 0.35e6)])

What the file must give, and what is made of it:

* element sets, each mapped to one material (``materials``: set name -> :class:`SetMaterial`;
  default: the sets named like the built-in tire's, "tread", "sidewall", "bead", "carcass",
  "belt1", "belt2", get its materials and cord angles).  Together the mapped sets must hold every
  element exactly once; the file's other element sets are dropped.
* the node set ``bead_set`` that the rigid rim holds: a closed ring round the rim axis;
* the surface ``inner_surface`` that carries the inflation pressure (the cavity wall), and the
  surface ``outer_surface`` of the gravel contact, or, when it is None, the free faces of the mesh
  that are not in the inner surface and not wholly on bead nodes (the faces clamped by the rim);
  it is stored as the surface "outer";
* coordinates in file units, times ``scale`` (metres per file unit: 1e-3 for a mesh in mm); the
  rim axis must be the y axis and the tire's mid-plane y = 0 (the generated tire's frame).

Fibre frames of the cord layers, per element from the file (``SetMaterial.frames_from_file``:
the Abaqus ``*ORIENTATION`` of the set's ``*SOLID SECTION``, per element through a
``*DISTRIBUTION``, or the cell data ``fibre_a``, ``fibre_b`` of other formats;
:mod:`rutlab.fem.mesh_orientation`), or from a cord angle (``SetMaterial.cord_angle``, rad, the cord's angle from the
circumferential direction about the layer normal; radial carcass pi/2, belts +-20 deg): per
element, with g_xi, g_eta, g_zeta the sums of its four edges along each natural direction, the
circumferential tangent t is the g most nearly parallel to the geometric circumferential
direction (z, 0, -x)/r at the element centre, the meridian direction m the longer of the other
two (a cord layer is thin), and the layer normal n = t x m, turned to point away from the cavity
(n . (c - c_ref) > 0 with c_ref on the mid-plane at the element's angle, at the mean of the rim
and outer radii).  Then ``materials.fibre_frames(t, n, angle)``: for a mesh written by the
generator (t = g_zeta, m = g_xi) these are the generator's own frames, bit for bit.

Errors (:class:`InputError`, elements and nodes named by their file ids): those of
``read_hex_mesh`` (missing file, not hexahedra, inverted or degenerate elements), an unknown set
or surface name (with the names the file has), elements in no mapped set or in two, a cord angle
on a rubber set, a bead set that does not close a ring round the axis (its largest angular gap
against the largest angular extent of an element), a mesh not centred on the rim axis (the bead
ring's centre and tilt found, against the y axis through the origin).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rutlab.core.errors import InputError
from rutlab.fem.materials import MooneyRivlin, Orthotropic, fibre_frames
from rutlab.fem.mesh import HEX_FACES, HexMesh
from rutlab.fem.mesh_io import map_materials, read_hex_cell_data, read_hex_mesh_ids
from rutlab.fem.mesh_orientation import FIELDS, read_set_frames
from rutlab.fem.tire.materials import DEFAULT_MATERIALS
from rutlab.fem.tire.mesh import TireMesh
from rutlab.fem.tire.parameters import TireParameters

CENTRE_TOLERANCE = 5e-3
"""Largest offset of the bead ring's centre from the origin as a fraction of the rim radius, and
the sine of the largest tilt of its axis from y (0.29 deg)."""


@dataclass(frozen=True)
class SetMaterial:
    """The material of one element set and, for a cord layer, its fibre frames: either a cord
    angle (rad) from the circumferential direction about the layer normal, or, with
    ``frames_from_file``, the material axes per element that the mesh file gives
    (:mod:`rutlab.fem.mesh_orientation`); neither for rubber."""

    material: MooneyRivlin | Orthotropic
    cord_angle: float | None = None
    frames_from_file: bool = False


def default_set_materials() -> dict[str, SetMaterial]:
    """The built-in tire's materials and cord angles by set name (radial carcass, belts at
    +-``TireParameters.belt_angle``)."""
    belt = TireParameters().belt_angle
    angle = {"carcass": 0.5 * np.pi, "belt1": belt, "belt2": -belt}
    return {n: SetMaterial(m, angle.get(n)) for n, m in DEFAULT_MATERIALS.by_set().items()}


def read_tire(path: str | os.PathLike, materials: dict[str, SetMaterial] | None = None, *, scale: float = 1.0,
              bead_set: str = "bead", inner_surface: str = "inner", outer_surface: str | None = None,
              key: str = "tire.mesh") -> TireMesh:
    """The tire of a mesh file (module docstring); errors are named under ``key``."""
    if not scale > 0.0:
        raise InputError(f"{key}_scale", scale, "> 0 (metres per file unit)")
    raw, node_id, element_id = read_hex_mesh_ids(path)
    name = Path(path).name
    if materials is None:
        materials = {n: m for n, m in default_set_materials().items() if n in raw.element_sets}
        if not materials:
            raise InputError(f"{key} {name}", f"element sets {sorted(raw.element_sets)}",
                             "element sets named tread, sidewall, bead, carcass, belt1, belt2, or a material "
                             "table (tire.materials) naming the file's sets")
    for s, m in materials.items():
        cord = isinstance(m.material, Orthotropic)
        if m.cord_angle is not None and m.frames_from_file:
            raise InputError(f"tire.materials[{s}].cord_angle", m.cord_angle,
                             "no cord angle where the fibre frames come from the file (orientation = \"file\")")
        if cord != (m.cord_angle is not None or m.frames_from_file):
            raise InputError(f"tire.materials[{s}].cord_angle", m.cord_angle,
                             "a cord angle or frames from the file for an orthotropic set, neither for rubber")
    sets = map_materials(raw, materials, element_id, key="tire.materials")
    x = raw.node_position * scale
    if bead_set not in raw.node_sets:
        raise InputError("tire.bead_set", bead_set, f"a node set of {name}: {sorted(raw.node_sets)}")
    bead = raw.node_sets[bead_set]
    _check_rim_axis(x, raw.element_nodes, bead, node_id)
    if inner_surface not in raw.surfaces:
        raise InputError("tire.inner_surface", inner_surface, f"a surface of {name}: {sorted(raw.surfaces)}")
    inner = raw.surfaces[inner_surface]
    if outer_surface is None:
        outer = derived_outer_surface(raw.element_nodes, inner, bead)
    elif outer_surface not in raw.surfaces:
        raise InputError("tire.outer_surface", outer_surface, f"a surface of {name}: {sorted(raw.surfaces)} "
                         "(empty: the free faces not in the inner surface)")
    else:
        outer = raw.surfaces[outer_surface]
    if outer.shape[0] == 0:
        raise InputError("tire.outer_surface", outer_surface or "derived", "a surface with at least one face")
    node_sets = dict(raw.node_sets)
    node_sets["bead"] = bead
    mesh = HexMesh(x, raw.element_nodes, element_sets=sets, node_sets=node_sets,
                   surfaces={"inner": inner, "outer": outer})
    angle = np.full(mesh.element_count, 0.5 * np.pi)
    for s, m in materials.items():
        if m.cord_angle is not None:
            angle[sets[s]] = m.cord_angle
    frame = file_fibre_frames(mesh, angle, bead)
    from_file = [s for s, m in materials.items() if m.frames_from_file]
    if from_file:
        data = None if Path(path).suffix.lower() == ".inp" else read_hex_cell_data(path, FIELDS)
        for s, frames in read_set_frames(path, sets, element_id, from_file, data).items():
            frame[sets[s]] = frames
    return TireMesh(mesh=mesh, element_frame=frame, materials={s: m.material for s, m in materials.items()},
                    parameters=None)


def derived_outer_surface(element_nodes: np.ndarray, inner: np.ndarray, bead: np.ndarray) -> np.ndarray:
    """The free faces of the mesh (faces of one hexahedron only, outward node order) that are
    not in ``inner`` and not wholly on ``bead`` nodes, (f, 4)."""
    faces = element_nodes[:, HEX_FACES].reshape(-1, 4)
    keys = np.sort(faces, axis=1)
    _, index, count = np.unique(keys, axis=0, return_index=True, return_counts=True)
    free = np.sort(index[count == 1])
    inner_keys = {tuple(k) for k in np.sort(inner, axis=1).tolist()}
    on_bead = np.isin(faces[free], bead).all(axis=1)
    keep = [f for f, b in zip(free, on_bead) if not b and tuple(keys[f].tolist()) not in inner_keys]
    return faces[np.asarray(keep, dtype=np.int64)].reshape(-1, 4)


def file_fibre_frames(mesh: HexMesh, angle: np.ndarray, bead: np.ndarray) -> np.ndarray:
    """(element_count, 3, 3) fibre frames from the element edges (module docstring)."""
    x = mesh.node_position[mesh.element_nodes]  # (e, 8, 3)
    g = np.stack([x[:, 1] - x[:, 0] + x[:, 2] - x[:, 3] + x[:, 5] - x[:, 4] + x[:, 6] - x[:, 7],
                  x[:, 3] - x[:, 0] + x[:, 2] - x[:, 1] + x[:, 7] - x[:, 4] + x[:, 6] - x[:, 5],
                  x[:, 4] - x[:, 0] + x[:, 5] - x[:, 1] + x[:, 6] - x[:, 2] + x[:, 7] - x[:, 3]], axis=1)
    c = x.mean(axis=1)
    r = np.hypot(c[:, 0], c[:, 2])
    circ = np.column_stack([c[:, 2], np.zeros_like(r), -c[:, 0]]) / r[:, None]
    length = np.linalg.norm(g, axis=2)
    along = np.abs(np.einsum("eai,ei->ea", g, circ)) / length
    a_t = np.argmax(along, axis=1)
    others = np.array([[1, 2], [0, 2], [0, 1]])[a_t]
    rows = np.arange(mesh.element_count)
    longer = np.where(length[rows, others[:, 0]] >= length[rows, others[:, 1]], others[:, 0], others[:, 1])
    t = g[rows, a_t]
    normal = np.cross(t, g[rows, longer])
    xb = mesh.node_position[bead]
    r_ref = 0.5 * (np.hypot(xb[:, 0], xb[:, 2]).min() + np.hypot(mesh.node_position[:, 0],
                                                                   mesh.node_position[:, 2]).max())
    ref = np.column_stack([c[:, 0] * r_ref / r, np.zeros_like(r), c[:, 2] * r_ref / r])
    normal = np.where((np.einsum("ei,ei->e", normal, c - ref) < 0.0)[:, None], -normal, normal)
    return fibre_frames(t, normal, angle)


def _check_rim_axis(x: np.ndarray, element_nodes: np.ndarray, bead: np.ndarray, node_id: np.ndarray) -> None:
    """The bead nodes close a ring round the y axis, centred on the origin (module docstring).

    Ring: the largest gap between the sorted angles theta = atan2(x, z) of the bead nodes is at
    most 1.5 x the largest angular extent of an element.  Centre: least squares
    rho = a + b sin(theta) + c cos(theta) over the bead nodes (rho = sqrt(x^2 + z^2)); a ring
    shifted by (x0, z0) has (b, c) = (x0, z0) to first order.  Mid-plane: the mean y of the bead
    nodes.  Axis: the mean of the normals of the best-fit planes (least principal direction) of
    the bead nodes on each side of the mid-plane (one plane if all lie on one side); its tilt is
    its angle to y.
    """
    if bead.size < 3:
        raise InputError("tire.bead_set", f"{bead.size} nodes", "a ring of bead nodes round the rim axis")
    xb = x[bead]
    theta = np.arctan2(xb[:, 0], xb[:, 2])
    rho = np.hypot(xb[:, 0], xb[:, 2])
    a = np.column_stack([np.ones_like(theta), np.sin(theta), np.cos(theta)])
    (r0, x0, z0), *_ = np.linalg.lstsq(a, rho, rcond=None)
    y0 = float(xb[:, 1].mean())
    axis = np.zeros(3)
    for side in (xb[:, 1] < y0, xb[:, 1] >= y0):
        if side.sum() >= 3:
            normal = np.linalg.svd(xb[side] - xb[side].mean(axis=0))[2][-1]
            axis += normal if normal[1] >= 0.0 else -normal
    tilt = np.degrees(np.arccos(min(1.0, abs(axis[1]) / max(np.linalg.norm(axis), 1e-300))))
    tol = CENTRE_TOLERANCE * r0
    tilt_tol = np.degrees(np.arcsin(CENTRE_TOLERANCE))
    if max(abs(x0), abs(z0), abs(y0)) > tol or tilt > tilt_tol or r0 <= 0.0:
        raise InputError("tire.mesh", f"bead ring centred at ({x0:.3g}, {y0:.3g}, {z0:.3g}) m with its axis "
                         f"tilted {tilt:.3g} deg from y (rim radius {r0:.4g} m)",
                         f"a tire on the rim axis: the y axis through the origin, mid-plane y = 0 (centre within "
                         f"{tol:.2g} m, tilt below {tilt_tol:.2g} deg); move or rotate the mesh, or check "
                         "tire.mesh_scale")
    order = np.argsort(theta)
    ts = theta[order]
    gaps = np.diff(np.concatenate([ts, [ts[0] + 2.0 * np.pi]]))
    k = int(np.argmax(gaps))
    te = np.arctan2(x[element_nodes, 0], x[element_nodes, 2])
    te = np.angle(np.exp(1j * (te - te[:, :1])))                 # relative to node 0, in (-pi, pi]
    extent = float(np.ptp(te, axis=1).max())
    if gaps[k] > 1.5 * extent:
        raise InputError("tire.bead_set", f"a gap of {np.degrees(gaps[k]):.3g} deg between bead nodes "
                         f"{int(node_id[bead[order[k]]])} ({np.degrees(ts[k]):.4g} deg) and "
                         f"{int(node_id[bead[order[(k + 1) % ts.size]]])} "
                         f"({np.degrees(ts[(k + 1) % ts.size]):.4g} deg) round the y axis",
                         f"a closed ring round the rim axis (no gap wider than 1.5 elements, "
                         f"{np.degrees(1.5 * extent):.3g} deg)")
