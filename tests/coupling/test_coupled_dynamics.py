"""Coupled DE-FE dynamics: impacts on meshed surfaces, conservation, determinism, bad input.

References: ``reference/verification.md`` 1 (Chung & Ooi Test 2) and 4.4 (C6, C7, C9).
"""

import math

import numba
import numpy as np
import pytest

from coupling_helpers import couple, fixed_plate, one_sphere, v_groove
from rutlab.contact.materials import Material
from rutlab.core.errors import InputError
from rutlab.coupling import CouplingBuilder, run, step, time_step_estimates
from rutlab.coupling.inside_outside import EDGE, FACET, NODE
from rutlab.dem import ModelBuilder, templates
from rutlab.fem import FemModelBuilder, FemOptions, MooneyRivlin, init_state
from rutlab.fem.box import box_mesh

# ---------------------------------------------------------------------------------------------
# C9: Chung & Ooi Test 2 (elastic normal impact of a sphere on a rigid plane, R = 0.10 m,
# v = 0.2 m/s, e = 1, mu = 0) with the plane meshed as fixed FE quads; expected [C,
# verification.md 1, Test 2 table]: Al alloy (E 7.0e10, nu 0.30, rho 2699) E* 7.692e10,
# m 11.306 kg, delta_max 49.72 um, F_max 11.370 kN, t_c 731.7 us; tolerance 0.5 %, also for an
# impact exactly on a node and on an edge.
# ---------------------------------------------------------------------------------------------
AL = Material("al_alloy", young=7.0e10, poisson=0.30, density=2699.0, friction=0.0, restitution=1.0)
RIGID = Material("rigid_mesh", young=math.inf, poisson=0.3, friction=0.0, restitution=1.0)


@pytest.mark.parametrize("where, kind", [((0.375, 0.375), FACET), ((0.5, 0.375), EDGE), ((0.5, 0.5), NODE)])
def test_c9_chung_test2_on_a_meshed_plane(where, kind):
    R, v = 0.10, 0.2
    dem = one_sphere(R, (where[0], where[1], R), material=AL, velocity=(0, 0, -v))
    model, state = couple(dem, fixed_plate(), "z1", material=RIGID)
    assert model.coupling.pair_e_star[0] == pytest.approx(7.692e10, rel=5e-4)
    assert model.dem.body_mass[0] == pytest.approx(11.306, rel=1e-4)
    dt = 731.7e-6 / 100
    overlap_max = force_max = 0.0
    started, prev, end = False, 0.0, math.nan
    for _ in range(400):
        step(model, state, dt)
        c = state.coupling.contacts()
        overlap = R - state.dem.body_position[0, 2]
        if c["force"].shape[0]:
            assert c["force"].shape[0] == 1 and int(c["kind"][0]) == kind
            started = True
            force_max = max(force_max, float(c["force"][0, 2]))
            overlap_max = max(overlap_max, overlap)
        elif started:
            end = state.time - dt + dt * prev / (prev - overlap)
            break
        prev = overlap
    assert overlap_max == pytest.approx(49.72e-6, rel=5e-3)
    assert force_max == pytest.approx(11.370e3, rel=5e-3)
    assert abs(end - 731.7e-6) <= dt
    assert state.dem.body_velocity[0, 2] == pytest.approx(v, rel=1e-4)


# ---------------------------------------------------------------------------------------------
# A free rubber cube (Mooney-Rivlin, one-point hexahedra, no bulk viscosity) hit off-centre by
# a sphere.  C7: linear and angular momentum of sphere + cube are conserved to round-off (the
# forces are equal and opposite and applied at consistent points); with e = 1 and mu = 0 the
# energy (kinetic + internal + hourglass) is conserved within 1 %.  C6: the nodal reactions sum
# to minus the sphere's contact force and have no moment about the contact point.
# ---------------------------------------------------------------------------------------------
RUBBER = MooneyRivlin(c10=0.5e6, c01=0.1e6, bulk=50e6, density=1100.0)


def _rubber_cube(friction, restitution, fe_substeps=1):
    mesh = box_mesh((3, 3, 3), (0.1, 0.1, 0.1), (0.0, 0.0, -0.1))
    opts = FemOptions(bulk_viscosity_quadratic=0.0, bulk_viscosity_linear=0.0)
    fm = FemModelBuilder(mesh, {"all": RUBBER}, options=opts).build()
    fs = init_state(fm)
    r = 0.02
    stone = Material("stone", young=1e8, poisson=0.3, density=2600.0, friction=friction, restitution=restitution)
    v = np.array([0.3, -0.2, -1.0])
    dem = one_sphere(r, (0.035, 0.06, r), material=stone, velocity=v)
    skin = Material("rubber", young=3.6e6, poisson=0.45, friction=friction, restitution=restitution)
    return couple(dem, (fm, fs), "z1", material=skin, fe_substeps=fe_substeps)


