"""Parametric hexahedral mesh of the smooth off-road tire 37x12.5R16.5 (Guo et al.'s AR117).

Geometry (all in the meridian half-plane (y, r), r = distance from the axle, y = axial):

* The *inner contour* (inside of the carcass, i.e. the cavity wall) is built from four
  tangent-continuous pieces per side, mirrored about y = 0:

  1. crown: flat, r = r_ci = outer_radius - t_crown, 0 <= y <= crown_flat_width/2;
  2. shoulder + upper sidewall: quarter ellipse from (crown_flat_width/2, r_ci) (horizontal
     tangent) to the maximum-width point (y_mw, r_mw) (vertical tangent), with
     y_mw = section_width/2 - t_side and r_mw = rim_radius + max_width_height_ratio (outer_radius -
     rim_radius);
  3. lower sidewall: cubic Hermite from (y_mw, r_mw) to the top of the rim flange
     (y_toe, rim_radius + flange_height), vertical tangents at both ends;
  4. bead: vertical segment down to the bead seat (y_toe, rim_radius),
     y_toe = rim_width/2 - bead_width.

* The wall is built *outward* from that contour along its unit normal n(s) with a thickness
  t(s): t_crown = carcass + 2 belts + tread on the crown, blended by a C1 smoothstep to
  t_side = carcass + sidewall over the shoulder, and to bead_width towards the rim flange.
  Offsetting outward keeps the convex crown/shoulder free of fold-over.  The outer crown radius
  is exactly ``outer_radius``, the maximum outer width is ``section_width`` and the bead heel sits
  at y = +-rim_width/2, r = rim_radius.

* Through the thickness (index j, from the cavity outward): one carcass layer, two belt layers,
  then ``rubber_layers`` layers of tread / sidewall / bead rubber.  The belt layers exist all
  round the section (the mesh is structured); outside the belt width they are rubber.

* The section is swept about the y axis (x = r sin(theta), z = r cos(theta); theta = pi is the
  bottom, the ground lies towards -z) with ``circumferential_elements`` elements.

Element sets: "tread", "sidewall", "bead", "carcass", "belt1", "belt2" (a partition).
Node sets: "bead" (all nodes of the bead piece below the rim-flange top, i.e. the bead bundle
clamped between the bead seat and the flange, held rigidly by the rim), "bead_left",
"bead_right", "crown_line" (outer nodes on the mid-plane y = 0, for the radial growth).
Surfaces: "inner" (cavity wall, normals into the cavity, for the inflation pressure) and "outer"
(tread and sidewall outside, the DE-FE contact segments; faces on the rim flange excluded).

Fibre frames (``TireMesh.element_frame``, (element_count, 3, 3), the solver's convention of
``rutlab.fem.materials.orthotropic``): row a of ``element_frame[e]`` is local axis a in global
reference coordinates (a = 0 cord direction, 1 in-plane normal to the cords, 2 the outward layer
normal).  Carcass cords are radial (along the meridian); belt1 cords at
+belt_angle and belt2 at -belt_angle from the circumferential direction (towards +meridian);
rubber elements get the (meridian, circumferential, normal) frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numba import njit

from rutlab.core.errors import InputError, require
from rutlab.fem.materials import fibre_frames
from rutlab.fem.mesh import HexMesh
from rutlab.fem.mesh_io import element_jacobians, element_volume
from rutlab.fem.tire_materials import DEFAULT_MATERIALS, TireMaterials

MATERIAL_SETS = ("tread", "sidewall", "bead", "carcass", "belt1", "belt2")
"""Element-set names of the generated tire, each mapped to one material."""



@dataclass(frozen=True)
class TireParameters:
    """Geometry, layup and resolution of the generated tire.  SI units (m, rad).

    Defaults: 37x12.5R16.5 smooth tire of Guo et al. (outer radius 445 mm, section width 310 mm,
    paper-data.md §2, [B]); rim 16.5 in (radius 209.55 mm) and rim width 0.254 m
    ([T] Chrono HMMWV ANCF tire).  Wall thicknesses, flange height and profile shape are
    [I] assumptions typical of a light-truck radial tire; they give a tire mass of ~31 kg against
    37.6 kg for the Chrono HMMWV tire models ([T], checked in tests).
    """

    outer_radius: float = 0.445
    section_width: float = 0.310
    rim_radius: float = 0.20955
    rim_width: float = 0.254
    flange_height: float = 0.020
    max_width_height_ratio: float = 0.55
    crown_flat_width: float = 0.160
    tread_thickness: float = 0.012
    sidewall_thickness: float = 0.008
    bead_width: float = 0.030
    carcass_thickness: float = 0.002
    belt_thickness: float = 0.002
    belt_width: float = 0.240
    belt_angle: float = np.deg2rad(20.0)
    circumferential_elements: int = 48
    crown_elements: int = 3
    shoulder_elements: int = 3
    lower_sidewall_elements: int = 2
    bead_elements: int = 1
    rubber_layers: int = 2

    def __post_init__(self) -> None:
        p = self
        for name in ("outer_radius", "section_width", "rim_radius", "rim_width", "flange_height",
                     "crown_flat_width", "tread_thickness", "sidewall_thickness", "bead_width",
                     "carcass_thickness", "belt_thickness", "belt_width"):
            require(getattr(p, name) > 0.0, f"tire.{name}", getattr(p, name), "> 0")
        require(p.circumferential_elements >= 12, "tire.circumferential_elements",
                p.circumferential_elements, "integer >= 12")
        for name in ("crown_elements", "shoulder_elements", "lower_sidewall_elements",
                     "bead_elements", "rubber_layers"):
            require(int(getattr(p, name)) == getattr(p, name) and getattr(p, name) >= 1,
                    f"tire.{name}", getattr(p, name), "integer >= 1")
        require(0.2 <= p.max_width_height_ratio <= 0.8, "tire.max_width_height_ratio",
                p.max_width_height_ratio, "in [0.2, 0.8]")
        require(0.0 < p.belt_angle < np.pi / 2, "tire.belt_angle", p.belt_angle, "in (0, pi/2) rad")
        require(p.rim_radius < p.outer_radius - 0.05, "tire.rim_radius", p.rim_radius,
                f"< outer_radius - 0.05 = {p.outer_radius - 0.05:.4f} m")
        require(p.rim_width < p.section_width, "tire.rim_width", p.rim_width,
                f"< section_width = {p.section_width} m")
        require(p.sidewall_thickness > 2.0 * p.belt_thickness + 1e-4 * p.rubber_layers,
                "tire.sidewall_thickness", p.sidewall_thickness,
                f"> 2 belt_thickness = {2 * p.belt_thickness} m (belt layers run through the sidewall)")
        require(p.bead_width > p.carcass_thickness + 2 * p.belt_thickness, "tire.bead_width",
                p.bead_width, f"> carcass + 2 belts = {p.carcass_thickness + 2 * p.belt_thickness} m")
        r_ci = p.outer_radius - self.crown_thickness
        r_mw = p.rim_radius + p.max_width_height_ratio * (p.outer_radius - p.rim_radius)
        r_f = p.rim_radius + p.flange_height
        require(r_f < r_mw - 0.02, "tire.flange_height", p.flange_height,
                f"< {r_mw - 0.02 - p.rim_radius:.4f} m (below the maximum-width point)")
        require(r_ci > r_mw + 0.02, "tire.tread_thickness", p.tread_thickness,
                "small enough that the inner crown lies 20 mm above the maximum-width point")
        y_mw = p.section_width / 2 - self.side_thickness
        require(p.crown_flat_width / 2 < y_mw - 0.01, "tire.crown_flat_width", p.crown_flat_width,
                f"< {2 * (y_mw - 0.01):.4f} m (2 x (inner maximum half-width - 10 mm))")
        y_toe = p.rim_width / 2 - p.bead_width
        require(y_toe > 0.02, "tire.bead_width", p.bead_width, f"< rim_width/2 - 0.02 = {p.rim_width / 2 - 0.02:.4f} m")

    @property
    def crown_thickness(self) -> float:
        return self.carcass_thickness + 2.0 * self.belt_thickness + self.tread_thickness

    @property
    def side_thickness(self) -> float:
        return self.carcass_thickness + self.sidewall_thickness

    @property
    def section_count(self) -> int:
        """Elements across the section (bead to bead)."""
        return 2 * (self.crown_elements + self.shoulder_elements + self.lower_sidewall_elements
                    + self.bead_elements)

    @property
    def layer_count(self) -> int:
        """Elements through the wall thickness."""
        return 3 + self.rubber_layers

    @property
    def element_count(self) -> int:
        return self.circumferential_elements * self.section_count * self.layer_count

    @classmethod
    def for_element_count(cls, elements: int, **overrides) -> "TireParameters":
        """Parameters whose mesh has about ``elements`` hexahedra (section and circumferential
        counts scaled together from the default 48 x 18 x 5 = 4320 mesh)."""
        require(elements >= 500, "elements", elements, "integer >= 500")
        base = cls(**overrides)
        rubber = 2 if elements < 30000 else 3
        base_count = base.circumferential_elements * base.section_count
        scale = np.sqrt(elements / (3 + rubber) / base_count)
        counts = np.array([base.crown_elements, base.shoulder_elements, base.lower_sidewall_elements,
                           base.bead_elements], dtype=float) * scale
        counts = np.maximum(1, np.round(counts)).astype(int)
        n_sec = 2 * counts.sum()
        n_circ = max(12, int(round(elements / (3 + rubber) / n_sec)))
        return replace(base, circumferential_elements=n_circ, crown_elements=int(counts[0]),
                       shoulder_elements=int(counts[1]), lower_sidewall_elements=int(counts[2]),
                       bead_elements=int(counts[3]), rubber_layers=rubber)


@dataclass
class TireMesh:
    """Generated tire: the mesh, fibre frames and the material of every element set.

    Attributes
    ----------
    mesh : HexMesh
        Nodes (m), hexahedra, element sets ``MATERIAL_SETS``, node sets, surfaces (module doc).
    element_frame : (element_count, 3, 3) float64
        Row a = local material axis a in global coordinates (orthonormal, right-handed).
    materials : dict set name -> material parameters (``tire_materials``)
    parameters : TireParameters
    """

    mesh: HexMesh
    element_frame: np.ndarray
    materials: dict
    parameters: TireParameters
    section_index: np.ndarray = field(repr=False, default=None)  # (element_count, 3) i, j, k

    def mass(self) -> float:
        """Total mass, kg (element volumes x set densities)."""
        vol = element_volume(self.mesh.node_position, self.mesh.element_nodes)
        return float(sum(vol[idx].sum() * self.materials[name].density
                         for name, idx in self.mesh.element_sets.items()))


# --------------------------------------------------------------------------------------------
# meridian profile
# --------------------------------------------------------------------------------------------

def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _resample(points: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """``count + 1`` points equally spaced in arc length along a dense polyline, and their
    arc lengths from the polyline start."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    target = np.linspace(0.0, s[-1], count + 1)
    out = np.column_stack([np.interp(target, s, points[:, 0]), np.interp(target, s, points[:, 1])])
    return out, target


