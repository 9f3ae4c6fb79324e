"""The tire test's damping forces (rutlab.rigs.soil_bin.tire_test.apply_damping): relative damping of the
free nodes, -alpha m (v - v_rigid), and the rig damper on the rim, sum over the tied nodes of
f_z = -c v_z (closed forms)."""

from types import SimpleNamespace

import numpy as np

from rutlab.fem import FemModelBuilder, MooneyRivlin, init_state
from rutlab.fem.box import box_mesh
from rutlab.rigs.scenario import Scenario
from rutlab.rigs.soil_bin.tire_test import apply_damping, damper_force


def test_rim_damper_and_relative_damping():
    mesh = box_mesh(shape=(3, 2, 2), size=(0.3, 0.2, 0.2))
    b = FemModelBuilder(mesh, {"all": MooneyRivlin(c10=0.5e6, c01=0.1e6, bulk=50e6, density=1100)})
    b.add_rigid_body("rim", "x0", mass=2.0, inertia=np.eye(3) * 0.01, center=(0.0, 0.1, 0.1),
                     velocity={d: 0.0 for d in ("x", "y", "rx", "ry", "rz")})
    fm = b.build()
    fs = init_state(fm)
    fs.body_velocity[0] = (0.0, 0.0, -0.4)
    u = np.random.default_rng(2).normal(size=fs.v.shape)
    fs.v[:] = fs.body_velocity[0] + u
    scenario = Scenario.model_validate({"test": {"vertical_damping": 5000.0}, "tire": {"damping": 80.0}})
    model = SimpleNamespace(fem=fm)
    state = SimpleNamespace(fem=fs, time=1.0, fe_applied_force=np.zeros((fm.node_count, 3)))
    apply_damping(scenario, model, state)
    f = state.fe_applied_force
    tied = fm.body_node
    free = np.setdiff1d(np.arange(fm.node_count), tied)
    # rig damper: -c v_z = -5000 * (-0.4) = +2000 N on the rim, shared by the tied nodes, which
    # also take the relative damping's reaction (rutlab.fem.damping): the tied nodes' resultant
    # is the damper's force minus the free nodes' damping force
    assert damper_force(scenario, model, state) == 2000.0
    scale = 80.0 * fm.node_mass.max() * np.abs(u).max() * fm.node_count
    np.testing.assert_allclose(f[tied].sum(axis=0), (0.0, 0.0, 2000.0) - f[free].sum(axis=0), rtol=0,
                               atol=1e-12 * (2000.0 + scale))
    # relative damping after the drive ramp: alpha = tire.damping = 80 1/s
    np.testing.assert_allclose(f[free], -80.0 * fm.node_mass[free, None] * u[free], rtol=1e-12, atol=1e-15)
    # released (issue 16 §3): from test.damper_release on the damper carries nothing
    released = Scenario.model_validate({"test": {"vertical_damping": 5000.0, "damper_release": 0.5},
                                        "tire": {"damping": 80.0}})
    assert damper_force(released, model, SimpleNamespace(fem=fs, time=0.4999)) == 2000.0
    f[:] = 0.0
    apply_damping(released, model, state)
    assert damper_force(released, model, state) == 0.0
    np.testing.assert_allclose(f.sum(axis=0), 0.0, rtol=0, atol=1e-12 * scale)   # the damping alone: internal


def test_tread_keys_are_the_gravel_tire_pair_values():
    """``tire.tread_friction`` and ``tire.tread_restitution`` are documented as the gravel-tire
    pair's own values; with gravel friction 0.5 and restitution 0.6 the pair must still be
    0.8 / 0.3 (the mixing rule would give sqrt(0.5 x 0.8) = 0.632 and sqrt(0.6 x 0.3) = 0.424)."""
    from rutlab.dem import ModelBuilder, templates
    from rutlab.rigs.soil_bin.bed import Bed
    from rutlab.rigs.soil_bin.tire_test import build_rig

    scenario = Scenario.model_validate({
        "gravel": {"friction": 0.5, "restitution": 0.6},
        "tire": {"elements": 500, "tread_friction": 0.8, "tread_restitution": 0.3}})
    b = ModelBuilder(gravity=(0.0, 0.0, -9.81))
    b.add_material(scenario.gravel.material())
    b.add_wall((0.0, 0.0, 0.0), (0, 0, 1), "gravel", name="floor")
    b.add_particle(templates.sphere(0.01), "gravel", position=(0.05, 0.0, 0.01))
    dm, ds = b.build()
    model, _, _ = build_rig(scenario, Bed(dm, ds, {}, {"surface_height_m": 0.02}))
    k = [m.name for m in dm.materials].index("gravel")
    assert model.coupling.pair_friction[k] == 0.8
    assert model.coupling.pair_restitution[k] == 0.3
