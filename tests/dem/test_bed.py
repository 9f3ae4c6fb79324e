"""Many-particle behaviour: determinism, history across neighbour rebuilds, the benchmark
problem against the peers, input validation."""

import copy
import dataclasses
import math
from pathlib import Path

import numba
import numpy as np
import pytest

from rutlab.contact.materials import Material
from rutlab.core.errors import InputError
from rutlab.dem import ModelBuilder, run, step, templates
from rutlab.dem.quaternion import random_unit
from rutlab.dem.size_distribution import paper_default

GRAVEL = Material("gravel", young=5e7, poisson=0.3, density=2600.0, friction=0.5, restitution=0.3)
T_BED = 0.15  # s: the four-layer column falls and packs
PEERS = next((p / "shared" / "peers" for p in Path(__file__).resolve().parents
              if (p / "shared" / "peers" / "gen_pack.py").is_file()), Path("shared/peers"))


def _gravel_bed(seed=7, n=64, skin=None, rolling=0.0):
    """A loose column of the paper's gravel mixture (cylinders, cones, cubes, r 5-7 mm)."""
    dist = paper_default()
    sample = dist.sample(n, seed)
    b = ModelBuilder(gravity=(0.0, 0.0, -9.81), skin=skin)
    b.add_material(Material("gravel", young=5e7, poisson=0.3, density=2600.0, friction=0.5,
                            restitution=0.3, rolling_friction=rolling))
    b.add_box((0, 0, 0), (0.1, 0.1, 1.0), "gravel")
    tpls = dist.particle_templates(sample)
    rng = np.random.default_rng(seed)
    pitch = 0.022  # > twice the largest bounding radius (10.4 mm)
    side = 4
    pos = []
    for k in range(n):
        i, j, layer = k % side, (k // side) % side, k // (side * side)
        pos.append((0.017 + i * pitch, 0.017 + j * pitch, 0.012 + layer * pitch))
    pos = np.array(pos)
    quat = random_unit(n, rng)
    b.add_particles(tpls, "gravel", pos, quaternion=quat,
                    velocity=rng.normal(0.0, 0.05, (n, 3)))
    return b.build()


def _fingerprint(state):
    return np.concatenate([state.body_position.ravel(), state.body_quaternion.ravel(),
                           state.body_velocity.ravel(), state.body_angular_velocity.ravel()])


def test_identical_runs_are_bit_identical():
    """Determinism (DESIGN.md principle 5): same input, same threads -> bit-identical state."""
    out = []
    for _ in range(2):
        model, state = _gravel_bed()
        run(model, state, T_BED, 2e-5)
        out.append(_fingerprint(state))
    # precondition: the bed is in contact, so contacts are exercised (clump-clump contacts of the
    # packed column: 16 +- 7 over seeds 0-5, 9 at the fewest, so only "some" is a safe bound)
    assert state.contact_count > 0
    assert np.array_equal(out[0], out[1])


def test_one_and_two_threads_agree_bit_for_bit():
    """Every force sum runs in a fixed order (per-sphere gather over a sorted list, per-block
    wall reductions), so the result does not depend on the thread count.  The packed bed is
    advanced from the same state with 1 and with 2 threads, parallel kernels forced on."""
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 threads")
    model, state = _gravel_bed(rolling=0.1)
    run(model, state, T_BED, 2e-5)
    model = dataclasses.replace(model, parallel_threshold=0)
    out = []
    for threads in (1, 2):
        numba.set_num_threads(threads)
        try:
            s = copy.deepcopy(state)
            run(model, s, T_BED + 0.004, 2e-5)
        finally:
            numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
        out.append(_fingerprint(s))
    assert s.contact_count > 0
    assert np.array_equal(out[0], out[1])


def test_history_survives_neighbour_rebuilds():
    """A tiny skin forces a rebuild nearly every step; the tangential history is inherited, so
    the result equals the large-skin run to round-off (a reset would change it by far more)."""
    res = []
    builds = []
    for skin in (1e-7, 3e-3):
        model, state = _gravel_bed(skin=skin)
        run(model, state, T_BED, 2e-5)
        res.append(_fingerprint(state))
        builds.append(state.neighbour_builds)
    # every step vs rarely: 7501 rebuilds in 7500 steps in each of seeds 0-5 (some sphere of
    # the settling column moves more than skin / 2 = 5e-8 m in every step)
    assert builds[0] == 7501 and builds[1] < builds[0] / 50
    scale = np.abs(res[1]).max()
    assert np.abs(res[0] - res[1]).max() < 1e-9 * scale


def test_newtons_third_law_in_a_bed():
    """Contacts between clumps are equal and opposite and their torques balance: with gravity
    and walls off the total force and total torque about the origin vanish to round-off."""
    model, state = _gravel_bed(n=64)
    run(model, state, T_BED, 2e-5)
    b = ModelBuilder(gravity=(0.0, 0.0, 0.0))
    b.add_material(GRAVEL)
    # squeeze the same particles closer so that many overlap slightly, random spins
    rng = np.random.default_rng(3)
    centre = state.body_position.mean(axis=0)
    pos = centre + (state.body_position - centre) * 0.995
    tpls = [model.templates[t] for t in model.body_template]
    b.add_particles(tpls, "gravel", pos, quaternion=state.body_quaternion,
                    velocity=rng.normal(0, 0.1, pos.shape), angular_velocity=rng.normal(0, 5, pos.shape))
    b.overlap_tolerance = 0.2
    m2, s2 = b.build()
    for _ in range(20):
        step(m2, s2, 2e-5)
    assert s2.contact_count > 0                  # precondition: the squeezed bed is in contact
    f = s2.body_force.sum(axis=0)
    torque = (np.cross(s2.body_position, s2.body_force) + s2.body_torque).sum(axis=0)
    fscale = np.abs(s2.body_force).max()
    assert np.abs(f).max() < 1e-12 * fscale * m2.body_count
    assert np.abs(torque).max() < 1e-12 * fscale * 0.1 * m2.body_count


@pytest.mark.skipif(not (PEERS / "gen_pack.py").is_file(), reason="shared/peers not present")
def test_settle_lattice_matches_peers_data(tmp_path):
    """The built-in settle lattice is the peers' data file (gen_pack.py) to its 9 digits."""
    from rutlab.benchmarks import dem as bench

    data = bench.generate_peer_data("settle", 2000, PEERS, tmp_path)
    pos_file, radius, _, box = bench.read_data(data)
    pos, lx, ly = bench.fcc_lattice(2000)
    assert np.allclose(pos, pos_file, rtol=0, atol=1e-9)
    assert lx == pytest.approx(box[1], abs=1e-9) and ly == pytest.approx(box[3], abs=1e-9)
    assert np.all(radius == 0.006)


@pytest.mark.skipif(not (PEERS / "results.csv").is_file(), reason="shared/peers/results.csv not present")
def test_settle_benchmark_matches_the_peers_bed_height():
    """peers/README.md section 6 and results.csv: after 2000 steps of the 10,000-sphere settle
    (FCC lattice start, mean height 23.088 mm), LAMMPS, LIGGGHTS and Yade give a mean sphere
    height of 22.917-22.929 mm (their damping formulas differ: 12 um apart).  rutlab must land
    within that spread widened by the spread itself on each side (22.905-22.941 mm)."""
    import csv

    from rutlab.benchmarks import dem as bench

    rows = [r for r in csv.DictReader(open(PEERS / "results.csv"))
            if r["problem"] == "settle" and r["n"] == "10000" and r["steps"] == "2000" and r["zmean1"]]
    peers = {r["code"]: float(r["zmean1"]) for r in rows}
    assert {"lammps", "liggghts", "yade"} <= set(peers), sorted(peers)
    lo, hi = min(peers.values()), max(peers.values())
    r = bench.run("settle", 10000, 1999)          # + the benchmark's warm-up step: 2000 steps
    assert lo - (hi - lo) <= r["mean_z"] <= hi + (hi - lo), (r["mean_z"], peers)


def test_settle_benchmark_single_layer_falls_onto_the_floor():
    """The 2,000-sphere settle lattice is one layer: it falls from its 0.1 mm gap onto the
    floor and rests there (mean height = the radius, 6 mm; every sphere on the floor)."""
    from rutlab.benchmarks import dem as bench

    r = bench.run("settle", 2000, 1200)
    for key in ("sphere_steps_per_s", "particle_steps_per_s", "contacts_per_sphere", "threads",
                "peak_rss_mb", "steps", "wall_s"):
        assert key in r
    # one layer of 2000 spheres on the floor: it drops from 0.1 mm + 6 mm
    assert r["mean_z"] == pytest.approx(0.006, abs=2e-5)
    assert r["wall_contacts"] >= 2000


def test_self_similar_settle_beds_keep_the_depth_and_scale_the_plan():
    """``bench dem --layers L``: the settle bed of N spheres in L layers.  At L = 25, N = 50,000
    it is the peers' bed exactly (80 x 50 sites); at N = 12,500 and 200,000 the plan is 40 x 25
    and 160 x 100 sites (x 1/2, x 2 per side) with the same lattice height, so the box grows as
    (n_sites - 1) h + 2 (r + clearance).  Counts the lattice cannot fill are refused."""
    from rutlab.benchmarks import dem as bench

    peers, lx, ly = bench.fcc_lattice(50000)
    same, lx25, ly25 = bench.fcc_lattice(50000, 25)
    assert np.array_equal(peers, same) and (lx, ly) == (lx25, ly25)
    h = math.sqrt(2.0) * bench.R * bench.SPACING
    for n, sites in ((12500, (40, 25)), (200000, (160, 100))):
        assert bench.footprint(n, 25) == sites
        pos, lx_n, ly_n = bench.fcc_lattice(n, 25)
        assert pos.shape == (n, 3)
        assert pos[:, 2].max() == pytest.approx(peers[:, 2].max(), rel=1e-12)        # the same depth
        assert lx_n == pytest.approx((sites[0] - 1) * h + 2 * (bench.R + bench.CLEAR), rel=1e-12)
        assert ly_n == pytest.approx((sites[1] - 1) * h + 2 * (bench.R + bench.CLEAR), rel=1e-12)
    with pytest.raises(InputError, match="--n"):
        bench.footprint(1001, 25)
    with pytest.raises(InputError, match="--layers"):
        bench.run("clumps", 5000, 1, layers=25)


def test_bad_input_messages():
    """Each bad input raises one InputError naming the field and what is allowed."""
    with pytest.raises(InputError, match="radius"):
        templates.sphere(-0.001)
    with pytest.raises(InputError, match="density"):
        Material("x", young=1e7, poisson=0.3, density=0.0)
    with pytest.raises(InputError, match="poisson"):
        Material("x", young=1e7, poisson=0.5)
    with pytest.raises(InputError, match="restitution"):
        Material("x", young=1e7, poisson=0.3, restitution=0.0)
    with pytest.raises(InputError, match="restitution"):
        Material("x", young=1e7, poisson=0.3, restitution=1.2)
    with pytest.raises(InputError, match="young"):
        Material("x", young="stiff", poisson=0.3)
    b = ModelBuilder()
    b.add_material(GRAVEL)
    with pytest.raises(InputError, match="material"):
        b.add_particle(templates.sphere(0.01), "steel", (0, 0, 0))
    # initially interpenetrating clumps
    b.add_particle(templates.sphere(0.01), "gravel", (0, 0, 0.05))
    b.add_particle(templates.sphere(0.01), "gravel", (0.015, 0, 0.05))
    with pytest.raises(InputError, match=r"particle\[0\] and particle\[1\]"):
        b.build()
    # a particle outside the bin
    b = ModelBuilder()
    b.add_material(GRAVEL)
    b.add_box((0, 0, 0), (0.1, 0.1, 0.1), "gravel")
    b.add_particle(templates.sphere(0.01), "gravel", (0.05, 0.05, 0.05))
    b.add_particle(templates.sphere(0.01), "gravel", (0.15, 0.05, 0.05))
    with pytest.raises(InputError, match=r"particle\[1\].*x_max"):
        b.build()


def test_unstable_time_step_is_refused():
    """dt above 0.3 of the Rayleigh step is refused with the estimates in the message."""
    b = ModelBuilder()
    b.add_material(GRAVEL)
    b.add_particle(templates.sphere(0.006), "gravel", (0, 0, 0))
    model, state = b.build()
    from rutlab.dem.timestep import estimates

    est = estimates(model)
    # Rayleigh step for r = 6 mm, rho 2600, G = 19.2 MPa, nu 0.3 (peers/README: 2.4e-4 s)
    assert est["rayleigh"] == pytest.approx(2.4e-4, rel=0.02)
    with pytest.raises(InputError, match="Rayleigh"):
        step(model, state, 1e-4)
    step(model, state, 1e-4, allow_unsafe_dt=True)
    assert math.isfinite(state.body_position[0, 2])


def test_readme_example_runs():
    """The scripting example of README.md runs as written and the particle comes to rest."""
    import re

    text = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    code = re.findall(r"```python\n(.*?)```", text, re.S)[0]
    ns: dict = {}
    exec(compile(code, "README.md", "exec"), ns)
    state = ns["state"]
    assert abs(state.body_velocity[0, 2]) < 1e-3
    assert np.linalg.norm(state.wall_reaction[0]) == pytest.approx(ns["model"].body_mass[0] * 9.81, rel=1e-3)


def test_run_until_stops_after_the_first_chunk_where_the_criterion_holds():
    """``run_until``, the chunked loop of the rigs' settle and compaction criteria: a sphere
    falling from rest under g (no contact) passes z0 - h at t* = sqrt(2 h / g) (free fall);
    the run stops at the end of the chunk that contains t*, and returns False after whole
    chunks covering the time limit when the criterion never holds."""
    from rutlab.dem import run_until

    g, h, dt, every = 9.81, 0.05, 1e-5, 100
    b = ModelBuilder(gravity=(0.0, 0.0, -g))
    b.add_material(GRAVEL)
    b.add_particle(templates.sphere(0.005), "gravel", position=(0.0, 0.0, 1.0))
    model, state = b.build()
    fallen = run_until(model, state, dt, lambda m, s: s.body_position[0, 2] < 1.0 - h, every_steps=every,
                       limit=1.0)
    t_star = math.sqrt(2.0 * h / g)                                  # 0.10096 s
    chunk = every * dt
    assert fallen and state.time == pytest.approx(math.ceil(t_star / chunk) * chunk, abs=0.5 * dt)
    t0 = state.time
    assert not run_until(model, state, dt, lambda m, s: False, every_steps=every, limit=0.01)
    assert 0.01 - 0.5 * dt <= state.time - t0 <= 0.01 + chunk + 0.5 * dt    # whole chunks, at least the limit
