"""Rigid flat ground: node-to-plane penalty contact with optional damping and Coulomb friction.

Plane: points x with (x - p0) . n = h, unit normal n pointing out of the ground (towards the
tire), p0 = ``GroundModel.point``, h = ``GroundState.offset`` (the plane can be moved along n,
e.g. pushed up against a tire held by its rim; its speed along n is ``GroundState.speed``).

For every candidate node a (nodes of a contact surface, by default the tire's "outer"), with
gap g = (x_a - p0) . n - h, approach speed v_n = (v_a . n) - speed, tangential velocity
v_t = v_a - (v_a . n) n:

    contact pressure  p_a = max(0, -k g - c v_n)            if g < 0, else 0        [Pa]
    tributary area    A_a = sum over the surface faces f adjacent to a of |n . N_f| area_f / 4
                            (area projected on the plane, current configuration)   [m^2]
    tangential trac.  t*  = t_a - k_t v_t dt                (elastic stick predictor)
                      t_a = t*  if |t*| <= mu p_a  else  mu p_a t*/|t*|  (Coulomb slip)  [Pa]
    nodal force       f_a = A_a (p_a n + t_a)                                       [N]

(the contact law ``linear_penalty`` of ``rutlab.contact.laws``: its tangential part is the
Coulomb-capped history spring the Hertz-Mindlin law uses, with history xi = -t / k_t).

k = ``penalty`` [Pa/m], c = ``damping`` [Pa s/m], k_t = ``tangential_penalty`` [Pa/m],
mu = ``friction``.  The pressure is clipped at zero (no adhesion), so the damping term never
pulls.  t_a is the per-node tangential traction history (``GroundState.traction``); it is reset
when the node leaves the plane.  Sum of A_a over nodes of a flat patch lying in the plane equals
the patch area exactly, so the total normal reaction of a uniformly pressed patch is k d A.

The kernel loops over candidate nodes in parallel; each iteration writes only its own node, so
the result does not depend on scheduling (deterministic).  Forces are returned as a
(node_count, 3) array to pass as ``external_force`` to the FE step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from rutlab.contact.laws.linear_penalty import penalty_traction
from rutlab.core.errors import InputError, require
from rutlab.core.quad import diagonal_cross
from rutlab.fem.mesh import HexMesh


@dataclass(frozen=True)
class GroundModel:
    """Rigid plane and the candidate nodes that may touch it (frozen during a run).

    point (3,) m, normal (3,) unit; penalty Pa/m; damping Pa s/m; friction (-);
    tangential_penalty Pa/m; node_index (n,) candidate node ids; surface_faces (f, 4) faces used
    for the tributary areas; node_face_ptr (n+1,), node_face (m,) CSR list of faces of each
    candidate node; node_count = nodes of the mesh.
    """

    point: np.ndarray
    normal: np.ndarray
    penalty: float
    damping: float
    friction: float
    tangential_penalty: float
    node_index: np.ndarray
    surface_faces: np.ndarray
    node_face_ptr: np.ndarray
    node_face: np.ndarray
    node_count: int

    def record(self) -> GroundRecord:
        return GroundRecord(*(getattr(self, name) for name in GroundRecord._fields))


class GroundRecord(NamedTuple):
    """The kernel record of a :class:`GroundModel` (same field names)."""

    point: np.ndarray
    normal: np.ndarray
    penalty: float
    damping: float
    friction: float
    tangential_penalty: float
    node_index: np.ndarray
    surface_faces: np.ndarray
    node_face_ptr: np.ndarray
    node_face: np.ndarray


class GroundOutputs(NamedTuple):
    """What the kernel writes: traction history (n, 3) Pa, nodal force (N, 3) N, pressure (n,) Pa,
    contact area (n,) m^2, gap (n,) m."""

    traction: np.ndarray
    force: np.ndarray
    pressure: np.ndarray
    area: np.ndarray
    gap: np.ndarray


@dataclass
class GroundState:
    """Changing part of the ground: plane offset h (m) and speed (m/s) along n, tangential
    traction history (n, 3) Pa of the candidate nodes."""

    offset: float
    speed: float
    traction: np.ndarray


@dataclass
class GroundContact:
    """Result of one evaluation.

    force (node_count, 3) N: nodal contact forces (zero for nodes not in contact);
    pressure (n,) Pa and area (n,) m^2 per candidate node (``GroundModel.node_index`` order;
    area is zero for nodes not in contact); gap (n,) m; reaction (3,) N: total force on the tire
    (minus the force on the ground); contact_area m^2: sum of the contact areas.
    """

    force: np.ndarray
    pressure: np.ndarray
    area: np.ndarray
    gap: np.ndarray
    reaction: np.ndarray
    contact_area: float


def build_ground(mesh: HexMesh, point=(0.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0), penalty: float = 1e9,
                 damping: float = 0.0, friction: float = 0.0, tangential_penalty: float | None = None,
                 surface: str = "outer") -> GroundModel:
    """Ground model for the nodes of ``mesh.surfaces[surface]``.

    Default penalty 1e9 Pa/m: 0.35 mm penetration under a 0.35 MPa contact pressure (the
    inflation pressure, roughly the mean pressure of a tire patch).  ``tangential_penalty``
    defaults to ``penalty``."""
    if surface not in mesh.surfaces:
        raise InputError("ground.surface", surface, f"one of the mesh surfaces {sorted(mesh.surfaces)}")
    n = np.asarray(normal, dtype=np.float64)
    require(n.shape == (3,) and np.linalg.norm(n) > 0.0, "ground.normal", normal, "a non-zero 3-vector")
    n = n / np.linalg.norm(n)
    p0 = np.asarray(point, dtype=np.float64)
    require(p0.shape == (3,), "ground.point", point, "a 3-vector")
    require(penalty > 0.0, "ground.penalty", penalty, "> 0 Pa/m")
    require(damping >= 0.0, "ground.damping", damping, ">= 0 Pa s/m")
    require(friction >= 0.0, "ground.friction", friction, ">= 0")
    kt = penalty if tangential_penalty is None else tangential_penalty
    require(kt > 0.0, "ground.tangential_penalty", kt, "> 0 Pa/m")
    faces = np.ascontiguousarray(mesh.surfaces[surface], dtype=np.int64)
    nodes = np.unique(faces)
    local = np.searchsorted(nodes, faces.ravel())
    order = np.argsort(local, kind="stable")
    counts = np.bincount(local, minlength=nodes.size)
    ptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    node_face = (order // 4).astype(np.int64)
    return GroundModel(point=p0, normal=n, penalty=float(penalty), damping=float(damping),
                       friction=float(friction), tangential_penalty=float(kt), node_index=nodes,
                       surface_faces=faces, node_face_ptr=ptr, node_face=node_face,
                       node_count=mesh.node_count)


def ground_state(model: GroundModel, offset: float = 0.0, speed: float = 0.0) -> GroundState:
    """Initial ground state: plane at ``offset`` along n, no tangential history."""
    return GroundState(offset=float(offset), speed=float(speed),
                       traction=np.zeros((model.node_index.size, 3)))


@njit(cache=True, parallel=True)
def ground_contact_kernel(x, v, ground, offset, speed, dt, out):
    """Node-to-plane contact for all candidate nodes: ``ground`` the :class:`GroundRecord` of the
    model, ``out`` the :class:`GroundOutputs` (traction updated in place; force rows of
    candidate nodes, pressure, area, gap overwritten)."""
    node_index = ground.node_index
    faces = ground.surface_faces
    face_ptr = ground.node_face_ptr
    face_list = ground.node_face
    point = ground.point
    normal = ground.normal
    k = ground.penalty
    c = ground.damping
    kt = ground.tangential_penalty
    mu = ground.friction
    traction = out.traction
    force = out.force
    pressure = out.pressure
    area = out.area
    gap_out = out.gap
    n0 = normal[0]
    n1 = normal[1]
    n2 = normal[2]
    for a in prange(node_index.shape[0]):
        node = node_index[a]
        gap = ((x[node, 0] - point[0]) * n0 + (x[node, 1] - point[1]) * n1
               + (x[node, 2] - point[2]) * n2 - offset)
        gap_out[a] = gap
        if gap >= 0.0:
            traction[a, 0] = 0.0
            traction[a, 1] = 0.0
            traction[a, 2] = 0.0
            pressure[a] = 0.0
            area[a] = 0.0
            force[node, 0] = 0.0
            force[node, 1] = 0.0
            force[node, 2] = 0.0
            continue
        # tributary area projected on the plane
        tributary = 0.0
        for q in range(face_ptr[a], face_ptr[a + 1]):
            f = face_list[q]
            cx, cy, cz = diagonal_cross(x, faces[f, 0], faces[f, 1], faces[f, 2], faces[f, 3])
            cn = cx * n0 + cy * n1 + cz * n2
            tributary += 0.125 * abs(cn)  # |n . (d1 x d2)| / 2 / 4
        vdot = v[node, 0] * n0 + v[node, 1] * n1 + v[node, 2] * n2
        p, t0, t1, t2 = penalty_traction(
            gap, vdot - speed, v[node, 0] - vdot * n0, v[node, 1] - vdot * n1, v[node, 2] - vdot * n2,
            traction[a, 0], traction[a, 1], traction[a, 2], n0, n1, n2, k, c, kt, mu, dt)
        pressure[a] = p
        traction[a, 0] = t0
        traction[a, 1] = t1
        traction[a, 2] = t2
        area[a] = tributary if p > 0.0 else 0.0
        force[node, 0] = tributary * (p * n0 + t0)
        force[node, 1] = tributary * (p * n1 + t1)
        force[node, 2] = tributary * (p * n2 + t2)


def ground_forces(model: GroundModel, state: GroundState, node_position: np.ndarray,
                  node_velocity: np.ndarray, dt: float, out: np.ndarray | None = None) -> GroundContact:
    """Evaluate the contact and update ``state.traction``.

    ``out`` (node_count, 3), if given, receives the forces: rows of candidate nodes are
    overwritten, the others are left untouched (pass a zeroed buffer once and reuse it)."""
    x = np.ascontiguousarray(node_position, dtype=np.float64)
    v = np.ascontiguousarray(node_velocity, dtype=np.float64)
    if x.shape != (model.node_count, 3) or v.shape != (model.node_count, 3):
        raise InputError("ground.node_position", x.shape, f"shape ({model.node_count}, 3)")
    force = np.zeros((model.node_count, 3)) if out is None else out
    n = model.node_index.size
    pressure = np.empty(n)
    area = np.empty(n)
    gap = np.empty(n)
    ground_contact_kernel(x, v, model.record(), float(state.offset), float(state.speed), float(dt),
                          GroundOutputs(state.traction, force, pressure, area, gap))
    reaction = force[model.node_index].sum(axis=0)
    return GroundContact(force=force, pressure=pressure, area=area, gap=gap, reaction=reaction,
                         contact_area=float(area.sum()))
