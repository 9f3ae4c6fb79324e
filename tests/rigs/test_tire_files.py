"""The [tire] keys of issue 19 §1 in the soil-bin scenario: a tire mesh file (tire.mesh,
mesh_scale, [[tire.materials]], bead_set, inner_surface, outer_surface) and the generated lugged
tread (tire.lug_*); the errors name the key; and ``rutlab run`` on a tiny bin with the lugged
generated tire and with the same tire read back from an Abaqus .inp file."""

import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from rutlab.core.errors import InputError
from rutlab.fem.mesh_io import write_hex_mesh
from rutlab.fem.tire import generate_tire
from rutlab.fem.tire.materials import BELT, TREAD
from rutlab.rigs.scenario import absolute_paths, load_scenario, scenario_from_dict
from rutlab.rigs.soil_bin import bench, preflight, tire_test

LUGS = {"outer_radius": 0.3, "section_width": 0.3, "elements": 500, "lug_count": 6, "lug_width": 0.16,
        "lug_height": 0.015}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A small lugged tire from the scenario keys, written to lugged.inp (and in mm to lugged_mm.inp)."""
    d = tmp_path_factory.mktemp("tire_files")
    tire = tire_test.tire_mesh(scenario_from_dict({"tire": LUGS}))
    frames = {s: tire.element_frame[tire.mesh.element_sets[s]] for s in tire.cord_sets()}
    write_hex_mesh(d / "lugged.inp", tire.mesh, element_frames=frames)      # the cord frames per element too
    tire.mesh.node_position *= 1e3
    write_hex_mesh(d / "lugged_mm.inp", tire.mesh)
    return d


FROM_FILE = [{"set": "tread", "material": "tread"},
             {"set": "bead", "material": "bead"}, {"set": "carcass", "material": "carcass", "orientation": "file"},
             {"set": "belt1", "material": "belt", "orientation": "file"},
             {"set": "belt2", "material": "belt", "orientation": "file"}]
"""The built-in materials with every cord set's fibre frames read from the file."""


def _file_tire(files, **keys):
    x = generate_tire(tire_test.tire_parameters(scenario_from_dict({"tire": LUGS}))).mesh.node_position
    size = {"outer_radius": float(np.hypot(x[:, 0], x[:, 2]).max()), "section_width": float(np.ptp(x[:, 1]))}
    return scenario_from_dict({"tire": {"mesh": str(files / "lugged.inp"), **size, **keys}})


def test_the_file_tire_is_the_generated_one(files):
    generated = tire_test.tire_mesh(scenario_from_dict({"tire": LUGS}))
    read = tire_test.tire_mesh(_file_tire(files, outer_surface="outer"))
    np.testing.assert_array_equal(read.mesh.node_position, generated.mesh.node_position)
    np.testing.assert_array_equal(read.element_frame, generated.element_frame)
    np.testing.assert_array_equal(read.mesh.surfaces["outer"], generated.mesh.surfaces["outer"])
    assert read.materials == {n: m for n, m in generated.materials.items() if generated.mesh.element_sets[n].size}
    # the pre-run check reads it: the estimate counts its elements
    s = _file_tire(files)
    assert preflight.estimate(s)["tire_elements"] == generated.mesh.element_count == 504


def test_mm_file_and_the_size_check(files):
    s = _file_tire(files).model_dump()
    s["tire"]["mesh"] = str(files / "lugged_mm.inp")
    with pytest.raises(InputError, match=r"tire.outer_radius = 0.315 .*315 m, the outer radius of tire.mesh "
                                         r"lugged_mm.inp \(x tire.mesh_scale 1\) within 1 %"):
        tire_test.tire_mesh(scenario_from_dict(s))
    s["tire"]["mesh_scale"] = 1e-3
    assert tire_test.tire_mesh(scenario_from_dict(s)).mesh.element_count == 504
    s["tire"]["section_width"] = 0.3
    with pytest.raises(InputError, match=r"tire.section_width = 0.3 .*0.33 m, the section width"):
        tire_test.tire_mesh(scenario_from_dict(s))


