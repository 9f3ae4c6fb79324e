"""Parametric 37x12.5R16.5 tire mesh (rutlab.fem.tire): geometry, validity, sets, frames.

Reference dimensions: outer radius 445 mm and section width 310 mm (Guo et al., seed paper,
paper-data.md §2 [B]); rim radius 16.5 in / 2 = 209.55 mm; rim width 0.254 m (Chrono HMMWV ANCF
tire, paper-data.md §3.2 [T]); tire mass 37.6 kg (Chrono HMMWV tire models, paper-data.md §2 [T]).
"""

import numpy as np
import pytest

from rutlab.core.errors import InputError
from rutlab.fem.mesh_io import element_jacobians
from rutlab.fem.tire import MATERIAL_SETS, TireParameters, generate_tire, outer_segments
from rutlab.fem.materials import MooneyRivlin, Orthotropic
from rutlab.fem.tire.materials import DEFAULT_MATERIALS, SOURCES


@pytest.fixture(scope="module")
def tire():
    return generate_tire()


def radius(x):
    return np.hypot(x[:, 0], x[:, 2])


def test_dimensions(tire):
    x = tire.mesh.node_position
    np.testing.assert_allclose(radius(x).max(), 0.445, rtol=1e-12)
    np.testing.assert_allclose(np.abs(x[:, 1]).max(), 0.310 / 2, rtol=1e-12)
    np.testing.assert_allclose(radius(x).min(), 0.20955, rtol=1e-12)
    bead = tire.mesh.node_sets["bead"]
    # bead seat at the rim radius, between the bead toe and the heel at y = +-rim_width/2
    seat = bead[np.isclose(radius(x[bead]), 0.20955)]
    np.testing.assert_allclose(np.abs(x[seat, 1]).max(), 0.254 / 2, rtol=1e-12)
    assert radius(x[bead]).max() <= 0.20955 + 0.020 + 1e-12  # no bead node above the flange
    np.testing.assert_allclose(radius(x[tire.mesh.node_sets["crown_line"]]), 0.445, rtol=1e-12)
    np.testing.assert_allclose(x[tire.mesh.node_sets["crown_line"], 1], 0.0, atol=1e-15)


def test_counts_sets_and_positive_volume(tire):
    p = tire.parameters
    m = tire.mesh
    assert m.element_count == p.circumferential_elements * p.section_count * p.layer_count == 4320
    assert m.node_count == p.circumferential_elements * (p.section_count + 1) * (p.layer_count + 1)
    assert set(m.element_sets) == set(MATERIAL_SETS)
    count = np.zeros(m.element_count, int)
    for name in MATERIAL_SETS:
        assert m.element_sets[name].size > 0, name
        np.add.at(count, m.element_sets[name], 1)
    assert np.all(count == 1)  # partition: one material per element
    assert element_jacobians(m.node_position, m.element_nodes).min() > 0.0
    assert np.unique(m.element_nodes).size == m.node_count  # no orphan node


@pytest.mark.parametrize("kw", [
    dict(circumferential_elements=120, crown_elements=6, shoulder_elements=6, lower_sidewall_elements=4,
         bead_elements=2, rubber_layers=4),
    dict(circumferential_elements=12, crown_elements=1, shoulder_elements=1, lower_sidewall_elements=1,
         bead_elements=1, rubber_layers=1),
    dict(tread_thickness=0.025, sidewall_thickness=0.015, bead_width=0.04, belt_width=0.2),
    dict(max_width_height_ratio=0.4, crown_flat_width=0.05, flange_height=0.03),
])
def test_variants_have_positive_jacobians(kw):
    t = generate_tire(TireParameters(**kw))
    assert element_jacobians(t.mesh.node_position, t.mesh.element_nodes).min() > 0.0


def test_for_element_count():
    for target in (2000, 20000, 100000):
        p = TireParameters.for_element_count(target)
        assert abs(p.element_count - target) / target < 0.15, (target, p.element_count)


def test_surfaces_point_out_of_the_body(tire):
    m = tire.mesh
    x = m.node_position
    for name in ("inner", "outer"):
        seg, normal = outer_segments(m, surface=name)
        owner_j = 0 if name == "inner" else tire.parameters.layer_count - 1
        np.testing.assert_allclose(np.linalg.norm(normal, axis=1), 1.0, rtol=1e-12)
        # right-hand normal agrees with the bilinear normal, and points away from the element
        rh = np.cross(x[seg[:, 1]] - x[seg[:, 0]], x[seg[:, 3]] - x[seg[:, 0]])
        assert np.all(np.einsum("ij,ij->i", rh, normal) > 0)
        elems = np.flatnonzero(tire.section_index[:, 1] == owner_j)
        centre = x[m.element_nodes].mean(axis=1)
        cen_face = x[seg].mean(axis=1)
        # each face's owner: the element of that layer sharing all four nodes
        lookup = {tuple(sorted(m.element_nodes[e, [0, 1, 5, 4] if name == "inner" else [2, 3, 7, 6]])): e for e in elems}
        owner = np.array([lookup[tuple(sorted(f))] for f in seg])
        assert np.all(np.einsum("ij,ij->i", normal, cen_face - centre[owner]) > 0)
    # the inner surface faces the cavity: on the crown line its normal points to the axle
    seg, normal = outer_segments(m, surface="inner")
    c = x[seg].mean(axis=1)
    top = np.abs(c[:, 1]) < 0.02
    radial = np.column_stack([c[top, 0], np.zeros(top.sum()), c[top, 2]])
    radial /= np.linalg.norm(radial, axis=1)[:, None]
    assert np.all(np.einsum("ij,ij->i", normal[top], radial) < -0.99)