def _momenta(model, state):
    ds, fs, fm = state.dem, state.fem, model.fem
    m = model.dem.body_mass[0]
    p = m * ds.body_velocity[0] + (fm.node_mass[:, None] * fs.v).sum(axis=0)
    L = (m * np.cross(ds.body_position[0], ds.body_velocity[0]) + ds.body_angular_momentum[0]
         + (fm.node_mass[:, None] * np.cross(fs.x, fs.v)).sum(axis=0))
    return p, L


def _energy(model, state):
    e = state.fem.energies()
    m = model.dem.body_mass[0]
    ds = state.dem
    w = ds.body_angular_velocity[0]
    kin_dem = 0.5 * m * ds.body_velocity[0] @ ds.body_velocity[0] + 0.5 * w @ ds.body_angular_momentum[0]
    return kin_dem + e["kinetic"] + e["internal"] + e["hourglass"]


@pytest.mark.parametrize("friction", [0.0, 0.5])
def test_c7_momentum_conserved_in_a_free_collision(friction):
    model, state = _rubber_cube(friction, 1.0 if friction == 0 else 0.5)
    dt = 2e-5
    p0, L0 = _momenta(model, state)
    touched = False
    for _ in range(1500):
        step(model, state, dt)
        touched |= state.coupling.contact_count > 0
        if touched and state.coupling.contact_count == 0:
            break
    assert touched and state.coupling.contact_count == 0
    step(model, state, dt)  # one force-free step: DEM full- and half-step velocities agree
    p1, L1 = _momenta(model, state)
    scale_p = model.dem.body_mass[0] * 1.0
    np.testing.assert_allclose(p1, p0, rtol=0, atol=1e-12 * scale_p)
    np.testing.assert_allclose(L1, L0, rtol=0, atol=1e-12 * scale_p * 0.1)
    if friction:
        assert np.linalg.norm(state.dem.body_angular_velocity[0]) > 1.0  # friction spun the sphere


def test_c7_elastic_impact_conserves_energy():
    model, state = _rubber_cube(0.0, 1.0)
    dt = 2e-5
    e0 = _energy(model, state)
    touched = False
    for _ in range(1500):
        step(model, state, dt)
        touched |= state.coupling.contact_count > 0
        if touched and state.coupling.contact_count == 0:
            break
    assert touched
    e1 = _energy(model, state)
    assert abs(e1 - e0) <= 0.01 * e0
    # a real impact: the cube took a good share of the energy
    assert state.fem.energies()["kinetic"] + state.fem.energies()["internal"] > 0.05 * e0


def _impact(model, state, dt):
    touched, f_max = False, 0.0
    for _ in range(1500):
        step(model, state, dt)
        f_max = max(f_max, float(np.linalg.norm(state.coupling.surface_force)))
        touched |= state.coupling.contact_count > 0
        if touched and state.coupling.contact_count == 0:
            return f_max
    raise AssertionError("impact did not end")


def test_fe_substeps_conserve_momentum_and_do_not_change_the_impact():
    """Sub-cycling the FE solver (4 FE steps per coupled step, contact force held) keeps the
    linear momentum exchange exact and changes the impact (peak force, rebound velocity) by
    well under 1 %.  Angular momentum is exact without sub-steps; with them the nodal forces are
    held while the nodes move, an O(dt) moment error (measured 1e-5 of |L| here)."""
    out = []
    for k in (1, 4):
        model, state = _rubber_cube(0.5, 0.5, fe_substeps=k)
        p0, L0 = _momenta(model, state)
        f_max = _impact(model, state, 2e-5)
        step(model, state, 2e-5)
        p1, L1 = _momenta(model, state)
        np.testing.assert_allclose(p1, p0, rtol=0, atol=1e-12)
        tol = 1e-13 if k == 1 else 1e-4 * np.linalg.norm(L0)
        np.testing.assert_allclose(L1, L0, rtol=0, atol=tol)
        assert state.fem.step_count == k * state.step_count
        out.append((f_max, state.dem.body_velocity[0].copy()))
    assert out[1][0] == pytest.approx(out[0][0], rel=5e-3)
    np.testing.assert_allclose(out[1][1], out[0][1], rtol=0, atol=5e-3 * np.linalg.norm(out[0][1]))


