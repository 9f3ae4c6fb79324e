"""Sphere against a meshed FE surface under the linear (Hooke) contact law: the sphere-segment
kernel dispatches on the pair's law like the sphere-sphere one.

Expected values: F_n = k delta for a sphere of stiffness k_g on a surface whose spring is rigid
(``normal_stiffness = inf``: the FE mesh carries the surface's own compliance), k = 2 k_g
(``rutlab.contact.materials`` half-spring rule); at rest under gravity delta = m g / k on a
facet, an edge and a node alike (verification.md 4.4 C2 with the linear law: a double count
would halve or quarter the overlap).
"""

import math

import numpy as np
import pytest
from coupling_helpers import couple, fixed_plate, one_sphere, place

from rutlab.contact.materials import Material
from rutlab.core.errors import InputError
from rutlab.coupling import CouplingBuilder, run
from rutlab.coupling.inside_outside import EDGE, FACET, NODE
from rutlab.coupling.timestep import time_step_estimates

R = 0.1
K_G = 5e5
GRAVEL = Material("gravel", young=1e8, poisson=0.3, density=2600.0, friction=0.5, restitution=0.3,
                  contact_law="hooke", normal_stiffness=K_G)
RIGID_SPRING = Material("plate", young=1e8, poisson=0.3, friction=0.5, restitution=0.3, contact_law="hooke")


def test_linear_force_is_constant_across_the_mesh():
    """Kinematic sphere at overlap delta moved across facets, edges and nodes: one contact,
    F = 2 k_g delta along +z (1e-12)."""
    delta = 2e-3
    model, state = couple(one_sphere(R, (0.05, 0.05, R - delta), material=GRAVEL, fixed=True), fixed_plate(),
                          "z1", material=RIGID_SPRING)
    assert model.coupling.pair_normal_stiffness[0] == pytest.approx(2 * K_G, rel=1e-15)
    for t in np.linspace(0.0, 1.0, 101):
        c = place(model, state, (0.05 + 0.9 * t, 0.05 + 0.9 * t, R - delta))
        assert c["force"].shape[0] == 1
        assert c["force"][0, 2] == pytest.approx(2 * K_G * delta, rel=1e-12)
        assert abs(c["force"][0, 0]) <= 1e-12 * K_G * delta


@pytest.mark.parametrize("where, kind", [((0.5, 0.5), NODE), ((0.5, 0.375), EDGE), ((0.375, 0.375), FACET)])
def test_resting_sphere_overlap_is_weight_over_stiffness(where, kind):
    g = 9.81
    model, state = couple(one_sphere(R, (where[0], where[1], R), material=GRAVEL, gravity=(0, 0, -g)),
                          fixed_plate(), "z1", material=RIGID_SPRING)
    m = model.dem.body_mass[0]
    est = time_step_estimates(model)
    assert est["surface_collision"] == pytest.approx(math.pi * math.sqrt(m / (2 * K_G)), rel=1e-12)
    run(model, state, 0.3, min(est["coupled_max_stable"], 2e-4))   # 2e-4 s: the plate's FE step
    c = state.coupling.contacts()
    assert c["force"].shape[0] == 1 and int(c["kind"][0]) == kind
    assert c["overlap"][0] == pytest.approx(m * g / (2 * K_G), rel=1e-3)
    assert c["force"][0, 2] == pytest.approx(m * g, rel=1e-3)


def test_different_laws_of_sphere_and_surface_need_a_pair_law():
    """A Hooke gravel on a Hertz-Mindlin rubber: the builder names the pair; set_pair gives it."""
    dm, ds = one_sphere(R, (0.5, 0.5, R), material=GRAVEL)
    fm, fs = fixed_plate()
    rubber = Material("rubber", young=2e7, poisson=0.45)
    with pytest.raises(InputError) as err:
        CouplingBuilder(dm, fm, surface="z1", material=rubber).build(ds, fs)
    assert err.value.field == "pair[gravel,rubber].contact_law"
    model, _ = (CouplingBuilder(dm, fm, surface="z1", material=rubber)
                .set_pair("gravel", contact_law="hooke", normal_stiffness=3e5, tangential_stiffness=1e5)
                .build(ds, fs))
    assert (model.coupling.pair_normal_stiffness[0], model.coupling.pair_tangential_stiffness[0]) == (3e5, 1e5)


def test_wall_materials_do_not_need_a_spring_against_the_surface():
    """Only the materials of spheres touch the FE surface: a bin whose steel walls are rigid
    springs (normal_stiffness = inf, like the surface's) couples without a wall-surface pair
    stiffness (it raised 'pair[steel,plate].normal_stiffness' before the fix: the soil-bin test
    with a hooke gravel failed after preparing its bed)."""
    from rutlab.dem import ModelBuilder, templates

    b = ModelBuilder(gravity=(0, 0, 0))
    b.add_material(GRAVEL)
    b.add_material(Material("steel", young=2e11, poisson=0.3, contact_law="hooke"))
    b.add_wall((0.0, 0.0, -0.5), (0.0, 0.0, 1.0), "steel")
    b.add_particle(templates.sphere(R), "gravel", (0.5, 0.5, R + 0.01))
    dm, ds = b.build()
    fm, fs = fixed_plate()
    model, _ = CouplingBuilder(dm, fm, surface="z1", material=RIGID_SPRING).build(ds, fs)
    assert model.coupling.pair_normal_stiffness[0] == pytest.approx(2 * K_G, rel=1e-15)
