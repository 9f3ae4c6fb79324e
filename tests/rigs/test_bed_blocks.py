"""Bed blocks (issue 16 §1): one x-periodic block, tiled into a bed of any length.

* Tiling is exact: copy k of the block is the block translated by k L_b (before the final
  settle), every kept particle lies inside the bin, the counts add up, and the report records
  the block and the tiling.
* No seam: along x, the packing and the floor pressure of slices centred on the seams between
  copies are those of the other interior slices.  Margin measured over seeds 0-3 (this bed:
  0.6 x 0.24 m, 0.1 m deep, block 0.2 m, slices 0.05 m), with the copies keeping the block's
  contacts (2026-12-25): the seam slices' z-scores against the interior slices were -0.18,
  3.02, 1.60, -0.12 (packing) and 1.09, 1.30, 2.48, 0.72 (floor pressure); before, with the
  whole tiled bed settled again, within +-1.9 and +-2.7.  So the test asks |z| <= 4 (the
  z-score of one slice against seven, a t statistic with 6 degrees of freedom, exceeds 3 in
  about 2 % of draws), while the slices against the bin's end walls (a real seam: the wall
  layering) reached z = -6.6 to +0.5 in packing (before: -1.1 to -23).
* The copies keep the block's contact state (tangential and rolling histories): before the
  final settle, the contact force and torque on every particle of an inner copy equal those on
  its block particle to round-off (1e-9 of m g; with the histories dropped they differ by the
  friction forces, a good part of m g), and only the particles by the end walls settle, so
  that the number settled does not grow with the bin length.
* A block file is reused for another bin length without preparing a block again, and refused
  with the differing keys when it was made for other gravel or another bin width.
"""

import copy

import numpy as np
import pytest

from rutlab.core.errors import InputError
from rutlab.dem import active as dem_active
from rutlab.dem.simulation import compute_forces
from rutlab.rigs.scenario import Scenario
from rutlab.rigs.soil_bin.bed import BLOCK_FILE, _tile_preparation, block_path, prepare_bed, save_bed
from rutlab.rigs.soil_bin.bed_measures import x_profile

pytestmark = pytest.mark.xdist_group("bed_blocks")

BLOCK = 0.2
LENGTH = 0.6
WIDTH = 0.24
D = 0.028
SEAM_Z = 4.0
"""Bound on a seam slice's z-score (module docstring: measured within 1.9 and 2.7)."""


def _scenario(**bed):
    return Scenario.model_validate({
        "gravel": {"radius_min": 0.012, "radius_max": 0.016, "young": 1e8},
        "bin": {"length": bed.pop("length", LENGTH), "width": bed.pop("width", WIDTH)},
        "bed": {"height": 0.10, "rest_energy": 1e-3, "block_length": BLOCK, **bed}})


@pytest.fixture(scope="module")
def tiled():
    return prepare_bed(_scenario())


def test_the_tiled_bed_is_made_of_translated_copies_of_the_block(tiled):
    block = tiled.block
    assert block is not None and block.model.domain_period == (BLOCK, 0.0, 0.0)
    rep = tiled.report["block"]
    assert rep["copies"] == 3 and rep["block_length_m"] == BLOCK and rep["block_particles"] == block.model.body_count
    prep = _tile_preparation(_scenario(), block)             # the tiling before its settle
    m, s = prep.model, prep.state
    assert m.body_count == 3 * block.model.body_count - rep["removed_at_end_walls"] == tiled.model.body_count
    assert not m.periodic and {"x_min", "x_max"} <= {w.name for w in m.walls}
    x_lo = s.sphere_position[:, 0] - m.sphere_radius
    x_hi = s.sphere_position[:, 0] + m.sphere_radius
    assert x_lo.min() >= 0.0 and x_hi.max() <= LENGTH
    # every kept particle is a block particle translated by a whole number of blocks
    bx = block.state.body_position
    for b in range(m.body_count):
        k = np.round((s.body_position[b, 0] - bx[:, 0]) / BLOCK)
        hit = np.flatnonzero(np.all(np.abs(s.body_position[b] - bx - np.outer(k, [BLOCK, 0, 0])) < 1e-12, axis=1)
                             & np.all(np.abs(s.body_quaternion[b] - block.state.body_quaternion) < 1e-15, axis=1))
        assert hit.size == 1
    assert tiled.report["settled"] and tiled.report["particles"] == tiled.model.body_count


