"""The sphere-segment contact on a soft layer over a stiff substrate: the layer thickness the
coupling measures under each segment (``rutlab.coupling.layer``) and the Hertz force on it
(``rutlab.contact.laws.bonded_layer``, Dimitriadis et al. 2002, Biophys. J. 82:2798, bonded
incompressible layer: F = (4/3) E* R^(1/2) delta^(3/2) g(sqrt(R delta) / h))."""

import math

import numpy as np
import pytest
from coupling_helpers import couple, one_sphere

from rutlab.contact.laws.bonded_layer import layer_factor, layer_overlap
from rutlab.contact.materials import Material
from rutlab.core.errors import InputError
from rutlab.coupling import CouplingBuilder, run
from rutlab.coupling.layer import segment_layer_thickness
from rutlab.coupling.timestep import estimates
from rutlab.fem import FemModelBuilder, LinearElastic, init_state
from rutlab.fem.box import box_mesh
from rutlab.fem.tire import CORD_SETS, TireParameters, generate_tire

H = 0.005
"""Layer thickness of the test plate, m."""


def layered_plate(h=H, shape=(4, 4)):
    """Fixed plate [0, 1]^2 of a layer h thick (element set "layer") on a substrate 2h thick
    (set "substrate", two element layers); contact surface z1 at z = 0."""
    mesh = box_mesh((shape[0], shape[1], 3), (1.0, 1.0, 3 * h), (0.0, 0.0, -3 * h))
    per_layer = shape[0] * shape[1]
    mesh.element_sets = {"substrate": np.arange(2 * per_layer), "layer": np.arange(2 * per_layer, 3 * per_layer)}
    material = LinearElastic(youngs=1e6, poisson=0.3, density=1000.0)  # all nodes fixed: a rigid surface
    b = FemModelBuilder(mesh, {"substrate": material, "layer": material})
    b.fix(np.arange(mesh.node_count), "xyz")
    model = b.build()
    return model, init_state(model)


def test_thickness_of_a_flat_layer_is_exact():
    fm, _ = layered_plate()
    h = segment_layer_thickness(fm.mesh, fm.mesh.surfaces["z1"], ["substrate"])
    assert h == pytest.approx(np.full(16, H), rel=1e-12)


def test_thickness_under_the_tire_tread_is_the_tread_rubber():
    """Crown segments: the 12 mm tread over the belts (TireParameters.tread_thickness); every
    outer segment has cords under it at most the bead width away."""
    p = TireParameters()
    tire = generate_tire(p)
    outer = tire.mesh.surfaces["outer"]
    h = segment_layer_thickness(tire.mesh, outer, CORD_SETS)
    x = tire.mesh.node_position[outer].mean(axis=1)
    crown = np.abs(x[:, 1]) < 0.25 * p.section_width
    assert h[crown] == pytest.approx(p.tread_thickness, rel=0.005)
    assert np.all(np.isfinite(h)) and h.max() <= p.bead_width and h.min() > 0.5 * p.sidewall_thickness


def test_unknown_substrate_set_is_named():
    fm, _ = layered_plate()
    with pytest.raises(InputError, match="coupling.layer_substrate"):
        segment_layer_thickness(fm.mesh, fm.mesh.surfaces["z1"], ["belt"])


