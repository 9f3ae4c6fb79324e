"""The soil-bin scenario schema: defaults, cross-checks, the documented key reference."""

import math
from pathlib import Path

import pytest

from rutlab.core.errors import InputError
from rutlab.dem import templates
from rutlab.rigs.scenario import DEFAULT_SCENARIO, Scenario, load_scenario, scenario_from_dict, scenario_reference

ROOT = Path(__file__).resolve().parents[2]


def test_paper_defaults():
    """Defaults are the seed paper's protocol (seed-paper.md Section 4, paper-data.md §2)."""
    s = Scenario()
    t = s.test
    assert (t.pressure, t.inflation_time, t.load, t.load_start, t.load_end) == (0.35e6, 0.010, 10163.0, 0.010, 0.012)
    assert (t.drive_start, t.drive_end, t.slip) == (0.012, 0.015, 0.2)
    assert (s.tire.outer_radius, s.tire.section_width) == (0.445, 0.310)
    assert (s.gravel.radius_min, s.gravel.radius_max) == (0.005, 0.007)


def test_spin_from_slip():
    """s = 1 - v/(omega R)  =>  omega = v / ((1 - s) R): 1 m/s, s = 0.2, R = 0.445 m gives 2.80899 rad/s."""
    s = Scenario()
    assert math.isclose(s.spin, 1.0 / (0.8 * 0.445), rel_tol=1e-12)
    assert math.isclose(1.0 - s.test.velocity / (s.spin * s.reference_radius), 0.2, rel_tol=1e-12)


def test_builtin_and_paper_scenarios_load():
    load_scenario(DEFAULT_SCENARIO)
    paper = load_scenario(ROOT / "examples" / "paper.toml")
    assert paper.gravel.radius_min == 0.005 and paper.test.slip == 0.2 and paper.tire.outer_radius == 0.445
    assert paper.active.enabled and paper.test.until_steady and paper.bed.block_length > 0.0
    # the steady scenario: 1.8 m, the window its last 1.2 m (after the 0.6 m transient of the 3 m
    # runs, docs/soil-bin.md §4), seven 0.425 m blocks, the damper released at 0.08 s
    steady = load_scenario(ROOT / "examples" / "steady.toml")
    assert steady.active.enabled and not steady.test.until_steady and steady.bed.block_length == 0.425
    assert steady.test.travel == 1.8 and steady.test.steady_window == 1.2
    assert steady.bin.length == pytest.approx(7 * 0.425) and steady.test.damper_release == 0.08
    three = load_scenario(ROOT / "examples" / "steady_3m.toml")
    assert three.test.travel == 3.0 and three.test.steady_window == 2.4 and three.bin.length == pytest.approx(10 * 0.425)
    assert three.gravel == steady.gravel and three.active == steady.active and three.test.damper_release == 0.08
    assert three.tire == steady.tire


def test_bin_too_short_is_named():
    with pytest.raises(InputError) as e:
        scenario_from_dict({"bin": {"length": 1.0}, "test": {"travel": 1.0}})
    assert e.value.field == "bin.length" and "travel" in e.value.allowed


def test_bin_too_narrow_for_the_tire():
    with pytest.raises(InputError) as e:
        scenario_from_dict({"bin": {"width": 0.3}})
    assert e.value.field == "bin.width"


def test_unknown_key_and_bad_value():
    with pytest.raises(InputError) as e:
        scenario_from_dict({"test": {"slipp": 0.2}})
    assert e.value.field == "test.slipp"
    with pytest.raises(InputError) as e:
        scenario_from_dict({"test": {"slip": 1.5}})
    assert e.value.field == "test.slip"
    with pytest.raises(InputError) as e:
        scenario_from_dict({"test": {"load_start": 0.02, "load_end": 0.01}})
    assert e.value.field == "test" and "load_end" in e.value.allowed
    with pytest.raises(InputError) as e:
        scenario_from_dict({"gravel": 3})
    assert e.value.field == "gravel"


def test_docs_list_every_key():
    """docs/scenario.md carries the generated key reference (regenerate with
    ``python -c "from rutlab.rigs.scenario import scenario_reference; print(scenario_reference())"``)."""
    text = (ROOT / "docs" / "scenario.md").read_text()
    assert scenario_reference() in text


