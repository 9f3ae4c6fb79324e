"""Cylindrical walls (inside and outside, finite extent, radial motion) against closed forms.

The wall contact treats the surface as locally flat (R* = r, the LIGGGHTS/LAMMPS ``wall/gran``
convention), so a sphere on a cylinder obeys the same Hertz law as on a plane:
F = K delta^1.5 with K = (4/3) E* sqrt(r), E* = E/(1 - nu^2) against a rigid wall
(verification.md 2.1).  Expected values below follow from that and from Chung & Ooi Test 2
(verification.md 1: Al alloy, R = 0.1 m, v = 0.2 m/s: delta_max 49.72 um, F_max 11.370 kN,
t_c 731.7 us).
"""

import math

import numpy as np
import pytest

from rutlab.core.errors import InputError
from rutlab.dem import Material, ModelBuilder, run, step, templates

AL = Material("al_alloy", young=7.0e10, poisson=0.30, density=2699.0, friction=0.0, restitution=1.0)
RIGID = Material("rigid", young=math.inf, poisson=0.3, friction=0.0, restitution=1.0)


def _model(inside=True, radius=1.0, r=0.1, position=(0.9, 0.0, 0.0), velocity=(0, 0, 0), gravity=(0, 0, 0),
           axis=(0, 0, 1), extent=(-math.inf, math.inf), material=AL, radial_velocity=0.0, fixed=False):
    b = ModelBuilder(gravity=gravity, characteristic_speed=0.2)
    b.add_material(material)
    b.add_material(RIGID)
    b.set_pair(material.name, "rigid", friction=material.friction, restitution=material.restitution)
    b.add_cylinder((0, 0, 0), axis, radius, "rigid", inside=inside, extent=extent, name="drum",
                   radial_velocity=radial_velocity)
    b.add_particle(templates.sphere(r), material.name, position, velocity=velocity, fixed=fixed)
    return b.build()


@pytest.mark.parametrize("inside", [True, False])
def test_chung_test2_against_a_cylinder(inside):
    """Radial elastic impact on the inner (or outer) surface of a cylinder of radius 1 m."""
    r, v = 0.1, 0.2
    x0, vx = (1.0 - r, v) if inside else (1.0 + r, -v)
    model, state = _model(inside=inside, position=(x0, 0, 0.5), velocity=(vx, 0, 0))
    dt = 731.7e-6 / 100
    fmax = dmax = 0.0
    started = False
    for _ in range(300):
        step(model, state, dt)
        f = state.wall_reaction[0]
        gap = (1.0 - abs(state.body_position[0, 0])) if inside else (abs(state.body_position[0, 0]) - 1.0)
        if np.any(f != 0.0):
            started = True
            fmax = max(fmax, float(np.linalg.norm(f)))
            dmax = max(dmax, r - gap)
        elif started:
            break
    assert dmax == pytest.approx(49.72e-6, rel=5e-3)
    assert fmax == pytest.approx(11.370e3, rel=5e-3)
    assert state.body_velocity[0, 0] == pytest.approx(-vx, rel=1e-4)   # elastic rebound


@pytest.mark.parametrize("inside", [True, False])
def test_sphere_resting_on_a_horizontal_cylinder(inside):
    """At the bottom of a horizontal drum (inside) or on top of a horizontal log (outside):
    overlap (m g / K)^(2/3), force m g, along the radius."""
    g, r = 9.81, 0.05
    soft = Material("stone", young=1e7, poisson=0.3, density=2600.0, friction=0.5, restitution=0.2)
    z0 = -(1.0 - r) if inside else (1.0 + r)
    model, state = _model(inside=inside, r=r, position=(0.0, 0.0, z0), gravity=(0, 0, -g), axis=(0, 1, 0),
                          material=soft)
    run(model, state, 0.3, 2e-5)
    m = model.body_mass[0]
    K = 4.0 / 3.0 * model.pairs.e_star[0, 1] * math.sqrt(r)
    delta = (m * g / K) ** (2.0 / 3.0)
    rho = math.hypot(state.body_position[0, 0], state.body_position[0, 2])
    overlap = (rho + r - 1.0) if inside else (1.0 + r - rho)
    assert overlap == pytest.approx(delta, rel=1e-3)
    np.testing.assert_allclose(state.wall_reaction[0], [0, 0, -m * g], rtol=1e-3, atol=1e-6 * m * g)


