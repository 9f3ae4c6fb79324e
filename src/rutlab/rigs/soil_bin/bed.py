"""Gravel bed preparation for the soil bin, and bed files that many tire tests reuse.

Protocol (``prepare_bed``; keys of the scenario's ``[gravel]``, ``[bin]`` and ``[bed]``):

1. **Insert.** N particles of the scenario's mixture of multi-sphere GPMs (cylinder, cone,
   cube, sphere, and shapes from files, ``rutlab.rigs.soil_bin.gravel_shapes``; number
   fractions, equivalent radius uniform in [radius_min, radius_max]) are
   placed by random sequential addition without overlaps: random orientations, centres
   uniform in a column above the bin floor, every member sphere inside the bin and clear of
   every member sphere placed before. The column is as tall as the particles need to fill
   ``insertion_fraction`` of its volume. N fills the bin to 1.05 x ``height`` + one diameter at a packing of 0.55, so
   that trimming leaves a full bed.
2. **Settle** under gravity (with the particle friction ``deposition_friction`` if given, and
   then no rolling resistance: a common way to make a dense bed, since low friction lets the
   particles pack closer; with the Young's modulus ``deposition_young`` if given, whose longer
   time step makes the deposition cheaper) until the mean kinetic energy per particle is below
   ``rest_energy`` x m g d (m, d: mean particle mass and diameter), checked every 10 ms after
   the first 50 ms, at most ``max_settle_time``.
3. **Compact** (optional, ``compaction_packing`` > 0): a rigid frictionless plate comes down at
   ``compaction_speed`` until the particles under it fill ``compaction_packing`` of the volume
   below it or its pressure reaches ``compaction_pressure`` (a jammed bed is not crushed), goes
   back up, and the bed settles again; which limit stopped it is reported.
4. **Trim** the particles whose centre lies above ``height`` and settle again, now with the
   gravel's own friction.

**Bed blocks** (``block_length`` > 0, issue 16 §1): steps 1-4 make one block of the bin's width
and depth, ``block_length`` long and periodic along x (``rutlab.dem.periodic``: no end walls,
clumps straddle the boundary), or ``block_file`` gives one made before.  5. **Tile**: copies of
the block at x = 0, L_b, 2 L_b, ... fill the bin (a periodic block's copies meet without a seam);
the particles that cross the bin's end walls are removed and the bed settles once more.  The
cost of steps 1-4 is that of the block, whatever the bin length; the block is saved beside the
bed (``bed-block.h5``, reusable for any bin length), and the bed's report records the block and
the tiling (``block``).

A preparation given :class:`BedCheckpoints` saves a :class:`Preparation` (phase, Model, State,
what was measured) every ``bed.checkpoint_interval`` of simulated time and on SIGINT/SIGTERM, and
continues from it when run again: the bed is bit-identical to an uninterrupted preparation.

Reported (``Bed.report``): particle and sphere counts, the particles of each shape (``shapes``)
and the fit of each file shape (``shape_fits``: spheres, volume and inertia error against the
mesh, ``rutlab.dem.template_files``), surface height (the mean over a grid of
cells of width 2 d, away from the walls, of the highest sphere top in each cell: where the
tire is placed and its sinkage counted from), the bulk packing fraction and the equivalent
height (``rutlab.dem.packing.bed_packing``: the solid fraction of the union of the spheres,
measured 2 d clear of the walls, d clear of the floor and of the top; the height of a flat bed
of that fraction holding the same solid), settling times and wall time.

``save_bed`` / ``load_bed``: an HDF5 checkpoint (``rutlab.core.checkpoint``) of the DEM Model
and State with a *signature*, the scenario keys the bed was made from (``[gravel]``, ``[bin]``
and ``[bed]`` except ``file``, and ``run.seed``; a ``[[gravel.templates]]`` file enters as the
SHA-256 of its content, not its path). Loading a bed whose signature differs from
the scenario is an :class:`InputError` naming the differing keys, never a silent mix.  With
``bed.resettle`` a bed that differs in the gravel's contact keys alone (:data:`CONTACT_KEYS`) is
rebuilt under the scenario's and settled again (:func:`resettle`): the same grains at other
contact constants, so that a study of those constants compares them on one bed.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
from numba import njit

from rutlab.contact.materials import Material
from rutlab.core.checkpoint import load_checkpoint, save_checkpoint
from rutlab.core.config import differences
from rutlab.core.errors import InputError, RunStopped
from rutlab.dem import active as dem_active
from rutlab.dem import neighbours, timestep
from rutlab.dem.model import ModelBuilder
from rutlab.dem.quaternion import random_unit, to_matrix
from rutlab.dem.simulation import run as dem_run
from rutlab.dem.simulation import compute_forces, run_until
from rutlab.dem.size_distribution import SizeDistribution
from rutlab.rigs.soil_bin import gravel_shapes
from rutlab.rigs.soil_bin.bed_measures import bulk_packing, particle_volumes, shape_counts, surface_height

GRAVITY = 9.81
SETTLE_CHECK = 0.01
"""Interval (s) of the settling criterion."""
SETTLE_MIN = 0.05
"""Settling runs at least this long (s)."""
FILL_PACKING = 0.55
"""Packing fraction assumed to size the particle count."""
REBUILD_OVERLAP = 0.2
"""Overlap (fraction of the smaller radius) allowed when a settled bed is rebuilt (trimming)."""
TIME_STEP_FACTOR = 0.8
"""Preparation time step as a fraction of the DEM stable limit."""
END_ZONE_DIAMETERS = 4.0
"""A tiled bed settles the particles within this many largest particle diameters of its end
walls; the rest keeps the block's equilibrium, frozen (``_carry_contacts``)."""
INSERT_ATTEMPTS = 4
INSERT_GROWTH = 1.25
"""A random insertion that finds no place is retried in a column this much taller, at most
``INSERT_ATTEMPTS`` times in all."""
BLOCK_FILE = "bed-block.h5"
"""The periodic block of a run directory's tiled bed ``bed.h5``, written beside it (reusable:
``bed.block_file``; :func:`block_path`)."""


