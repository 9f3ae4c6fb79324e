"""Blow-up detection in the coupled DE-FE step (rutlab.coupling.health) and its diagnosis.

Provoked failures (the issue "Long runs are safe"):
* a sphere driven through a fixed FE plate: the sphere, its clump, the segment and its four FE
  nodes are named, with the cause (surface too soft for the impact, or the time step);
* a NaN in a clump's velocity during a coupled run: the DEM check names the clump;
* a NaN in an FE node's velocity during a coupled run: the FE check names the node.
The healthy coupled runs (README example, the pile on a rubber block in
``test_checkpoint_coupled.py``) run with the checks on.
"""

import json

import numpy as np
import pytest

from coupling_helpers import GRAVEL, couple, fixed_plate, one_sphere, place
from rutlab.contact.materials import Material
from rutlab.core.errors import NumericalError
from rutlab.coupling import run, step, time_step_estimates
from rutlab.fem import FemModelBuilder, MooneyRivlin, init_state
from rutlab.fem.box import box_mesh

R = 0.1
WHERE = (0.375, 0.625)   # inside segment (1, 2) of the 4 x 4 plate: a facet contact


def _segment_under(model, state, xy):
    seg = model.coupling.topology.segment_nodes
    x = state.fem.x[seg]
    inside = np.all((x[:, :, :2].min(axis=1) < xy) & (xy < x[:, :, :2].max(axis=1)), axis=1)
    (k,) = np.flatnonzero(inside)
    return int(k)


def _assert_common(err, state, solver):
    d = err.diagnostic
    assert json.loads(json.dumps(d, allow_nan=False)) == d
    assert d["solver"] == solver
    text = str(err)
    assert text.splitlines()[0] == err.summary and "likely cause:" in text and "hint:" in text
    return d


@pytest.mark.parametrize("speed, dt_factor, cause", [
    (30.0, 0.5, "the sphere-surface contact is too soft for its load or impact speed"),
    (5.0, 10.0, "x the coupled limit")])
def test_sphere_driven_through_a_fixed_plate_names_the_sphere_and_the_segment(speed, dt_factor, cause):
    """A 0.1 m gravel sphere (E = 100 MPa) hits the fixed plate (E = 100 MPa).  At 30 m/s the
    elastic Hertz overlap would be 0.49 R (delta_max = (15 m v^2 / (16 E* sqrt(R)))^(2/5), m = 10.9
    kg, E* = 55 MPa; 0.37 R measured with the damping of e = 0.5) whatever the step, above the
    0.2 bound: the surface is too soft.  At 5 m/s with dt 10 x the coupled limit (t_c / 10 = 0.95 ms
    at 1 m/s for this heavy, soft sphere) the sphere moves 0.4 R in one step into the plate,
    before the contact can push back: the time step."""
    dem = one_sphere(R, (WHERE[0], WHERE[1], R + 1e-4), velocity=(0.0, 0.0, -speed))
    model, state = couple(dem, fixed_plate(), "z1", fe_substeps=40)    # the FE below its Courant limit
    dt = dt_factor * time_step_estimates(model)["coupled_max_stable"]
    seg = _segment_under(model, state, np.array(WHERE))
    with pytest.raises(NumericalError) as info:
        for _ in range(200):
            step(model, state, dt, check_every=1, allow_unsafe_dt=dt_factor > 1)
    err = info.value
    d = _assert_common(err, state, "coupling")
    assert (d["what"], d["entity"], d["index"]) == ("overlap", "sphere", 0)
    assert d["time"] == state.dem.time and d["step"] == state.step_count
    assert d["related"]["body"] == 0 and d["related"]["segment"] == seg and d["related"]["feature"] == "facet"
    assert d["related"]["segment_nodes"] == model.coupling.topology.segment_nodes[seg].tolist()
    np.testing.assert_allclose(err.position, [WHERE[0], WHERE[1], 0.0], atol=1e-9)   # on the plate
    assert err.value == pytest.approx((R - state.dem.body_position[0, 2]) / R) and err.value > err.bound == 0.2
    assert d["quantity"] == "overlap / sphere radius"
    # after the step's final kick: still moving in at 30 m/s; catapulted out by the unresolved contact
    assert (d["related"]["approach_speed"] > 0.0) == (dt_factor < 1)
    assert cause in err.cause
    assert np.all(np.isfinite(state.dem.body_position))


