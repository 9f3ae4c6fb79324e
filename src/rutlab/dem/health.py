"""Blow-up detection for the DEM: one kernel pass over the clumps and the contact lists.

``check(model, state, dt)`` raises :class:`rutlab.core.errors.NumericalError` with a diagnosis
(which clump and sphere, where, when, the measured value and its bound, the likely cause and a
hint) when one of these checks fails, in this order:

1. **non-finite** ("non-finite"): NaN or inf in a clump's position, quaternion, velocity,
   angular momentum, angular velocity, force or torque, or in a wall's point, velocity, radius
   or radial velocity.
   Sphere positions, contact forces and histories feed these (the next gather or placement
   turns a NaN there into a NaN here), so checking the clumps is enough.  A NaN spreads within
   one step from a clump's pose to the forces and velocities of its neighbours, so the clump
   named is the first with a non-finite pose, else velocity, else force: the one that has been
   non-finite longest, the likely origin (the count of non-finite clumps is reported too).
2. **overlap** ("overlap"): the deepest sphere-sphere overlap (r_i + r_j - d) / min(r_i, r_j)
   over the listed pairs and the deepest sphere-wall overlap (r - gap) / r over the listed
   sphere-wall pairs, against ``HealthBounds.overlap`` (default 0.2).  Hertz's law assumes
   delta << R: with real gravel stiffness a contact overlaps by 1e-4 .. 1e-2 of the radius, and
   even the seed paper's softened gravel (E = 50 MPa) reaches only 0.06 of the smaller member
   radius in 0.7 m/s impacts (measured in ``tests/dem/test_health.py``; the Hertz overlap
   grows as v^(4/5) E^(-2/5), so 0.2 takes about 3 m/s there).  At 0.2 the contact radius
   sqrt(R delta) is 0.45 R, the law is far outside its validity and the neighbouring members of
   a clump start to act through one another.  A sphere that overlaps that much has been driven
   in by a time step too coarse to resolve the collision, or by a load or impact the stiffness
   cannot carry (raise the bound only knowingly, for very soft particles).
3. **energy growth** ("energy growth"): the kinetic energy per unit mass of every free clump,
   e_b = (m v.v + omega.L) / (2 m), against ``HealthBounds.energy_factor`` (default 25) times
   what a dissipative system can give it::

       e_b <= factor (e_0 + v_d^2 / 2 + |g| max(0, h_top - h_b))

   e_0: the largest e_b at the reference (the first call, e.g. a projectile's initial speed);
   v_d: the drive speed, the largest of the model's ``characteristic_speed`` (the impact speed
   the time step was chosen for), twice the fastest wall surface (velocity plus a cylinder's
   radial velocity: a wall moving at v bounces a particle off at up to 2v) and twice the speed
   passed by the caller (``rutlab.coupling``: the fastest FE surface node or the rig's drive),
   running maximum over the checks;
   h_b: the clump's height along -g; h_top: the highest any free clump has been at a check.
   Contacts only dissipate, so with a factor 1 this is the energy balance of one particle that
   fell from the top of the bed and was pushed by the fastest drive (plus what it had at the
   start).  The factor 25 (5x the speed) leaves room for energy concentrating on light
   particles in collisions (a light ball struck by a heavy one leaves at up to 2v, 4x the
   specific energy; the two-ball stack drop gives 3v, 9x) and for the elastic energy of a
   loaded bed (by a Hertz estimate, a 0.3 m bed of the 50 MPa gravel stores the equivalent of
   about 0.3 m/s).  A numerical
   blow-up (a time step beyond the Rayleigh/Hertz limit) catapults particles at tens to
   hundreds of m/s and breaks it within a few steps.

The likely cause compares dt with the DEM limit (``rutlab.dem.timestep``: 0.3 Rayleigh, the
Hertz collision time / 10 at the characteristic speed) and with the Hertz limit at the speed
actually measured (t_c scales as v^(-1/5)); otherwise it names the stiffness (overlap) or an
energy source (energy growth) or an injected value (non-finite).

Cost: one parallel pass over the clumps, their spheres' pair and wall rows, in fixed blocks of
``BLOCK`` clumps reduced in block order, so the result (and the diagnosis) is the same for any
thread count.  It reads the positions of both spheres of every listed pair (a square root only
for touching ones).  Measured on the settle benchmark state with 50,000 spheres after 2000 steps
(``rutlab.benchmarks.dem.build("settle", 50000)``: 285,655 listed pairs, 187,882 contacts), on
this 2-core machine while another job was running, median of 5: one check 1.75 ms against
12.1 ms per step on 1 thread (2.36 ms against 15.5 ms on 2 threads), 0.14-0.15 of a step.
``CHECK_EVERY`` = 20 keeps it at 0.7-0.75 % of the run (``rutlab.dem.simulation.step``/``run``
check every ``check_every`` steps, and ``run`` also on its last step); a blow-up is then seen
within 20 steps, and even a NaN it has produced by then is diagnosed with its time-step cause.
Between the full checks every step runs :func:`finite_motion` (three array sums), and a
non-finite sum triggers the full check at once: a NaN is named in the step it appears.

The reference (e_0, h_top, the running drive speed) is a :class:`HealthRecord` kept on the State
as ``state.health_record`` (saved in checkpoints with the State, so a resumed run checks against the
same reference).  It is updated only at the regular checks (``step_count % check_every == 0``),
so a run of 2N steps and a run of N steps resumed to 2N hold the same record.

When a check fails the State holds the step that failed (the bad values are there to be
inspected); nothing else is modified.  The run layer keeps the last good checkpoint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from rutlab.core.errors import InputError, require
from rutlab.dem import records
from rutlab.dem.diagnosis import (
    Context,
    check_walls_finite,
    energy_runaway,
    height_direction,
    non_finite,
    pair_overlap,
    wall_overlap,
)
from rutlab.dem.periodic import minimum_image
from rutlab.dem.walls import wall_gap

BLOCK = 512
"""Clumps per block of the check pass (fixed: the reduction order does not depend on threads)."""

CHECK_EVERY = 20
"""Default number of steps between checks (0.7 % of the run on the 50,000-sphere settle state)."""

_OUT = 13  # per-block results, see _scan


@dataclass(frozen=True)
class HealthBounds:
    """Bounds of the DEM health checks (the coupled step and the rigs add their own:
    ``rutlab.coupling.health.CouplingHealthBounds``).

    overlap : largest overlap relative to the smaller radius of a sphere-sphere pair, to the
        sphere radius for a sphere-wall contact (default 0.2; see the module docstring).
    energy_factor : factor on the kinetic energy per unit mass a clump can have (default 25).
    """

    overlap: float = 0.2
    energy_factor: float = 25.0

    def __post_init__(self):
        require(isinstance(self.overlap, (int, float)) and self.overlap > 0.0, "health.overlap", self.overlap,
                "a relative overlap > 0 (fraction of the smaller radius)")
        require(isinstance(self.energy_factor, (int, float)) and self.energy_factor >= 1.0,
                "health.energy_factor", self.energy_factor, "a factor >= 1")


DEFAULT_BOUNDS = HealthBounds()


@dataclass
class HealthRecord:
    """Reference of the energy check (see the module docstring): e_initial J/kg, the largest
    kinetic energy per unit mass at the reference; h_top m, the highest a free clump has been
    (along -g) at a check; drive_energy J/kg, running maximum of v_d^2 / 2; step, the step
    count of the last update."""

    e_initial: float
    h_top: float
    drive_energy: float
    step: int


def check_every_value(check_every) -> int:
    """Validate ``check_every`` (an integer >= 0; 0 switches the checks off)."""
    if isinstance(check_every, bool) or not isinstance(check_every, (int, np.integer)) or check_every < 0:
        raise InputError("check_every", check_every, "an integer >= 0 (steps between health checks, 0 = off)")
    return int(check_every)


# ---------------------------------------------------------------------------------------------
# kernel
# ---------------------------------------------------------------------------------------------
@njit(cache=True, parallel=True)
def _scan(clumps, spheres, pairs, wall_contacts, walls, gravity, h_top, e_base, out):
    """One pass over fixed blocks of BLOCK clumps; out (nblock, 13) per block:
    0 first clump with a non-finite position or quaternion (-1 none); 1 largest e_b / budget_b,
    2 its clump; 3 highest free clump (along -g, -inf none); 4 deepest overlap / min radius of a
    touching pair (-inf none), 5, 6 its spheres i < j; 7 deepest wall overlap / radius (-inf
    none), 8 its sphere, 9 its wall; 10 first clump with a non-finite velocity, angular momentum
    or angular velocity (finite pose), 11 first with only a non-finite force or torque, 12 number
    of non-finite clumps.  budget_b = e_base + |g| max(0, h_top - h_b) (J/kg), h = -g.x / |g|."""
    x = clumps.body_position
    q = clumps.body_quaternion
    v = clumps.body_velocity
    angmom = clumps.body_angular_momentum
    omega = clumps.body_angular_velocity
    force = clumps.body_force
    torque = clumps.body_torque
    mass = clumps.body_mass
    free = clumps.body_free
    body_active = clumps.body_active
    sphere_start = clumps.body_sphere_start
    xs = spheres.sphere_position
    rad = spheres.sphere_radius
    period = spheres.domain_period
    periodic = period[0] > 0.0 or period[1] > 0.0 or period[2] > 0.0
    live = spheres.sphere_live
    pstart = pairs.pair_start
    pcol = pairs.pair_col
    wstart = wall_contacts.wall_start
    wcol = wall_contacts.wall_col
    nb = x.shape[0]
    gnorm = np.sqrt(gravity[0] * gravity[0] + gravity[1] * gravity[1] + gravity[2] * gravity[2])
    gx = 0.0
    gy = 0.0
    gz = 0.0
    if gnorm > 0.0:
        gx = -gravity[0] / gnorm
        gy = -gravity[1] / gnorm
        gz = -gravity[2] / gnorm
    nblock = out.shape[0]
    for blk in prange(nblock):
        lo = blk * BLOCK
        hi = min(nb, lo + BLOCK)
        bad = -1.0      # first clump with a non-finite pose (non-finite for the longest)
        bad_v = -1.0    # ... velocity / angular momentum / angular velocity
        bad_f = -1.0    # ... force / torque only (the newest: set by this step's contacts)
        nbad = 0
        rmax = -np.inf
        rb = -1.0
        htop = -np.inf
        for b in range(lo, hi):
            # x * 0 is 0 for finite x, NaN for NaN and inf (no fast-math here)
            zp = q[b, 3] * 0.0
            zv = 0.0
            zf = 0.0
            for d in range(3):
                zp += x[b, d] * 0.0 + q[b, d] * 0.0
                zv += v[b, d] * 0.0 + angmom[b, d] * 0.0 + omega[b, d] * 0.0
                zf += force[b, d] * 0.0 + torque[b, d] * 0.0
            if zp != 0.0 or zv != 0.0 or zf != 0.0:
                nbad += 1
                if zp != 0.0:
                    if bad < 0.0:
                        bad = b
                elif zv != 0.0:
                    if bad_v < 0.0:
                        bad_v = b
                elif bad_f < 0.0:
                    bad_f = b
                continue
            if not free[b] or not body_active[b]:
                continue
            e = 0.5 * (v[b, 0] * v[b, 0] + v[b, 1] * v[b, 1] + v[b, 2] * v[b, 2]) + 0.5 * (
                omega[b, 0] * angmom[b, 0] + omega[b, 1] * angmom[b, 1] + omega[b, 2] * angmom[b, 2]) / mass[b]
            h = gx * x[b, 0] + gy * x[b, 1] + gz * x[b, 2]
            if h > htop:
                htop = h
            r = e / (e_base + gnorm * max(0.0, h_top - h))
            if r > rmax:
                rmax = r
                rb = b
        omax = -np.inf
        oi = -1.0
        oj = -1.0
        wmax = -np.inf
        ws = -1.0
        ww = -1.0
        for i in range(sphere_start[lo], sphere_start[hi]):
            if not live[i]:
                continue          # frozen, with frozen partners only: nothing moves here
            ri = rad[i]
            xi = xs[i, 0]
            yi = xs[i, 1]
            zi = xs[i, 2]
            for k in range(pstart[i], pstart[i + 1]):
                j = pcol[k]
                dx = xi - xs[j, 0]
                dy = yi - xs[j, 1]
                dz = zi - xs[j, 2]
                if periodic:
                    dx, dy, dz = minimum_image(dx, dy, dz, period)
                sr = ri + rad[j]
                d2 = dx * dx + dy * dy + dz * dz
                if d2 < sr * sr:          # touching (most listed pairs of a loose bed are not)
                    o = (sr - np.sqrt(d2)) / min(ri, rad[j])
                    if o > omax:
                        omax = o
                        oi = i
                        oj = j
            for k in range(wstart[i], wstart[i + 1]):
                w = wcol[k]
                active, gap, _, _, _ = wall_gap(w, walls, xi, yi, zi)
                if not active:
                    continue
                o = (ri - gap) / ri
                if o > wmax:
                    wmax = o
                    ws = i
                    ww = w
        out[blk, 0] = bad
        out[blk, 1] = rmax
        out[blk, 2] = rb
        out[blk, 3] = htop
        out[blk, 4] = omax
        out[blk, 5] = oi
        out[blk, 6] = oj
        out[blk, 7] = wmax
        out[blk, 8] = ws
        out[blk, 9] = ww
        out[blk, 10] = bad_v
        out[blk, 11] = bad_f
        out[blk, 12] = nbad


def scan(model, state, *, h_top: float = 0.0, e_base: float = 1.0) -> dict:
    """Run the check pass and reduce its blocks in order (first maximum wins, as in a serial
    loop).  Returns bad_body (-1 if all finite: the first clump with a non-finite pose, else
    velocity, else force; a NaN spreads from a clump's pose to its neighbours' forces and
    velocities within a step, so the one non-finite longest is the likely origin), bad_counts
    (number of non-finite clumps), energy_ratio, energy_body, h_top (highest free clump now),
    overlap, overlap_i, overlap_j (spheres), wall_overlap, wall_sphere, wall (-1 if none)."""
    nb = model.body_count
    nblock = max(1, (nb + BLOCK - 1) // BLOCK)
    out = np.empty((nblock, _OUT))
    _scan(records.clumps(model, state), records.spheres(model, state), records.pair_contacts(state),
          records.wall_contacts(state), records.walls(model, state), np.asarray(model.gravity, dtype=np.float64),
          float(h_top), float(e_base), out)
    res = {"bad_body": -1, "bad_counts": 0, "energy_ratio": -np.inf, "energy_body": -1, "h_top": -np.inf,
           "overlap": -np.inf, "overlap_i": -1, "overlap_j": -1,
           "wall_overlap": -np.inf, "wall_sphere": -1, "wall": -1}
    first = [-1, -1, -1]   # per class: pose, velocity, force
    for blk in range(nblock):
        o = out[blk]
        for c, col in enumerate((0, 10, 11)):
            if first[c] < 0 and o[col] >= 0:
                first[c] = int(o[col])
        res["bad_counts"] += int(o[12])
        if o[1] > res["energy_ratio"]:
            res["energy_ratio"], res["energy_body"] = float(o[1]), int(o[2])
        res["h_top"] = max(res["h_top"], float(o[3]))
        if o[4] > res["overlap"]:
            res["overlap"], res["overlap_i"], res["overlap_j"] = float(o[4]), int(o[5]), int(o[6])
        if o[7] > res["wall_overlap"]:
            res["wall_overlap"], res["wall_sphere"], res["wall"] = float(o[7]), int(o[8]), int(o[9])
    res["bad_body"] = next((b for b in first if b >= 0), -1)
    return res


def finite_motion(state) -> bool:
    """Cheap test run after every step between the full checks: the sums of the clump positions,
    velocities and angular velocities are finite.  A NaN or inf anywhere makes its sum
    non-finite (O(N) reads, no temporary array: about 0.1 ms for 200,000 clumps), so an injected
    or produced NaN is caught in the step it appears, before it spreads to the neighbours'
    poses, and the full check then names the clump it came from."""
    return math.isfinite(float(state.body_position.sum()) + float(state.body_velocity.sum())
                         + float(state.body_angular_velocity.sum()))


# ---------------------------------------------------------------------------------------------
# reference and check
# ---------------------------------------------------------------------------------------------
def _specific_energy(model, state) -> np.ndarray:
    v, w, L = state.body_velocity, state.body_angular_velocity, state.body_angular_momentum
    e = 0.5 * np.einsum("ij,ij->i", v, v) + 0.5 * np.einsum("ij,ij->i", w, L) / model.body_mass
    return np.where(model.body_free, e, 0.0)


def drive_speed(model, state, extra: float = 0.0) -> float:
    """v_d (m/s): characteristic speed, 2 x fastest wall surface (|velocity| + |radial velocity|),
    2 x extra (the fastest driver outside the DEM)."""
    wv = state.wall_velocity.reshape(-1, 3)
    wall = float((np.sqrt((wv * wv).sum(axis=1)) + np.abs(state.wall_radial_velocity)).max()) if wv.shape[0] else 0.0
    return max(float(model.characteristic_speed), 2.0 * wall, 2.0 * float(extra))


def reference(model, state, extra_speed: float = 0.0) -> HealthRecord:
    """The record at the current state (the start of a run): e_0, h_top, v_d^2 / 2."""
    e = _specific_energy(model, state)
    hdir, _ = height_direction(model)
    h = state.body_position @ hdir
    free = model.body_free
    e0 = float(np.nanmax(e)) if e.size else 0.0
    top = float(h[free].max()) if np.any(free) else 0.0
    vd = drive_speed(model, state, extra_speed)
    return HealthRecord(e_initial=e0 if math.isfinite(e0) else 0.0, h_top=top if math.isfinite(top) else 0.0,
                        drive_energy=0.5 * vd * vd, step=int(state.step_count))


def record(model, state, extra_speed: float = 0.0) -> HealthRecord:
    """``state.health_record``, created at the current state if the State has none yet."""
    rec = state.health_record
    if rec is None:
        rec = reference(model, state, extra_speed)
        state.health_record = rec
    return rec


def check(model, state, dt: float, bounds: HealthBounds | None = None, *, extra_speed: float = 0.0,
          update: bool = True) -> dict:
    """Check ``state`` (after a step of ``dt`` s); raise NumericalError with the diagnosis.

    extra_speed : m/s, the speed of a driver outside the DEM (coupling: the fastest FE surface
        node); update : store the new h_top and drive energy in the record (the regular
        checks; the extra check at the end of a run does not, see the module docstring).
    Returns the scan results (for reports and tests).
    """
    bounds = DEFAULT_BOUNDS if bounds is None else bounds
    rec = record(model, state, extra_speed)
    vd = drive_speed(model, state, extra_speed)
    drive_energy = max(rec.drive_energy, 0.5 * vd * vd)
    e_base = rec.e_initial + drive_energy
    _, gnorm = height_direction(model)
    res = scan(model, state, h_top=rec.h_top, e_base=e_base)
    ctx = Context(model, state, dt)
    check_walls_finite(ctx)
    if res["bad_body"] >= 0:
        raise non_finite(ctx, res["bad_body"], res["bad_counts"])
    ov = bounds.overlap
    if res["overlap"] > ov or res["wall_overlap"] > ov:
        if res["overlap"] >= res["wall_overlap"]:
            raise pair_overlap(ctx, res, ov)
        raise wall_overlap(ctx, res, ov)
    if res["energy_ratio"] > bounds.energy_factor:
        raise energy_runaway(ctx, res, bounds, rec, e_base, gnorm)
    if update:
        rec.h_top = max(rec.h_top, res["h_top"])
        rec.drive_energy = drive_energy
        rec.step = int(state.step_count)
    return res
