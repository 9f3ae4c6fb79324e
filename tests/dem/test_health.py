"""DEM blow-up detection (rutlab.dem.health) and the diagnosis it raises.

Provoked failures (the issue "Long runs are safe": too large a time step, a NaN injected; the
diagnosis is checked, not only the exception type):
* a time step 10, 30 and 100 x the DEM limit (allow_unsafe_dt) on a small gravel bed: an
  overlap or energy-growth diagnosis that blames the time step, within a bounded number of
  steps and while every state array is still finite;
* a NaN / inf injected into one clump's velocity or angular momentum: that clump is named;
* a sphere shot into the floor: the wall is named, and the cause is the stiffness (too soft for
  the impact speed) or the Hertz limit at the measured speed;
* a healthy bed (the ``test_bed`` column packing under gravity) checked at every step never
  triggers, with a wide margin to the bounds.
Also: the check pass gives the same answer on 1 and 2 threads; bounds and check_every are
validated; ``NumericalError`` stays compatible with a plain message, JSON and pickle.
"""

import json
import pickle

import numba
import numpy as np
import pytest

from rutlab.contact.materials import Material
from rutlab.core.errors import DIAGNOSTIC_KEYS, InputError, NumericalError
from rutlab.dem import ModelBuilder, run, step, templates, timestep
from rutlab.dem import health
from rutlab.dem.health import HealthBounds
from test_bed import T_BED, _gravel_bed


def _finite(state) -> bool:
    return all(np.all(np.isfinite(a)) for a in (
        state.body_position, state.body_quaternion, state.body_velocity, state.body_angular_momentum,
        state.body_angular_velocity, state.body_force, state.body_torque, state.sphere_position))


def _assert_diagnostic(err, model, state):
    d = err.diagnostic
    assert list(d) == list(DIAGNOSTIC_KEYS)
    assert json.loads(json.dumps(d, allow_nan=False)) == d        # written as is by the run layer
    assert d["solver"] == "dem" and d["time"] == state.time and d["step"] == state.step_count
    assert d["entity"] == "body" and 0 <= d["index"] < model.body_count
    text = str(err)
    assert text.splitlines()[0] == err.summary
    for label in ("what:", "where:", "when:", "measured:", "likely cause:", "hint:"):
        assert label in text
    return d


@pytest.mark.parametrize("factor, max_steps", [(10, 400), (30, 100), (100, 20)])
def test_time_step_far_above_the_limit_is_diagnosed_before_any_nan(factor, max_steps):
    """The bed falls onto the floor (2.5 cm, 70 ms); with dt = factor x the DEM limit (0.3 x
    Rayleigh / Hertz t_c / 10) the first contacts are not resolved and catapult the clumps.
    Checked every step: caught within max_steps (measured 284 / 53 / 10), with a diagnosis that
    says dt is factor x the limit, while every state array is still finite."""
    model, state = _gravel_bed(n=32)
    limit = timestep.estimates(model)["max_stable"]
    dt = factor * limit
    with pytest.raises(NumericalError) as info:
        for _ in range(max_steps):
            step(model, state, dt, allow_unsafe_dt=True, check_every=1)
    err = info.value
    d = _assert_diagnostic(err, model, state)
    assert d["what"] in ("overlap", "energy growth")
    assert err.value > err.bound
    assert _finite(state)                                             # before any NaN
    assert f"time step {dt:.3g} s is {factor:.3g}x the DEM limit {limit:.3g} s" in err.cause
    assert err.hint == f"reduce dt to at most {limit:.3g} s"
    if d["what"] == "overlap":
        assert d["quantity"].startswith("overlap /") and err.bound == 0.2
        assert {"sphere", "relative_speed"} <= set(d["related"])
    else:
        assert d["related"]["speed"] > 5.0 * model.characteristic_speed   # 5x the speed budget: catapulted
        np.testing.assert_array_equal(err.position, state.body_position[err.index])


def test_time_step_blow_up_with_the_default_interval_still_blames_the_time_step():
    """With the default check_every (20) a blow-up at 30 x the limit is caught within 100 steps
    (measured with every step checked: 53), and the time step is named whatever check fires."""
    model, state = _gravel_bed(n=32)
    limit = timestep.estimates(model)["max_stable"]
    with pytest.raises(NumericalError) as info:
        for _ in range(4 * health.CHECK_EVERY):
            step(model, state, 30 * limit, allow_unsafe_dt=True)
    assert state.step_count % health.CHECK_EVERY == 0 and state.step_count <= 100
    assert "30x the DEM limit" in info.value.cause


