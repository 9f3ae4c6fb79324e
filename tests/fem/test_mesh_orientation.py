"""Fibre frames per element from a mesh file (issue 19 §1, rutlab.fem.mesh_orientation).

References: the Abaqus rectangular local system by coordinates (Abaqus Analysis User's Guide,
"Orientations"): e1 along a, e2 in the plane of a and b, e3 = e1 x e2; the optional second data
line rotates the system about one local axis.  Checked against: the generator's own frames
written out and read back (to round-off, 1e-15), the rotation line against the cord-angle
formula of ``fibre_frames`` (a1 = cos t + sin n x t), hand-computed frames of a brick, and the
Gmsh cell-data path against the same frames."""

import math

import meshio
import numpy as np
import pytest
from fem_helpers import SMALL_TIRE as SMALL

from rutlab.core.errors import InputError
from rutlab.fem.mesh_io import read_hex_cell_data, read_hex_mesh_ids, write_hex_mesh
from rutlab.fem.mesh_orientation import FIELDS, frames_from_points, read_set_frames
from rutlab.fem.tire import (
    SetMaterial,
    build_tire_model,
    default_set_materials,
    generate_tire,
    read_tire,
)
from rutlab.fem.tire.from_file import file_fibre_frames


def _from_file(names=None):
    """The default set materials with the cord sets' frames from the file."""
    return {n: SetMaterial(m.material, frames_from_file=True) if m.cord_angle is not None and
            (names is None or n in names) else m for n, m in default_set_materials().items()}


@pytest.fixture(scope="module")
def tire():
    return generate_tire(SMALL)


def test_generated_frames_round_trip_through_abaqus_orientations(tire, tmp_path):
    frames = {s: tire.element_frame[tire.mesh.element_sets[s]] for s in tire.cord_sets()}
    path = tmp_path / "tire.inp"
    write_hex_mesh(path, tire.mesh, element_frames=frames)
    text = path.read_text()
    assert text.count("*DISTRIBUTION, NAME=") == text.count("*SOLID SECTION") == 3
    back = read_tire(path, _from_file(), outer_surface="outer")
    np.testing.assert_allclose(back.element_frame, tire.element_frame, rtol=0.0, atol=1e-15)
    a = build_tire_model(tire, pressure_table=0.35e6)
    b = build_tire_model(back, pressure_table=0.35e6)
    np.testing.assert_allclose(b.element_frame, a.element_frame, rtol=0.0, atol=1e-15)
    np.testing.assert_array_equal(b.material_param, a.material_param)


def test_rotation_line_is_the_cord_angle(tire, tmp_path):
    """Frames (t, n x t, n) at cord angle 0 per element, turned by '3, 20.' in the file, are the
    frames of cord angle 20 deg (fibre_frames: a1 = cos(20) t + sin(20) n x t)."""
    mesh = tire.mesh
    base = file_fibre_frames(mesh, np.zeros(mesh.element_count), mesh.node_sets["bead"])
    idx = mesh.element_sets["belt1"]
    path = tmp_path / "turned.inp"
    write_hex_mesh(path, mesh, element_frames={"belt1": base[idx]})
    path.write_text(path.read_text().replace("belt1_ORI_DIST\n3, 0.", "belt1_ORI_DIST\n3, 20."))
    turned = read_tire(path, _from_file(["belt1"]), outer_surface="outer")
    angle = dict(_from_file(["belt1"]))
    angle["belt1"] = SetMaterial(angle["belt1"].material, math.radians(20.0))
    reference = read_tire(path, angle, outer_surface="outer")
    np.testing.assert_allclose(turned.element_frame[idx], reference.element_frame[idx], rtol=0.0, atol=2e-15)
    # the other cord sets keep their cord angles
    others = np.setdiff1d(np.arange(mesh.element_count), idx)
    np.testing.assert_array_equal(turned.element_frame[others], reference.element_frame[others])


