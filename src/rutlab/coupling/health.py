"""Blow-up detection of the coupled DE-FE step.

``check(model, state, dt, bounds)`` (called by ``rutlab.coupling.simulation.step``/``run``
every ``check_every`` steps and after the last step of ``run``) raises
:class:`rutlab.core.errors.NumericalError` when

1. **overlap** ("overlap", solver "coupling"): a sphere-segment contact overlaps by more than
   ``bounds.surface_overlap`` (default: the DEM bound ``bounds.dem.overlap``, 0.2, as for
   sphere-sphere contacts, see ``rutlab.dem.health``)
   of the sphere radius, delta / r with delta = ``state.coupling.slots.delta``, or by as much
   as the soft layer under its segment is thick (delta >= h, ``CouplingModel.segment_layer``:
   the grain pressed through the tread onto the cords, where the layered Hertz law no longer
   holds).  Named: the sphere, its clump, the segment, its four FE nodes, the feature (facet /
   edge / node), the contact point and normal.  A sphere this deep in the surface has been
   driven through it by a time step too coarse for the sphere-surface collision
   (``time_step_estimates``), by a surface too soft for the load, or it is about to pass through
   a thin mesh.  The bound may exceed one radius (below ``SURFACE_OVERLAP_LIMIT`` = 2): the
   contact holds while the centre is less than one radius behind the surface
   (``rutlab.coupling.forces``, rules 0 and 2f; ``tests/coupling/test_deep_contact.py``).
2. the DEM checks of ``rutlab.dem.health`` (non-finite, sphere-sphere / sphere-wall overlap,
   energy growth), with the fastest FE surface node and ``bounds.drive_speed`` (a driver outside
   both solvers, the rig's actuator) counted as drives (a surface moving at v throws particles
   off at up to 2v).

The FE solver checks its own state every FE step (non-finite node, inverted element, Courant
limit: ``rutlab.fem.health``).  The sphere-segment pass is serial over the spheres in the
contact domain (a few per cent of the DEM spheres), so its cost is small against the DEM pass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from rutlab.core.errors import NumericalError, require
from rutlab.coupling.inside_outside import EDGE, FACET, NODE
from rutlab.coupling.timestep import time_step_estimates
from rutlab.dem import health as dem_health
from rutlab.dem import timestep as dem_timestep

_KIND = {FACET: "facet", EDGE: "edge", NODE: "node"}


SURFACE_OVERLAP_LIMIT = 2.0
"""Sphere-segment overlaps are contacts up to 2 r (the centre one radius behind the surface,
``rutlab.coupling.forces`` step 1): the largest bound ``CouplingHealthBounds.surface_overlap``
may have."""


@dataclass(frozen=True)
class CouplingHealthBounds:
    """Bounds of the coupled step's health checks.

    dem : the DEM bounds (``rutlab.dem.health.HealthBounds``: sphere-sphere / sphere-wall overlap,
        energy factor).
    surface_overlap : largest sphere-segment overlap relative to the sphere radius (None: the DEM
        overlap bound); a soft rubber surface is indented further than gravel by gravel.
    drive_speed : m/s, speed of a driver outside both solvers that moves the particles (a rig's
        actuator: the rim's forward and circumferential speed); the FE surface nodes are counted
        by the check itself.
    """

    dem: dem_health.HealthBounds = field(default_factory=dem_health.HealthBounds)
    surface_overlap: float | None = None
    drive_speed: float = 0.0

    def __post_init__(self):
        require(isinstance(self.dem, dem_health.HealthBounds), "health.dem", self.dem, "a HealthBounds")
        require(self.surface_overlap is None or (isinstance(self.surface_overlap, (int, float))
                                                 and 0.0 < self.surface_overlap < SURFACE_OVERLAP_LIMIT),
                "health.surface_overlap", self.surface_overlap,
                f"None or a relative overlap in (0, {SURFACE_OVERLAP_LIMIT:g}) (the contact is lost when the "
                f"centre is one radius behind the surface)")
        require(isinstance(self.drive_speed, (int, float)) and math.isfinite(self.drive_speed)
                and self.drive_speed >= 0.0, "health.drive_speed", self.drive_speed, "a speed >= 0 m/s")


DEFAULT_BOUNDS = CouplingHealthBounds()


@njit(cache=True)
def worst_layer_share(domain, count, delta, segment, layer):
    """Largest delta / h over the active sphere-segment contacts, h the layer thickness under the
    contact's segment (0 where it is a half-space): (value, domain row, slot), (-inf, -1, -1) if
    there are none.  Serial, in domain order (deterministic)."""
    worst = -np.inf
    wd = -1
    wk = -1
    for d in range(domain.shape[0]):
        for k in range(count[d]):
            o = delta[d, k] / layer[segment[d, k]]
            if o > worst:
                worst = o
                wd = d
                wk = k
    return worst, wd, wk


@njit(cache=True)
def worst_segment_overlap(domain, count, delta, radius):
    """Largest delta / r over the active sphere-segment contacts: (value, domain row, slot),
    (-inf, -1, -1) if there are none.  Serial, in domain order (deterministic)."""
    worst = -np.inf
    wd = -1
    wk = -1
    for d in range(domain.shape[0]):
        r = radius[domain[d]]
        for k in range(count[d]):
            o = delta[d, k] / r
            if o > worst:
                worst = o
                wd = d
                wk = k
    return worst, wd, wk


def surface_speed(model, state) -> float:
    """Largest speed (m/s) of the FE surface nodes."""
    nodes = model.coupling.topology.node_ids
    v = state.fem.v[nodes]
    return float(np.sqrt((v * v).sum(axis=1).max())) if nodes.size else 0.0


def check(model, state, dt: float, bounds=None, *, update: bool = True, peaks=None) -> dict:
    """Sphere-segment overlap, then the DEM checks (see the module docstring).

    Returns the DEM scan (``rutlab.dem.health.check``) with ``surface_overlap``, the deepest
    sphere-segment overlap / r (-inf: no contact).  ``peaks`` (a float array of 2, or None) is
    raised in place to the largest sphere-segment overlap (0) and the largest sphere-sphere or
    sphere-wall overlap (1) seen, relative as against the bounds: how close a run came to them."""
    bounds = DEFAULT_BOUNDS if bounds is None else bounds
    dm, cs = model.dem, state.coupling
    n = cs.slots
    worst, d, k = worst_segment_overlap(cs.domain, n.count, n.delta, dm.sphere_radius)
    if peaks is not None:
        peaks[0] = max(peaks[0], worst)
    bound = bounds.dem.overlap if bounds.surface_overlap is None else bounds.surface_overlap
    if worst > bound:
        raise _segment_overlap(model, state, dt, worst, d, k, bound)
    if model.coupling.layer_thickness is not None:
        share, d, k = worst_layer_share(cs.domain, n.count, n.delta, n.segment, model.coupling.segment_layer)
        if share >= 1.0:
            raise _segment_overlap(model, state, dt, n.delta[d, k] / dm.sphere_radius[cs.domain[d]], d, k, bound,
                                   layer=float(model.coupling.segment_layer[n.segment[d, k]]))
    res = dem_health.check(dm, state.dem, dt, bounds.dem,
                           extra_speed=max(surface_speed(model, state), bounds.drive_speed), update=update)
    if peaks is not None:
        peaks[1] = max(peaks[1], res["overlap"], res["wall_overlap"])
    return {**res, "surface_overlap": float(worst)}


def record(model, state, bounds=None) -> None:
    """Create the DEM health reference (``state.dem.health_record``) if there is none yet."""
    if state.dem.health_record is None:             # the surface-speed scan only when it is made
        bounds = DEFAULT_BOUNDS if bounds is None else bounds
        dem_health.record(model.dem, state.dem, max(surface_speed(model, state), bounds.drive_speed))


def _segment_overlap(model, state, dt, value, d, k, bound, layer: float | None = None) -> NumericalError:
    """The overlap failure of contact (d, k): ``value`` its overlap / r against ``bound``, or with
    ``layer`` (m) its overlap as deep as the layer under its segment is thick."""
    dm, cm, cs, ds, fs = model.dem, model.coupling, state.coupling, state.dem, state.fem
    n = cs.slots
    s = int(cs.domain[d])
    b = int(dm.sphere_body[s])
    seg = int(n.segment[d, k])
    nodes = cm.topology.segment_nodes[seg]
    key = int(n.key[d, k])
    point, normal = n.point[d, k].copy(), n.normal[d, k].copy()
    uv = n.uv[d, k]
    shape = np.array([(1 - uv[0]) * (1 - uv[1]), uv[0] * (1 - uv[1]), uv[0] * uv[1], (1 - uv[0]) * uv[1]])
    v_surface = shape @ fs.v[nodes]
    v_rel = ds.body_velocity[b] + np.cross(ds.body_angular_velocity[b], point - ds.body_position[b]) - v_surface
    approach = float(-(v_rel @ normal))
    speed = float(np.linalg.norm(v_rel))
    est = time_step_estimates(model)
    lim = est["coupled_max_stable"]
    vc = float(dm.characteristic_speed)
    mat = dm.materials[int(dm.sphere_material[s])].name
    if dt > lim:
        cause = (f"time step {dt:.3g} s is {dt / lim:.3g}x the coupled limit {lim:.3g} s (DEM limit "
                 f"{est['max_stable']:.3g} s, sphere-surface collision time {est['surface_collision']:.3g} s "
                 f"/ {dem_timestep.COLLISION_STEPS:g})", f"reduce dt to at most {lim:.3g} s")
    elif speed > vc and dt > (tc := est["surface_collision"] * (vc / speed) ** est[
            "surface_collision_speed_exponent"]) / dem_timestep.COLLISION_STEPS:
        cause = (f"time step {dt:.3g} s is {dt * dem_timestep.COLLISION_STEPS / tc:.3g}x a tenth of the "
                 f"sphere-surface collision time {tc:.3g} s at the measured speed {speed:.3g} m/s "
                 f"(the limit was set for characteristic_speed {vc:g} m/s)",
                 f"reduce dt to at most {tc / dem_timestep.COLLISION_STEPS:.3g} s or set characteristic_speed "
                 f">= {speed:.3g} m/s")
    else:
        cause = (f"the sphere-surface contact is too soft for its load or impact speed ({speed:.3g} m/s; "
                 f"dt {dt:.3g} s is within the coupled limit {lim:.3g} s; stiffness of {mat!r} against the "
                 f"surface material {cm.material.name!r}, E = {cm.material.young:.3g} Pa)",
                 "raise the Young's modulus of the surface or gravel material, reduce the load or impact "
                 "speed, or raise health.surface_overlap if such overlaps are intended")
    quantity, measured, limit, through = "overlap / sphere radius", float(value), float(bound), ""
    if layer is not None:
        delta = float(value) * float(dm.sphere_radius[s])
        quantity, measured, limit = "overlap / layer thickness", delta / layer, 1.0
        through = f", through the {layer:.3g} m layer of {cm.material.name!r} under it"
    return NumericalError(
        f"coupling overlap: sphere {s} (clump {b}) is {value:.3g} of its radius deep in segment {seg}{through} "
        f"(nodes {nodes.tolist()}) at t = {ds.time:.9g} s",
        what="overlap", solver="coupling", entity="sphere", index=s, position=point,
        time=float(ds.time), step=int(state.step_count), quantity=quantity, value=measured,
        bound=limit, cause=cause[0], hint=cause[1],
        related={"body": b, "segment": seg, "segment_nodes": nodes.tolist(), "feature": _KIND.get(key % 3, "?"),
                 "normal": normal, "radius": float(dm.sphere_radius[s]), "approach_speed": approach,
                 "surface": cm.surface})

