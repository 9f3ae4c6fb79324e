"""The moving active region of the soil-bin test (rutlab.rigs.soil_bin.active_region): the box
around the rim, and the rule that a clump outside it is frozen only once at rest."""

from types import SimpleNamespace

import numpy as np

from rutlab.contact.materials import Material
from rutlab.dem import ModelBuilder, templates
from rutlab.rigs.scenario import scenario_from_dict
from rutlab.rigs.soil_bin import active_region


def test_the_box_follows_the_rim_with_its_keys():
    s = scenario_from_dict({"active": {"enabled": True, "ahead": 0.3, "behind": 0.2, "side": 0.25, "depth": 0.1}})
    p = np.array([[1.29, 0.0, 0.15], [1.31, 0.0, 0.15], [0.81, 0.0, 0.15], [0.79, 0.0, 0.15],
                  [1.0, 0.26, 0.15], [1.0, -0.24, 0.15], [1.0, 0.0, 0.09], [1.0, 0.0, 0.11]])
    mask = active_region.box_mask(s, p, x_rim=1.0, surface=0.2)
    assert mask.tolist() == [True, False, True, False, False, True, False, True]


def _three_spheres():
    b = ModelBuilder(gravity=(0.0, 0.0, 0.0))
    b.add_material(Material("gravel", young=1e8, poisson=0.3, density=2600.0, friction=0.5, restitution=0.5))
    for x in (0.0, 1.0, 2.0):
        b.add_particle(templates.sphere(0.01), "gravel", (x, 0.0, 0.0))
    return b.build()


def test_a_clump_left_by_the_box_is_frozen_only_at_rest():
    s = scenario_from_dict({"active": {"enabled": True, "ahead": 0.5, "behind": 0.5, "rest_energy": 1e-3}})
    m, st = _three_spheres()
    rim = SimpleNamespace(body_position=np.array([[0.0, 0.0, 0.3]]))
    model = SimpleNamespace(dem=m, fem=SimpleNamespace(body_index=lambda name: 0))
    state = SimpleNamespace(dem=st, fem=rim)
    e_rest = active_region.rest_energy(s, m)
    st.body_velocity[1] = (0.0, 0.0, 2.0 * np.sqrt(2.0 * e_rest / m.body_mass[1]))    # 4 x the rest energy
    active_region.update(s, model, state, surface=0.0)
    # in the box: 0; outside: 1 still moves (stays active), 2 at rest (frozen)
    assert st.body_active.tolist() == [True, True, False]
    st.body_velocity[1] = 0.0
    rim.body_position[0, 0] = 2.0                   # the box moves on: 0 behind it at rest, 2 inside
    active_region.update(s, model, state, surface=0.0)
    assert st.body_active.tolist() == [False, False, True]