def block_path(bed_path):
    """Where the block of the tiled bed ``bed_path`` is written: ``<stem>-block.h5`` beside it
    (``bed-block.h5`` for a run's ``bed.h5``; a sweep's shared ``bed-<key>.h5`` beds each keep
    their own block)."""
    from pathlib import Path

    bed_path = Path(bed_path)
    return bed_path.with_name(f"{bed_path.stem}-block.h5")
CHARACTERISTIC_SPEED = 2.0
"""Impact speed (m/s) for the Hertz time-step estimate of the tire test's particles."""


@dataclass
class Bed:
    """A prepared bed: the DEM ``model`` and ``state`` (bin walls and particles, at rest),
    the ``signature`` it was made from and the ``report`` of the preparation."""

    model: object
    state: object
    signature: dict
    report: dict = field(default_factory=dict)
    block: Bed | None = None
    """The periodic block the bed was tiled from (``bed.block_length`` > 0), else None."""


LINEAR_LAW_KEYS = ("contact_law", "normal_stiffness", "tangential_stiffness_ratio")
"""Gravel keys of the linear law: out of the signature of a Hertz-Mindlin bed, which they do not
change (so the beds of versions before them still load)."""


CONTACT_KEYS = ("young", "poisson", "restitution", "friction", "rolling_friction", "contact_law") + LINEAR_LAW_KEYS
"""Gravel keys of the contact law alone: a bed made with other values holds the same grains, and
``bed.resettle`` settles it again under the scenario's (:func:`resettle`)."""


def signature(scenario) -> dict:
    """The scenario keys a bed depends on (see the module docstring)."""
    bed = scenario.bed.model_dump()
    for key in ("file", "block_file", "checkpoint_interval", "resettle"):
        bed.pop(key, None)
    if not bed["block_length"]:
        bed.pop("block_length")          # an untiled bed: the signature of the versions before blocks
    gravel = scenario.gravel.model_dump()
    if gravel["contact_law"] == "hertz_mindlin":
        for key in LINEAR_LAW_KEYS:
            gravel.pop(key)
    if gravel["templates"]:              # a file shape is its content, wherever the file lies
        for entry, digest in zip(gravel["templates"], gravel_shapes.file_digests(scenario.gravel)):
            entry["file"] = "sha256:" + digest
    else:
        gravel.pop("templates")          # built-in shapes only: the signature of the versions before files
    return {"gravel": gravel, "bin": scenario.bin.model_dump(), "bed": bed, "seed": scenario.run.seed}


def block_signature(scenario) -> dict:
    """The keys a bed block depends on: the bed's, less the bin length."""
    sig = signature(scenario)
    sig["bin"].pop("length")
    return sig


def block_scenario(scenario):
    """The scenario of the block of a tiled bed: the bin ``bed.block_length`` long."""
    return scenario.model_copy(update={"bin": scenario.bin.model_copy(update={"length": scenario.bed.block_length})})


def rest_threshold(factor: float, scenario, model) -> float:
    """A settling threshold: ``factor`` x m g d (J), m the model's mean particle mass, d the
    gravel's mean diameter."""
    d = 2.0 * 0.5 * (scenario.gravel.radius_min + scenario.gravel.radius_max)
    return factor * float(model.body_mass.mean()) * GRAVITY * d


def distribution(scenario) -> SizeDistribution:
    return gravel_shapes.distribution(scenario.gravel)


def bin_builder(scenario, extra_height: float = 0.0, overlap_tolerance: float = 1e-3,
                deposition: bool = False, periodic: bool = False) -> tuple[ModelBuilder, Material]:
    """Builder with the gravel and the bin walls (floor z = 0, 0 <= x <= L, |y| <= W/2).
    ``overlap_tolerance``: the initial overlaps allowed (a settled bed has contact overlaps);
    ``deposition``: the deposition material instead of the gravel's, with ``bed.deposition_friction``
    (if given; then no rolling resistance either, so that the packing of such a bed does not
    depend on the test's rolling friction) and ``bed.deposition_young`` (if given); ``periodic``:
    periodic along x over [0, L) instead of the end walls (a bed block)."""
    b_, bd = scenario.bin, scenario.bed
    mat = scenario.gravel.material()
    if deposition and bd.deposition_friction is not None:
        mat = replace(mat, friction=bd.deposition_friction, rolling_friction=0.0)
    if deposition and bd.deposition_young is not None:
        mat = replace(mat, young=bd.deposition_young)
    b = ModelBuilder(gravity=(0.0, 0.0, -GRAVITY), overlap_tolerance=overlap_tolerance,
                     characteristic_speed=max(CHARACTERISTIC_SPEED, math.sqrt(2 * GRAVITY * extra_height)))
    b.add_material(mat)
    # steel walls; under the linear law their spring is rigid (a particle on a wall: 2 k_n)
    wall = Material("wall", young=2.0e11, poisson=0.3, density=7850.0, friction=b_.wall_friction,
                    restitution=mat.restitution, contact_law=mat.contact_law)
    floor = Material("floor", young=2.0e11, poisson=0.3, density=7850.0, friction=b_.floor_friction,
                     restitution=mat.restitution, contact_law=mat.contact_law)
    b.add_material(wall)
    b.add_material(floor)
    b.set_pair("gravel", "wall", friction=b_.wall_friction)
    b.set_pair("gravel", "floor", friction=b_.floor_friction)
    w = 0.5 * b_.width
    b.add_wall((0.0, 0.0, 0.0), (0, 0, 1), "floor", name="floor")
    if periodic:
        b.set_periodic("x", 0.0, b_.length)
    else:
        b.add_wall((0.0, 0.0, 0.0), (1, 0, 0), "wall", name="x_min")
        b.add_wall((b_.length, 0.0, 0.0), (-1, 0, 0), "wall", name="x_max")
    b.add_wall((0.0, -w, 0.0), (0, 1, 0), "wall", name="y_min")
    b.add_wall((0.0, w, 0.0), (0, -1, 0), "wall", name="y_max")
    return b, mat


