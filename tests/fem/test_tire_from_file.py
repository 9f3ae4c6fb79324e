"""Tire models from files (issue 19 §1, rutlab.fem.tire.from_file): the generated tire, smooth and
lugged, written to Abaqus .inp and read back is the same model (node positions, element sets,
materials, fibre frames, surfaces, and the built FE model's arrays), in m or in mm with
tire.mesh_scale; the derived outer surface is the generator's; and every validation error names
the key, the offending file ids and what is expected."""

import numpy as np
import pytest
from fem_helpers import SMALL_TIRE as SMALL

from rutlab.core.errors import InputError
from rutlab.fem.mesh_io import write_hex_mesh
from rutlab.fem.tire import (
    SetMaterial,
    TireParameters,
    build_tire_model,
    default_set_materials,
    generate_tire,
    read_tire,
)
from rutlab.fem.tire.materials import CARCASS, TREAD

LUGGED = TireParameters(circumferential_elements=16, crown_elements=1, shoulder_elements=1,
                        lower_sidewall_elements=2, lug_count=8, lug_width=0.17, lug_angle=np.radians(15.0))


def faces(a):
    return sorted(map(tuple, np.sort(a, axis=1).tolist()))


@pytest.fixture(scope="module", params=["smooth", "lugged"])
def written(request, tmp_path_factory):
    tire = generate_tire(SMALL if request.param == "smooth" else LUGGED)
    path = tmp_path_factory.mktemp("tire") / f"{request.param}.inp"
    write_hex_mesh(path, tire.mesh)
    return tire, path


def test_round_trip_is_the_same_model(written):
    tire, path = written
    back = read_tire(path, outer_surface="outer")
    np.testing.assert_array_equal(back.mesh.node_position, tire.mesh.node_position)
    np.testing.assert_array_equal(back.mesh.element_nodes, tire.mesh.element_nodes)
    assert set(back.materials) == {n for n, v in tire.mesh.element_sets.items() if v.size}
    for name, idx in back.mesh.element_sets.items():
        np.testing.assert_array_equal(idx, tire.mesh.element_sets[name])
        assert back.materials[name] == tire.materials[name]
    for name in ("inner", "outer"):
        np.testing.assert_array_equal(back.mesh.surfaces[name], tire.mesh.surfaces[name])
    np.testing.assert_array_equal(back.mesh.node_sets["bead"], tire.mesh.node_sets["bead"])
    np.testing.assert_array_equal(back.element_frame, tire.element_frame)     # the generator's frames, bit for bit
    assert back.rim_radius == tire.rim_radius and back.cord_sets() == ("carcass", "belt1", "belt2")
    # the derived outer surface (free faces, less the inner surface and the faces on the rim) is the generator's
    assert faces(read_tire(path).mesh.surfaces["outer"]) == faces(tire.mesh.surfaces["outer"])
    a = build_tire_model(tire, pressure_table=0.35e6)
    b = build_tire_model(back, pressure_table=0.35e6)
    for key in ("node_mass", "element_volume", "element_frame", "material_param", "face_nodes", "body_node",
                "body_inertia", "element_step_factor"):
        np.testing.assert_array_equal(getattr(b, key), getattr(a, key), err_msg=key)


def test_a_mesh_in_mm_is_scaled(tmp_path):
    mesh = generate_tire(SMALL).mesh
    mesh.node_position *= 1e3
    write_hex_mesh(tmp_path / "mm.inp", mesh)
    back = read_tire(tmp_path / "mm.inp", scale=1e-3)
    ref = generate_tire(SMALL)
    np.testing.assert_allclose(back.mesh.node_position, ref.mesh.node_position, rtol=1e-15, atol=1e-16)
    np.testing.assert_allclose(back.element_frame, ref.element_frame, atol=1e-12)


def test_material_table_with_other_set_names(tmp_path):
    tire = generate_tire(SMALL)
    mesh = tire.mesh
    mesh.element_sets = {"RUBBER": np.concatenate([mesh.element_sets[n] for n in ("tread", "sidewall", "bead")]),
                         "PLY": mesh.element_sets["carcass"],
                         "BELTS": np.concatenate([mesh.element_sets["belt1"], mesh.element_sets["belt2"]])}
    mesh.node_sets = {"RIM": mesh.node_sets["bead"]}
    mesh.surfaces = {"CAVITY": mesh.surfaces["inner"]}
    write_hex_mesh(tmp_path / "other.inp", mesh)
    belt = default_set_materials()["belt1"].material
    back = read_tire(tmp_path / "other.inp", {"RUBBER": SetMaterial(TREAD), "PLY": SetMaterial(CARCASS, np.pi / 2),
                                              "BELTS": SetMaterial(belt, np.radians(30.0))},
                     bead_set="RIM", inner_surface="CAVITY")
    ply = back.mesh.element_sets["PLY"]
    np.testing.assert_array_equal(back.element_frame[ply], tire.element_frame[ply])
    # a belt cord at 30 deg from the circumferential direction, in the layer plane
    e = back.mesh.element_sets["BELTS"]
    c = back.mesh.node_position[back.mesh.element_nodes[e]].mean(axis=1)
    circ = np.column_stack([c[:, 2], np.zeros(len(e)), -c[:, 0]]) / np.hypot(c[:, 0], c[:, 2])[:, None]
    np.testing.assert_allclose(np.abs(np.einsum("ei,ei->e", back.element_frame[e, 0], circ)), np.cos(np.radians(30)),
                               atol=2e-3)
    assert back.cord_sets() == ("PLY", "BELTS")