BRICKS = """\
*NODE
1, 0, 0, 0
2, 1, 0, 0
3, 1, 1, 0
4, 0, 1, 0
5, 0, 0, 1
6, 1, 0, 1
7, 1, 1, 1
8, 0, 1, 1
9, 2, 0, 0
10, 2, 1, 0
11, 2, 0, 1
12, 2, 1, 1
*ELEMENT, TYPE=C3D8, ELSET=PLY
11, 1, 2, 3, 4, 5, 6, 7, 8
12, 2, 9, 10, 3, 6, 11, 12, 7
{extra}"""


def _bricks(tmp_path, extra):
    path = tmp_path / "bricks.inp"
    path.write_text(BRICKS.format(extra=extra))
    mesh, _, element_id = read_hex_mesh_ids(path)
    return path, mesh, element_id


def test_one_orientation_for_the_set_with_origin_and_rotation(tmp_path):
    # a = (2, 2, 1) - c, b = (0, 2, 1) - c with c = (1, 1, 1): e1 = (1, 1, 0)/sqrt2, e3 = z,
    # e2 = (-1, 1, 0)/sqrt2; then 45 deg about e3: e1 -> (0, 1, 0), e2 -> (-1, 0, 0)
    path, mesh, ids = _bricks(tmp_path, "*ORIENTATION, NAME=Turned\n2., 2., 1., 0., 2., 1., 1., 1., 1.\n3, 45.\n"
                                        "*SOLID SECTION, ELSET=ply, MATERIAL=CORD, ORIENTATION=TURNED\n")
    f = read_set_frames(path, mesh.element_sets, ids, ["PLY"])["PLY"]
    expected = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(f, np.broadcast_to(expected, (2, 3, 3)), atol=1e-15)


def test_distribution_per_element_and_default(tmp_path):
    dist = ("*DISTRIBUTION TABLE, NAME=T\nCOORD3D, COORD3D\n*DISTRIBUTION, NAME=D, LOCATION=ELEMENT, TABLE=T\n"
            ", 1., 0., 0., 0., 1., 0.\n12, 0., 0., 3., 1., 0., 0.\n"
            "*ORIENTATION, NAME=O\nD\n*SOLID SECTION, ELSET=PLY, MATERIAL=CORD, ORIENTATION=O\n")
    path, mesh, ids = _bricks(tmp_path, dist)
    f = read_set_frames(path, mesh.element_sets, ids, ["PLY"])["PLY"]
    np.testing.assert_allclose(f[0], np.eye(3), atol=1e-15)                  # the default line
    np.testing.assert_allclose(f[1], [[0, 0, 1], [1, 0, 0], [0, 1, 0]], atol=1e-15)   # element 12: e3 = z x x = y


def test_gmsh_cell_data_fibre_a_and_b(tmp_path):
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1],
                    [0, 1, 1], [2, 0, 0], [2, 1, 0], [2, 0, 1], [2, 1, 1]], float)
    hexes = np.array([[0, 1, 2, 3, 4, 5, 6, 7], [1, 8, 9, 2, 5, 10, 11, 6]])
    a = np.array([[0.0, 2.0, 0.0], [1.0, 1.0, 0.0]])
    b = np.array([[0.0, 0.0, 5.0], [0.0, 0.0, 1.0]])
    m = meshio.Mesh(pts, [("hexahedron", hexes)],
                    cell_data={"gmsh:physical": [np.array([1, 1])], "gmsh:geometrical": [np.array([1, 1])],
                               "fibre_a": [a], "fibre_b": [b]},
                    field_data={"ply": np.array([1, 3])})
    path = tmp_path / "bricks.msh"
    m.write(path, file_format="gmsh22", binary=True)      # meshio 5.3 does not read back its ASCII $ElementData
    mesh, _, ids = read_hex_mesh_ids(path)
    f = read_set_frames(path, mesh.element_sets, ids, ["ply"], read_hex_cell_data(path, FIELDS))["ply"]
    np.testing.assert_allclose(f, frames_from_points(a, b), atol=1e-15)
    np.testing.assert_allclose(f[0], [[0, 1, 0], [0, 0, 1], [1, 0, 0]], atol=1e-15)
    with pytest.raises(InputError, match=r"ply\].orientation.*cell data \['fibre_a', 'fibre_b'\]"):
        read_set_frames(path, mesh.element_sets, ids, ["ply"], {})


