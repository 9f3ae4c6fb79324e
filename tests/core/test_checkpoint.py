"""Checkpoints (rutlab.core.checkpoint): bit-identical round trips of every supported type, a DEM
and an FE run resumed from a checkpoint continue bit for bit, random streams continue, writes
survive SIGKILL at any moment, and bad files / unsupported objects give one clear InputError.

Reference: the issue's contract "a run of 2T and a run of T followed by a resume to 2T give
bit-identical rows and final state" (DESIGN.md: Checkpoint = State + Model); equality here is
byte equality of every array (np.ndarray.tobytes), not a tolerance.
"""

import collections
import dataclasses
import hashlib
import math
import random
import struct
import subprocess
import sys
import textwrap

import h5py
import numpy as np
import pytest

import rutlab
from rutlab.contact.materials import Material
from rutlab.core import checkpoint
from rutlab.core.checkpoint import FORMAT_VERSION, load_checkpoint, save_checkpoint
from rutlab.core.errors import InputError
from rutlab.coupling.records import Slots, empty_slots
from rutlab.dem import ModelBuilder, step, templates
from rutlab.dem.model import Wall, _Particle
from rutlab.dem.quaternion import random_unit
from rutlab.dem.size_distribution import paper_default
from rutlab.fem import FemModelBuilder, MooneyRivlin, init_state, stable_time_step
from rutlab.fem import step as fem_step
from rutlab.fem.box import box_mesh
from rutlab.fem.tire import TireParameters, build_tire_model, generate_tire


def assert_identical(a, b, path="obj", skip=()):
    """Same types, same dict/attribute order, byte-equal arrays and floats (nan, -0.0 included)."""
    assert type(a) is type(b), path
    if isinstance(a, np.ndarray):
        assert (a.dtype, a.shape, a.flags.writeable) == (b.dtype, b.shape, b.flags.writeable), path
        assert a.tobytes() == b.tobytes(), path
    elif isinstance(a, np.generic):
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), path
    elif isinstance(a, float):
        assert struct.pack("<d", a) == struct.pack("<d", b), path
    elif dataclasses.is_dataclass(a):
        assert_identical(vars(a), vars(b), path, skip)
    elif isinstance(a, dict):
        assert list(a) == list(b), path
        for k in a:
            if k not in skip:
                assert_identical(a[k], b[k], f"{path}[{k!r}]", skip)
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), path
        for k, (x, y) in enumerate(zip(a, b)):
            assert_identical(x, y, f"{path}[{k}]", skip)
    elif isinstance(a, np.random.Generator):
        assert_identical(a.bit_generator.state, b.bit_generator.state, path)
    else:
        assert a == b, path


def round_trip(tmp_path, **objects):
    save_checkpoint(tmp_path / "checkpoint.h5", **objects)
    return load_checkpoint(tmp_path / "checkpoint.h5")


# --------------------------------------------------------------------------------------------
# types
# --------------------------------------------------------------------------------------------
def _tree():
    ro = np.arange(12, dtype=np.int32).reshape(3, 4)
    ro.setflags(write=False)
    particle = _Particle(0, "gravel", np.array([0.1, 0.2, 0.3]), np.array([1.0, 0, 0, 0]), np.zeros(3),
                         np.zeros(3), True)
    particle._scratch = np.ones(2)  # a private attribute set after __init__
    return {
        "scalars": [None, True, False, 0, -7, 2**63 - 1, -(2**63), 2**200, -(3**90), 0.1, -0.0, math.inf,
                    -math.inf, math.nan, "", "gravel/bed ü"],
        "numpy_scalars": (np.float64(0.1), np.float32(-1.5), np.int64(-3), np.uint8(200), np.bool_(True),
                          np.complex128(1 - 2j)),
        "arrays": {"f8": np.linspace(0.0, 1.0, 7), "nan": np.array([np.nan, -0.0, np.inf]), "ro": ro,
                   "empty": np.zeros((0, 3)), "0d": np.array(2.5), "bool": np.array([True, False]),
                   "big_endian": np.arange(3, dtype=">f8"), "u64": np.array([2**64 - 1], np.uint64),
                   "c16": np.array([1 + 1j]), "f_order": np.asfortranarray(np.arange(6.0).reshape(2, 3))},
        "dicts": {"a/b": 1, ".": 2, "": 3, "0": {}, "nested": {"list": [], "tuple": ()}},
        "frozen": Material("gravel", young=5e7, poisson=0.3),
        "frozen_with_arrays": Wall("floor", np.zeros(3), np.array([0.0, 0.0, 1.0]), "gravel", np.zeros(3)),
        "mutable": particle,
    }