@njit(cache=True)
def _clear_of_placed(xs, rr, keys, dims, periodic_x, period, head, nxt, px, pr):
    """True when no member sphere (xs, rr; cells ``keys``) overlaps a placed sphere: the placed
    spheres of the 27 cells around each one (cell lists ``head``/``nxt`` over the grid ``dims``,
    cells 2 r_max wide, so every overlapping pair is in neighbouring cells), the x separation in
    the minimum image when ``periodic_x``."""
    nx, ny, nz = dims[0], dims[1], dims[2]
    for a in range(xs.shape[0]):
        for dz in range(-1, 2):
            cz = keys[a, 2] + dz
            if cz < 0 or cz >= nz:
                continue
            for dy in range(-1, 2):
                cy = keys[a, 1] + dy
                if cy < 0 or cy >= ny:
                    continue
                for dx in range(-1, 2):
                    cx = keys[a, 0] + dx
                    if periodic_x:
                        cx %= nx
                    elif cx < 0 or cx >= nx:
                        continue
                    j = head[(cz * ny + cy) * nx + cx]
                    while j >= 0:
                        sx = xs[a, 0] - px[j, 0]
                        if periodic_x:
                            sx -= period * np.floor(sx / period + 0.5)
                        sy = xs[a, 1] - px[j, 1]
                        sz = xs[a, 2] - px[j, 2]
                        rs = rr[a] + pr[j]
                        if sx * sx + sy * sy + sz * sz < rs * rs:
                            return False
                        j = nxt[j]
    return True


def insert_random(templates, lower, upper, rng: np.random.Generator, tries: int = 1000, periodic_x: bool = False):
    """Random sequential addition of clumps: for every template (largest first) a random centre
    and orientation such that every member sphere lies inside the box [lower, upper] and
    overlaps no member sphere placed before.  Returns (centres (n, 3), quaternions (n, 4)).
    ``periodic_x``: the box is periodic along x (centres uniform in [lower_x, upper_x), member
    spheres may cross, overlaps in the minimum image).
    Raises InputError when a particle finds no place in ``tries`` attempts (box too full)."""
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    n = len(templates)
    r_max = max(float(t.sphere_radius.max()) for t in templates)
    cell = 2.0 * r_max
    period = float(upper[0] - lower[0]) if periodic_x else 0.0
    nx = max(1, int(period / cell)) if periodic_x else 0
    edge = np.array([period / nx if periodic_x else cell, cell, cell])
    dims = np.floor((upper - lower) / edge).astype(np.int64) + 1
    if periodic_x:
        dims[0] = nx
    head = np.full(int(np.prod(dims)), -1, np.int64)
    total = sum(len(t.sphere_radius) for t in templates)
    nxt = np.full(total, -1, np.int64)
    px = np.zeros((total, 3))
    pr = np.zeros(total)
    placed = 0
    pos = np.zeros((n, 3))
    quat = np.zeros((n, 4))
    order = np.argsort([-t.bounding_radius for t in templates], kind="stable")
    solid_placed = 0.0
    for i in order:
        tpl = templates[i]
        rr = np.asarray(tpl.sphere_radius, float)
        for _ in range(tries):
            q = random_unit(1, rng)[0]
            off = np.asarray(tpl.sphere_offset) @ to_matrix(q).T
            lo = (lower + rr[:, None] - off).max(axis=0)
            hi = (upper - rr[:, None] - off).min(axis=0)
            if periodic_x:
                lo[0], hi[0] = lower[0], upper[0]
            if np.any(hi <= lo):
                continue
            c = rng.uniform(lo, hi)
            xs = c + off
            keys = np.floor((xs - lower) / edge).astype(np.int64)
            if periodic_x:
                keys[:, 0] %= nx
            if placed and not _clear_of_placed(xs, rr, keys, dims, periodic_x, period, head, nxt, px, pr):
                continue
            pos[i], quat[i] = c, q
            for x, r, k in zip(xs, rr, keys):
                cid = (k[2] * dims[1] + k[1]) * dims[0] + k[0]
                px[placed], pr[placed] = x, r
                nxt[placed], head[cid] = head[cid], placed
                placed += 1
            solid_placed += tpl.volume
            break
        else:
            raise InputError("bed.insertion_fraction", f"{solid_placed / np.prod(upper - lower):.3g} reached",
                             f"a smaller fraction: random insertion found no free place for particle {i} "
                             f"in {tries} tries")
    return pos, quat


def settle(model, state, dt: float, rest: float, limit: float, progress=None, label: str = "settle",
           *, t0: float | None = None, tick=None) -> tuple[bool, float]:
    """Run until the mean kinetic energy per particle (of the active particles,
    ``rutlab.dem.active``) is below ``rest`` (J); (settled, time).

    t0 : the time the settling started (default now; a resumed preparation passes the saved one);
    tick : called after every criterion check (``Preparation`` checkpoints and stop requests)."""
    t0 = state.time if t0 is None else t0

    def rested(model, state) -> bool:
        moving = model.body_free if getattr(state, "body_active", None) is None else model.body_free & state.body_active
        ke = float(state.body_kinetic_energy(model)[moving].mean())
        if progress is not None:
            progress(label, state.time - t0, limit, ke / rest)
        if state.time - t0 >= SETTLE_MIN and ke < rest:
            return True
        if tick is not None:
            tick()
        return False

    settled = run_until(model, state, dt, rested, every_steps=max(1, int(round(SETTLE_CHECK / dt))), limit=limit,
                        t0=t0)
    return settled, state.time - t0