def test_c6_nodal_reactions_balance_the_contact_force():
    model, state = _rubber_cube(0.5, 0.5)
    dt = 2e-5
    checked = 0
    for _ in range(400):
        step(model, state, dt)
        c = state.coupling.contacts()
        if c["force"].shape[0] != 1:
            continue
        f_nodes = state.coupling.node_force
        f = c["force"][0]
        q = c["point"][0]
        np.testing.assert_allclose(f_nodes.sum(axis=0), -f, rtol=0, atol=1e-12 * np.linalg.norm(f))
        moment = np.cross(state.fem.x - q, f_nodes).sum(axis=0)
        assert np.linalg.norm(moment) <= 1e-12 * np.linalg.norm(f) * 0.1
        checked += 1
    assert checked > 20


# ---------------------------------------------------------------------------------------------
# Determinism and the fixed-capacity slots
# ---------------------------------------------------------------------------------------------
def _pile_on_block(threads_threshold=0, slots=4):
    mesh = box_mesh((6, 6, 2), (0.3, 0.3, 0.06), (0.0, 0.0, -0.06))
    fb = FemModelBuilder(mesh, {"all": RUBBER}, options=FemOptions(parallel_min_elements=0))
    fb.fix("z0", "xyz")
    fm = fb.build()
    fs = init_state(fm)
    g = Material("gravel", young=5e7, poisson=0.3, density=2600.0, friction=0.5, restitution=0.3)
    b = ModelBuilder(gravity=(0, 0, -9.81), parallel_threshold=threads_threshold)
    b.add_material(g)
    rng = np.random.default_rng(11)
    cube = templates.cube(0.012)
    pos = np.array([[x, y, 0.015 + 0.03 * k] for k in range(3) for x in np.linspace(0.05, 0.25, 5)
                    for y in np.linspace(0.05, 0.25, 5)]) + rng.uniform(-0.003, 0.003, (75, 3))
    b.add_particles(cube, "gravel", pos, velocity=np.tile([0.0, 0.0, -0.5], (75, 1)))
    dem = b.build()
    return CouplingBuilder(dem[0], fm, surface="z1", slots=slots, parallel_threshold=threads_threshold,
                           material=Material("rubber", young=3.6e6, poisson=0.45, friction=0.8,
                                             restitution=0.3)).build(dem[1], fs)


def _snapshot(state):
    return [state.dem.body_position.copy(), state.dem.body_velocity.copy(),
            state.dem.body_angular_momentum.copy(), state.fem.x.copy(), state.fem.v.copy(),
            state.coupling.node_force.copy()]


def test_results_do_not_depend_on_thread_count():
    prev = numba.get_num_threads()
    out = []
    try:
        for threads in (1, 2):
            numba.set_num_threads(threads)
            model, state = _pile_on_block()
            run(model, state, 300 * 2e-5, 2e-5)
            assert state.coupling.contact_count > 5
            out.append(_snapshot(state))
    finally:
        numba.set_num_threads(prev)
    for a, b in zip(*out):
        assert np.array_equal(a, b)


def test_slot_overflow_grows_and_gives_the_same_result():
    """A sphere settling into a V-groove has two surface contacts: with one slot the first
    evaluation overflows, the slots grow, the step is redone, and the run is bit-identical to
    one that had room from the start."""
    runs = []
    for slots in (1, 4):
        soft = Material("gravel", young=1e7, poisson=0.3, density=2600.0, friction=0.5, restitution=0.3)
        dem = one_sphere(0.1, (0.0, 0.5, 0.1 / math.cos(math.radians(30)) + 0.002), material=soft,
                         gravity=(0, 0, -9.81), velocity=(0.05, 0, 0))
        model, state = couple(dem, v_groove(math.radians(30)), "top", slots=slots,
                              material=Material("plate", young=1e7, poisson=0.3))
        run(model, state, 0.05, 2e-5)
        assert state.coupling.contact_count == 2
        runs.append((state.coupling.capacity, _snapshot(state)))
    assert runs[0][0] > 1   # grown from one slot
    for a, b in zip(runs[0][1], runs[1][1]):
        assert np.array_equal(a, b)


