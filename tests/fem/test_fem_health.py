"""FE blow-up diagnosis (rutlab.fem.health): an element inverted by a prescribed velocity, a NaN
node velocity and a NaN external force are each reported with the element or node that failed,
its position, the time and step, the measured value and the likely cause; the state stays at t_n.

Reference: the issue "Long runs are safe" (NaN/inf in any state array, FE element inversion
(negative Jacobian); tests provoke each case and check the diagnosis).
"""

import json

import numpy as np
import pytest

from rutlab.core.errors import NumericalError
from rutlab.fem import FemModelBuilder, FemOptions, MooneyRivlin, init_state, stable_time_step, step
from rutlab.fem.box import box_mesh

RUBBER = MooneyRivlin(c10=0.5e6, c01=0.1e6, bulk=50e6, density=1100.0)
CORNER = 15   # node (i, j, k) = (3, 1, 1) of the 3 x 1 x 1 bar: only in element 2


def _bar(corner_velocity=None, check_time_step=True):
    """3 x 1 x 1 Mooney-Rivlin bar of 1 cm cubes (elements 0, 1, 2 along x), fixed at x = 0; the
    far top corner node optionally driven diagonally into its element (m/s, all components)."""
    b = FemModelBuilder(box_mesh((3, 1, 1), (0.03, 0.01, 0.01)), {"all": RUBBER},
                        options=FemOptions(check_time_step=check_time_step))
    b.fix("x0", "xyz")
    if corner_velocity is not None:
        for c in "xyz":
            b.prescribe_velocity(np.array([CORNER]), c, -corner_velocity)
    model = b.build()
    return model, init_state(model)


def _assert_common(err, state, solver="fem"):
    d = err.diagnostic
    assert json.loads(json.dumps(d, allow_nan=False)) == d          # the run layer writes it as is
    assert d["solver"] == solver and d["time"] == state.time and d["step"] == state.step_count
    text = str(err)
    assert text.splitlines()[0] == err.summary and "likely cause:" in text and "hint:" in text
    return d


@pytest.mark.parametrize("speed, check_time_step, steps", [(1000.0, True, 1), (100.0, False, 5)])
def test_element_inverted_by_a_prescribed_velocity_is_named(speed, check_time_step, steps):
    """The corner moves sqrt(3) speed dt per step along the diagonal; the element inverts when it
    passes the plane of its three neighbours, 0.58 h away.  At 1000 m/s that is the first step
    (faster than the Courant check can see the element shrink, c = 216 m/s); at 100 m/s (0.72 h
    per step) with the Courant check off, within a few steps, and the diagnosis adds that dt is
    above the Courant limit of the shrinking element."""
    model, state = _bar(corner_velocity=speed, check_time_step=check_time_step)
    assert model.mesh.element_nodes[2, 6] == CORNER and CORNER not in model.mesh.element_nodes[:2]
    dt = stable_time_step(model, state)
    with pytest.raises(NumericalError, match="inverted or non-finite") as info:
        for _ in range(200):
            x_before, v_before = state.x.copy(), state.v.copy()
            step(model, state, dt)
    err = info.value
    assert state.step_count <= steps
    d = _assert_common(err, state)
    assert (d["what"], d["entity"], d["index"]) == ("inverted element", "element", 2)
    assert err.value <= 0.0 and err.bound == 0.0 and d["quantity"] == "J = det F"
    np.testing.assert_allclose(err.position, state.x[model.element_nodes[2]].mean(axis=0))
    assert d["related"]["nodes"] == model.element_nodes[2].tolist()
    assert d["related"]["prescribed_nodes"] == [CORNER] and d["related"]["material_set"] == "all"
    assert "prescribed motion of its nodes [15]" in err.cause
    assert ("also above the Courant limit" in err.cause) == (not check_time_step)
    # the state stays at t_n
    assert np.array_equal(state.x, x_before) and np.array_equal(state.v, v_before)


@pytest.mark.parametrize("what, index", [("v", 1), ("x", 0)])
def test_nan_in_a_node_is_named(what, index):
    model, state = _bar()
    dt = 0.5 * stable_time_step(model, state)
    state.v[:] = 0.01
    state.v[model.mesh.node_sets["x0"]] = 0.0
    for _ in range(5):
        step(model, state, dt)
    node = 9
    getattr(state, what)[node, index] = np.nan if what == "v" else np.inf
    x0, v0 = state.x.copy(), state.v.copy()
    with pytest.raises(NumericalError) as info:
        step(model, state, dt)
    err = info.value
    d = _assert_common(err, state)
    assert (d["what"], d["entity"], d["index"]) == ("non-finite", "node", node)
    assert d["quantity"] == ("velocity v" if what == "v" else "position x")
    assert d["related"]["elements"] == [0, 1]          # node 9 = (1, 0, 1), shared by elements 0 and 1
    assert f"set on node {node}" in err.cause           # not blamed on the forces of the last step
    assert state.step_count == 5 and np.array_equal(state.x, x0, equal_nan=True)
    assert np.array_equal(state.v, v0, equal_nan=True)


def test_nan_external_force_is_traced_to_the_node():
    """A NaN contact force on node 9 moves the node to NaN in that step; the next step names
    the node and the non-finite force of the previous step."""
    model, state = _bar()
    dt = 0.5 * stable_time_step(model, state)
    f = np.zeros((model.node_count, 3))
    f[9, 2] = np.nan
    step(model, state, dt, external_force=f)
    with pytest.raises(NumericalError) as info:
        step(model, state, dt)
    d = _assert_common(info.value, state)
    assert (d["what"], d["entity"], d["index"]) == ("non-finite", "node", 9)
    assert "force on node 9 at the previous step was non-finite" in d["cause"]
    # the NaN force is also caught when it is given to the failing step itself
    model, state = _bar()
    state.v[9, 0] = np.nan
    with pytest.raises(NumericalError) as info:
        step(model, state, dt, external_force=f)
    assert "external (contact) force given to this step is non-finite on node 9" in info.value.cause


def test_unstable_time_step_names_the_element_and_the_limit():
    model, state = _bar()
    dt = stable_time_step(model, state)
    limit = dt / model.options.time_step_safety
    with pytest.raises(NumericalError, match="exceeds the stability limit") as info:
        step(model, state, 1.2 * dt)
    d = _assert_common(info.value, state)
    assert (d["what"], d["entity"]) == ("unstable time step", "element") and 0 <= d["index"] < 3
    assert d["value"] == 1.2 * dt and d["bound"] == pytest.approx(limit, rel=1e-12)
    assert f"{1.2 * dt / limit:.3g}x the Courant limit" in d["cause"]
    assert "state.time_step_limit" in d["hint"] and state.step_count == 0