def test_every_supported_type_round_trips_bit_identically(tmp_path):
    tree = _tree()
    back = round_trip(tmp_path, **tree)
    assert list(back) == list(tree)
    assert_identical(tree, back)
    assert back["mutable"]._scratch.tolist() == [1.0, 1.0]
    with pytest.raises(dataclasses.FrozenInstanceError):
        back["frozen"].young = 1.0  # still frozen
    assert not back["arrays"]["ro"].flags.writeable and back["arrays"]["f8"].flags.writeable


def test_compressed_round_trip_is_identical(tmp_path):
    tree = {"x": np.random.default_rng(1).normal(size=(40000, 3)), "ids": np.zeros(50000, np.int64)}
    save_checkpoint(tmp_path / "c.h5", compress=True, **tree)
    with h5py.File(tmp_path / "c.h5") as f:
        assert f["x"].compression == "gzip" and f["ids"].id.get_storage_size() < 1e-2 * tree["ids"].nbytes
    assert_identical(tree, load_checkpoint(tmp_path / "c.h5"))


def test_shared_objects_stay_shared(tmp_path):
    a = np.zeros(4)
    rng = np.random.default_rng(0)
    back = round_trip(tmp_path, first={"a": a, "rng": rng}, second=[a, rng])
    assert back["first"]["a"] is back["second"][0]
    assert back["first"]["rng"] is back["second"][1]


def _particles(n):
    rng = np.random.default_rng(3)
    out = [_Particle(k % 3, f"gravel-{k}", rng.normal(size=3), np.array([1.0, 0, 0, -0.0]), np.full(3, np.nan),
                     rng.normal(size=3), k % 2 == 0) for k in range(n)]
    out[1].position[0] = -0.0
    return out


def test_lists_of_one_dataclass_are_stored_as_tables_and_round_trip_bit_identically(tmp_path):
    """A list of N dataclass instances with leaf attributes is one table node, not N x attributes
    nodes (1,125 clump templates were 6,751 nodes and 3.7 s per run checkpoint), and a long list
    of scalars of one kind (a history column) one dataset; the values, their types, the ragged
    arrays, the read-only flags and the sharing come back exactly."""
    parts = _particles(checkpoint.TABLE_MIN_ITEMS + 3)
    tpls = tuple(templates.cube(0.004 + 1e-4 * k) if k % 2 else templates.cylinder(0.005 + 1e-4 * k)
                 for k in range(12))
    assert len({t.sphere_count for t in tpls}) > 1                # ragged member arrays
    short = _particles(checkpoint.TABLE_MIN_ITEMS - 1)           # below the table size
    odd = _particles(checkpoint.TABLE_MIN_ITEMS)
    odd[3]._scratch = np.ones(2)                                  # one item with an extra attribute
    floats = [0.1 * k for k in range(9)] + [math.nan, -0.0, math.inf]
    values = {"floats": floats, "ints": tuple(range(-3, 5)) + (2**63 - 1,), "strs": [f"s{k} ü" for k in range(8)],
              "bools": [k % 3 == 0 for k in range(8)], "f4": [np.float32(k) for k in range(8)],
              "huge": [2**64] * 8, "mixed": [1.0] * 7 + [1]}
    tree = {"particles": parts, "templates": tpls, "short": short, "odd": odd, "values": values,
            "again": [parts[4], tpls[2].sphere_offset]}          # items and arrays reached twice
    back = round_trip(tmp_path, **tree)
    assert_identical(tree, back)
    assert back["again"][0] is back["particles"][4] and back["again"][1] is back["templates"][2].sphere_offset
    assert not back["templates"][5].sphere_radius.flags.writeable and back["particles"][0].position.flags.writeable
    with h5py.File(tmp_path / "checkpoint.h5") as f:
        assert f["particles"].attrs["type"] == "list_table" and f["templates"].attrs["type"] == "tuple_table"
        assert f["short"].attrs["type"] == "list" and f["odd"].attrs["type"] == "list"
        assert f["again/0"].attrs["target"] == "/particles#4"
        kinds = {f[f"values/{k}"].attrs["key"]: f[f"values/{k}"].attrs["type"] for k in f["values"]}
        assert kinds == {"floats": "list_values", "ints": "tuple_values", "strs": "list_values",
                         "bools": "list_values", "f4": "list_values", "huge": "list", "mixed": "list"}
        nodes = []
        f["templates"].visit(nodes.append)
        assert len(nodes) == 14    # name, volume; 3 array groups (data, lengths, readonly)
    with pytest.raises(dataclasses.FrozenInstanceError):
        back["templates"][0].volume = 1.0