def test_material_table(files):
    s = _file_tire(files, materials=[{"set": "tread", "material": "tread", "c10": 1e6},
                                     {"set": "bead", "material": "bead"},
                                     {"set": "carcass", "material": "carcass"},
                                     {"set": "belt1", "material": "belt", "e1": 36e9},
                                     {"set": "belt2", "material": "belt", "cord_angle": -20.0}])
    m = tire_test.set_materials(s)
    assert m["tread"].material.c10 == 1e6 and m["tread"].material.c01 == TREAD.c01 and m["tread"].cord_angle is None
    assert m["belt1"].material.e1 == 36e9 and m["belt1"].material.e2 == BELT.e2
    assert m["belt1"].cord_angle == pytest.approx(math.radians(20.0)) and m["carcass"].cord_angle == math.pi / 2
    assert m["belt2"].cord_angle == pytest.approx(-math.radians(20.0))
    tire = tire_test.tire_mesh(s)
    assert tire.materials["tread"].c10 == 1e6
    with pytest.raises(InputError, match="tire.materials.*elements without a material"):
        tire_test.tire_mesh(_file_tire(files, materials=[{"set": "tread", "material": "tread"}]))


def test_fibre_frames_from_the_file(files):
    """[[tire.materials]] orientation = "file": the frames the file gives per element (here the
    generator's, written as Abaqus *DISTRIBUTION / *ORIENTATION) are the model's, to round-off."""
    generated = tire_test.tire_mesh(scenario_from_dict({"tire": LUGS}))
    s = _file_tire(files, materials=FROM_FILE)
    assert all(m.frames_from_file for n, m in tire_test.set_materials(s).items() if n in generated.cord_sets())
    read = tire_test.tire_mesh(s)
    np.testing.assert_allclose(read.element_frame, generated.element_frame, rtol=0.0, atol=1e-15)


@pytest.mark.parametrize("tire, match", [
    ({"materials": [{"set": "tread", "material": "tread"}]}, "apply to a tire mesh file"),
    ({"mesh": "t.inp", "lug_count": 4}, "applies to the generated tire"),
    ({"mass_scaling_sets": ["PLY"]}, "the generated tire's sets are"),
    ({"mesh": "t.inp", "materials": [{"set": "A", "material": "tread", "e1": 1e9}]}, "e1 do not apply to the rubber"),
    ({"mesh": "t.inp", "materials": [{"set": "A", "material": "belt", "c10": 1e6}]}, "c10 do not apply to the orthotropic"),
    ({"mesh": "t.inp", "materials": [{"set": "A", "material": "tread"}, {"set": "A", "material": "bead"}]},
     "name a set twice"),
    ({"mesh": "t.inp", "materials": [{"set": "A", "material": "tread", "orientation": "file"}]},
     "orientation do not apply to the rubber"),
    ({"mesh": "t.inp", "materials": [{"set": "A", "material": "belt", "orientation": "file", "cord_angle": 20.0}]},
     "give cord_angle or orientation = \"file\", not both"),
    ({"lug_count": 200, "lug_width": 0.05}, "tire.lug_width .*below the lug pitch"),
])
def test_bad_keys_name_the_key(tire, match):
    with pytest.raises(InputError, match=match):
        tire_test.tire_mesh(scenario_from_dict({"tire": tire}))


def test_mesh_path_is_relative_and_its_content_is_the_identity(files, tmp_path):
    toml = files / "case.toml"
    s = _file_tire(files)
    toml.write_text(f'[tire]\nmesh = "lugged.inp"\nouter_radius = {s.tire.outer_radius}\n'
                    f'section_width = {s.tire.section_width}\n')
    s = absolute_paths(load_scenario(toml), toml.parent)
    assert s.tire.mesh == str(files / "lugged.inp")
    before = bench.start_directory(s, tmp_path)
    (files / "copy.inp").write_bytes((files / "lugged.inp").read_bytes())
    assert bench.start_directory(s.model_copy(update={"tire": s.tire.model_copy(update={"mesh": str(files / "copy.inp")})}),
                                 tmp_path).name != before.name          # the path is in the scenario text
    text = (files / "lugged.inp").read_text()
    (files / "lugged.inp").write_text(text.replace("*NODE\n1, ", "*NODE\n1,  ", 1))   # same mesh, other bytes
    assert bench.start_directory(s, tmp_path) != before
    (files / "lugged.inp").write_text(text)
    assert bench.start_directory(s, tmp_path) == before