def test_shrinking_cylinder_loads_a_fixed_sphere_as_hertz():
    """The wall closes at dR/dt = -v on a fixed sphere touching it at t = 0: overlap v t exactly,
    force K (v t)^1.5 (e = 1, no damping)."""
    r, v = 0.1, 0.05
    model, state = _model(position=(0.9, 0.0, 0.0), radial_velocity=-v, fixed=True)
    K = 4.0 / 3.0 * model.pairs.e_star[0, 1] * math.sqrt(r)
    dt = 1e-5
    for k in range(1, 51):
        step(model, state, dt)
        assert state.wall_radius[0] == pytest.approx(1.0 - v * k * dt, rel=1e-12)
        f = state.wall_reaction[0]
        assert f[0] == pytest.approx(K * (v * k * dt) ** 1.5, rel=1e-9)   # pushes the wall outwards
        assert abs(f[1]) < 1e-9 * f[0] and abs(f[2]) < 1e-9 * f[0]


def test_cylinder_acts_only_within_its_extent():
    """A lifted cylinder (extent 0 <= z <= 1 about its point) releases a sphere once its lower
    end has passed the sphere: the sphere then crosses the radius of the wall untouched."""
    model, state = _model(position=(0.85, 0.0, 0.05), extent=(0.0, 1.0), velocity=(1.0, 0, 0))
    state.wall_velocity[0] = (0.0, 0.0, 5.0)   # the lower end passes z = 0.05 at t = 0.01 s
    dt = 1e-4
    for _ in range(3000):
        step(model, state, dt, allow_unsafe_dt=True)
        assert not np.any(state.wall_reaction[0] != 0.0)
    assert state.body_position[0, 0] == pytest.approx(0.85 + 0.3, rel=1e-9)   # straight through


def test_cylinder_holds_a_sphere_within_its_extent():
    """The same sphere with the cylinder not lifted bounces back elastically."""
    model, state = _model(position=(0.85, 0.0, 0.05), extent=(0.0, 1.0), velocity=(1.0, 0, 0))
    for _ in range(3000):
        step(model, state, 1e-4, allow_unsafe_dt=True)
    assert state.body_velocity[0, 0] == pytest.approx(-1.0, rel=1e-3)


def test_bad_cylinder_input():
    b = ModelBuilder()
    b.add_material(AL)
    for kwargs, field in [(dict(radius=-1.0), "radius"), (dict(radius=1.0, axis=(0, 0, 0)), "axis"),
                          (dict(radius=1.0, extent=(1.0, 0.0)), "extent"),
                          (dict(radius=1.0, extent="long"), "extent")]:
        axis = kwargs.pop("axis", (0, 0, 1))
        with pytest.raises(InputError) as err:
            b.add_cylinder((0, 0, 0), axis, material="al_alloy", name="c", **kwargs)
        assert err.value.field == f"wall['c'].{field}"


def test_particle_outside_a_cylinder_at_start_is_refused():
    with pytest.raises(InputError, match="penetrates wall 'drum'"):
        _model(position=(1.05, 0.0, 0.0))


def test_rim_gap_and_normal_are_continuous_past_the_open_end():
    """Beyond an end the nearest point of the tube is its rim circle (rutlab.dem.walls): for a
    centre at (rho, s) with s < s0, g = sqrt((s - s0)^2 + (rho - R)^2) and n = ((s - s0) a +
    (rho - R) e_rho) / g; at s = s0 this is the face's g = |rho - R|, n = -e_rho (inside)."""
    from rutlab.dem.records import Walls
    from rutlab.dem.walls import CYLINDER_INSIDE, wall_gap

    walls = Walls(wall_kind=np.array([CYLINDER_INSIDE]), wall_point=np.zeros((1, 3)),
                  wall_normal=np.array([[0.0, 0.0, 1.0]]), wall_radius=np.array([1.0]),
                  wall_extent=np.array([[0.0, 1.0]]), wall_velocity=np.zeros((1, 3)),
                  wall_radial_velocity=np.zeros(1), wall_material=np.zeros(1, np.int64))
    for s in (-0.3, -0.05, -1e-9, 0.0, 1e-9, 0.4, 1.0, 1.0 + 1e-9, 1.2):
        for rho in (0.8, 0.95, 1.05, 1.3):
            x = rho * np.array([math.cos(0.7), math.sin(0.7), 0.0]) + [0.0, 0.0, s]
            active, g, nx, ny, nz = wall_gap(0, walls, *x)
            ds = s if s < 0.0 else (s - 1.0 if s > 1.0 else 0.0)
            assert active and g == pytest.approx(math.hypot(ds, rho - 1.0), rel=1e-12)
            n_expected = (np.array([math.cos(0.7), math.sin(0.7), 0.0]) * (rho - 1.0) + [0.0, 0.0, ds]) / g
            np.testing.assert_allclose([nx, ny, nz], n_expected, atol=1e-9)
            # the contact point c = x - g n lies on the tube (radius R, within the extent)
            c = x - g * np.array([nx, ny, nz])
            assert math.hypot(c[0], c[1]) == pytest.approx(1.0, rel=1e-9) and -1e-9 <= c[2] <= 1.0 + 1e-9