@pytest.mark.parametrize("field, value", [("body_velocity", np.nan), ("body_angular_momentum", np.inf)])
def test_nan_injected_into_one_clump_names_that_clump(field, value):
    """A NaN in one clump of the packed bed (the highest-numbered clump touching a lower-numbered
    one, taken from the contact list: which pairs touch is a chaotic outcome of the packing)
    spreads within the step to the forces and velocities of the clumps it touches; the clump
    named is the one non-finite longest (its pose), not the lowest index."""
    model, state = _gravel_bed()
    run(model, state, T_BED, 2e-5)
    c = state.contacts(model)
    pairs = sorted({tuple(sorted((int(model.sphere_body[i]), int(model.sphere_body[j]))))
                    for i, j in zip(c["sphere_i"], c["sphere_j"])}, key=lambda p: (p[1], p[0]))
    neighbour, victim = pairs[-1]                                     # neighbour < victim: not the lowest index
    getattr(state, field)[victim, 1] = value
    with pytest.raises(NumericalError) as info:
        step(model, state, 2e-5, check_every=1)
    err = info.value
    d = _assert_diagnostic(err, model, state)
    assert (d["what"], d["index"]) == ("non-finite", victim)
    assert not np.all(np.isfinite(state.body_velocity[neighbour])) and d["related"]["non_finite_bodies"] >= 2
    assert d["quantity"] == d["related"]["fields"][0] and d["quantity"] in ("position", "quaternion")  # pose
    assert d["related"]["spheres"] == list(range(model.body_sphere_start[victim], model.body_sphere_start[victim + 1]))
    assert "within the DEM limit" in err.cause and f"clump {victim}" in err.hint   # not blamed on dt


@pytest.mark.parametrize("speed, dt_factor, cause", [
    (200.0, 0.18, "the contact is too soft for its load or impact speed"),
    (20.0, 0.9, "x a tenth of the collision time")])
def test_sphere_shot_into_the_floor_names_the_wall_and_the_cause(speed, dt_factor, cause):
    """A 5 mm gravel sphere (E = 50 MPa) shot onto the floor, dt within the DEM limit (set for
    characteristic_speed = 1 m/s).  At 200 m/s no time step helps: the Hertz overlap would
    exceed the radius (too soft for that speed).  At 20 m/s, 0.9 x the limit is too coarse for
    the shorter collision at that speed (t_c ~ v^(-1/5)): the measured-speed limit is named."""
    b = ModelBuilder(gravity=(0, 0, -9.81))
    b.add_material(Material("gravel", young=5e7, poisson=0.3, density=2600.0, friction=0.5, restitution=0.3))
    b.add_box((0, 0, 0), (0.1, 0.1, 0.1), "gravel")
    b.add_particle(templates.sphere(0.005), "gravel", (0.05, 0.05, 0.0055), velocity=(0, 0, -speed))
    model, state = b.build()
    dt = dt_factor * timestep.estimates(model)["max_stable"]
    with pytest.raises(NumericalError) as info:
        for _ in range(10):
            step(model, state, dt, check_every=1)
    err = info.value
    d = _assert_diagnostic(err, model, state)
    assert d["what"] == "overlap" and d["quantity"] == "overlap / sphere radius" and state.step_count <= 2
    assert d["related"]["wall_name"] == "floor" and d["related"]["wall"] == 0 and d["related"]["sphere"] == 0
    assert err.position[2] == pytest.approx(0.0)                       # the contact point on the floor
    assert err.value == pytest.approx((0.005 - state.sphere_position[0, 2]) / 0.005)
    assert cause in err.cause
    assert ("Young's modulus" in err.hint) == (speed == 200.0)


