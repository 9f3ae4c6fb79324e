"""A coupled DE-FE run resumed from a checkpoint continues bit for bit.

Reference: the issue "Long runs are safe": "A run of 2T and a run of T followed by a resume to 2T
give bit-identical history rows and final state (test in CI on a small coupled case)".
DESIGN.md: Checkpoint = State + Model.  Equality is byte equality of every array and float of
the coupled Model and State (DEM State, FE State, CouplingState with its contact slots and
tangential history, the health-check reference), except the wall-clock ``stage_seconds``.
"""

import numpy as np

from identical import assert_identical
from rutlab.contact.materials import Material
from rutlab.core.checkpoint import load_checkpoint, save_checkpoint
from rutlab.coupling import CouplingBuilder, run
from rutlab.dem import ModelBuilder
from rutlab.dem.quaternion import random_unit, to_matrix
from rutlab.dem.size_distribution import paper_default
from rutlab.fem import FemModelBuilder, FemOptions, MooneyRivlin, init_state
from rutlab.fem.box import box_mesh

DT = 2e-5
N = 200          # steps before and after the checkpoint (10 health checks each, check_every = 20)
EVERY = 10       # steps per history row


def _gravel_on_rubber_block(n=50, seed=5):
    """n clumps of the paper's gravel mixture (r 5-7 mm, rolling resistance) in two layers of
    5 x 5, 24 mm apart, the lowest point of the first layer 1 mm above a 0.3 x 0.3 x 0.06 m
    Mooney-Rivlin block (6 x 6 x 2 hexahedra, some mass damping, glued to the floor), falling at
    0.5 m/s with random horizontal velocities: the first layer lands on the rubber from step ~60
    and bounces, the second meets it from step ~300; two FE sub-steps per coupled step."""
    mesh = box_mesh((6, 6, 2), (0.3, 0.3, 0.06), (0.0, 0.0, -0.06))
    fb = FemModelBuilder(mesh, {"all": MooneyRivlin(c10=0.5e6, c01=0.1e6, bulk=50e6, density=1100.0)},
                         options=FemOptions(mass_damping=200.0))
    fb.fix("z0", "xyz")
    fem_model = fb.build()
    dist = paper_default()
    tpls = dist.particle_templates(dist.sample(n, seed))
    rng = np.random.default_rng(seed)
    quat = random_unit(n, rng)
    rot = to_matrix(quat)
    z = np.array([[(rot[i] @ o)[2] for o in t.sphere_offset] for i, t in enumerate(tpls)], dtype=object)
    lowest = np.array([min(zi - t.sphere_radius) for zi, t in zip(z, tpls)])
    highest = np.array([max(zi + t.sphere_radius) for zi, t in zip(z, tpls)])
    k = np.arange(n)
    height = 1e-3 - lowest                                 # first layer: 1 mm above the rubber
    height[25:] += height[:25] + highest[:25] + 1e-3       # second: 1 mm above the clump below
    pos = np.column_stack([0.1 + (k % 5) * 0.024, 0.1 + (k // 5 % 5) * 0.024, height])
    vel = np.column_stack([rng.uniform(-0.2, 0.2, (n, 2)), np.full(n, -0.5)])
    db = ModelBuilder(gravity=(0.0, 0.0, -9.81))
    db.add_material(Material("gravel", young=5e7, poisson=0.3, density=2600.0, friction=0.5, restitution=0.3,
                             rolling_friction=0.1))
    db.add_particles(tpls, "gravel", pos, quaternion=quat, velocity=vel)
    dem_model, dem_state = db.build()
    rubber = Material("rubber", young=3.6e6, poisson=0.45, friction=0.8, restitution=0.3)
    return CouplingBuilder(dem_model, fem_model, surface="z1", material=rubber, fe_substeps=2).build(
        dem_state, init_state(fem_model))


def _row(model, state):
    ds, fs = state.dem, state.fem
    kin = 0.5 * (model.dem.body_mass * (ds.body_velocity ** 2).sum(axis=1)).sum()
    return [state.step_count, state.time, *state.coupling.surface_force, kin, fs.energy_kinetic,
            fs.energy_internal, float(state.coupling.contact_count)]


def _history(rows):
    def callback(model, state):
        rows.append(_row(model, state))
    return callback


def test_coupled_run_resumed_from_a_checkpoint_is_bit_identical(tmp_path):
    model, state = _gravel_on_rubber_block()
    rows_first = []
    run(model, state, N * DT, DT, callback=_history(rows_first), every=EVERY)
    assert state.step_count == N
    at_checkpoint = (state.dem.neighbour_builds, state.coupling.builds, state.coupling.contact_count)
    save_checkpoint(tmp_path / "checkpoint.h5", model=model, state=state)
    rows_2t = []
    run(model, state, 2 * N * DT, DT, callback=_history(rows_2t), every=EVERY)   # the uninterrupted run

    saved = load_checkpoint(tmp_path / "checkpoint.h5")
    model2, state2 = saved["model"], saved["state"]
    assert state2.step_count == N
    rows_resumed = []
    run(model2, state2, 2 * N * DT, DT, callback=_history(rows_resumed), every=EVERY)

    # preconditions: both halves exercise contacts with history, list rebuilds, FE deformation
    assert at_checkpoint[2] > 10 and state.coupling.contact_count >= 5 and state.dem.contact_count >= 2
    assert state.dem.neighbour_builds > at_checkpoint[0] and state.coupling.builds > at_checkpoint[1]
    assert np.count_nonzero(state.coupling.slots.history) > 10 and np.count_nonzero(state.dem.pair_rolling) > 0
    assert state.fem.energy_internal > 0.0 and state.step_count == 2 * N
    assert state.dem.health_record.step == 2 * N                               # the health checks ran
    # history rows and final state, bit for bit
    assert len(rows_2t) == len(rows_resumed) == N // EVERY
    assert np.array_equal(np.array(rows_2t), np.array(rows_resumed))
    assert_identical(model, model2, "model")
    assert_identical(state, state2, "state")
    for name in ("dem", "fem", "coupling"):                              # the three states, explicitly
        for key, value in vars(getattr(state, name)).items():
            if isinstance(value, np.ndarray):
                assert np.array_equal(value, vars(getattr(state2, name))[key]), f"{name}.{key}"


def test_slots_saved_as_dicts_by_an_older_version_resume_as_records():
    """Checkpoints written before the kernel records held the contact slots as dicts of arrays;
    ``CouplingState.upgrade`` (called by ``rutlab resume``) turns them into ``Slots`` with the
    same arrays, so a run checkpointed by the older version continues."""
    from rutlab.coupling.model import CouplingState
    from rutlab.coupling.records import Slots, empty_slots

    new = empty_slots(2, 3)
    cs = object.__new__(CouplingState)
    cs.slots, cs.previous = new._asdict(), dict(empty_slots(2, 3)._asdict())
    cs.upgrade()
    assert type(cs.slots) is Slots and type(cs.previous) is Slots
    assert all(a is b for a, b in zip(cs.slots, new))
    cs.upgrade()                                                  # idempotent
    assert type(cs.slots) is Slots


def test_fe_state_saved_with_the_old_time_step_field_name_resumes():
    """FemState's ``stable_time_step`` field (named like the function) is ``time_step_limit``
    since the refactor; ``FemState.upgrade`` (called through ``CoupledState.upgrade`` by
    ``rutlab resume``) moves a value saved under the old name, once, and gives a state without
    the rim's constraint impulses zero ones."""
    from rutlab.fem import FemState

    fs = object.__new__(FemState)
    fs.stable_time_step = 1.25e-6
    fs.body_constraint_force = np.array([[1.0, 2.0, 3.0]])        # one rim, as an older state has
    fs.upgrade()
    assert fs.time_step_limit == 1.25e-6 and "stable_time_step" not in vars(fs)
    # the rim's constraint impulses (added later) start at zero, shaped like its force
    assert np.array_equal(fs.body_constraint_impulse, np.zeros((1, 3)))
    assert np.array_equal(fs.body_constraint_angular_impulse, np.zeros((1, 3)))
    fs.body_constraint_impulse[0, 0] = 4.0
    fs.upgrade()                                                  # idempotent
    assert fs.time_step_limit == 1.25e-6 and fs.body_constraint_impulse[0, 0] == 4.0
