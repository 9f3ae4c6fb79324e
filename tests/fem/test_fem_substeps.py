"""``rutlab.fem.substeps.advance``: k FE steps in one compiled call are k calls of
``rutlab.fem.solver.step``, bit for bit (same kernels, same order, the energy accounting
rewritten in the kernel), and fail the same way at the same sub-step."""

from __future__ import annotations

import numpy as np
import pytest

from rutlab.core.errors import NumericalError
from rutlab.fem import FemModelBuilder, FemOptions, MooneyRivlin, init_state, stable_time_step, step
from rutlab.fem.box import box_mesh
from rutlab.fem.substeps import advance

RUBBER = MooneyRivlin(0.5e6, 0.1e6, 60e6, 1100.0)


def _model(mass_damping=5.0, parallel_min_elements=None):
    """A rubber block on a driven rigid rim (its base), inflated from inside its top face by a
    ramped pressure, with Rayleigh damping: every stage of the step has work to do."""
    mesh = box_mesh((3, 2, 2), (0.03, 0.02, 0.02))
    parallel = {} if parallel_min_elements is None else {"parallel_min_elements": parallel_min_elements}
    b = FemModelBuilder(mesh, {"all": RUBBER}, options=FemOptions(mass_damping=mass_damping,
                                                                  bulk_viscosity_linear=0.06, **parallel))
    b.add_pressure("z1", [(0.0, 0.0), (1e-3, 2e5)])
    b.add_rigid_body("rim", "z0", mass=2.0, inertia=np.diag([1e-3, 1e-3, 2e-3]), center=(0.015, 0.01, -0.005),
                     velocity={"x": [(0.0, 0.0), (1e-3, 0.5)], "rz": 3.0}, load={"z": -50.0})
    return b.build()


def _external(model, k):
    rng = np.random.default_rng(k)
    return rng.normal(0.0, 5.0, (model.node_count, 3))


def _same(a, b):
    for key, value in vars(a).items():
        if key == "stage_seconds":
            continue
        other = vars(b)[key]
        if isinstance(value, np.ndarray):
            assert np.array_equal(value, other, equal_nan=True), key
        else:
            assert value == other or (value != value and other != other), key


@pytest.mark.parametrize("parallel_min_elements", [None, 1], ids=["serial", "threaded"])
def test_advance_is_k_steps_bit_for_bit(parallel_min_elements):
    model = _model(parallel_min_elements=parallel_min_elements)
    a, b = init_state(model), init_state(model)
    dt = 0.5 * stable_time_step(model, a)
    stable_time_step(model, b)
    for k in range(6):                                  # 6 coupled steps of 4 FE sub-steps
        f = _external(model, k)
        for _ in range(4):
            step(model, a, dt, f)
        advance(model, b, dt, 4, f)
    assert b.step_count == 24 and b.time == a.time
    _same(a, b)


def test_advance_without_external_force_or_damping_matches_too():
    model = _model(mass_damping=0.0)
    a, b = init_state(model), init_state(model)
    dt = 0.5 * stable_time_step(model, a)
    stable_time_step(model, b)
    for _ in range(10):
        step(model, a, dt)
    advance(model, b, dt, 10)
    _same(a, b)


def test_advance_fails_at_the_same_sub_step_with_the_same_diagnosis():
    """dt above the Courant limit: ``step`` raises on its first call; ``advance`` raises the
    same NumericalError (same element and limit) and leaves the same state."""
    model = _model()
    a, b = init_state(model), init_state(model)
    dt = 1.5 * stable_time_step(model, a) / model.options.time_step_safety
    stable_time_step(model, b)
    with pytest.raises(NumericalError) as ea:
        step(model, a, dt)
    with pytest.raises(NumericalError) as eb:
        advance(model, b, dt, 3)
    assert ea.value.diagnostic == eb.value.diagnostic
    assert a.step_count == b.step_count == 0
    _same(a, b)


def test_advance_refuses_a_bad_count_or_force_shape():
    from rutlab.core.errors import InputError

    model = _model()
    state = init_state(model)
    with pytest.raises(InputError, match="count"):
        advance(model, state, 1e-7, 0)
    with pytest.raises(InputError, match="external_force"):
        advance(model, state, 1e-7, 2, np.zeros((3, 3)))