def test_linear_contact_law_keys():
    """gravel.contact_law = 'hooke' with its stiffness: the particles, the bin walls and the
    tread take the linear law (walls and tread with a rigid spring, so a particle on them has
    2 k_n: rutlab.contact.materials); the preflight collision time is pi sqrt(m*/k) for
    particle-particle (m* = m/2, k_n) and particle-tread (m* = m, 2 k_n) alike.  A Hertz-Mindlin
    bed's signature does not carry the linear keys (beds of earlier versions still load), a
    linear one does; the missing stiffness is one error naming the section."""
    from rutlab.rigs.soil_bin.bed import bin_builder, signature
    from rutlab.rigs.soil_bin.preflight import probe_model, time_step_limits

    k = 2e5
    s = scenario_from_dict({"gravel": {"contact_law": "hooke", "normal_stiffness": k}})
    mat = s.gravel.material()
    assert (mat.contact_law, mat.normal_stiffness, mat.tangential_stiffness_ratio) == ("hooke", k, 2 / 7)
    assert s.tread_material().contact_law == "hooke"
    b, _ = bin_builder(s)
    b.add_particle(templates.sphere(0.006), "gravel", (0.1, 0.0, 0.1))
    pairs = b.build()[0].pairs.coefficients()
    assert pairs.normal_stiffness[0, 0] == pytest.approx(k, rel=1e-15)
    assert pairs.normal_stiffness[0, 1] == pytest.approx(2 * k, rel=1e-15)       # the side walls
    m = probe_model(s).body_mass.min()
    lim = time_step_limits(s)
    assert lim["collision"] == pytest.approx(math.pi * math.sqrt(0.5 * m / k), rel=1e-12)
    assert lim["surface_collision"] == pytest.approx(math.pi * math.sqrt(m / (2 * k)), rel=1e-12)
    assert math.isinf(lim["rayleigh"])          # no elastic-wave bound for a linear-law material
    assert "contact_law" in signature(s)["gravel"]
    assert not {"contact_law", "normal_stiffness"} & set(signature(Scenario())["gravel"])
    with pytest.raises(InputError) as err:
        scenario_from_dict({"gravel": {"contact_law": "hooke"}})
    assert err.value.field == "gravel" and "normal_stiffness" in str(err.value)


def test_preflight_warns_of_an_end_wall_in_the_passive_zone_and_prices_bed_blocks():
    """Passive zone ahead of the tire: z tan(45 + phi/2) + 2 d (Rankine passive wedge, Terzaghi
    1943), z = 53.6 mm (the paper's sinkage), phi = 45 deg, d = 32 mm for the built-in gravel:
    0.0536 x 2.41421 + 0.064 = 0.1934 m.  A tiled bed prepares its block only, plus the settle
    of its end zones (0.23 s against 0.55 s for a preparation, for the particles within 4
    diameters of 14 mm, the default 5-7 mm gravel's, of either end: 2 x 0.056 m of the 2 m bin)."""
    from rutlab.rigs.soil_bin.preflight import passive_zone, preflight

    s = load_scenario()
    assert passive_zone(s) == pytest.approx(0.0536 * math.tan(math.radians(67.5)) + 0.064, rel=1e-12)
    assert passive_zone(s) == pytest.approx(0.1934, abs=1e-4)
    assert not any(w.startswith("test.end_clearance") for w in preflight(s)["warnings"])   # 0.2 m
    near = scenario_from_dict({"test": {"end_clearance": 0.05}})
    assert any(w.startswith("test.end_clearance") for w in preflight(near)["warnings"])
    far = scenario_from_dict({"bin": {"length": 2.0}, "test": {"end_clearance": 0.2}})
    assert not any(w.startswith("test.end_clearance") for w in preflight(far)["warnings"])
    whole = preflight(far)["estimate"]["bed_s"]
    tiled = preflight(scenario_from_dict({"bin": {"length": 2.0}, "test": {"end_clearance": 0.2},
                                          "bed": {"block_length": 0.5}}))["estimate"]["bed_s"]
    assert tiled == pytest.approx(whole * (0.55 * 0.25 + 0.23 * 2 * 0.056 / 2.0) / 0.55, rel=1e-9)
    with pytest.raises(InputError, match="bed.block_file"):
        preflight(scenario_from_dict({"bed": {"block_length": 0.3, "block_file": "/nonexistent/block.h5"}}))
    with pytest.raises(InputError, match="bed.block_length"):
        scenario_from_dict({"bed": {"block_length": 3.0}})


