"""Gravel bed preparation and bed files (rutlab.rigs.soil_bin.bed)."""

import numpy as np
import pytest

from rutlab.core.errors import InputError
from rutlab.rigs.soil_bin.bed import insert_random, load_bed, prepare_bed, save_bed
from rutlab.rigs.soil_bin.bed_measures import shape_counts
from rutlab.rigs.soil_bin.run import obtain_bed
from rutlab.rigs.scenario import Scenario

pytestmark = pytest.mark.xdist_group("soil_bed")     # one worker builds the module fixture once

SMALL = {"gravel": {"radius_min": 0.012, "radius_max": 0.016, "young": 1e8},
         "bin": {"length": 0.20, "width": 0.16}, "bed": {"height": 0.10, "rest_energy": 1e-3}}


def _small(**changes):
    data = {k: dict(v) for k, v in SMALL.items()}
    for key, value in changes.items():
        table, name = key.split("__")
        data.setdefault(table, {})[name] = value
    return Scenario.model_validate(data)   # no cross-checks: a bin too small for a tire is fine here


def test_random_insertion_has_no_overlaps():
    """Every member sphere inside the box and clear of every other particle's spheres."""
    from rutlab.dem import templates
    from rutlab.dem.quaternion import to_matrix

    rng = np.random.default_rng(3)
    tpls = [templates.build(s, r) for s, r in zip(rng.choice(["cylinder", "cone", "cube"], 150),
                                                    rng.uniform(0.008, 0.012, 150))]
    pos, quat = insert_random(tpls, (0, 0, 0), (0.2, 0.2, 0.2), rng)
    xs, rs, owner = [], [], []
    for i, (t, c, q) in enumerate(zip(tpls, pos, quat)):
        xs.append(c + np.asarray(t.sphere_offset) @ to_matrix(q).T)
        rs.append(np.asarray(t.sphere_radius))
        owner.append(np.full(len(t.sphere_radius), i))
    x, r, o = np.vstack(xs), np.concatenate(rs), np.concatenate(owner)
    assert np.all(x - r[:, None] >= -1e-12) and np.all(x + r[:, None] <= 0.2 + 1e-12)
    d = np.linalg.norm(x[:, None] - x[None], axis=2)
    other = o[:, None] != o[None]
    assert np.all(d[other] >= (r[:, None] + r[None])[other] - 1e-12)
    np.testing.assert_allclose(np.linalg.norm(quat, axis=1), 1.0)


def test_random_insertion_too_full_is_an_input_error():
    from rutlab.dem import templates

    with pytest.raises(InputError) as e:
        insert_random([templates.sphere(0.1)] * 50, (0, 0, 0), (0.3, 0.3, 0.3), np.random.default_rng(0), tries=50)
    assert e.value.field == "bed.insertion_fraction"


@pytest.fixture(scope="module")
def bed():
    return prepare_bed(_small())


def test_bed_is_settled_trimmed_and_packed(bed):
    rep = bed.report
    assert rep["settled"]
    # trimmed: every centre at or below the target height (state after the final settle)
    assert bed.state.body_position[:, 2].max() <= 0.10 + 0.01
    # bulk packing (bed_packing, 2 d clear of the walls) of a poured bed of angular clumps:
    # spheres pack random loose 0.55-0.60, random close 0.64 (Scott & Kilgour 1969); measured here
    # over seeds 0-3: 0.567 +- 0.020, so the band 0.40-0.64 is more than 3 sigma on both sides
    assert 0.40 < rep["packing_fraction"] < 0.64
    # peak surface 0.106-0.115 m over seeds 0-3; the equivalent height (0.092-0.098 m) lies
    # below it, since the rough top holds less solid than the bulk
    assert 0.08 < rep["surface_height_m"] < 0.13
    assert 0.08 < rep["equivalent_height_m"] < rep["surface_height_m"]
    assert set(shape_counts(bed.model)) == {"cylinder", "cone", "cube"}
    assert rep["particles"] == bed.model.body_count and rep["spheres"] == bed.model.sphere_count


def test_bed_file_round_trip_and_signature_check(bed, tmp_path):
    p = tmp_path / "bed.h5"
    save_bed(p, bed)
    back = load_bed(p, _small())
    np.testing.assert_array_equal(back.state.body_position, bed.state.body_position)
    assert back.report == bed.report
    with pytest.raises(InputError) as e:
        load_bed(p, _small(gravel__friction=0.7))
    assert e.value.field == "bed.file" and "gravel.friction" in e.value.allowed
    with pytest.raises(InputError) as e:
        load_bed(p, _small(gravel__sphere=0.5))
    assert "gravel.sphere" in e.value.allowed