TINY = """\
[run]
name = "{name}"
output_interval = 5e-4
vtk_interval = 0.0
checkpoint_interval = 0.01
progress = false
threads = 1

[gravel]
young = 1.0e8
radius_min = 0.018
radius_max = 0.02
cylinder = 0.0
cone = 0.0
cube = 0.0
sphere = 1.0

[bin]
length = 0.36
width = 0.5

[bed]
height = 0.12
insertion_fraction = 0.4
rest_energy = 0.01
deposition_friction = 0.1
max_settle_time = 0.05
{bed_file}
[tire]
mass_scaling_time_step = 5.5e-6
{tire}

[test]
inflation_time = 0.002
load = 200.0
load_start = 0.002
load_end = 0.003
drive_start = 0.003
drive_end = 0.004
duration = 0.007
steady_window = 0.002
end_clearance = 0.0
"""


def _run(case, out, cwd):
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "rutlab.cli.main", "run", str(case), "--out", str(out)],
                       capture_output=True, text=True, timeout=900, cwd=cwd, check=False)
    assert r.returncode == 0, r.stderr
    print(f"{case.name}: {time.perf_counter() - t0:.1f} s")
    return json.loads((out / "summary.json").read_text()), r.stderr


@pytest.mark.slow
@pytest.mark.xdist_group("tire_files_run")
def test_rutlab_run_with_a_lugged_tire_and_with_a_tire_file(files):
    """``rutlab run`` on a tiny bin: the generated lugged tire (6 lugs, 504 elements), then the same
    tire read from lugged.inp (a relative path, its cord frames from the file) on the bed the
    first run prepared."""
    tire = "\n".join(f"{k} = {v}" for k, v in LUGS.items())
    (files / "lugged.toml").write_text(TINY.format(name="lugged", bed_file="", tire=tire))
    first, _ = _run(files / "lugged.toml", files / "run_lugged", files.parent)
    assert first["bed"]["particles"] > 0
    s = _file_tire(files)
    tire = f'mesh = "lugged.inp"\nouter_radius = {s.tire.outer_radius}\nsection_width = {s.tire.section_width}'
    tire += "".join("\n[[tire.materials]]\n" + "\n".join(f'{k} = "{v}"' for k, v in m.items()) for m in FROM_FILE)
    bed = f'file = "{files / "run_lugged" / "bed.h5"}"\n'
    (files / "from_file.toml").write_text(TINY.format(name="from-file", bed_file=bed, tire=tire))
    second, err = _run(files / "from_file.toml", files / "run_file", files.parent)
    assert "504 tire elements" in err                    # the estimate counts the file's elements
    assert second["bed"]["file"] == str(files / "run_lugged" / "bed.h5")


def test_the_example_file_is_the_example_generated_tire():
    """examples/tire_file.toml reads examples/lugged_tire.inp: the tire of examples/lugged.toml, its
    cord frames from the file's orientations (round-off of the 17-digit text)."""
    root = Path(__file__).resolve().parents[2] / "examples"
    generated = tire_test.tire_mesh(load_scenario(root / "lugged.toml"))
    scenario = absolute_paths(load_scenario(root / "tire_file.toml"), root)
    read = tire_test.tire_mesh(scenario)
    np.testing.assert_array_equal(read.mesh.node_position, generated.mesh.node_position)
    np.testing.assert_array_equal(read.mesh.element_nodes, generated.mesh.element_nodes)
    assert all(m.frames_from_file for n, m in tire_test.set_materials(scenario).items() if n in read.cord_sets())
    np.testing.assert_allclose(read.element_frame, generated.element_frame, rtol=0.0, atol=1e-15)
    assert faces(read.mesh.surfaces["outer"]) == faces(generated.mesh.surfaces["outer"])
    assert preflight.preflight(scenario)["estimate"]["tire_elements"] == 2628


def faces(a):
    return sorted(map(tuple, np.sort(a, axis=1).tolist()))