def test_kernel_records_round_trip_as_their_class(tmp_path):
    """NamedTuple records of rutlab (the coupling's contact slots live in the State as one)
    come back as the same class with the same fields; a foreign NamedTuple is refused."""
    slots = empty_slots(3, 4)
    slots.history[1, 2] = [0.5, -0.0, math.nan]
    back = round_trip(tmp_path, slots=slots, walls=[slots.count])
    assert type(back["slots"]) is Slots and back["slots"]._fields == Slots._fields
    assert_identical(tuple(slots), tuple(back["slots"]))
    assert back["walls"][0] is back["slots"].count
    with h5py.File(tmp_path / "checkpoint.h5") as f:
        assert f["slots"].attrs["type"] == "namedtuple"
        assert f["slots"].attrs["class"] == "rutlab.coupling.records:Slots"
    Foreign = collections.namedtuple("Foreign", "a b")
    with pytest.raises(InputError) as err:
        save_checkpoint(tmp_path / "foreign.h5", x=Foreign(1, 2))
    assert err.value.field == "x"


def test_file_layout_and_attributes(tmp_path):
    model, state = _bed(n=8)
    save_checkpoint(tmp_path / "checkpoint.h5", model=model, state=state)
    with h5py.File(tmp_path / "checkpoint.h5") as f:
        assert f.attrs["format"] == "rutlab-checkpoint"
        assert f.attrs["format_version"] == FORMAT_VERSION
        assert f.attrs["rutlab_version"] == rutlab.__version__
        assert f["state"].attrs["class"] == "rutlab.dem.state:State"
        assert np.array_equal(f["state/body_position"][...], state.body_position)
    data = (tmp_path / "checkpoint.h5").read_bytes()  # header: SHA-256 of everything after 512 bytes
    digest = hashlib.sha256(data[512:]).hexdigest().encode()
    assert data[:512].rstrip(b"\0") == b"rutlab-checkpoint sha256 " + digest + b"\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["checkpoint.h5"]  # no temporary file left


@pytest.mark.parametrize("name", ["MT19937", "PCG64", "PCG64DXSM", "Philox", "SFC64"])
def test_random_generator_continues_its_stream(tmp_path, name):
    rng = np.random.Generator(getattr(np.random, name)(12345))
    rng.normal(size=5)
    rng.integers(0, 10, size=3, dtype=np.uint32)  # leaves a buffered 32-bit half in some generators
    back = round_trip(tmp_path, rng=rng)["rng"]
    assert back is not rng
    assert np.array_equal(rng.random(1000), back.random(1000))
    assert np.array_equal(rng.integers(0, 2**31, 50, dtype=np.uint32), back.integers(0, 2**31, 50, dtype=np.uint32))