def _ring(tmp_path, name, edit=None):
    """A small smooth tire as .inp text with an optional edit of its mesh."""
    tire = generate_tire(SMALL)
    if edit is not None:
        edit(tire.mesh)
    path = tmp_path / f"{name}.inp"
    write_hex_mesh(path, tire.mesh)
    return path


def test_errors_name_the_key_and_the_file_ids(tmp_path):
    good = _ring(tmp_path, "good")
    with pytest.raises(InputError, match=r"tire.materials.*an element set of the mesh"):
        read_tire(good, {"TREAD": SetMaterial(TREAD)})
    # elements in no set: file ids are 1-based element numbers
    m = dict(default_set_materials())
    del m["belt2"]
    belt2 = generate_tire(SMALL).mesh.element_sets["belt2"]
    with pytest.raises(InputError, match=rf"elements \[{belt2[0] + 1}, {belt2[1] + 1}, .* are in none of") as e:
        read_tire(good, m)
    assert "elements without a material" in str(e.value)

    def overlap(mesh):
        mesh.element_sets["bead"] = np.union1d(mesh.element_sets["bead"], mesh.element_sets["carcass"][:3])
    with pytest.raises(InputError, match=r"in two mapped sets.*is in \['bead', 'carcass'\]"):
        read_tire(_ring(tmp_path, "two", overlap))
    with pytest.raises(InputError, match="a cord angle or frames from the file for an orthotropic set"):
        read_tire(good, {n: SetMaterial(v.material, None) for n, v in default_set_materials().items()})

    def invert(mesh):
        mesh.element_nodes[5] = mesh.element_nodes[5][[4, 5, 6, 7, 0, 1, 2, 3]]
    with pytest.raises(InputError, match=r"mesh.element \[6\].*inverted or degenerate"):
        read_tire(_ring(tmp_path, "inverted", invert))

    def collapse(mesh):
        mesh.node_position[mesh.element_nodes[7, 1]] = mesh.node_position[mesh.element_nodes[7, 0]]
    with pytest.raises(InputError, match=r"mesh.element \[.*8.*\].*inverted or degenerate"):
        read_tire(_ring(tmp_path, "degenerate", collapse))
    with pytest.raises(InputError, match=r"tire.bead_set.*a node set of good.inp"):
        read_tire(good, bead_set="rim")
    with pytest.raises(InputError, match=r"tire.inner_surface.*a surface of good.inp: \['inner', 'outer'\]"):
        read_tire(good, inner_surface="cavity")

    def gap(mesh):      # the bead nodes of a quarter of the ring dropped from the set
        x = mesh.node_position[mesh.node_sets["bead"]]
        theta = np.arctan2(x[:, 0], x[:, 2])
        mesh.node_sets["bead"] = mesh.node_sets["bead"][(theta < 0.0) | (theta > np.pi / 2)]
    with pytest.raises(InputError, match=r"tire.bead_set.*a gap of 135 deg between bead nodes \d+ \(-22.5 deg\) and \d+ \(112.5 deg\).*a closed ring"):
        read_tire(_ring(tmp_path, "gap", gap))

    def shift(mesh):
        mesh.node_position[:, 0] += 0.01
    with pytest.raises(InputError, match=r"bead ring centred at \(0.00998, .*y axis through the origin"):
        read_tire(_ring(tmp_path, "shifted", shift))

    def tilt(mesh):
        a = np.radians(2.0)
        rot = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
        mesh.node_position[:] = mesh.node_position @ rot.T
    with pytest.raises(InputError, match=r"axis tilted 2 deg from y"):
        read_tire(_ring(tmp_path, "tilted", tilt))


def test_lugged_outer_surface_has_the_lug_tops_and_sides():
    p = LUGGED
    tire = generate_tire(p)
    smooth = generate_tire(SMALL)
    lug = np.flatnonzero(tire.section_index[:, 1] == p.layer_count)
    assert lug.size > 0 and set(lug) <= set(tire.mesh.element_sets["tread"].tolist())
    np.testing.assert_array_equal(tire.mesh.node_position[:smooth.mesh.node_count], smooth.mesh.node_position)
    outer = set(faces(tire.mesh.surfaces["outer"]))
    en = tire.mesh.element_nodes
    tops = faces(en[lug][:, [2, 3, 7, 6]])
    assert set(tops) <= outer                      # every lug top
    covered = faces(en[lug][:, [0, 1, 5, 4]])      # the tread faces under the lugs are inside now
    assert not set(covered) & outer
    # lug sides: every face of a lug element that no other element shares
    side = [f for e in lug for f in faces(en[e][[[0, 3, 2, 1], [4, 5, 6, 7], [0, 4, 7, 3], [1, 2, 6, 5]]])]
    free = [f for f in side if side.count(f) == 1]
    assert set(free) <= outer and len(free) > 0
    assert len(outer) == len(smooth.mesh.surfaces["outer"]) - len(covered) + len(tops) + len(free)
    # heights: the lug tops stand lug_height above the tread along the wall's grid lines
    r = np.hypot(tire.mesh.node_position[:, 0], tire.mesh.node_position[:, 2])
    assert r.max() == pytest.approx(p.outer_radius + p.lug_height, rel=1e-12)
    # each lug covers faces within its band only: 8 separate lugs (gaps between them)
    assert tire.mass() > smooth.mass()


def test_lug_width_below_one_element_is_an_error():
    with pytest.raises(InputError, match="tire.lug_width.*at least one tread element"):
        generate_tire(TireParameters(circumferential_elements=16, crown_elements=1, shoulder_elements=1,
                                     lower_sidewall_elements=2, lug_count=7, lug_width=0.05))
    with pytest.raises(InputError, match="tire.lug_width.*below the lug pitch"):
        TireParameters(lug_count=20, lug_width=0.2)