def inner_contour(p: TireParameters, dense: int = 400) -> dict[str, np.ndarray]:
    """Right half (y >= 0) of the inner contour, resampled at the element boundaries.

    Returns ``yr`` (m+1, 2) points from the crown centre to the bead seat, ``s`` their arc
    length from the centre, ``tangent`` (m+1, 2) unit tangents (y, r), ``breaks`` arc lengths
    at the piece ends (crown, shoulder, lower sidewall, bead)."""
    r_ci = p.outer_radius - p.crown_thickness
    r_mw = p.rim_radius + p.max_width_height_ratio * (p.outer_radius - p.rim_radius)
    y_mw = p.section_width / 2 - p.side_thickness
    y_cf = p.crown_flat_width / 2
    y_toe = p.rim_width / 2 - p.bead_width
    r_f = p.rim_radius + p.flange_height
    u = np.linspace(0.0, 1.0, dense)
    phi = np.pi / 2 * (1.0 - u)
    pieces = [
        (np.column_stack([u * y_cf, np.full_like(u, r_ci)]),
         np.column_stack([np.ones_like(u), np.zeros_like(u)]), p.crown_elements),
        (np.column_stack([y_cf + (y_mw - y_cf) * np.cos(phi), r_mw + (r_ci - r_mw) * np.sin(phi)]),
         np.column_stack([(y_mw - y_cf) * np.sin(phi), -(r_ci - r_mw) * np.cos(phi)]), p.shoulder_elements),
        (np.column_stack([y_mw + (y_toe - y_mw) * (3 * u**2 - 2 * u**3), r_mw + (r_f - r_mw) * u]),
         np.column_stack([(y_toe - y_mw) * (6 * u - 6 * u**2), np.full_like(u, r_f - r_mw)]),
         p.lower_sidewall_elements),
        (np.column_stack([np.full_like(u, y_toe), r_f + (p.rim_radius - r_f) * u]),
         np.column_stack([np.zeros_like(u), -np.ones_like(u)]), p.bead_elements),
    ]
    pts, tans, ss, breaks = [], [], [], []
    s0 = 0.0
    for k, (dense_pts, dense_tan, count) in enumerate(pieces):
        seg = np.linalg.norm(np.diff(dense_pts, axis=0), axis=1)
        sd = np.concatenate([[0.0], np.cumsum(seg)])
        res, sl = _resample(dense_pts, count)
        tan = np.column_stack([np.interp(sl, sd, dense_tan[:, 0]), np.interp(sl, sd, dense_tan[:, 1])])
        tan /= np.linalg.norm(tan, axis=1)[:, None]
        start = 0 if k == 0 else 1
        pts.append(res[start:])
        tans.append(tan[start:])
        ss.append(s0 + sl[start:])
        s0 += sd[-1]
        breaks.append(s0)
    return {"yr": np.vstack(pts), "s": np.concatenate(ss), "tangent": np.vstack(tans),
            "breaks": np.array(breaks)}