def test_resting_sphere_sinks_to_the_layered_hertz_overlap():
    """C2 on a layer: a sphere at rest under gravity sits at the overlap where the layered Hertz
    force carries m g (chi = 0.66 here: g = 2.54, the overlap 0.54 of the half-space one)."""
    g, radius = 9.81, 0.05
    soft = Material("gravel", young=1e7, poisson=0.3, density=2600.0, friction=0.5, restitution=0.1)
    plate = Material("plate", young=1e7, poisson=0.3, restitution=0.1)
    dem = one_sphere(radius, (0.375, 0.375, radius), material=soft, gravity=(0, 0, -g))
    model, state = couple(dem, layered_plate(), "z1", material=plate, layer_substrate=("substrate",))
    m = model.dem.body_mass[0]
    e_star = model.coupling.pair_e_star[0]
    expected = layer_overlap(m * g, e_star, radius, H)
    half_space = (0.75 * m * g / (e_star * math.sqrt(radius))) ** (2.0 / 3.0)
    assert math.sqrt(radius * expected) / H == pytest.approx(0.659, abs=0.001)
    run(model, state, 0.3, 2e-5)
    c = state.coupling.contacts()
    assert c["overlap"][0] == pytest.approx(expected, rel=1e-3)
    assert c["overlap"][0] / half_space == pytest.approx(0.537, abs=0.001)
    assert c["force"][0, 2] == pytest.approx(m * g, rel=1e-3)


def test_overlap_peaks_are_the_deepest_overlaps_the_check_saw():
    """The health check's peaks (``rutlab.coupling.health.check``): the resting sphere above sits at
    the layered Hertz overlap, so the sphere-tire peak is that overlap / r (closed form, as in the
    test above); no sphere-sphere or sphere-wall contact exists, so that peak stays -inf; a peak
    is only ever raised."""
    from rutlab.coupling.health import check

    g, radius = 9.81, 0.05
    soft = Material("gravel", young=1e7, poisson=0.3, density=2600.0, friction=0.5, restitution=0.1)
    plate = Material("plate", young=1e7, poisson=0.3, restitution=0.1)
    dem = one_sphere(radius, (0.375, 0.375, radius), material=soft, gravity=(0, 0, -g))
    model, state = couple(dem, layered_plate(), "z1", material=plate, layer_substrate=("substrate",))
    run(model, state, 0.3, 2e-5)
    expected = layer_overlap(model.dem.body_mass[0] * g, model.coupling.pair_e_star[0], radius, H) / radius
    peaks = np.full(2, -np.inf)
    res = check(model, state, 2e-5, peaks=peaks)
    assert peaks[0] == pytest.approx(expected, rel=1e-3) and res["surface_overlap"] == peaks[0]
    assert peaks[1] == -np.inf
    peaks[0] = 2.0 * expected
    check(model, state, 2e-5, peaks=peaks)
    assert peaks[0] == 2.0 * expected


def test_without_a_substrate_the_contact_is_a_half_space():
    dem = one_sphere(0.05, (0.375, 0.375, 0.05))
    model, _ = couple(dem, layered_plate(), "z1")
    assert model.coupling.layer_thickness is None
    assert np.all(np.isinf(model.coupling.segment_layer)) and math.isinf(model.coupling.thinnest_layer)


def test_collision_time_limit_on_a_layer():
    """t_c of the lightest sphere with E* g(chi_m), chi_m at the half-space impact's largest
    overlap (module docstring of rutlab.coupling.timestep): shorter than on a half-space by
    g^(-2/5)."""
    dm, _ = one_sphere(0.005, (0.375, 0.375, 0.005), material=Material("gravel", young=1e9, poisson=0.3,
                                                                         density=2600.0))
    fm, _ = layered_plate()
    b = CouplingBuilder(dm, fm, surface="z1", material=Material("plate", young=2e7, poisson=0.49),
                        layer_substrate=("substrate",))
    e_star = float(b.surface_pairs()["pair_e_star"][0])
    half = estimates(dm, [e_star])
    layered = estimates(dm, [e_star], layer_thickness=b.thinnest_layer())
    m, r, v = float(dm.body_mass[0]), 0.005, dm.characteristic_speed
    delta_m = (15 * m * v * v / (16 * e_star * math.sqrt(r))) ** 0.4
    g = layer_factor(math.sqrt(r * delta_m) / H)
    assert g > 1.01
    assert layered["surface_collision"] == pytest.approx(half["surface_collision"] * g ** -0.4, rel=1e-12)