def _rebuild(scenario, model, state, keep: np.ndarray, deposition: bool = False):
    """A new model and state with the particles ``keep`` only (at their current poses, at rest;
    their contact overlaps are allowed, up to the DEM health bound), periodic if ``model`` is;
    ``deposition``: with the deposition material (:func:`bin_builder`)."""
    b, mat = bin_builder(scenario, overlap_tolerance=REBUILD_OVERLAP, deposition=deposition, periodic=model.periodic)
    tpl = [model.templates[k] for k in model.body_template[keep]]
    b.add_particles(tpl, mat.name, state.body_position[keep], quaternion=state.body_quaternion[keep])
    return b.build()


@dataclass(eq=False)
class Preparation:
    """Where a bed preparation stands, so that an interrupted one continues (``prepare_bed`` with
    ``checkpoints``): the phase, the DEM Model and State of that phase, the time the phase
    started, the step, the settling energy and what has been measured so far (``info``)."""

    phase: str
    model: object
    state: object
    phase_start: float
    dt: float
    rest: float
    info: dict
    block: Bed | None = None
    """The finished periodic block, once a tiled bed's block is done (phase ``tile`` on)."""


@dataclass
class BedCheckpoints:
    """Checkpointing of a bed preparation: ``path`` (a ``Preparation`` and the bed's signature) is
    written every ``interval`` s of simulated time; a request on ``stop``
    (:class:`rutlab.core.signals.StopRequests`) makes the preparation write it and raise
    :class:`RunStopped` for ``run_dir``."""

    path: object
    interval: float
    run_dir: object = None
    stop: object = None
    _last: float = field(default=-math.inf, repr=False)


def prepare_bed(scenario, progress=None, checkpoints: BedCheckpoints | None = None) -> Bed:
    """Insert, settle, optionally compact, trim and settle the bed (module docstring).
    ``progress(phase, time, limit, energy_ratio)`` is called every settling check.

    With ``checkpoints`` the preparation is saved every ``checkpoints.interval`` of simulated time
    and on a stop request, and a preparation found at ``checkpoints.path`` (made with the same
    scenario keys) is continued instead of started: the bed is bit-identical to an uninterrupted
    preparation."""
    t_wall = time.perf_counter()
    sig = signature(scenario)
    prep = _load_preparation(checkpoints, sig) if checkpoints is not None else None
    if prep is None and scenario.bed.block_file:
        block = _load_block(scenario)
        prep = _tile_preparation(scenario, block)
        prep.block = block
    elif prep is None:
        prep = _insert(block_scenario(scenario) if scenario.bed.block_length else scenario)
    wall_before = prep.info.get("wall_s", 0.0)

    def tick():
        if checkpoints is None:
            return
        stop = checkpoints.stop is not None and checkpoints.stop.requested
        if stop or prep.state.time - checkpoints._last >= checkpoints.interval:
            prep.info["wall_s"] = wall_before + time.perf_counter() - t_wall
            save_checkpoint(checkpoints.path, preparation=prep, signature=sig)
            checkpoints._last = prep.state.time
        if stop:
            raise RunStopped(checkpoints.run_dir, prep.state.time, prep.state.step_count,
                             f"{checkpoints.stop.name} while preparing the bed ({prep.phase})",
                             checkpoints.stop.signal_number)

    while prep.phase != "done":
        # the phases before the tiling prepare the block: a bin block_length long, periodic
        in_block = prep.model.periodic and prep.phase != "tile"
        if prep.phase == "tile":
            prep.info["wall_s"] = wall_before + time.perf_counter() - t_wall
        _PHASE_RUNNERS[prep.phase](block_scenario(scenario) if in_block else scenario, prep, progress, tick)
    report = _measure(scenario, prep.model, prep.state, prep.info, prep.dt,
                      wall_s=wall_before + time.perf_counter() - t_wall)
    if prep.block is not None:
        report["block"] = dict(prep.info["tiling"], block=prep.block.report)
    return Bed(prep.model, prep.state, sig, report, prep.block)


def _surface_and_packing(scenario, model, state):
    """The bed's surface height (m) and bulk packing (module docstring), on cells and margins of
    the gravel's mean diameter d."""
    bn = scenario.bin
    d = 2.0 * 0.5 * (scenario.gravel.radius_min + scenario.gravel.radius_max)
    return (surface_height(model, state, 2.0 * d, 2.0 * d, bn.length, bn.width),
            bulk_packing(model, state, bn.length, bn.width, d))


def _measure(scenario, model, state, info: dict, dt: float, wall_s: float) -> dict:
    """The report of a finished bed (module docstring); its clock is reset to zero."""
    h, bulk = _surface_and_packing(scenario, model, state)
    state.time = 0.0
    state.step_count = 0
    return {
        "particles": model.body_count, "spheres": model.sphere_count, "inserted": info["inserted"],
        "surface_height_m": h, "packing_fraction": bulk.packing_fraction, "equivalent_height_m": bulk.height,
        "insertion_column_m": info["column"],
        "settled": bool(info["settled"] and info["settled2"] and info.get("tiling", {}).get("settled", True)),
        "settle_time_s": info["t_settle"],
        "compaction_time_s": info.get("t_compact", 0.0), "trim_settle_time_s": info["t_settle2"], "dt_s": dt,
        "deposition_dt_s": info.get("deposition_dt", dt),
        "wall_s": wall_s, **info.get("compaction", {}),
        "shapes": shape_counts(model),
        **({"shape_fits": gravel_shapes.fit_reports(scenario.gravel)} if scenario.gravel.templates else {}),
    }