def test_lower_rim_sweeping_past_a_sphere_loads_it_as_hertz_without_a_jump():
    """A tube (R = 1 m) moves down at 1 m/s past a fixed sphere (r = 0.1 m) whose centre is
    0.085 m inside its wall, 0.2 m below its lower end.  The rim circle touches the sphere when
    sqrt(ds^2 + 0.085^2) < r and the overlap grows continuously to 0.015 m as the end passes the
    centre; the force on the wall is K delta^1.5 along -n at every step (e = 1, mu = 0: no
    damping, no friction).  Before the rim contact the wall acted only on centres within the
    extent, and the force jumped from 0 to K (0.015)^1.5 in one step."""
    r, v, dt = 0.1, 1.0, 1e-5
    model, state = _model(position=(0.915, 0.0, -0.2), extent=(0.0, 1.0), fixed=True)
    state.wall_velocity[0] = (0.0, 0.0, -v)
    K = 4.0 / 3.0 * model.pairs.e_star[0, 1] * math.sqrt(r)
    forces = []
    for _ in range(30000):
        step(model, state, dt)
        ds = -0.2 - state.wall_point[0, 2]           # centre's axial coordinate from the lower end
        g = math.hypot(min(ds, 0.0), 0.085)
        delta = max(r - g, 0.0)
        f = state.wall_reaction[0]
        n = np.array([-0.085, 0.0, min(ds, 0.0)]) / g
        np.testing.assert_allclose(f, -K * delta**1.5 * n, rtol=1e-9, atol=1e-9 * K * 0.015**1.5)
        forces.append(float(np.linalg.norm(f)))
    assert forces[-1] == pytest.approx(K * 0.015**1.5, rel=1e-9)
    # largest change in one step: the Hertz slope over one step of travel, not the whole force
    assert max(np.abs(np.diff(forces))) < 1e-3 * forces[-1]


def test_sphere_resting_on_the_top_rim_of_a_tube():
    """A sphere balanced on the upper rim (centre on the tube's radius): it sinks by the Hertz
    overlap (m g / K)^(2/3) and the rim carries m g, as a plane would (R* = r)."""
    g, r = 9.81, 0.05
    soft = Material("stone", young=1e7, poisson=0.3, density=2600.0, friction=0.0, restitution=0.2)
    model, state = _model(r=r, position=(1.0, 0.0, 1.0 + r), gravity=(0, 0, -g), extent=(0.0, 1.0), material=soft)
    run(model, state, 0.3, 2e-5)
    m = model.body_mass[0]
    K = 4.0 / 3.0 * model.pairs.e_star[0, 1] * math.sqrt(r)
    assert 1.0 + r - state.body_position[0, 2] == pytest.approx((m * g / K) ** (2.0 / 3.0), rel=1e-3)
    np.testing.assert_allclose(state.wall_reaction[0], [0, 0, -m * g], rtol=1e-3, atol=1e-6 * m * g)


def test_a_thin_tube_has_two_faces():
    """A sphere that has left an inside cylinder (round its open end) meets the outer face:
    thrown radially at the tube from outside, it rebounds elastically, as from the inside."""
    r, v = 0.1, 0.2
    model, state = _model(position=(0.85, 0.0, 0.5), extent=(0.0, 1.0))
    state.body_position[0] = (1.0 + r, 0.0, 0.5)   # moved out after the build (the build refuses it)
    state.body_velocity[0] = (-v, 0.0, 0.0)
    state.place_spheres(model)
    state.rebuild_neighbours(model)
    dt = 731.7e-6 / 100
    for _ in range(2000):
        step(model, state, dt)
    assert state.body_velocity[0, 0] == pytest.approx(v, rel=1e-4) and state.body_position[0, 0] > 1.0 + r


def test_particle_on_the_wrong_side_of_a_cylinder_is_refused():
    with pytest.raises(InputError, match="wrong side of cylinder 'drum'"):
        _model(position=(1.5, 0.0, 0.0))
    with pytest.raises(InputError, match="wrong side of cylinder 'drum'"):
        _model(inside=False, position=(0.5, 0.0, 0.0))