def test_segments_follow_current_coordinates(tire):
    m = tire.mesh
    a = 0.3
    R = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    seg0, n0 = outer_segments(m)
    seg1, n1 = outer_segments(m, m.node_position @ R.T + [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(seg0, seg1)
    np.testing.assert_allclose(n1, n0 @ R.T, atol=1e-12)


def test_fibre_frames(tire):
    m = tire.mesh
    f = tire.element_frame
    assert f.shape == (m.element_count, 3, 3)
    np.testing.assert_allclose(np.einsum("eij,ekj->eik", f, f), np.broadcast_to(np.eye(3), f.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(f), 1.0, atol=1e-12)
    x = m.node_position
    centre = x[m.element_nodes].mean(axis=1)
    # circumferential unit vector at the element centre (rotation about +y; x = r sin, z = r cos)
    e_c = np.column_stack([centre[:, 2], np.zeros(len(centre)), -centre[:, 0]])
    e_c /= np.linalg.norm(e_c, axis=1)[:, None]
    cos_c = np.abs(np.einsum("ij,ij->i", f[:, 0], e_c))
    carcass = m.element_sets["carcass"]
    assert cos_c[carcass].max() < 0.02  # radial cords: normal to the circumferential direction
    # belts: 20 deg to the circumferential direction (the frame is built on the element's own
    # circumferential edge, which differs from the centre tangent by the half element angle)
    half = np.pi / tire.parameters.circumferential_elements
    for name in ("belt1", "belt2"):
        idx = m.element_sets[name]
        ang = np.degrees(np.arccos(np.clip(cos_c[idx], -1, 1)))
        np.testing.assert_allclose(ang, 20.0, atol=np.degrees(half) * 0.05 + 1e-6)
        # one winding sense per belt: the cord's meridian component has one sign in the set
        e_m = np.cross(f[idx, 2], e_c[idx])  # in-plane meridian direction
        sgn = np.sign(np.einsum("ij,ij->i", f[idx, 0], e_m))
        assert np.all(sgn == sgn[0])
    # +20 deg for belt1 and -20 deg for belt2: opposite senses
    b1 = f[m.element_sets["belt1"], 0]
    b2 = f[m.element_sets["belt2"], 0]
    e_m1 = np.cross(f[m.element_sets["belt1"], 2], e_c[m.element_sets["belt1"]])
    e_m2 = np.cross(f[m.element_sets["belt2"], 2], e_c[m.element_sets["belt2"]])
    assert np.sign(np.einsum("ij,ij->i", b1, e_m1)[0]) == -np.sign(np.einsum("ij,ij->i", b2, e_m2)[0])


def test_mass_against_chrono_hmmwv_tire(tire):
    # Chrono HMMWV tire models: 37.6 kg.  Our smooth tire has no tread pattern blocks, a buffed
    # radius (445 vs 470 mm) and no separate bead-wire steel, so it must be lighter, but within 20 %.
    mass = tire.mass()
    assert 0.8 * 37.6 < mass < 37.6, mass


def test_materials_are_documented_and_consistent():
    mats = DEFAULT_MATERIALS.by_set()
    assert set(mats) == set(MATERIAL_SETS)
    for name in mats:
        assert SOURCES[name], name
    for name in ("tread", "sidewall", "bead"):
        assert isinstance(mats[name], MooneyRivlin)
        assert 1e6 <= mats[name].shear_modulus <= 5e6  # paper-data.md 3.2: 1-2 MPa, apex harder
        np.testing.assert_allclose(mats[name].bulk / mats[name].shear_modulus, 100.0)
    for name in ("carcass", "belt1", "belt2"):
        assert isinstance(mats[name], Orthotropic)
    # carcass keeps Chrono's membrane stiffness E1 t = 7.56 GPa x 0.5 mm over our 2 mm layer
    np.testing.assert_allclose(mats["carcass"].e1 * 2e-3, 7.56e9 * 0.5e-3, rtol=0.01)


def test_parameter_errors():
    with pytest.raises(InputError, match="tire.circumferential_elements"):
        TireParameters(circumferential_elements=6)
    with pytest.raises(InputError, match="tire.rim_radius"):
        TireParameters(rim_radius=0.43)
    with pytest.raises(InputError, match="tire.rim_width"):
        TireParameters(rim_width=0.4)
    with pytest.raises(InputError, match="tire.sidewall_thickness"):
        TireParameters(sidewall_thickness=0.003)
    with pytest.raises(InputError, match="tire.tread_thickness"):
        TireParameters(tread_thickness=-0.01)
    with pytest.raises(InputError, match="elements"):
        TireParameters.for_element_count(10)