def _sphere_overlaps(bed) -> dict[tuple[int, int], float]:
    """Overlap r_i + r_j - |x_i - x_j| (m) of every touching pair of spheres of two particles."""
    from scipy.spatial import cKDTree

    m, x = bed.model, bed.state.sphere_position
    pairs = cKDTree(x).query_pairs(2.0 * float(m.sphere_radius.max()), output_type="ndarray")
    pairs = pairs[m.sphere_body[pairs[:, 0]] != m.sphere_body[pairs[:, 1]]]
    gap = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1) - m.sphere_radius[pairs].sum(axis=1)
    return {(int(i), int(j)): -g for (i, j), g in zip(pairs, gap) if g < 0.0}


def test_a_bed_is_settled_again_under_other_contact_keys(bed, tmp_path):
    """bed.resettle: the same grains under a Young's modulus ten times lower.  The bed carries
    its own weight through the same contact network, so each contact force stays about the same
    and its Hertz overlap, delta = (3 F / (4 E* sqrt(R)))^(2/3) (Johnson 1985, eq. 4.23), grows
    by (E*_before / E*_after)^(2/3) = 10^(2/3) = 4.64; the grains move by a small part of their
    radius.  The softer bed touches at more points, which share the load, so the ratio falls
    below that.  Measured over seeds 0-3 of this bed (contacts kept 233-263 of 255-285, 0.90-0.95
    of them; after, 282-327): median overlap ratio 4.34 / 4.36 / 3.99 / 4.26 (4.24 +- 0.17; the
    band is 3 standard deviations: 3.73-4.75, which holds 10^(2/3) and excludes a linear law's 10
    and a Rayleigh-like 10^(1/2)), median grain moved 0.053 / 0.042 / 0.039 / 0.037 r_min (0.015 mm
    when only the contact histories are reset, at the same modulus), surface change -0.082 /
    -0.061 / -0.154 / -0.051 r_min (-0.087 +- 0.046: lower on every seed, the softer contacts'
    overlaps)."""
    p = tmp_path / "bed.h5"
    save_bed(p, bed)
    softer = _small(gravel__young=1e7, bed__file=str(p), bed__resettle=True)
    (tmp_path / "run").mkdir()
    again, path = obtain_bed(softer, tmp_path / "run")       # what rutlab run does with bed.file
    assert path == str(tmp_path / "run" / "bed.h5")
    assert again.model.materials[again.model.material_index("gravel")].young == 1e7
    rep = again.report["resettled"]
    assert rep["keys"] == ["gravel.young"] and rep["settled"] and rep["from_file"] == str(p)
    assert again.state.time == 0.0 and again.report["settled"]
    before, after = _sphere_overlaps(bed), _sphere_overlaps(again)
    both = sorted(before.keys() & after.keys())
    assert len(both) > 0.8 * len(before)          # 0.93 +- 0.02 over the four seeds
    ratio = np.median([after[k] / before[k] for k in both])
    assert 4.24 - 3 * 0.17 < ratio < 4.24 + 3 * 0.17
    moved = np.linalg.norm(again.state.body_position - bed.state.body_position, axis=1)
    assert np.median(moved) < 0.1 * 0.012          # 0.043 +- 0.007 r_min over the four seeds
    assert (-0.087 - 3 * 0.046) * 0.012 < again.report["surface_height_m"] - bed.report["surface_height_m"] < 0.0
    # the run's bed file has the new contact keys: it loads as it is, without a second settle
    back = load_bed(path, softer)
    np.testing.assert_array_equal(back.state.body_position, again.state.body_position)
    assert back.report["resettled"] == rep


def test_resettle_allows_contact_keys_only(bed, tmp_path):
    p = tmp_path / "bed.h5"
    save_bed(p, bed)
    with pytest.raises(InputError) as e:
        load_bed(p, _small(gravel__young=1e7, bed__file=str(p)))
    assert "gravel.young" in e.value.allowed
    with pytest.raises(InputError) as e:
        load_bed(p, _small(gravel__young=1e7, gravel__radius_max=0.017, bed__file=str(p), bed__resettle=True))
    assert "gravel.radius_max" in e.value.allowed and "gravel.young" not in e.value.allowed
    with pytest.raises(ValueError, match="bed.resettle"):
        _small(bed__resettle=True)