def _block_particle(block, s, b):
    """The block particle of which tiled particle b is a copy, and the copy's shift k."""
    bx = block.state.body_position
    k = np.round((s.body_position[b, 0] - bx[:, 0]) / BLOCK)
    hit = np.flatnonzero(np.all(np.abs(s.body_position[b] - bx - np.outer(k, [BLOCK, 0, 0])) < 1e-12, axis=1))
    return int(hit[0]), int(k[hit[0]])


def test_the_copies_keep_the_block_contact_state(tiled):
    block = tiled.block
    prep = _tile_preparation(_scenario(), block)
    m, s = prep.model, prep.state
    zone = prep.info["tiling"]["end_zone_m"]
    x = s.body_position[:, 0]
    assert np.array_equal(s.body_active, (x < zone) | (x > LENGTH - zone)) and 0 < s.body_active.sum() < m.body_count
    dem_active.set_active(m, s, np.ones(m.body_count, bool))
    compute_forces(m, s, 0.0)
    at_rest = copy.deepcopy(block.state)           # the copies start at rest: no damping forces
    for a in (at_rest.body_velocity, at_rest.body_angular_momentum, at_rest.body_angular_velocity):
        a[:] = 0.0
    compute_forces(block.model, at_rest, 0.0)
    weight = block.model.body_mass * 9.81
    inner = np.flatnonzero((x > BLOCK) & (x < 2 * BLOCK))          # copy 1: every neighbour kept
    assert inner.size > 50
    for b in inner:
        src, k = _block_particle(block, s, b)
        assert k == 1
        for field in ("body_force", "body_torque"):
            tiled_v, block_v = getattr(s, field)[b], getattr(at_rest, field)[src]
            assert np.allclose(tiled_v, block_v, rtol=0.0, atol=1e-9 * weight[src]), (field, b, tiled_v, block_v)
    # the same without the carried histories: the friction forces are lost
    s.pair_history[:] = 0.0
    s.pair_rolling[:] = 0.0
    compute_forces(m, s, 0.0)
    gap = max(np.abs(s.body_force[b] - at_rest.body_force[_block_particle(block, s, b)[0]]).max() / weight[0]
              for b in inner)
    assert gap > 0.05


def test_the_seams_between_copies_leave_no_mark(tiled):
    centres = np.round(np.arange(0.05, LENGTH - 0.049, 0.05), 6)
    slices = [(c - 0.025, c + 0.025) for c in centres]
    prof = x_profile(tiled.model, tiled.state, WIDTH, tiled.report["surface_height_m"], D, slices)
    seams = np.isin(centres, [BLOCK, 2 * BLOCK])
    interior = ~seams & (centres > 0.05) & (centres < LENGTH - 0.05)
    for key in ("packing", "floor_pressure"):
        v = prof[key]
        z = (v[seams] - v[interior].mean()) / v[interior].std(ddof=1)
        assert np.all(np.abs(z) <= SEAM_Z), (key, z)
    assert 0.5 < prof["packing"][interior].mean() < 0.65


def test_a_block_file_tiles_another_bin_and_is_checked(tiled, tmp_path):
    save_bed(tmp_path / "bed.h5", tiled)
    block_file = tmp_path / BLOCK_FILE
    assert block_file.is_file()
    save_bed(tmp_path / "bed-0123abcd.h5", tiled)          # a sweep's shared bed keeps its own block
    assert block_path(tmp_path / "bed-0123abcd.h5").name == "bed-0123abcd-block.h5"
    assert (tmp_path / "bed-0123abcd-block.h5").is_file()
    longer = prepare_bed(_scenario(length=0.8, block_file=str(block_file)))
    rep = longer.report["block"]
    assert rep["copies"] == 4 and rep["block_file"] == str(block_file)
    assert longer.report["settle_time_s"] == tiled.block.report["settle_time_s"]     # the block's, not redone
    # the end zones are the same block particles at any length: what settles does not grow with it
    assert rep["settled_particles"] == tiled.report["block"]["settled_particles"] < tiled.model.body_count / 2
    with pytest.raises(InputError) as e:
        prepare_bed(_scenario(width=0.3, block_file=str(block_file)))
    assert e.value.field == "bed.block_file" and "bin" in str(e.value) and "width" in str(e.value)
    with pytest.raises(InputError, match="bed.block_file"):
        prepare_bed(_scenario(block_file=str(tmp_path / "missing.h5")))
