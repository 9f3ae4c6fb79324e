"""Gravel bed preparation and bed files (rutlab.rigs.bed)."""

import numpy as np
import pytest

from rutlab.core.errors import InputError
from rutlab.rigs.bed import insert_random, load_bed, prepare_bed, save_bed, shape_counts
from rutlab.rigs.scenario import Scenario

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
    # random loose packing of angular clumps in a small box with walls: 0.45-0.62
    # (spheres: random loose 0.55-0.60, random close 0.64, Scott & Kilgour 1969; wall effect lowers it)
    assert 0.40 < rep["packing_fraction"] < 0.64
    assert 0.08 < rep["surface_height_m"] < 0.13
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


@pytest.mark.slow
def test_plate_compaction_stops_at_the_target_or_the_pressure_cap():
    """The plate stops at the target packing or at the pressure cap (a jammed bed is not
    crushed, no overlap failure); the bed under the plate at the stop is denser than the loose
    bed, and the final bed is at least as dense as the loose one."""
    loose = prepare_bed(_small(bed__height=0.08)).report
    dense = prepare_bed(_small(bed__height=0.08, bed__compaction_packing=0.62,
                               bed__compaction_pressure=1.0e4, bed__compaction_speed=0.2)).report
    assert dense["compaction_stop"] in ("packing", "pressure")
    if dense["compaction_stop"] == "packing":
        assert dense["compaction_packing_reached"] >= 0.62
    else:
        assert dense["compaction_pressure_reached_Pa"] >= 1.0e4
    assert dense["compaction_packing_reached"] > loose["packing_fraction"]
    assert dense["packing_fraction"] >= loose["packing_fraction"] - 0.005