@pytest.mark.parametrize("extra, match", [
    ("", r"tire.materials\[PLY\].orientation = 'file'.*SOLID SECTION, ELSET=PLY"),
    ("*SOLID SECTION, ELSET=PLY, MATERIAL=C, ORIENTATION=NONE\n", r"ELSET=PLY = 'NONE'.*an \*ORIENTATION"),
    ("*ORIENTATION, NAME=O, DEFINITION=NODES\n1, 2, 3\n*SOLID SECTION, ELSET=PLY, MATERIAL=C, ORIENTATION=O\n",
     "DEFINITION=COORDINATES"),
    ("*ORIENTATION, NAME=O\n1., 0., 0., 2., 0., 0.\n*SOLID SECTION, ELSET=PLY, MATERIAL=C, ORIENTATION=O\n",
     "a point b off the line through a"),
    ("*ORIENTATION, NAME=O\n1., 0., 0., 2.\n*SOLID SECTION, ELSET=PLY, MATERIAL=C, ORIENTATION=O\n",
     "6 or 9 numbers"),
    ("*ORIENTATION, NAME=O\nD\n*SOLID SECTION, ELSET=PLY, MATERIAL=C, ORIENTATION=O\n", "a \\*DISTRIBUTION of the file"),
    (("*DISTRIBUTION, NAME=D, LOCATION=ELEMENT\n12, 1., 0., 0., 0., 1., 0.\n*ORIENTATION, NAME=O\nD\n"
     "*SOLID SECTION, ELSET=PLY, MATERIAL=C, ORIENTATION=O\n"), r"1 elements not listed \(ids 11\)"),
    (("*DISTRIBUTION, NAME=D, LOCATION=ELEMENT\n99, 1., 0., 0., 0., 1., 0.\n*ORIENTATION, NAME=O\nD\n"
     "*SOLID SECTION, ELSET=PLY, MATERIAL=C, ORIENTATION=O\n"), "an element id of the file"),
    (("*DISTRIBUTION, NAME=D, LOCATION=ELEMENT\n, 0., 0., 0., 0., 1., 0.\n*ORIENTATION, NAME=O\nD\n"
     "*SOLID SECTION, ELSET=PLY, MATERIAL=C, ORIENTATION=O\n"), "D element 11 = .*a non-zero point a"),
])
def test_errors_name_the_file_keyword_and_element(tmp_path, extra, match):
    path, mesh, ids = _bricks(tmp_path, extra)
    with pytest.raises(InputError, match=match):
        read_set_frames(path, mesh.element_sets, ids, ["PLY"])


def test_set_material_takes_an_angle_or_the_file_not_both(tire, tmp_path):
    path = tmp_path / "plain.inp"
    write_hex_mesh(path, tire.mesh)
    both = _from_file()
    both["belt1"] = SetMaterial(both["belt1"].material, 0.3, frames_from_file=True)
    with pytest.raises(InputError, match=r"belt1\].cord_angle.*no cord angle where the fibre frames come from the file"):
        read_tire(path, both)
    rubber = _from_file()
    rubber["tread"] = SetMaterial(rubber["tread"].material, frames_from_file=True)
    with pytest.raises(InputError, match=r"tread\].cord_angle.*neither for rubber"):
        read_tire(path, rubber)
    with pytest.raises(InputError, match=r"carcass\].orientation = 'file'.*SOLID SECTION, ELSET=carcass"):
        read_tire(path, _from_file())                          # asked for, but the file has no orientations