def _load_block(scenario) -> Bed:
    """The block of ``bed.block_file``, checked against the scenario (gravel, bin width, bed)."""
    from pathlib import Path

    path = Path(scenario.bed.block_file)
    if not path.is_file():
        raise InputError("bed.block_file", str(path), "an existing block file (bed-block.h5 of an earlier run), "
                         "or empty to prepare the block")
    saved = load_checkpoint(path)
    if any(k not in saved for k in ("model", "state", "signature")) or not getattr(saved["model"], "periodic", False):
        raise InputError("bed.block_file", str(path), "a periodic bed block written by rutlab (bed-block.h5)")
    diff = _differences(saved["signature"], block_signature(scenario))
    if diff:
        raise InputError("bed.block_file", str(path), "a block made with the scenario's [gravel], bin width, [bed] "
                         "and run.seed; this one differs in " + "; ".join(diff))
    return Bed(saved["model"], saved["state"], saved["signature"], saved.get("report", {}))


def _load_preparation(checkpoints: BedCheckpoints, sig: dict) -> Preparation | None:
    from pathlib import Path

    path = Path(checkpoints.path)
    if not path.is_file():
        return None
    saved = load_checkpoint(path)
    diff = _differences(saved.get("signature", {}), sig)
    if "preparation" not in saved or diff:
        raise InputError("bed preparation checkpoint", str(path), "one made with the scenario's [gravel], [bin], "
                         "[bed] and run.seed" + ("; this one differs in " + "; ".join(diff) if diff else ""))
    checkpoints._last = saved["preparation"].state.time
    return saved["preparation"]


def _insert(scenario) -> Preparation:
    """Phase 1: random sequential addition in the insertion column; the settling phase next.
    With ``bed.block_length`` > 0 (``scenario`` the block's) the bin is periodic along x."""
    periodic = scenario.bed.block_length > 0.0
    g, bn, bd = scenario.gravel, scenario.bin, scenario.bed
    rng = np.random.default_rng(scenario.run.seed)
    dist = distribution(scenario)
    r_mean = 0.5 * (g.radius_min + g.radius_max)
    d = 2.0 * r_mean
    v_mean = 4.0 / 3.0 * math.pi * r_mean**3
    fill = 1.05 * bd.height + d
    n = max(1, int(math.ceil(FILL_PACKING * bn.length * bn.width * fill / v_mean)))
    sample = dist.sample(n, rng)
    tpls = dist.particle_templates(sample)
    solid = float(sum(t.volume for t in tpls))
    column = max(solid / (bd.insertion_fraction * bn.length * bn.width), 2.5 * max(t.bounding_radius for t in tpls))
    for attempt in range(INSERT_ATTEMPTS):
        # the walls exclude a layer one particle radius thick, so in a narrow bin the nominal
        # fraction can be out of reach: a taller column then (reported as insertion_column_m)
        try:
            pos, quat = insert_random(tpls, (0.0, -0.5 * bn.width, 0.0), (bn.length, 0.5 * bn.width, column), rng,
                                      periodic_x=periodic)
            break
        except InputError:
            if attempt == INSERT_ATTEMPTS - 1:
                raise
            column *= INSERT_GROWTH
    b, mat = bin_builder(scenario, column, deposition=True, periodic=periodic)
    b.add_particles(tpls, mat.name, pos, quaternion=quat)
    model, state = b.build()
    dt = TIME_STEP_FACTOR * timestep.estimates(model)["max_stable"]
    rest = rest_threshold(bd.rest_energy, scenario, model)
    return Preparation("settle", model, state, state.time, dt, rest, {"inserted": n, "column": column})


def _next(prep: Preparation, phase: str, model=None, state=None) -> None:
    if model is not None:
        prep.model, prep.state = model, state
    prep.phase, prep.phase_start = phase, prep.state.time


def _phase_settle(scenario, prep, progress, tick):
    """Phase 2: settle the deposited particles."""
    settled, t = settle(prep.model, prep.state, prep.dt, prep.rest, scenario.bed.max_settle_time, progress, "settle",
                        t0=prep.phase_start, tick=tick)
    prep.info.update(settled=settled, t_settle=t)
    _next(prep, "compact" if scenario.bed.compaction_packing > 0.0 else "trim")


def _phase_compact(scenario, prep, progress, tick):
    """Phase 3a: a new model with a frictionless plate above the bed, moving down."""
    bd = scenario.bed
    model, state = prep.model, prep.state
    top = float((state.sphere_position[:, 2] + model.sphere_radius).max())
    b, mat = bin_builder(scenario, overlap_tolerance=REBUILD_OVERLAP, deposition=True,
                         periodic=model.periodic)
    b.add_material(Material("plate", young=2.0e11, poisson=0.3, density=7850.0, friction=0.0,
                            restitution=mat.restitution, contact_law=mat.contact_law))
    plate = b.add_wall((0.0, 0.0, top + 1e-3), (0, 0, -1), "plate", name="plate")
    tpl = [model.templates[k] for k in model.body_template]
    b.add_particles(tpl, mat.name, state.body_position, quaternion=state.body_quaternion)
    model, state = b.build()
    state.time = prep.state.time          # one clock for the compaction limit
    state.wall_velocity[plate] = (0.0, 0.0, -bd.compaction_speed)
    prep.info.update(plate=plate, compact_top=top, compact_t0=state.time)
    _next(prep, "compact_press", model, state)


def _compaction_limit(scenario, prep) -> float:
    return scenario.bed.max_settle_time + prep.info["compact_top"] / scenario.bed.compaction_speed