def test_healthy_bed_never_triggers():
    """The column of test_bed packs under gravity in T_BED, checked at every step: no trigger,
    and the worst overlap and the largest energy ratio stay far from their bounds."""
    model, state = _gravel_bed()
    worst = {"overlap": 0.0, "energy_ratio": 0.0}

    def watch(model, state):
        rec = state.health_record
        res = health.scan(model, state, h_top=rec.h_top, e_base=rec.e_initial + rec.drive_energy)
        worst["overlap"] = max(worst["overlap"], res["overlap"], res["wall_overlap"])
        worst["energy_ratio"] = max(worst["energy_ratio"], res["energy_ratio"])

    run(model, state, T_BED, 2e-5, callback=watch, every=10, check_every=1)
    assert state.contact_count > 0 and state.health_record.step == state.step_count
    # measured over _gravel_bed seeds 0-5 (0.7 m/s impacts, E 50 MPa): worst overlap / radius
    # 0.064 +- 0.013 (0.045-0.080), so 0.6 x the bound (0.12) is 4 sigma above the mean;
    # energy ratio 0.536 +- 0.005, within the balance itself
    assert worst["overlap"] < 0.6 * HealthBounds().overlap
    assert worst["energy_ratio"] < 1.0


def test_check_pass_is_the_same_on_one_and_two_threads():
    """3 blocks of clumps (BLOCK = 512), parallel kernel: the reduction runs in block order."""
    from rutlab.benchmarks.dem import DT, build

    model, state = build("settle", 2000)
    run(model, state, 20 * DT, DT, check_every=0)
    state.body_velocity[1500, 0] = np.nan
    state.body_velocity[700, 2] = 3.0
    out = []
    for threads in (1, 2):
        numba.set_num_threads(threads)
        try:
            out.append(health.scan(model, state, h_top=0.05, e_base=0.5))
        finally:
            numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    assert out[0] == out[1]
    assert out[0]["bad_body"] == 1500 and out[0]["bad_counts"] == 1 and out[0]["energy_body"] == 700


def test_check_every_zero_switches_the_checks_off_and_bad_settings_are_refused():
    model, state = _gravel_bed(n=16)
    step(model, state, 2e-5, check_every=0)
    assert not hasattr(state, "_health")
    state.body_velocity[3] = np.nan
    step(model, state, 2e-5, check_every=0)                            # not checked
    with pytest.raises(NumericalError):
        run(model, state, state.time + 2e-5, 2e-5)                     # run checks its last step
    for bad in (-1, 1.5, True):
        with pytest.raises(InputError) as info:
            step(model, state, 2e-5, check_every=bad)
        assert info.value.field == "check_every"
    for kwargs, name in (({"overlap": 0.0}, "health.overlap"), ({"energy_factor": 0.5}, "health.energy_factor")):
        with pytest.raises(InputError) as info:
            HealthBounds(**kwargs)
        assert info.value.field == name
    # the coupled step's own bounds
    from rutlab.coupling.health import CouplingHealthBounds

    for kwargs, name in (({"drive_speed": -1.0}, "health.drive_speed"), ({"surface_overlap": 2.0}, "health.surface_overlap"),
                         ({"dem": 0.2}, "health.dem")):
        with pytest.raises(InputError) as info:
            CouplingHealthBounds(**kwargs)
        assert info.value.field == name


def test_bounds_are_configurable():
    """A 30 x dt blow-up is caught as an overlap with the default bounds at the step it happens;
    with the overlap bound raised to 1e9 the energy check catches it instead."""
    model, state = _gravel_bed(n=32)
    dt = 30 * timestep.estimates(model)["max_stable"]
    with pytest.raises(NumericalError) as info:
        for _ in range(200):
            step(model, state, dt, allow_unsafe_dt=True, check_every=1, health=HealthBounds(overlap=1e9))
    assert info.value.what == "energy growth" and info.value.bound > 0.0


def test_numerical_error_keeps_plain_messages_and_round_trips():
    plain = NumericalError("element 3 inverted")
    assert str(plain) == "element 3 inverted" and isinstance(plain, RuntimeError)
    assert plain.diagnostic["summary"] == "element 3 inverted" and plain.diagnostic["what"] is None
    err = NumericalError(what="overlap", solver="dem", entity="body", index=np.int64(4),
                         position=np.array([0.0, np.nan, 1.0]), time=0.5, step=7, value=np.float64(np.inf),
                         bound=0.2, cause="c", hint="h", related={"sphere": np.int32(9), "n": np.array([1, 2])})
    assert err.summary == "dem overlap: body 4 at t = 0.5 s"
    d = err.diagnostic
    assert d["position"] == [0.0, "nan", 1.0] and d["value"] == "inf" and d["related"] == {"sphere": 9, "n": [1, 2]}
    json.dumps(d, allow_nan=False)
    back = pickle.loads(pickle.dumps(err))
    assert str(back) == str(err) and back.diagnostic == d