@pytest.mark.slow
def test_plate_compaction_stops_at_the_target_or_the_pressure_cap():
    """The plate stops at the target packing or at the pressure cap (a jammed bed is not
    crushed, no overlap failure), and the compacted bed (deposited and pressed at friction
    0.05, the usual recipe for a dense bed) is denser than the loose one (deposited at the
    gravel's friction 0.8).

    Measured over seeds 0-5 on one machine (granular outcomes differ between machines within
    this scatter, so the bounds sit at least 3 standard deviations from the means):
    * solid volume per floor area under the trim height, dense / loose: 1.218 +- 0.030 (the
      difference is 8.9 standard deviations of its own scatter from zero);
    * bulk packing (``bed_packing``, 2 d clear of the walls): dense 0.660 +- 0.010, loose
      0.578 +- 0.032. This 2.6-diameter bed is too small to resolve their difference seed by
      seed (2.6 sigma), so the dense bed is held to the random-close-packing band instead:
      >= 0.62 is 4 sigma below its mean;
    * the stop: by the 3e4 Pa cap in every seed (plate packing 0.575-0.581 < 0.62).
    A plate at the gravel's friction hardly densifies this bed: with 1e4 Pa at 0.2 m/s the
    dense/loose solid ratio was 1.045 +- 0.028 (once 1.000), too close to 1 for any bound."""
    loose = prepare_bed(_small(bed__height=0.08))
    dense = prepare_bed(_small(bed__height=0.08, bed__compaction_packing=0.62, bed__compaction_pressure=3.0e4,
                               bed__compaction_speed=0.1, bed__deposition_friction=0.05))
    rep = dense.report
    assert rep["compaction_stop"] in ("packing", "pressure")
    if rep["compaction_stop"] == "packing":
        assert rep["compaction_packing_reached"] >= 0.62
    else:
        assert rep["compaction_pressure_reached_Pa"] >= 3.0e4
    assert rep["settled"] and dense.state.body_position[:, 2].max() <= 0.08 + 0.01
    solid = [float(sum(b.model.templates[k].volume for k in b.model.body_template)) for b in (loose, dense)]
    assert solid[1] > solid[0]
    assert rep["packing_fraction"] >= 0.62


def test_a_softer_deposition_takes_a_longer_step_and_the_bed_ends_with_the_gravels_modulus():
    """bed.deposition_young: the deposition settles at that modulus, on its longer stable step
    (here the Rayleigh time, pi r sqrt(rho / G) / (0.1631 nu + 0.8766) (Li et al. 2005), sets it:
    10^(1/2) = 3.16 x longer at a tenth of the modulus; the Hertz collision time would go as
    E^(-2/5)), and
    the trim settle and the bed end with the gravel's own modulus and step.  It changes the
    bed: over seeds 0-3 of this bed at E = 1 GPa the packing fraction was 0.544 +- 0.011
    deposited at 1 GPa and 0.568 +- 0.019 at 0.1 GPa (denser on every seed, by 0.015-0.038), in
    72 % of the wall time; docs/soil-bin.md section 1."""
    from rutlab.dem import timestep
    from rutlab.rigs.soil_bin.bed import _insert, bin_builder

    sc = _small(gravel__young=1e9, bed__deposition_young=1e8)
    _, deposit = bin_builder(sc, deposition=True)
    _, test = bin_builder(sc)
    assert (deposit.young, test.young) == (1e8, 1e9)
    steps = []
    soft = prepare_bed(sc, progress=lambda phase, t, limit, ratio: steps.append(phase))
    assert soft.model.materials[soft.model.material_index("gravel")].young == 1e9
    assert soft.report["settled"] and {"settle", "trim"} <= set(steps)
    stiff_dt = 0.8 * timestep.estimates(soft.model)["max_stable"]       # bed.TIME_STEP_FACTOR
    assert soft.report["dt_s"] <= stiff_dt
    stiff = _insert(_small(gravel__young=1e9))          # the deposition's start at the gravel's modulus
    assert soft.report["deposition_dt_s"] == _insert(sc).dt
    assert soft.report["deposition_dt_s"] / stiff.dt == pytest.approx(10 ** 0.5, rel=0.02)


def test_deposition_material_has_no_rolling_resistance():
    """bed.deposition_friction names a deposition material: that friction and mu_r = 0, so that
    the packing does not depend on the test's rolling friction; the trim settle and the test use
    the gravel's own friction and rolling friction."""
    from rutlab.rigs.soil_bin.bed import bin_builder

    sc = Scenario(gravel={"rolling_friction": 0.3}, bed={"deposition_friction": 0.1})
    _, deposit = bin_builder(sc, deposition=True)
    _, test = bin_builder(sc)
    assert (deposit.friction, deposit.rolling_friction) == (0.1, 0.0)
    assert (test.friction, test.rolling_friction) == (sc.gravel.friction, 0.3)