def _phase_compact_press(scenario, prep, progress, tick):
    """Phase 3b: press until the packing or the pressure limit (checked every ms)."""
    bn, bd = scenario.bin, scenario.bed
    model, state, plate = prep.model, prep.state, prep.info["plate"]
    vol = float(particle_volumes(model).sum())
    area = bn.length * bn.width
    chunk = max(1, max(1, int(round(SETTLE_CHECK / prep.dt))) // 10)
    limit = _compaction_limit(scenario, prep)
    t0 = prep.info["compact_t0"]
    packing, pressure = 0.0, 0.0

    def reached(model, state) -> bool:
        nonlocal packing, pressure
        packing = vol / (area * state.wall_point[plate, 2])
        pressure = abs(float(state.wall_reaction[plate, 2])) / area
        if progress is not None:
            progress("compact", state.time - t0, limit, packing)
        if packing >= bd.compaction_packing or pressure >= bd.compaction_pressure:
            return True
        tick()
        return False

    run_until(model, state, prep.dt, reached, every_steps=chunk, limit=limit, t0=t0)
    prep.info["compaction"] = {
        "compaction_stop": "packing" if packing >= bd.compaction_packing else
        "pressure" if pressure >= bd.compaction_pressure else "time",
        "compaction_packing_reached": packing, "compaction_pressure_reached_Pa": pressure}
    state.wall_velocity[plate] = (0.0, 0.0, bd.compaction_speed)
    _next(prep, "compact_lift")


def _phase_compact_lift(scenario, prep, progress, tick):
    """Phase 3c: lift the plate 5 cm above where it started."""
    model, state, plate = prep.model, prep.state, prep.info["plate"]
    chunk = max(1, max(1, int(round(SETTLE_CHECK / prep.dt))) // 10)
    limit = _compaction_limit(scenario, prep)
    t0, top = prep.info["compact_t0"], prep.info["compact_top"]
    while state.time - t0 < 2 * limit and state.wall_point[plate, 2] < top + 0.05:
        dem_run(model, state, state.time + chunk * prep.dt, prep.dt)
        tick()
    state.wall_velocity[plate] = 0.0
    _next(prep, "compact_settle")


def _phase_compact_settle(scenario, prep, progress, tick):
    """Phase 3d: settle under the lifted plate, then drop the plate."""
    settle(prep.model, prep.state, prep.dt, prep.rest, scenario.bed.max_settle_time, progress, "compact",
           t0=prep.phase_start, tick=tick)
    prep.info["t_compact"] = prep.state.time - prep.info["compact_t0"]
    keep = np.arange(prep.model.body_count)
    _next(prep, "trim", *_rebuild(scenario, prep.model, prep.state, keep, deposition=True))


def _phase_trim(scenario, prep, progress, tick):
    """Phase 4a: remove the particles whose centre is above the bed height; the gravel's own
    friction from here on."""
    keep = np.flatnonzero(prep.state.body_position[:, 2] <= scenario.bed.height)
    model, state = _rebuild(scenario, prep.model, prep.state, keep)
    # the gravel's own modulus from here: a softer deposition's step would be too long for it
    # (with the deposition at gravel.young the deposition's step, at its higher impact speed, is
    # the shorter one, and stays)
    prep.info["deposition_dt"] = prep.dt
    prep.dt = min(prep.dt, TIME_STEP_FACTOR * timestep.estimates(model)["max_stable"])
    _next(prep, "trim_settle", model, state)    # its clock starts at 0


def _phase_trim_settle(scenario, prep, progress, tick):
    """Phase 4b: settle the trimmed bed."""
    settled, t = settle(prep.model, prep.state, prep.dt, prep.rest, scenario.bed.max_settle_time, progress, "trim",
                        t0=prep.phase_start, tick=tick)
    prep.info.update(settled2=settled, t_settle2=t)
    _next(prep, "tile" if prep.model.periodic else "done")


def _phase_tile(scenario, prep, progress, tick):
    """Phase 5a: the finished block is kept (``prep.block``, measured as a bed of its own) and
    the bin is filled with copies of it (:func:`_tile_preparation`)."""
    block = Bed(prep.model, prep.state, block_signature(scenario),
                _measure(block_scenario(scenario), prep.model, prep.state, prep.info, prep.dt,
                         wall_s=prep.info.get("wall_s", 0.0)))
    tiled = _tile_preparation(scenario, block, prep.info)
    prep.model, prep.state, prep.phase, prep.phase_start = tiled.model, tiled.state, tiled.phase, tiled.phase_start
    prep.info, prep.block = tiled.info, block


def _tile_preparation(scenario, block: Bed, info: dict | None = None) -> Preparation:
    """Copies k = 0, 1, ... of the periodic ``block`` at x + k L_b fill the bin [0, L]; the
    particles with a member sphere beyond x = 0 or x = L are removed (the end walls); the
    particles are numbered in cell order along the bin (:func:`_cell_order`); the copies keep the
    block's contact state (:func:`_carry_contacts`); the ``tile_settle`` phase next."""
    bm, bs = block.model, block.state
    lb = float(bm.domain_period[0])
    length = scenario.bin.length
    copies = int(math.ceil(length / lb - 1e-9))
    r = bm.sphere_radius
    xs_lo = np.minimum.reduceat(bs.sphere_position[:, 0] - r, bm.body_sphere_start[:-1])
    xs_hi = np.maximum.reduceat(bs.sphere_position[:, 0] + r, bm.body_sphere_start[:-1])
    pos, quat, tpl, source, removed = [], [], [], [], 0
    for k in range(copies):
        shift = k * lb
        keep = (xs_lo + shift >= 0.0) & (xs_hi + shift <= length)
        removed += int((~keep & (xs_lo + shift < length)).sum())
        pos.append(bs.body_position[keep] + (shift, 0.0, 0.0))
        quat.append(bs.body_quaternion[keep])
        tpl += [bm.templates[t] for t in bm.body_template[keep]]
        source.append(np.stack([np.flatnonzero(keep), np.full(int(keep.sum()), k)], axis=1))
    pos, quat, source = np.concatenate(pos), np.concatenate(quat), np.concatenate(source)
    order = _cell_order(pos, 2.0 * scenario.gravel.radius_max)
    b, mat = bin_builder(scenario, overlap_tolerance=REBUILD_OVERLAP)
    b.add_particles([tpl[i] for i in order], mat.name, pos[order], quaternion=quat[order])
    model, state = b.build()
    _carry_contacts(bm, bs, model, state, source[order], copies)
    zone = END_ZONE_DIAMETERS * 2.0 * scenario.gravel.radius_max
    x = state.body_position[:, 0]
    dem_active.set_active(model, state, (x < zone) | (x > length - zone))
    dt = block.report.get("dt_s") or TIME_STEP_FACTOR * timestep.estimates(model)["max_stable"]
    rest = rest_threshold(scenario.bed.rest_energy, scenario, model)
    info = dict(info) if info is not None else {
        "inserted": block.report.get("inserted", bm.body_count), "column": block.report.get("insertion_column_m"),
        "settled": block.report.get("settled", True), "settled2": True, "t_settle": block.report.get("settle_time_s"),
        "t_settle2": block.report.get("trim_settle_time_s")}
    info["tiling"] = {"block_length_m": lb, "copies": copies, "block_particles": bm.body_count,
                      "removed_at_end_walls": removed, "block_file": scenario.bed.block_file or None,
                      "end_zone_m": zone, "settled_particles": int(state.body_active.sum())}
    return Preparation("tile_settle", model, state, state.time, dt, rest, info)


def _cell_order(position: np.ndarray, cell: float) -> np.ndarray:
    """The particles in the order of the cells of edge ``cell`` that hold their centres, x slowest,
    then y, then z: particles that touch are near in memory (the kernels' partners are then in
    cache), and a moving active region is a few stretches of consecutive particles."""
    c = np.floor((position - position.min(axis=0)) / cell).astype(np.int64)
    return np.lexsort((c[:, 2], c[:, 1], c[:, 0]))


def _carry_contacts(bm, bs, model, state, source: np.ndarray, copies: int) -> None:
    """Give the tiled bed (``model``, ``state``) the contact state of its block (``bm``, ``bs``):
    the tangential and rolling histories of every sphere pair and sphere-wall contact.

    ``source`` (nb, 2): the block particle and the copy k of each tiled particle.  A block pair
    (a, b) whose minimum image crosses the block's periodic boundary (x_b - x_a > L_b / 2, or
    < -L_b / 2) joins copy k of a to copy k - 1 (or k + 1) of b; both must be kept.  A pair that
    changes order in the tiled list (i > j) changes sign: the history is that of i relative to j
    and the rolling torque the one on i.  The copies are then in the block's equilibrium, and only
    the particles by the end walls, whose neighbours were removed there, have to settle."""
    tiled_of = np.full((bm.body_count, copies), -1, np.int64)
    tiled_of[source[:, 0], source[:, 1]] = np.arange(source.shape[0])
    block_start, tiled_start = bm.body_sphere_start, model.body_sphere_start
    lb = float(bm.domain_period[0])
    rows = np.repeat(np.arange(bm.sphere_count), np.diff(bs.pair_start))
    cols = bs.pair_col.astype(np.int64)
    dx = bs.sphere_position[cols, 0] - bs.sphere_position[rows, 0]
    step_b = np.where(dx > 0.5 * lb, -1, np.where(dx < -0.5 * lb, 1, 0))
    body_a, body_b = bm.sphere_body[rows], bm.sphere_body[cols]
    off_a, off_b = rows - block_start[body_a], cols - block_start[body_b]
    rolling = model.rolling_enabled
    pi, pj, ph, pr = [], [], [], []
    for k in range(copies):
        kb = k + step_b
        ok = (kb >= 0) & (kb < copies)
        ta = tiled_of[body_a[ok], k]
        tb = tiled_of[body_b[ok], kb[ok]]
        kept = (ta >= 0) & (tb >= 0)
        i = tiled_start[ta[kept]] + off_a[ok][kept]
        j = tiled_start[tb[kept]] + off_b[ok][kept]
        sign = np.where(i < j, 1.0, -1.0)[:, None]
        pi.append(np.minimum(i, j))
        pj.append(np.maximum(i, j))
        ph.append(sign * bs.pair_history[ok][kept])
        if rolling:
            pr.append(sign * bs.pair_rolling[ok][kept])
    rows, cols = np.concatenate(pi), np.concatenate(pj)
    state.pair_history = _carried(rows, cols, np.concatenate(ph), model.sphere_count, state.pair_start, state.pair_col)
    if rolling:
        state.pair_rolling = _carried(rows, cols, np.concatenate(pr), model.sphere_count, state.pair_start,
                                      state.pair_col)
    names = [w.name for w in model.walls]
    wall_of = np.array([names.index(w.name) for w in bm.walls], np.int64)
    wrows = np.repeat(np.arange(bm.sphere_count), np.diff(bs.wall_start))
    wbody, woff = bm.sphere_body[wrows], wrows - block_start[bm.sphere_body[wrows]]
    wi, ww, wh, wr = [], [], [], []
    for k in range(copies):
        t = tiled_of[wbody, k]
        kept = t >= 0
        wi.append(tiled_start[t[kept]] + woff[kept])
        ww.append(wall_of[bs.wall_col[kept]])
        wh.append(bs.wall_history[kept])
        if rolling:
            wr.append(bs.wall_rolling[kept])
    rows, cols = np.concatenate(wi), np.concatenate(ww)
    state.wall_history = _carried(rows, cols, np.concatenate(wh), model.sphere_count, state.wall_start, state.wall_col)
    if rolling:
        state.wall_rolling = _carried(rows, cols, np.concatenate(wr), model.sphere_count, state.wall_start,
                                      state.wall_col)
    state.forces_current = False


def _carried(rows: np.ndarray, cols: np.ndarray, values: np.ndarray, n: int, new_start, new_col) -> np.ndarray:
    """The history array of the list (``new_start``, ``new_col``) that carries ``values`` of the
    entries (``rows``, ``cols``), in any order (``rutlab.dem.neighbours.inherit``; absent: zero)."""
    order = np.lexsort((cols, rows))
    start = np.zeros(n + 1, np.int64)
    np.cumsum(np.bincount(rows, minlength=n), out=start[1:])
    return neighbours.inherit(start, cols[order].astype(np.int32), values[order], new_start, new_col)


def _phase_tile_settle(scenario, prep, progress, tick):
    """Phase 5b: settle the particles by the end walls of the tiled bed (the rest frozen in the
    block's equilibrium), then make every particle active again, with its contact forces."""
    settled, t = settle(prep.model, prep.state, prep.dt, prep.rest, scenario.bed.max_settle_time, progress, "tile",
                        t0=prep.phase_start, tick=tick)
    dem_active.set_active(prep.model, prep.state, np.ones(prep.model.body_count, np.bool_))
    compute_forces(prep.model, prep.state, 0.0)         # the frozen particles' forces, at rest
    prep.info["tiling"].update(settled=settled, settle_time_s=t)
    _next(prep, "done")


_PHASE_RUNNERS = {"settle": _phase_settle, "compact": _phase_compact, "compact_press": _phase_compact_press,
                  "compact_lift": _phase_compact_lift, "compact_settle": _phase_compact_settle,
                  "trim": _phase_trim, "trim_settle": _phase_trim_settle, "tile": _phase_tile,
                  "tile_settle": _phase_tile_settle}


def save_bed(path, bed: Bed) -> None:
    """Write the bed (atomic HDF5 checkpoint); a tiled bed's block goes beside it
    (:func:`block_path`: ``bed-block.h5`` for ``bed.h5``), unless it came from ``bed.block_file``."""
    save_checkpoint(path, model=bed.model, state=bed.state, signature=bed.signature, report=bed.report)
    if bed.block is not None and not bed.report.get("block", {}).get("block_file"):
        block = bed.block
        save_checkpoint(block_path(path), model=block.model, state=block.state,
                        signature=block.signature, report=block.report)


def _differences(saved: dict, wanted: dict) -> list[str]:
    """The keys in which a saved bed's signature differs from the scenario's, for a message."""
    return _describe(differences(saved, wanted))


def _describe(diffs) -> list[str]:
    return [f"{k} (bed file {va!r}, scenario {vb!r})" for k, va, vb in diffs]


def load_bed(path, scenario, progress=None) -> Bed:
    """Read a bed file and check it was made with this scenario's gravel, bin and bed keys; with
    ``bed.resettle``, a bed that differs in contact keys alone (:data:`CONTACT_KEYS`) is settled
    again under the scenario's (:func:`resettle`)."""
    saved = load_checkpoint(path)
    for key in ("model", "state", "signature"):
        if key not in saved:
            raise InputError("bed.file", str(path), "a bed file written by rutlab (save_bed)")
    want = signature(scenario)
    diff = differences(saved["signature"], want)
    contact = {f"gravel.{k}" for k in CONTACT_KEYS}
    other = [d for d in diff if d[0] not in contact]
    if other or (diff and not scenario.bed.resettle):
        shown = other if scenario.bed.resettle else diff
        raise InputError("bed.file", str(path), "a bed made with the scenario's [gravel], [bin], [bed] and run.seed"
                         + (" (bed.resettle allows other contact keys only)" if scenario.bed.resettle else "")
                         + "; this one differs in " + "; ".join(_describe(shown)))
    bed = Bed(saved["model"], saved["state"], saved["signature"], saved.get("report", {}))
    if not diff:
        return bed
    bed = resettle(bed, scenario, [d[0] for d in diff], progress)
    bed.report["resettled"]["from_file"] = str(path)
    return bed


def resettle(bed: Bed, scenario, keys: list[str], progress=None) -> Bed:
    """The bed's particles at their poses, rebuilt with the scenario's gravel material (``keys``:
    the contact keys that differ from the bed file's) and settled until the mean kinetic energy
    per particle is below ``bed.rest_energy`` x m g d, as the preparation's last phase: the same
    grains at other contact constants.  The contact histories start from zero; the overlaps of
    the old constants relax in the settle.  The surface height and packing are measured again
    and the report records the change (``resettled``); the clock starts at zero."""
    t_wall = time.perf_counter()
    model, state = _rebuild(scenario, bed.model, bed.state, np.arange(bed.model.body_count))
    dt = TIME_STEP_FACTOR * timestep.estimates(model)["max_stable"]
    rest = rest_threshold(scenario.bed.rest_energy, scenario, model)
    settled, t = settle(model, state, dt, rest, scenario.bed.max_settle_time, progress, "resettle")
    h, bulk = _surface_and_packing(scenario, model, state)
    old = bed.report
    report = dict(old, surface_height_m=h, packing_fraction=bulk.packing_fraction, equivalent_height_m=bulk.height,
                  dt_s=dt, settled=bool(old.get("settled", True) and settled),
                  resettled={"keys": keys, "settled": settled, "settle_time_s": t, "wall_s": time.perf_counter() - t_wall,
                             "surface_height_before_m": old.get("surface_height_m"),
                             "packing_fraction_before": old.get("packing_fraction")})
    state.time = 0.0
    state.step_count = 0
    return Bed(model, state, signature(scenario), report)