def test_nan_in_a_clump_during_a_coupled_run_names_the_clump():
    dem = one_sphere(R, (WHERE[0], WHERE[1], R), material=GRAVEL, gravity=(0, 0, -9.81))
    model, state = couple(dem, fixed_plate(), "z1")
    run(model, state, 0.01, 1e-5)
    assert state.coupling.contact_count == 1
    state.dem.body_velocity[0, 0] = np.nan
    with pytest.raises(NumericalError) as info:
        step(model, state, 1e-5, check_every=1)
    d = _assert_common(info.value, state, "dem")
    assert (d["what"], d["entity"], d["index"]) == ("non-finite", "body", 0)
    assert d["step"] == state.dem.step_count


def test_nan_in_an_fe_node_during_a_coupled_run_names_the_node():
    mesh = box_mesh((4, 4, 2), (0.8, 0.8, 0.1), (0.1, 0.1, -0.1))
    fb = FemModelBuilder(mesh, {"all": MooneyRivlin(c10=0.4e6, c01=0.1e6, bulk=50e6, density=1100.0)})
    fb.fix("z0", "xyz")
    fm = fb.build()
    dem = one_sphere(R, (WHERE[0], WHERE[1], R + 1e-3), material=GRAVEL, gravity=(0, 0, -9.81))
    model, state = couple(dem, (fm, init_state(fm)), "z1", material=Material("rubber", young=3e6, poisson=0.49),
                          fe_substeps=4)
    run(model, state, 2e-3, 2e-5)
    node = int(mesh.node_sets["z1"][7])
    state.fem.v[node, 2] = np.nan
    with pytest.raises(NumericalError) as info:
        step(model, state, 2e-5)
    d = _assert_common(info.value, state.fem, "fem")
    assert (d["what"], d["entity"], d["index"]) == ("non-finite", "node", node)
    assert d["time"] == state.fem.time and d["quantity"] == "velocity v"


def test_the_surface_overlap_bound_is_the_couplings_own():
    """The 30 m/s impact above peaks at an overlap of 0.37 R (measured).
    ``CouplingHealthBounds(surface_overlap=0.3)`` stops it at 0.3 (not at the DEM's 0.2); with
    0.6 the impact runs to the rebound; the DEM bound stays 0.2."""
    from rutlab.coupling.health import CouplingHealthBounds
    from rutlab.dem.health import HealthBounds

    for bound in (0.3, 0.6):
        dem = one_sphere(R, (WHERE[0], WHERE[1], R + 1e-4), velocity=(0.0, 0.0, -30.0))
        model, state = couple(dem, fixed_plate(), "z1", fe_substeps=40)
        dt = 0.5 * time_step_estimates(model)["coupled_max_stable"]
        bounds = CouplingHealthBounds(HealthBounds(), surface_overlap=bound)
        try:
            for _ in range(400):
                step(model, state, dt, check_every=1, health=bounds)
        except NumericalError as err:
            assert bound == 0.3 and err.what == "overlap" and err.bound == 0.3 < err.value < 0.4
        else:
            assert bound == 0.6 and state.dem.body_velocity[0, 2] > 0.0     # rebounded
        assert bounds.dem.overlap == 0.2


def test_a_grain_pressed_through_the_tread_layer_stops_the_run():
    """The surface bound may exceed one radius (up to 2, where the contact is lost); a sphere
    pressed as deep as the soft layer under its segment is thick stops the check whatever the
    bound: a 5 mm sphere 1.1 r deep in a 5 mm layer (test_layer_contact's plate) is 1.1 h deep."""
    from rutlab.coupling.health import CouplingHealthBounds, check
    from rutlab.core.errors import InputError
    from rutlab.dem.health import HealthBounds
    from test_layer_contact import H, layered_plate

    radius = 0.005
    dem = one_sphere(radius, (0.375, 0.375, radius), fixed=True)
    model, state = couple(dem, layered_plate(), "z1", layer_substrate=("substrate",))
    bounds = CouplingHealthBounds(HealthBounds(), surface_overlap=1.9)
    place(model, state, (0.375, 0.375, radius - 0.9 * H))
    check(model, state, 1e-6, bounds)                       # 0.9 h: a contact like any other
    place(model, state, (0.375, 0.375, radius - 1.1 * H))
    with pytest.raises(NumericalError) as info:
        check(model, state, 1e-6, bounds)
    err = info.value
    assert err.quantity == "overlap / layer thickness" and err.bound == 1.0
    assert err.value == pytest.approx(1.1, rel=1e-9) and "through the 0.005 m layer" in err.summary
    with pytest.raises(InputError, match="health.surface_overlap"):
        CouplingHealthBounds(HealthBounds(), surface_overlap=2.0)