def test_preflight_warns_that_a_deposition_modulus_changes_the_bed():
    from rutlab.rigs.soil_bin.preflight import preflight

    def warned(**bed):
        return any(w.startswith("bed.deposition_young") for w in preflight(scenario_from_dict({"bed": bed}))["warnings"])

    assert warned(deposition_young=1e8) and not warned() and not warned(deposition_young=1e9)


def test_preflight_asks_for_an_active_box_two_passive_zones_ahead():
    """active.ahead >= front half of the contact + 2 passive zones (rutlab.rigs.soil_bin.preflight):
    measured on the small case in a 1.6 m bin (docs/soil-bin.md §2), a box one zone ahead
    (0.46 m) sank 6-8 mm less than the fully active bed, one 2.2 zones ahead (0.7 m) within the
    window scatter.  For the built-in gravel: 0.2437 + 2 x 0.1934 = 0.631 m."""
    from rutlab.rigs.soil_bin.preflight import passive_zone, preflight

    def warned(ahead):
        s = load_scenario().model_copy(update={"active": load_scenario().active.model_copy(
            update={"enabled": True, "ahead": ahead, "behind": 0.4})})
        return any(w.startswith("active.ahead") for w in preflight(s)["warnings"]), s

    short, s = warned(0.46)
    assert short
    need = s.contact_half_length() + 2.0 * passive_zone(s)
    assert need == pytest.approx(0.631, abs=1e-3)
    assert warned(need + 1e-6)[0] is False and warned(need - 1e-3)[0] is True


def test_a_coupled_step_below_the_mass_scaling_target_is_allowed_with_a_warning():
    """A time-step study halves run.dt with the tire unchanged: the FE step the tire is mass
    scaled to, tire.mass_scaling_time_step, may then exceed run.dt (the FE takes one sub-step
    per coupled step, ceil(dt / (0.8 dt_FE)) = 1).  Legal, and said when the target is more than
    5 % longer than one sub-step needs, dt / 0.8: less added mass would give the same cost."""
    from rutlab.rigs.soil_bin.preflight import preflight

    def warned(dt, target):
        s = scenario_from_dict({"run": {"dt": dt}, "tire": {"mass_scaling_time_step": target}})
        return any(w.startswith("tire.mass_scaling_time_step") for w in preflight(s)["warnings"])

    assert warned(4e-6, 5.5e-6) and warned(4e-6, 5.3e-6)
    assert not warned(4e-6, 5.2e-6) and not warned(4e-6, 4e-6) and not warned(4e-6, 0.0)


def test_the_tire_can_be_refined_round_the_circumference_alone():
    """tire.circumferential_elements keeps the cross-section of tire.elements and sets the count
    round the tire: 2,500 elements give 36 x 2 x 2 x 2 x 1 (crown, shoulder, lower sidewall,
    bead) x 5 layers = 36 x 14 x 5 = 2,520 hexahedra; 72 round the same section, 5,040."""
    from rutlab.rigs.soil_bin import tire_test

    coarse = tire_test.tire_parameters(scenario_from_dict({"tire": {"elements": 2500}}))
    fine = tire_test.tire_parameters(scenario_from_dict({"tire": {"elements": 2500, "circumferential_elements": 72}}))
    assert (coarse.circumferential_elements, coarse.section_count * coarse.layer_count, coarse.element_count) == (36, 70, 2520)
    assert fine.circumferential_elements == 72 and fine.element_count == 5040
    assert [getattr(fine, k) for k in ("crown_elements", "shoulder_elements", "lower_sidewall_elements",
                                        "bead_elements", "rubber_layers")] == [2, 2, 2, 1, 2]
    with pytest.raises(InputError, match="circumferential_elements"):
        scenario_from_dict({"tire": {"circumferential_elements": 8}})
    with pytest.raises(InputError, match="circumferential_elements"):
        scenario_from_dict({"tire": {"circumferential_elements": 72, "mesh": "tire.inp"}})