def wall_thickness(p: TireParameters, s: np.ndarray, breaks: np.ndarray) -> np.ndarray:
    """Wall thickness t(s), m, at arc length |s| from the crown centre along the inner contour."""
    s = np.abs(s)
    belt_half = p.belt_width / 2
    s_a = min(belt_half, 0.5 * (breaks[0] + breaks[1]))
    s_b = breaks[1]
    s_c = breaks[1] + 0.4 * (breaks[2] - breaks[1])
    s_d = breaks[2]
    t = p.crown_thickness + (p.side_thickness - p.crown_thickness) * _smoothstep((s - s_a) / (s_b - s_a))
    t = t + (p.bead_width - p.side_thickness) * _smoothstep((s - s_c) / (s_d - s_c))
    return t


def _zones(p: TireParameters, breaks: np.ndarray) -> dict[str, float]:
    s_a = min(p.belt_width / 2, 0.5 * (breaks[0] + breaks[1]))
    return {"belt_half": p.belt_width / 2, "tread_end": 0.5 * (s_a + breaks[1]),
            "bead_start": breaks[1] + 0.4 * (breaks[2] - breaks[1])}


# --------------------------------------------------------------------------------------------
# generator
# --------------------------------------------------------------------------------------------

def generate_tire(parameters: TireParameters | None = None,
                  materials: TireMaterials | None = None) -> TireMesh:
    """Build the hexahedral tire mesh (see module docstring); vectorised NumPy, no Python loop
    over nodes or elements.  Raises ``InputError`` for bad parameters, including parameters whose
    mesh would have an element with a non-positive Jacobian."""
    p = TireParameters() if parameters is None else parameters
    mats = (DEFAULT_MATERIALS if materials is None else materials).by_set()
    half = inner_contour(p)
    # full contour, left bead -> crown -> right bead
    yr_r, s_r, tan_r = half["yr"], half["s"], half["tangent"]
    yr = np.vstack([yr_r[:0:-1] * [-1.0, 1.0], yr_r])
    s = np.concatenate([-s_r[:0:-1], s_r])
    tan = np.vstack([tan_r[:0:-1] * [1.0, -1.0], tan_r])  # mirrored and reversed: (ty, tr) -> (ty, -tr)
    normal = np.column_stack([-tan[:, 1], tan[:, 0]])  # outward of the cavity, into the wall
    n_s = yr.shape[0] - 1
    n_t = p.layer_count
    n_c = p.circumferential_elements
    t_wall = wall_thickness(p, s, half["breaks"])
    cord = np.array([0.0, p.carcass_thickness, p.carcass_thickness + p.belt_thickness,
                     p.carcass_thickness + 2 * p.belt_thickness])
    frac = np.linspace(0.0, 1.0, p.rubber_layers + 1)[1:]
    level = np.concatenate([np.broadcast_to(cord, (n_s + 1, 4)),
                            cord[-1] + np.outer(t_wall - cord[-1], frac)], axis=1)  # (n_s+1, n_t+1)
    sec = yr[:, None, :] + level[:, :, None] * normal[:, None, :]  # (n_s+1, n_t+1, 2) (y, r)
    theta = 2.0 * np.pi * np.arange(n_c) / n_c
    # node id = (k (n_t + 1) + j) (n_s + 1) + i  -> arrays indexed [k, j, i]
    y = np.ascontiguousarray(sec[:, :, 0].T)[None].repeat(n_c, axis=0)
    r = np.ascontiguousarray(sec[:, :, 1].T)[None].repeat(n_c, axis=0)
    x = r * np.sin(theta)[:, None, None]
    z = r * np.cos(theta)[:, None, None]
    node_position = np.column_stack([x.ravel(), y.ravel(), z.ravel()])

    def nid(k, j, i):
        return ((k % n_c) * (n_t + 1) + j) * (n_s + 1) + i

    k, j, i = np.meshgrid(np.arange(n_c), np.arange(n_t), np.arange(n_s), indexing="ij")
    k, j, i = k.ravel(), j.ravel(), i.ravel()
    element_nodes = np.column_stack([
        nid(k, j, i), nid(k, j, i + 1), nid(k, j + 1, i + 1), nid(k, j + 1, i),
        nid(k + 1, j, i), nid(k + 1, j, i + 1), nid(k + 1, j + 1, i + 1), nid(k + 1, j + 1, i),
    ])
    # materials by the element's section position
    zones = _zones(p, half["breaks"])
    s_mid = np.abs(0.5 * (s[i] + s[i + 1]))
    rubber_name = np.where(s_mid < zones["tread_end"], 0, np.where(s_mid > zones["bead_start"], 2, 1))
    code = np.where(j >= 3, rubber_name, 0)
    code = np.where(j == 0, 3, code)
    in_belt = s_mid < zones["belt_half"]
    code = np.where((j == 1) & in_belt, 4, np.where(j == 1, rubber_name, code))
    code = np.where((j == 2) & in_belt, 5, np.where(j == 2, rubber_name, code))
    element_sets = {name: np.flatnonzero(code == c) for c, name in
                    enumerate(("tread", "sidewall", "bead", "carcass", "belt1", "belt2"))}
    # node sets
    kk, jj = np.meshgrid(np.arange(n_c), np.arange(n_t + 1), indexing="ij")
    # the bead piece below the flange top (bead bundle clamped between seat and flange) is held
    # rigidly by the rim: all its nodes
    bead_left = [nid(kk, jj, b).ravel() for b in range(p.bead_elements + 1)]
    bead_right = [nid(kk, jj, n_s - b).ravel() for b in range(p.bead_elements + 1)]
    bead_left = np.unique(np.concatenate(bead_left))
    bead_right = np.unique(np.concatenate(bead_right))
    node_sets = {
        "bead": np.union1d(bead_left, bead_right), "bead_left": bead_left, "bead_right": bead_right,
        "crown_line": nid(np.arange(n_c), n_t, n_s // 2),
    }
    # surfaces: eta = -1 face (local 0,1,5,4) inner; eta = +1 face (local 2,3,7,6) outer
    inner = element_nodes[j == 0][:, [0, 1, 5, 4]]
    keep = (j == n_t - 1) & (i >= p.bead_elements) & (i < n_s - p.bead_elements)
    outer = element_nodes[keep][:, [2, 3, 7, 6]]
    mesh = HexMesh(node_position, element_nodes, element_sets=element_sets, node_sets=node_sets,
                   surfaces={"inner": inner, "outer": outer})
    detj = element_jacobians(mesh.node_position, mesh.element_nodes)
    if detj.min() <= 0.0:
        bad = int(np.argmin(detj.min(axis=1)))
        raise InputError("tire.parameters", p, f"a valid mesh (element {bad} at section index "
                         f"{i[bad]}, layer {j[bad]} has non-positive Jacobian {detj.min():.3e})")
    frame = _fibre_frames(mesh, code, p.belt_angle)
    return TireMesh(mesh=mesh, element_frame=frame, materials={n: mats[n] for n in MATERIAL_SETS},
                    parameters=p, section_index=np.column_stack([i, j, k]))


def _fibre_frames(mesh: HexMesh, code: np.ndarray, belt_angle: float) -> np.ndarray:
    """Local material frames (rows) from the element's circumferential (zeta) edge direction t
    and its outward layer normal n (along eta): ``materials.fibre_frames(t, n, angle)`` with
    angle pi/2 (radial carcass, cord along n x t = the meridian), +belt_angle (belt1, code 4),
    -belt_angle (belt2, code 5), pi/2 for rubber (isotropic, frame unused)."""
    x = mesh.node_position[mesh.element_nodes]  # (e, 8, 3)
    g_m = x[:, 1] - x[:, 0] + x[:, 2] - x[:, 3] + x[:, 5] - x[:, 4] + x[:, 6] - x[:, 7]
    g_c = x[:, 4] - x[:, 0] + x[:, 5] - x[:, 1] + x[:, 6] - x[:, 2] + x[:, 7] - x[:, 3]
    normal = np.cross(g_c, g_m)  # = +eta direction for a positive-volume element (xi x eta . zeta > 0)
    angle = np.where(code == 4, belt_angle, np.where(code == 5, -belt_angle, 0.5 * np.pi))
    return fibre_frames(g_c, normal, angle)


# --------------------------------------------------------------------------------------------
# contact segments
# --------------------------------------------------------------------------------------------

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
        d1x = node_position[c, 0] - node_position[a, 0]
        d1y = node_position[c, 1] - node_position[a, 1]
        d1z = node_position[c, 2] - node_position[a, 2]
        d2x = node_position[d, 0] - node_position[b, 0]
        d2y = node_position[d, 1] - node_position[b, 1]
        d2z = node_position[d, 2] - node_position[b, 2]
        nx = d1y * d2z - d1z * d2y
        ny = d1z * d2x - d1x * d2z
        nz = d1x * d2y - d1y * d2x
        norm = np.sqrt(nx * nx + ny * ny + nz * nz)
        area[f] = 0.5 * norm
        normal[f, 0] = nx / norm
        normal[f, 1] = ny / norm
        normal[f, 2] = nz / norm
        for q in range(3):
            centre[f, q] = 0.25 * (node_position[a, q] + node_position[b, q]
                                   + node_position[c, q] + node_position[d, q])


def _segment_geometry(node_position: np.ndarray, segment_nodes: np.ndarray):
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
    normal, _, _ = _segment_geometry(mesh.node_position if node_position is None else node_position, seg)
    return seg, normal


# --------------------------------------------------------------------------------------------
# FE model of the tire and the inflate / load protocol
# --------------------------------------------------------------------------------------------

RIM_DOFS = ("x", "y", "z", "rx", "ry", "rz")


def build_tire_model(tire: TireMesh, *, pressure_table, options=None, mass_scaling_time_step: float | None = None,
                     mass_scaling_sets=("belt1", "belt2", "carcass"), rim_mass: float = 20.0,
                     rim_velocity=None, rim_load=None, rim_center=(0.0, 0.0, 0.0)):
    """FE model of a generated (or imported) tire: materials by element set, fibre frames,
    follower pressure ``pressure_table`` (Pa, time table) on surface "inner", and a rigid rim
    "rim" holding node set "bead".  By default every rim DOF is prescribed at zero velocity
    (rim fixed); ``rim_velocity`` / ``rim_load`` dicts override (see FemModelBuilder).
    ``mass_scaling_time_step``: optional selective mass scaling of the cord layers (report in
    ``model.mass_scaling``).  rim_mass [T]: 20 kg, an assumed HMMWV 16.5 x 8.25 rim (only used if
    a rim DOF is free).  ``rim_center``: the rim's reference point (m), the axle centre of a mesh
    that was moved from the origin."""
    from rutlab.fem import FemModelBuilder, FemOptions

    b = FemModelBuilder(tire.mesh, tire.materials, fibre_frame=tire.element_frame,
                        options=options or FemOptions())
    b.add_pressure("inner", pressure_table)
    velocity = {d: 0.0 for d in RIM_DOFS} if rim_velocity is None else dict(rim_velocity)
    load = dict(rim_load or {})
    for d in load:
        velocity.pop(d, None)
    r = tire.parameters.rim_radius
    b.add_rigid_body("rim", "bead", mass=rim_mass, inertia=np.diag([0.5, 1.0, 0.5]) * rim_mass * r * r,
                     center=rim_center, velocity=velocity, load=load)
    if mass_scaling_time_step is not None:
        b.set_mass_scaling(mass_scaling_time_step, list(mass_scaling_sets))
    return b.build()


def crown_radius(tire: TireMesh, x: np.ndarray) -> float:
    """Mean radius (m) of the outer mid-plane nodes ("crown_line") in coordinates ``x``."""
    c = x[tire.mesh.node_sets["crown_line"]]
    return float(np.mean(np.hypot(c[:, 0], c[:, 2])))


def contact_patch(ground_model, contact, node_position: np.ndarray) -> dict:
    """Contact patch of a ground evaluation (``ground.ground_forces`` result): area (m^2), node
    count, length along x and width along y (m, extent of the nodes in contact), mean
    (area-weighted) and peak pressure (Pa)."""
    on = contact.area > 0.0
    if not on.any():
        return {"area": 0.0, "nodes": 0, "length": 0.0, "width": 0.0, "mean_pressure": 0.0, "max_pressure": 0.0}
    xc = node_position[ground_model.node_index[on]]
    return {"area": float(contact.area[on].sum()), "nodes": int(on.sum()),
            "length": float(np.ptp(xc[:, 0])), "width": float(np.ptp(xc[:, 1])),
            "mean_pressure": float((contact.pressure[on] * contact.area[on]).sum() / contact.area[on].sum()),
            "max_pressure": float(contact.pressure[on].max())}


def inflate_and_load(parameters: TireParameters | None = None, *, materials: TireMaterials | None = None,
                     pressure: float = 0.35e6, inflation_time: float = 0.010, hold_time: float = 0.005,
                     target_load: float = 10163.0, load_speed: float = 0.5, acceleration_time: float = 0.004,
                     overshoot: float = 1.2, max_deflection: float = 0.08, final_hold: float = 0.010,
                     inflation_damping: float = 300.0, load_damping: float = 50.0,
                     mass_scaling_time_step: float | None = None, penalty: float = 1e9,
                     contact_damping_ratio: float = 0.7, friction: float = 0.8,
                     hourglass_coefficient: float = 0.1, sample_interval: float = 2.5e-4,
                     progress=None) -> dict:
    """Inflate the tire on a fixed rim, then press it onto a rigid flat ground; return the
    histories, the load-deflection curve and a summary.

    Protocol (seed paper: inflation 0 -> ``pressure`` over 0-10 ms, then hold; load 10,163 N):

    1. pressure ramp over ``inflation_time``, held for ``hold_time``; rim fixed, ground away;
       mass-proportional damping ``inflation_damping`` (1/s).  Reported: crown radial growth
       (mean radius of the "crown_line" nodes - outer radius), its change over the second half
       of the hold, kinetic / internal / hourglass energies.
    2. the ground plane (normal +z) is put at the lowest node and driven up at ``load_speed``
       (reached with a smooth ramp over ``acceleration_time``); the rim stays fixed, so the
       ground displacement is the tire's vertical deflection (the same as pressing the rim down
       onto a fixed ground, gravity neglected).  Damping ``load_damping`` (1/s).  Stops when the
       rim force exceeds ``overshoot`` x ``target_load`` (or at ``max_deflection``).
    3. the ground is held ``final_hold`` with ``inflation_damping``; the time averages over the
       second half give one settled static point (ground reaction and rim force, which must agree).

    Damping is applied by this protocol as the external nodal force -alpha m v (the model's own
    mass damping is off), so that it can change between phases.  The curve gives both the ground
    reaction and the force transmitted to the rim (sum of the tied nodes' forces); during the
    ramp the difference is the inertia and damping of the moving tread (a measure of how
    quasi-static the ramp is); the deflection at the target load is interpolated on the rim-force
    curve and checked against the settled point.

    Returns dict with ``history`` (time, pressure, crown_growth, ground_offset, vertical_force,
    rim_force, contact_area, kinetic, internal, hourglass) and ``summary``.
    ``progress``: optional callable ``progress(history_row: dict, state)`` called at every sample.
    """
    import time as _time

    from rutlab.fem import FemOptions, init_state, stable_time_step, step
    from rutlab.fem.ground import build_ground, ground_forces, ground_state

    t_wall = _time.perf_counter()
    p = TireParameters() if parameters is None else parameters
    tire = generate_tire(p, materials)
    opts = FemOptions(hourglass_coefficient=hourglass_coefficient, mass_damping=0.0)
    model = build_tire_model(tire, pressure_table=[(0.0, 0.0), (inflation_time, pressure)], options=opts,
                             mass_scaling_time_step=mass_scaling_time_step)
    state = init_state(model)
    dt0 = stable_time_step(model, state)
    z_low = float(model.node_reference[:, 2].min())
    # contact damping: ratio ``contact_damping_ratio`` of the critical value 2 sqrt(k m_a / A_a)
    # of the median outer node (node mass m_a, reference tributary area A_a)
    seg = tire.mesh.surfaces["outer"]
    area = np.zeros(model.node_count)
    _, _, seg_area = _segment_geometry(tire.mesh.node_position, seg)
    np.add.at(area, seg.ravel(), np.repeat(seg_area / 4.0, 4))
    nodes = np.unique(seg)
    areal_mass = float(np.median(model.node_mass[nodes] / area[nodes]))
    contact_damping = contact_damping_ratio * 2.0 * np.sqrt(penalty * areal_mass)
    ground = build_ground(tire.mesh, point=(0.0, 0.0, z_low), normal=(0.0, 0.0, 1.0), penalty=penalty,
                          damping=contact_damping, friction=friction)
    gstate = ground_state(ground, offset=-0.05)
    rim = model.body_index("rim")
    mass = np.asarray(model.node_mass)[:, None]
    force = np.zeros((model.node_count, 3))
    external = np.zeros((model.node_count, 3))
    names = ("time", "pressure", "crown_growth", "ground_offset", "vertical_force", "rim_force",
             "contact_area", "kinetic", "internal", "hourglass")
    hist = {k: [] for k in names}
    next_sample = [0.0]
    window = np.zeros(3)  # time integrals of ground force z, rim force z, and the time
    last = {}

    def advance(t_end: float, alpha: float, offset_of_t=None, stop=None):
        while state.time < t_end - 1e-12:
            h = min(state.stable_time_step, t_end - state.time)
            if offset_of_t is not None:
                gstate.offset, gstate.speed = offset_of_t(state.time)
            contact = ground_forces(ground, gstate, state.x, state.v, h, out=force)
            np.multiply(mass, state.v, out=external)
            np.multiply(external, -alpha, out=external)
            np.add(external, force, out=external)
            step(model, state, h, external_force=external)
            last["contact"] = contact
            fz = float(contact.reaction[2])
            window[0] += h * fz
            window[1] += h * float(state.body_force[rim, 2])
            window[2] += h
            if state.time >= next_sample[0]:
                next_sample[0] += sample_interval
                for k, v in zip(names, (state.time, pressure * min(1.0, state.time / inflation_time),
                                        crown_radius(tire, state.x) - p.outer_radius, gstate.offset, fz,
                                        float(state.body_force[rim, 2]), contact.contact_area,
                                        state.energy_kinetic, state.energy_internal, state.energy_hourglass)):
                    hist[k].append(v)
                if progress is not None:
                    progress({k: hist[k][-1] for k in names}, state)
                if stop is not None and stop():
                    return True
        return False

    # 1. inflation and hold
    advance(inflation_time, inflation_damping)
    hg_end_ramp = state.energy_hourglass / max(state.energy_internal, 1e-300)
    advance(inflation_time + 0.5 * hold_time, inflation_damping)
    g_mid = crown_radius(tire, state.x) - p.outer_radius
    advance(inflation_time + hold_time, inflation_damping)
    growth = crown_radius(tire, state.x) - p.outer_radius
    summary = {
        "elements": model.element_count, "nodes": model.node_count, "mass": tire.mass(),
        "mass_scaling": model.mass_scaling, "time_step_initial": dt0,
        "inflation_pressure": pressure, "inflation_time": inflation_time, "hold_time": hold_time,
        "inflation_damping": inflation_damping, "load_damping": load_damping, "target_load": target_load,
        "contact_penalty": penalty, "contact_damping": contact_damping, "friction": friction,
        "crown_growth": growth, "crown_growth_change_last_half_hold": growth - g_mid,
        "section_width_inflated": float(np.ptp(state.x[:, 1])),
        "inflated_kinetic": state.energy_kinetic, "inflated_internal": state.energy_internal,
        "inflated_hourglass": state.energy_hourglass, "hourglass_ratio_end_of_ramp": hg_end_ramp,
        "hourglass_ratio_inflated": state.energy_hourglass / state.energy_internal,
        "inflated_hourglass_by_set": {n: float(state.element_hourglass_energy[i].sum())
                                      for n, i in tire.mesh.element_sets.items()},
        "inflated_internal_by_set": {n: float(state.element_internal_energy[i].sum())
                                     for n, i in tire.mesh.element_sets.items()},
    }
    # 2. ramp loading
    t0 = state.time
    offset0 = float(state.x[:, 2].min()) - z_low  # plane touching the lowest node
    n_load = len(hist["time"])

    def profile(t):
        u = min(max((t - t0) / acceleration_time, 0.0), 1.0)
        # speed ramps up as smoothstep(u); offset = integral of the speed
        dist = load_speed * acceleration_time * (u ** 3 - 0.5 * u ** 4) + load_speed * max(t - t0 - acceleration_time, 0.0)
        return offset0 + dist, load_speed * u * u * (3.0 - 2.0 * u)

    def stop():
        return hist["rim_force"][-1] >= overshoot * target_load or hist["ground_offset"][-1] - offset0 >= max_deflection

    advance(t0 + 0.5 * acceleration_time + max_deflection / load_speed, load_damping, profile, stop)
    # 3. hold at the final deflection
    final_offset = gstate.offset

    def held(t):
        return final_offset, 0.0

    t1 = state.time
    advance(t1 + 0.5 * final_hold, inflation_damping, held)
    window[:] = 0.0
    advance(t1 + final_hold, inflation_damping, held)
    contact = last["contact"]
    settled = {"deflection": final_offset - offset0, "vertical_force": window[0] / window[2],
               "rim_force": window[1] / window[2], "kinetic": state.energy_kinetic}
    patch = contact_patch(ground, contact, state.x)
    h = {k: np.array(v) for k, v in hist.items()}
    ramp = slice(n_load, None)
    d = h["ground_offset"][ramp] - offset0
    f_rim = h["rim_force"][ramp]
    f_gr = h["vertical_force"][ramp]
    moving = h["time"][ramp] <= t1 + 1e-12
    d, f_rim, f_gr = d[moving], f_rim[moving], f_gr[moving]
    summary.update({
        "load_speed": load_speed, "settled": settled, "patch_settled": patch,
        "steps": state.step_count, "time_step_mean": state.time / state.step_count,
        "energy_balance_error": state.balance_error, "simulated_time": state.time,
    })
    if f_rim.max() >= target_load:
        i = int(np.argmax(f_rim >= target_load))
        delta = float(np.interp(target_load, f_rim[i - 1:i + 1], d[i - 1:i + 1]))
        near = (f_rim > 0.8 * target_load) & (f_rim < 1.2 * target_load)
        slope = float(np.polyfit(d[near], f_rim[near], 1)[0]) if near.sum() >= 3 else float("nan")
        i_g = int(np.argmax(f_gr >= target_load)) if f_gr.max() >= target_load else None
        summary.update({
            "deflection_at_target": delta, "secant_stiffness": target_load / delta, "tangent_stiffness": slope,
            "deflection_at_target_ground_force": (float(np.interp(target_load, f_gr[i_g - 1:i_g + 1], d[i_g - 1:i_g + 1]))
                                                  if i_g else float("nan")),
            # settled point vs the ramp curve at the same deflection: how quasi-static the ramp is
            "ramp_rim_force_at_settled_deflection": float(np.interp(settled["deflection"], d, f_rim)),
        })
    summary["wall_s"] = _time.perf_counter() - t_wall
    curve = {"deflection": d, "rim_force": f_rim, "vertical_force": f_gr,
             "contact_area": h["contact_area"][ramp][moving]}
    return {"history": h, "curve": curve, "summary": summary}