# --------------------------------------------------------------------------------------------
# DEM and FE runs resumed from a checkpoint
# --------------------------------------------------------------------------------------------
def _bed(n=200, seed=3):
    """A loose column of the paper's gravel mixture (7 x 7 clumps per layer), falling at 0.3 m/s."""
    dist = paper_default()
    sample = dist.sample(n, seed)
    b = ModelBuilder(gravity=(0.0, 0.0, -9.81))
    b.add_material(Material("gravel", young=5e7, poisson=0.3, density=2600.0, friction=0.5,
                            restitution=0.3, rolling_friction=0.1))
    b.add_box((0, 0, 0), (0.17, 0.17, 1.0), "gravel")
    rng = np.random.default_rng(seed)
    side, pitch = 7, 0.022
    k = np.arange(n)
    pos = np.column_stack([0.017 + (k % side) * pitch, 0.017 + (k // side % side) * pitch,
                           0.011 + k // (side * side) * pitch])
    b.add_particles(dist.particle_templates(sample), "gravel", pos, quaternion=random_unit(n, rng),
                    velocity=rng.normal(0.0, 0.05, (n, 3)) - [0.0, 0.0, 0.3])
    return b.build()


def test_dem_run_resumed_from_checkpoint_is_bit_identical(tmp_path):
    dt, steps = 2e-5, 1000
    model, state = _bed()
    for _ in range(8 * steps):  # falls onto the floor and packs: T = 0.16 s
        step(model, state, dt)
    save_checkpoint(tmp_path / "checkpoint.h5", model=model, state=state)
    builds = state.neighbour_builds
    for _ in range(steps):  # the uninterrupted run on to T + 0.02 s
        step(model, state, dt)
    resumed = load_checkpoint(tmp_path / "checkpoint.h5")
    model2, state2 = resumed["model"], resumed["state"]
    assert_identical(model, model2)
    assert state2._checked_dt == dt  # private attributes come back (no time-step re-check)
    for _ in range(steps):  # the same 0.02 s from the checkpoint
        step(model2, state2, dt)
    # preconditions: contacts (with tangential and rolling history) and neighbour rebuilds exercised
    assert state.contact_count > 100 and state.neighbour_builds > builds
    assert np.count_nonzero(state.pair_history) > 100 and np.count_nonzero(state.pair_rolling) > 100
    assert np.count_nonzero(state.wall_history) > 10
    assert_identical(state, state2, "state", skip={"stage_seconds"})


def _box_model():
    """Mooney-Rivlin block: fixed x0, x1 pulled by a velocity table, a pressure ramp on z1."""
    b = FemModelBuilder(box_mesh((3, 2, 2), (0.03, 0.02, 0.02)),
                        {"all": MooneyRivlin(c10=0.6e6, c01=0.15e6, bulk=60e6, density=1100)})
    b.fix("x0", "xyz")
    b.prescribe_velocity("x1", "x", [(0.0, 0.0), (2e-4, 0.5)])
    b.add_pressure("z1", [(0.0, 0.0), (4e-4, 2e5)])
    return b.build()


def _tire_model():
    p = TireParameters(circumferential_elements=12, crown_elements=1, shoulder_elements=1,
                       lower_sidewall_elements=1, bead_elements=1, rubber_layers=1)
    return build_tire_model(generate_tire(p), pressure_table=[(0.0, 0.0), (0.01, 0.35e6)],
                            mass_scaling_time_step=1.2e-6, rim_velocity={"x": 0.0, "y": 0.0, "rx": 0.0,
                                                                         "ry": 0.0, "rz": 0.0},
                            rim_load={"z": [(0.0, 0.0), (0.01, -2e3)]})


@pytest.mark.parametrize("make_model", [_box_model, _tire_model], ids=["box", "tire"])
def test_fem_run_resumed_from_checkpoint_is_bit_identical(tmp_path, make_model):
    model = make_model()
    state = init_state(model)
    dt = 0.5 * stable_time_step(model, state)
    steps = 150
    for _ in range(steps):
        fem_step(model, state, dt)
    save_checkpoint(tmp_path / "checkpoint.h5", model=model, state=state)
    for _ in range(steps):
        fem_step(model, state, dt)
    resumed = load_checkpoint(tmp_path / "checkpoint.h5")
    model2, state2 = resumed["model"], resumed["state"]
    assert_identical(model, model2)
    for _ in range(steps):
        fem_step(model2, state2, dt)
    assert state.energy_internal > 0.0 and state.work_pressure != 0.0  # loads and strain exercised
    assert_identical(state, state2, "state", skip={"stage_seconds"})
    assert_identical(state.energies(), state2.energies())


# --------------------------------------------------------------------------------------------
# atomic writes
# --------------------------------------------------------------------------------------------
WRITER = textwrap.dedent("""
    import sys
    import numpy as np
    from rutlab.core.checkpoint import save_checkpoint
    path, version = sys.argv[1], int(sys.argv[2])
    print("ready", flush=True)
    while True:
        version += 1
        save_checkpoint(path, version=version, data=np.full(500_000, float(version)), tail=[version] * 50)
""")


def _check_complete(path):
    saved = load_checkpoint(path)
    v = saved["version"]
    assert saved["data"].shape == (500_000,) and np.all(saved["data"] == v)
    assert saved["tail"] == [v] * 50
    return v


def test_sigkill_at_any_moment_leaves_a_complete_checkpoint(tmp_path):
    """A writer rewrites the checkpoint in a loop (4 MB, a few ms per write); it is SIGKILLed at
    random moments; every time the file loads and holds one complete version."""
    path = tmp_path / "checkpoint.h5"
    save_checkpoint(path, version=0, data=np.zeros(500_000), tail=[0] * 50)
    chooser = random.Random(2024)
    version = 0
    for run in range(1, 7):  # writer number run writes versions run * 10^6 + 1, + 2, ...
        writer = subprocess.Popen([sys.executable, "-c", WRITER, str(path), str(run * 10**6)],
                                  stdout=subprocess.PIPE, text=True)
        assert writer.stdout.readline().strip() == "ready"
        try:
            writer.wait(timeout=chooser.uniform(0.05, 0.5))
        except subprocess.TimeoutExpired:
            writer.kill()  # SIGKILL
        writer.wait()
        writer.stdout.close()
        assert writer.returncode == -9
        new = _check_complete(path)
        assert new >= version
        version = new
    assert version > 0  # the writers did replace the file
    # a writer killed mid-write leaves its temporary file, which load never looks at
    leftovers = [p.name for p in tmp_path.iterdir() if p.name != "checkpoint.h5"]
    assert all(n.startswith(".checkpoint.h5.") and n.endswith(".tmp") for n in leftovers)


# --------------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------------
def test_missing_file(tmp_path):
    with pytest.raises(InputError) as e:
        load_checkpoint(tmp_path / "nope.h5")
    assert e.value.field == "checkpoint" and "nope.h5" in str(e.value) and "existing" in e.value.allowed


@pytest.mark.parametrize("damage", ["truncated", "bit_flip", "garbage", "empty", "not_a_checkpoint"])
def test_corrupt_file(tmp_path, damage):
    """Caught by the SHA-256 header before HDF5 parses anything (a corrupt HDF5 header can make
    the library loop forever)."""
    path = tmp_path / "checkpoint.h5"
    save_checkpoint(path, x=np.arange(100000.0), y={"a": 1})
    data = bytearray(path.read_bytes())
    if damage == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "bit_flip":
        data[len(data) // 2] ^= 0x10
        path.write_bytes(data)
    elif damage == "garbage":
        path.write_bytes(random.Random(0).randbytes(4096))
    elif damage == "empty":
        path.write_bytes(b"")
    else:
        with h5py.File(path, "w") as f:
            f["x"] = 1.0
    with pytest.raises(InputError) as e:
        load_checkpoint(path)
    assert str(path) in e.value.field and "checkpoint file written by save_checkpoint" in e.value.allowed


def test_newer_format_version_is_refused(tmp_path):
    path = tmp_path / "checkpoint.h5"
    save_checkpoint(path, x=1)
    with h5py.File(path, "r+") as f:
        f.attrs["format_version"] = FORMAT_VERSION + 1
    checkpoint._seal(path)  # a valid file of a future format
    with pytest.raises(InputError) as e:
        load_checkpoint(path)
    assert "format_version" in e.value.field and e.value.value == FORMAT_VERSION + 1
    assert "update rutlab" in e.value.allowed


def test_class_saved_under_a_module_that_has_moved_loads_from_its_new_module(tmp_path):
    """The rigs were grouped into packages (rutlab.rigs.repose -> rutlab.rigs.calibration.repose,
    checkpoint_tree.RENAMED_MODULES): a checkpoint or cached bed that names a class by its old
    module reads back as the class of the new one, with the same attributes."""
    from rutlab.rigs.calibration.repose import ReposeTest

    path = tmp_path / "checkpoint.h5"
    save_checkpoint(path, test=ReposeTest(shape="cube", seed=3))
    with h5py.File(path, "r+") as f:
        assert f["test"].attrs["class"] == "rutlab.rigs.calibration.repose:ReposeTest"
        f["test"].attrs["class"] = "rutlab.rigs.repose:ReposeTest"      # as written before the move
    checkpoint._seal(path)
    test = load_checkpoint(path)["test"]
    assert type(test) is ReposeTest and test == ReposeTest(shape="cube", seed=3)


@pytest.mark.parametrize("name", ["os:system", "collections:OrderedDict", "builtins:object",
                                  "rutlab.core.errors:InputError", "rutlab.no_such_module:Model",
                                  "rutlab.dem.model:Nope", "rutlab_evil:Model"])
def test_foreign_class_in_file_is_refused(tmp_path, name):
    path = tmp_path / "checkpoint.h5"
    save_checkpoint(path, materials=[Material("gravel", young=5e7, poisson=0.3)])
    with h5py.File(path, "r+") as f:
        f["materials/0"].attrs["class"] = name
    checkpoint._seal(path)  # a crafted file with a valid checksum
    with pytest.raises(InputError) as e:
        load_checkpoint(path)
    assert e.value.field == "materials[0]" and e.value.value == name
    assert "rutlab package" in e.value.allowed


@dataclasses.dataclass
class _NotRutlab:
    x: float = 1.0


def _cycle():
    a = []
    a.append({"self": a})
    return a


@pytest.mark.parametrize("bad, field", [
    ({1, 2}, "obj"),
    ({"k": [1, (2, frozenset())]}, "obj['k'][1][1]"),
    ({1: "a"}, "obj[1]"),
    (np.array(["a", "b"]), "obj"),
    (np.array([None]), "obj"),
    (np.ma.masked_array([1.0]), "obj"),
    (_NotRutlab(), "obj"),
    (np.int64, "obj"),
    (complex(1, 2), "obj"),
    (_cycle(), "obj[0]['self']"),
])
def test_unsupported_objects_are_refused_and_the_previous_checkpoint_kept(tmp_path, bad, field):
    path = tmp_path / "checkpoint.h5"
    save_checkpoint(path, obj=0)
    with pytest.raises(InputError) as e:
        save_checkpoint(path, obj=bad)
    assert e.value.field == field
    assert load_checkpoint(path) == {"obj": 0}  # the previous checkpoint is untouched
    assert [p.name for p in tmp_path.iterdir()] == ["checkpoint.h5"]


def test_unsupported_attribute_of_a_state_names_its_place(tmp_path):
    model, state = _bed(n=8)
    state.stage_seconds[1] = 0.0
    with pytest.raises(InputError) as e:
        save_checkpoint(tmp_path / "checkpoint.h5", model=model, state=state)
    assert e.value.field == "state.stage_seconds[1]" and "str" in e.value.allowed
