"""Impacts under the linear spring-dashpot law (``contact_law = "hooke"``) through the full DEM
model: the closed forms of a linear oscillator.

Sources of the expected numbers:
* elastic impact: m* delta'' = -k_n delta, so delta_max = v / omega_0, F_max = k_n delta_max,
  t_c = pi / omega_0, omega_0 = sqrt(k_n / m*) (any mechanics text; LAMMPS ``pair gran/hooke``);
* damped impact with the force clipped at zero: e = exp(-zeta tau(zeta)), t_c = tau(zeta)/omega_0
  (Schwager & Poeschel, Granular Matter 9 (2007) 465; ``rutlab.contact.laws.hooke``);
* tangential oscillation of a sphere stuck on a wall: the contact point's slip s obeys
  m_t s'' = -k_t s with 1/m_t = 1/m + l^2/I (lever l from the centre to the contact point), so
  for a solid sphere (I = 2/5 m R^2, l = R) and k_t/k_n = 2/7 the tangential and normal periods
  agree (Silbert et al., Phys. Rev. E 64 (2001) 051302, the reason for LAMMPS's 2/7 default).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from impact_helpers import run_impact, sphere_mass, sphere_wall_model, two_sphere_model

from rutlab.contact.laws.hooke import contact_duration, damping_ratio
from rutlab.dem import Material, ModelBuilder, step, templates, timestep

R, RHO, K_N = 0.005, 2500.0, 2.0e4


def _hooke(restitution: float, **kw) -> Material:
    return Material("hooke", young=1e8, poisson=0.3, density=RHO, friction=0.5, restitution=restitution,
                    contact_law="hooke", normal_stiffness=K_N, **kw)


def test_elastic_two_sphere_impact_is_a_half_sine():
    """e = 1: delta_max, F_max, t_c of the linear oscillator (0.1 %, dt = t_c / 200), e = 1 to 1e-6."""
    v = 0.5
    model, state = two_sphere_model(_hooke(1.0), R, v, characteristic_speed=2 * v)
    m_star = 0.5 * sphere_mass(R, RHO)
    omega = math.sqrt(K_N / m_star)
    t_c = math.pi / omega
    est = timestep.estimates(model)
    assert est["collision"] == pytest.approx(t_c, rel=1e-12) and est["collision_speed_exponent"] == 0.0
    res = run_impact(model, state, t_c / 200, "pair")
    assert res.overlap_max == pytest.approx(2 * v / omega, rel=1e-3)
    assert res.force_max == pytest.approx(K_N * 2 * v / omega, rel=1e-3)
    assert res.duration == pytest.approx(t_c, rel=1e-3)
    assert state.body_velocity[0, 0] == pytest.approx(-v, rel=1e-6)


@pytest.mark.parametrize("e", [0.2, 0.5, 0.8])
def test_damped_two_sphere_impact_restitution_and_duration(e):
    """The requested restitution comes back (0.3 % at dt = t_c / 400), speed independent (two
    speeds); the force lasts tau(zeta)/omega_0 (within two steps) and the overlap, which at that
    instant is 2 zeta e v/omega_0 and then closes at the rebound speed e v, ends at
    (tau + 2 zeta)/omega_0 (0.3 %): the clipped law's closed form."""
    m_star = 0.5 * sphere_mass(R, RHO)
    omega = math.sqrt(K_N / m_star)
    zeta = damping_ratio(e)
    dt = math.pi / omega / 400
    for v in (0.2, 2.0):
        model, state = two_sphere_model(_hooke(e), R, v, characteristic_speed=2 * v)
        res = run_impact(model, state, dt, "pair")
        assert -state.body_velocity[0, 0] / v == pytest.approx(e, rel=3e-3)
        # force sampled at step ends, its damping term from a velocity up to a step old: 2 dt
        assert abs(res.contact_steps * dt - contact_duration(zeta) / omega) <= 2 * dt
        assert res.duration == pytest.approx((contact_duration(zeta) + 2 * zeta) / omega, rel=3e-3)


def test_sphere_on_rigid_wall_has_twice_the_like_on_like_stiffness():
    """The wall is rigid: the pair is the sphere's half-spring 2 k_n alone (PairTable rule), so
    the elastic impact lasts pi sqrt(m / (2 k_n)) (0.1 %)."""
    v = 0.5
    model, state = sphere_wall_model(_hooke(1.0), R, (0.0, 0.0, -v), characteristic_speed=v)
    assert model.pairs.coefficients().normal_stiffness[0, 1] == pytest.approx(2 * K_N, rel=1e-15)
    t_c = math.pi * math.sqrt(sphere_mass(R, RHO) / (2 * K_N))
    res = run_impact(model, state, t_c / 200, "wall")
    assert res.duration == pytest.approx(t_c, rel=1e-3)
    assert state.body_velocity[0, 2] == pytest.approx(v, rel=1e-6)


def test_tangential_oscillation_on_a_wall_has_the_normal_period():
    """A sphere resting on a rigid floor at its static overlap, kicked sideways below the
    Coulomb limit, with k_t/k_n = 2/7: the tangential force is -k_t s, s = (v0/omega_t)
    sin(omega_t t), 1/m_t = 1/m + l^2/I, l = R - delta; its first zero crossing is at
    pi/omega_t (0.2 %), and with l = R the period would equal the normal one."""
    g = 9.81
    m = sphere_mass(R, RHO)
    k_wall = 2 * K_N
    delta = m * g / k_wall
    b = ModelBuilder(gravity=(0.0, 0.0, -g), characteristic_speed=0.1)
    b.add_material(_hooke(1.0))
    b.add_material(Material("floor", young=math.inf, poisson=0.3, friction=0.5, restitution=1.0))
    b.set_pair("hooke", "floor", friction=10.0)
    b.add_wall((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), "floor")
    v0 = 1e-3
    b.add_particle(templates.sphere(R), "hooke", position=(0.0, 0.0, R - delta), velocity=(v0, 0.0, 0.0))
    model, state = b.build()
    k_t = model.pairs.coefficients().tangential_stiffness[0, 1]
    assert k_t == pytest.approx(k_wall * 2 / 7, rel=1e-14)
    lever = R - delta
    m_t = 1.0 / (1.0 / m + lever**2 / (0.4 * m * R * R))
    omega_t = math.sqrt(k_t / m_t)
    assert omega_t == pytest.approx(math.sqrt(k_wall / m), rel=2 * delta / R)
    dt = math.pi / omega_t / 400
    fx_prev, t_zero = None, None
    for _ in range(800):
        step(model, state, dt)
        fx = float(state.wall_force[0, 0])
        if fx_prev is not None and fx_prev < 0.0 <= fx:
            t_zero = state.time - dt * fx / (fx - fx_prev)
            break
        fx_prev = fx
    assert t_zero == pytest.approx(math.pi / omega_t, rel=2e-3)
    assert np.isfinite(state.body_velocity).all()