# ---------------------------------------------------------------------------------------------
# Bad input: one InputError naming the field
# ---------------------------------------------------------------------------------------------
def test_bad_input_is_reported_by_field():
    dm, ds = one_sphere(0.1, (0.5, 0.5, 0.1))
    fm, fs = fixed_plate()
    rubber = Material("rubber", young=3.6e6, poisson=0.45)
    cases = [
        (dict(material="rubber"), "coupling.material"),
        (dict(material=rubber, surface="nope"), "coupling.surface"),
        (dict(material=Material("gravel", young=1e7, poisson=0.3)), "coupling.material.name"),
        (dict(material=rubber, fe_substeps=0), "coupling.fe_substeps"),
        (dict(material=rubber, skin=-1.0), "coupling.skin"),
    ]
    for kwargs, field in cases:
        kwargs.setdefault("surface", "z1")
        with pytest.raises(InputError) as err:
            CouplingBuilder(dm, fm, **kwargs)
        assert err.value.field == field
    b = CouplingBuilder(dm, fm, surface="z1", material=rubber)
    with pytest.raises(InputError, match="coupling pair material"):
        b.set_pair("granite", friction=0.3)
    with pytest.raises(InputError) as err:
        b.set_pair("gravel", friction=-1.0).build(ds, fs)
    assert "friction" in err.value.field
    model, state = CouplingBuilder(dm, fm, surface="z1", material=rubber).build(ds, fs)
    limit = time_step_estimates(model)["coupled_max_stable"]
    with pytest.raises(InputError) as err:
        step(model, state, 2 * limit)
    assert err.value.field == "dt"
    assert state.step_count == 0 and state.dem.step_count == 0   # nothing was advanced


def test_fe_state_can_start_beside_a_dem_state_that_has_run():
    """A DEM state advanced to t = 0.01 s couples with an FE state made at that time
    (``init_state(..., time=t)``); states at different times are refused."""
    from rutlab.dem import run as dem_run

    dm, ds = one_sphere(0.1, (0.5, 0.5, 0.5), gravity=(0.0, 0.0, -9.81))
    dem_run(dm, ds, 0.01, 1e-4)
    fm, _ = fixed_plate()
    fs = init_state(fm, time=ds.time)
    assert fs.time == ds.time == pytest.approx(0.01) and fs.energy_time == fs.time
    model, state = CouplingBuilder(dm, fm, surface="z1", material=Material("rubber", young=3.6e6, poisson=0.45)
                                   ).build(ds, fs)
    assert state.time == ds.time
    with pytest.raises(InputError) as err:
        CouplingBuilder(dm, fm, surface="z1", material=Material("rubber", young=3.6e6, poisson=0.45)
                        ).build(ds, init_state(fm))
    assert err.value.field == "coupled state time"
    with pytest.raises(InputError) as err:
        init_state(fm, time=math.nan)
    assert err.value.field == "fem state time"


def test_a_kinematically_driven_rigid_mesh_acts_as_a_rigid_wall():
    """Nodes tied to a rigid body whose six DOFs are all prescribed have infinite mass in the
    sphere-segment effective mass (1/m* = 1/m_clump + sum N_I^2 / m_I with 1/m_I = 0), as fully
    prescribed nodes have: a sphere pressed into such a plate with an approach speed gets the
    same contact force (normal damping included) as on the fixed plate."""
    from coupling_helpers import place

    rubber = Material("rubber", young=3.6e6, poisson=0.45, friction=0.5, restitution=0.5)
    mesh = box_mesh((4, 4, 1), (1.0, 1.0, 0.1), (0.0, 0.0, -0.1))
    b = FemModelBuilder(mesh, {"all": MooneyRivlin(c10=0.5e6, c01=0.1e6, bulk=50e6, density=1100)})
    b.add_rigid_body("driven", "z1", mass=1.0, inertia=np.eye(3), center=(0.5, 0.5, 0.0),
                     velocity={d: 0.0 for d in ("x", "y", "z", "rx", "ry", "rz")})
    driven = b.build()
    forces = []
    for fm, fs in ((driven, init_state(driven)), fixed_plate()):
        model, state = couple(one_sphere(0.05, (0.4, 0.6, 0.06)), (fm, fs), "z1", material=rubber)
        place(model, state, (0.4, 0.6, 0.049), velocity=(0.1, 0.0, -0.5), dt=1e-6)
        forces.append(state.dem.body_force[0].copy())
        if fm is driven:
            tied = driven.body_node
            assert np.all(model.coupling.node_inverse_mass[tied] == 0.0)
    assert forces[0][2] > 0.0
    np.testing.assert_allclose(forces[0], forces[1], rtol=1e-12)
