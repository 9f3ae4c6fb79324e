"""Import of user hexahedral meshes (rutlab.fem.mesh_io): Abaqus .inp written here, Gmsh .msh
written by meshio, round trip of the generated tire, and the error messages."""

import meshio
import numpy as np
import pytest

from rutlab.core.errors import InputError
from rutlab.fem.mesh_io import element_volume, map_materials, read_hex_mesh, write_hex_mesh
from rutlab.fem.tire import TireParameters, generate_tire

# two unit cubes side by side along x (Abaqus ids 1-based, node 99 unused by any element)
INP = """*HEADING
two C3D8 bricks
*NODE
1, 0., 0., 0.
2, 1., 0., 0.
3, 1., 1., 0.
4, 0., 1., 0.
5, 0., 0., 1.
6, 1., 0., 1.
7, 1., 1., 1.
8, 0., 1., 1.
9, 2., 0., 0.
10, 2., 1., 0.
11, 2., 0., 1.
12, 2., 1., 1.
99, 5., 5., 5.
*ELEMENT, TYPE=C3D8, ELSET=TREAD
1, 1, 2, 3, 4, 5, 6, 7, 8
*ELEMENT, TYPE=C3D8R
2, 2, 9, 10, 3,
   6, 11, 12, 7
*ELSET, ELSET=BELT1
2
*NSET, NSET=BEAD
1, 4, 5, 8
*SURFACE, TYPE=ELEMENT, NAME=OUTER
TREAD, S2
2, S4
*SURFACE, NAME=BOTTOM
TREAD, S1
BELT1, S1
"""


def outward(mesh, name):
    """normal . (face centroid - owning element centroid) for every face of a surface."""
    x = mesh.node_position
    faces = mesh.surfaces[name]
    out = []
    for f in faces:
        owner = [e for e in range(mesh.element_count) if set(f) <= set(mesh.element_nodes[e])][0]
        n = np.cross(x[f[1]] - x[f[0]], x[f[3]] - x[f[0]])
        out.append(n @ (x[f].mean(0) - x[mesh.element_nodes[owner]].mean(0)))
    return np.array(out)


def test_abaqus_inp_sets_and_surfaces(tmp_path):
    path = tmp_path / "bricks.inp"
    path.write_text(INP)
    mesh = read_hex_mesh(path)
    assert mesh.element_count == 2
    assert mesh.node_count == 12  # node 99 dropped: no element uses it
    np.testing.assert_allclose(element_volume(mesh.node_position, mesh.element_nodes), [1.0, 1.0], rtol=1e-12)
    assert mesh.element_sets["TREAD"].tolist() == [0]
    assert mesh.element_sets["BELT1"].tolist() == [1]
    np.testing.assert_allclose(mesh.node_position[mesh.node_sets["BEAD"], 0], 0.0)
    # OUTER: S2 of element 1 (top, z = 1) and S4 of element 2 (x = 2 face)
    x = mesh.node_position
    outer = mesh.surfaces["OUTER"]
    assert outer.shape == (2, 4)
    np.testing.assert_allclose(x[outer[0], 2], 1.0)
    np.testing.assert_allclose(x[outer[1], 0], 2.0)
    assert np.all(outward(mesh, "OUTER") > 0) and np.all(outward(mesh, "BOTTOM") > 0)
    np.testing.assert_allclose(x[mesh.surfaces["BOTTOM"], 2], 0.0)
    # node set of each surface (for a rim / ground node set)
    assert set(mesh.node_sets["BOTTOM"].tolist()) == set(np.flatnonzero(x[:, 2] == 0.0).tolist())


def test_gmsh_msh_written_by_meshio(tmp_path):
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1],
                    [0, 1, 1], [2, 0, 0], [2, 1, 0], [2, 0, 1], [2, 1, 1]], float)
    hexes = np.array([[0, 1, 2, 3, 4, 5, 6, 7], [1, 8, 9, 2, 5, 10, 11, 6]])
    quads = np.array([[4, 5, 6, 7], [5, 6, 11, 10]])  # top faces, one given clockwise
    lines = np.array([[0, 1]])  # boundary line in no physical group: ignored
    m = meshio.Mesh(pts, [("hexahedron", hexes), ("quad", quads), ("line", lines)],
                    cell_data={"gmsh:physical": [np.array([1, 2]), np.array([3, 3]), np.array([0])],
                               "gmsh:geometrical": [np.array([1, 2]), np.array([1, 1]), np.array([1])]},
                    field_data={"sidewall": np.array([1, 3]), "carcass": np.array([2, 3]),
                                "outer": np.array([3, 2])})
    path = tmp_path / "bricks.msh"
    m.write(path, file_format="gmsh22", binary=False)
    mesh = read_hex_mesh(path)
    assert mesh.element_sets["sidewall"].tolist() == [0]
    assert mesh.element_sets["carcass"].tolist() == [1]
    assert mesh.surfaces["outer"].shape == (2, 4)
    assert np.all(outward(mesh, "outer") > 0)  # re-oriented outward whatever the file order
    np.testing.assert_allclose(mesh.node_position[mesh.surfaces["outer"], 2], 1.0)


def test_round_trip_of_generated_tire(tmp_path):
    tire = generate_tire(TireParameters(circumferential_elements=16, crown_elements=1,
                                        shoulder_elements=1, lower_sidewall_elements=2))
    path = tmp_path / "tire.inp"
    write_hex_mesh(path, tire.mesh)
    mesh = read_hex_mesh(path)
    np.testing.assert_allclose(mesh.node_position, tire.mesh.node_position, rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(mesh.element_nodes, tire.mesh.element_nodes)
    for name, idx in tire.mesh.element_sets.items():
        np.testing.assert_array_equal(mesh.element_sets[name], idx)
    np.testing.assert_array_equal(mesh.node_sets["bead"], tire.mesh.node_sets["bead"])
    sets = map_materials(mesh, tire.materials)
    assert sum(v.size for v in sets.values()) == mesh.element_count


def test_errors(tmp_path):
    with pytest.raises(InputError, match="mesh.path"):
        read_hex_mesh(tmp_path / "missing.inp")
    tet = meshio.Mesh(np.eye(4, 3), [("tetra", np.array([[0, 1, 2, 3]]))])
    tet.write(tmp_path / "tet.msh", file_format="gmsh22", binary=False)
    with pytest.raises(InputError, match="8-node hexahedra only"):
        read_hex_mesh(tmp_path / "tet.msh")
    # inverted element: top and bottom faces swapped
    bad = INP.replace("1, 1, 2, 3, 4, 5, 6, 7, 8", "1, 5, 6, 7, 8, 1, 2, 3, 4")
    (tmp_path / "bad.inp").write_text(bad)
    with pytest.raises(InputError, match="positive-volume"):
        read_hex_mesh(tmp_path / "bad.inp")
    (tmp_path / "b.inp").write_text(INP)
    mesh = read_hex_mesh(tmp_path / "b.inp")
    with pytest.raises(InputError, match="an element set of the mesh"):
        map_materials(mesh, {"TREAD": 1, "sidewall": 2})
    with pytest.raises(InputError, match="without a material"):
        map_materials(mesh, {"TREAD": 1})
    bad_surf = INP.replace("2, S4", "2, S9")
    (tmp_path / "c.inp").write_text(bad_surf)
    with pytest.raises(InputError, match="S1..S6"):
        read_hex_mesh(tmp_path / "c.inp")
