"""Pre-run data check of a soil-bin scenario: everything that can be known before any work
starts (the "datacheck" of Abaqus, LAMMPS's input checks).  ``rutlab check`` prints it and
``rutlab run`` runs it before the bed is prepared.

    report = preflight(load_scenario("examples/paper.toml"))   # raises InputError, or:
    report["warnings"]    # legal but risky settings, one sentence each
    report["limits"]      # stable time steps (s)
    report["estimate"]    # particles, spheres, steps, run time, memory

Errors (:class:`InputError`, exit status 2), on top of the schema's types and ranges and
:func:`rutlab.rigs.scenario.check_consistency`:

* ``run.dt`` above the coupled stable limit, i.e. min(0.3 x Rayleigh time, Hertz collision time
  / 10) of the smallest particle of each shape at ``gravel.radius_min`` (``rutlab.dem.timestep``),
  and a tenth of the Hertz collision time of that particle's smallest sphere on the tread
  (``rutlab.coupling.timestep``); the rig checks the exact limit of the
  prepared bed again;
* a bed whose estimated memory exceeds this machine's memory;
* a ``bed.file`` or ``bed.block_file`` that does not exist (give the scenario with the files
  made absolute, as ``run_scenario`` does);
* a ``[[gravel.templates]]`` file that is missing or bad, or whose mesh the sphere fill cannot
  approximate within its tolerance (the templates are built here, and cached for the bed);
* a ``tire.mesh`` file that is missing or bad (``rutlab.fem.tire.from_file``: sets, surfaces, bead
  ring, rim axis, elements), or that does not match ``tire.outer_radius`` and
  ``tire.section_width`` (read here for its element count, ``tire_test.tire_mesh``).

Warnings include an end clearance shorter than the passive zone the tire pushes ahead of it
(:func:`passive_zone`).

The limits use the smallest particles, so they are a lower bound on the limits of any bed the
scenario can produce (the Rayleigh time and the collision time both grow with the radius).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import psutil

from rutlab.contact.materials import PairOverride, PairTable
from rutlab.core.errors import InputError
from rutlab.coupling import timestep as coupling_timestep
from rutlab.rigs.soil_bin import tire_test
from rutlab.rigs.soil_bin.bed import TIME_STEP_FACTOR as BED_FACTOR
from rutlab.rigs.soil_bin.bed import END_ZONE_DIAMETERS, bin_builder
from rutlab.rigs.soil_bin.gravel_shapes import unit_templates
from rutlab.rigs.soil_bin.steadiness import LEAD_IN_CONTACT_LENGTHS, MIN_CONTACT_LENGTHS

DEM_SECONDS_PER_SPHERE_STEP = 0.15e-6
"""Measured cost of the DEM phase on the 2-core development machine (s per moving sphere-step, 2
threads; 2026-12-25): 0.136 us in the built-in scenario's test (22,900 spheres, all moving),
0.169 us in the steady scenario's (about 38,000 moving spheres of 106,756, the active region's
bookkeeping included), 0.11 us in its block's deposition."""
FE_SECONDS_PER_ELEMENT_STEP = 0.22e-6
"""Measured cost of one FE sub-step on the 2-core development machine (s per element-step, 2
threads; 2026-12-25: 1.0-1.2 ms per coupled step for 2 sub-steps of 2,520 elements)."""
PREPARATION_TIME = 0.55
"""Simulated time (s) a bed (or block) preparation typically needs: the deposition settle (0.41 s
built-in, 0.46 s steady scenario) and the trim settle (0.05-0.06 s)."""
PACKING = 0.57
"""Packing fraction assumed for the particle count (the built-in bed: 0.574)."""
BYTES_PER_SPHERE = 2000.0
"""Memory per sphere (bytes): ``rutlab bench dem`` measures 1.0 kB per sphere of resident
memory without contacts (50,000 spheres); doubled for the contact lists and histories of a
dense bed."""
UNSCALED_FE_STEP = 2.5e-6
"""FE stable step of the unscaled built-in tire (s; its deforming bead elements, 2,520-element
mesh, safety factor included), for the estimate without mass scaling."""
TILE_SETTLE_TIME = 0.23
"""Simulated time (s) the end-zone settle of a tiled bed needs (0.21-0.25 s measured, 2026-12-25):
only the particles within ``END_ZONE_DIAMETERS`` of the end walls move."""
PASSIVE_SINKAGE = 0.0536
"""Sinkage (m) for the passive-zone estimate: the seed paper's steady sinkage at 20 % slip."""
PASSIVE_FRICTION_ANGLE = 45.0
"""Bulk friction angle (deg) for the passive-zone estimate: dense gravel (peak 40-50 deg, the
calibration targets of docs/calibration.md)."""
ACTIVE_AHEAD_ZONES = 2.0
"""The moving active box must reach this many passive zones ahead of the contact's front: on the
small case in a 1.6 m bin (docs/soil-bin.md §2) a box one zone ahead sank 6-8 mm (13-15 %) less
than the fully active bed, one 2.2 zones ahead within the window scatter (+0.2, -3.5 mm)."""
STEP_MARGIN = 0.9
"""A set ``run.dt`` above this fraction of the stable limit is legal but warned about."""


def probe_model(scenario):
    """DEM model of the smallest particle of each shape of the scenario (equivalent radius
    ``gravel.radius_min``), with the bed's materials and characteristic speed."""
    g = scenario.gravel
    b, _ = bin_builder(scenario)
    templates = [t.scaled(g.radius_min) for t in unit_templates(g).values()]
    spacing = 4.0 * g.radius_min
    pos = np.column_stack([spacing * (1 + np.arange(len(templates))), np.zeros(len(templates)),
                           np.full(len(templates), spacing)])
    pos[:, 1] = 0.0
    b.add_particles(templates, "gravel", pos)
    return b.build()[0]


def time_step_limits(scenario) -> dict:
    """Stable time steps (s) of the scenario's smallest particles (module docstring): the DEM
    estimates, ``surface_collision`` (sphere on the tread) and ``coupled_max_stable``."""
    dm = probe_model(scenario)
    # the pair table the run's coupling builds (the bin's materials and the tread), so that a
    # pair it refuses is refused here, before the bed is prepared
    k, t = len(dm.materials), scenario.tire
    tread = PairOverride(scenario.gravel.material().name, "tread", friction=t.tread_friction,
                         restitution=t.tread_restitution)
    table = PairTable.build(list(dm.materials) + [scenario.tread_material()], [tread],
                            contacts={(int(m), k) for m in np.unique(dm.sphere_material)})
    row = table.coefficients(against=k)
    return coupling_timestep.estimates(dm, row.e_star[:k], row.contact_law[:k], row.normal_stiffness[:k])


def estimate(scenario, limits: dict | None = None) -> dict:
    """Rough size and wall time of a run before it starts: particle and sphere counts from the
    bed volume at a packing of :data:`PACKING`, the step from the stable limit, the FE sub-steps
    from the mass-scaling step, times the measured costs per sphere-step and element-step on a
    2-core machine, the DEM part for the spheres of the moving active box (:func:`active_fraction`);
    a 16-core workstation is taken as 8x faster (ideal scaling of the Numba kernels, an
    optimistic bound); memory at :data:`BYTES_PER_SPHERE`."""

    limits = limits or time_step_limits(scenario)
    g, b = scenario.gravel, scenario.bin
    elements = (tire_test.tire_mesh(scenario).mesh.element_count if scenario.tire.mesh
                else tire_test.tire_parameters(scenario).element_count)
    r_mean = 0.5 * (g.radius_min + g.radius_max)
    particles = PACKING * b.length * b.width * scenario.bed.height / (4.0 / 3.0 * math.pi * r_mean**3)
    per_particle = {k: t.sphere_count for k, t in unit_templates(g).items()}
    spheres = particles * sum(f * per_particle[k] for k, f in g.fractions().items())
    dt = scenario.run.dt or tire_test.TIME_STEP_FACTOR * limits["coupled_max_stable"]
    dt_fe = tire_test.FE_SUBSTEP_SAFETY * (scenario.tire.mass_scaling_time_step or UNSCALED_FE_STEP)
    substeps = max(1, math.ceil(dt / dt_fe))
    steps = scenario.end_time / dt
    bed = scenario.bed
    # a tiled bed prepares its block (unless given) and settles the particles of its end zones
    prepared = spheres * (bed.block_length / b.length if bed.block_length else 1.0)
    end_zones = min(1.0, 2.0 * END_ZONE_DIAMETERS * 2.0 * g.radius_max / b.length)
    prep_time = (0.0 if bed.block_file else PREPARATION_TIME * prepared) + (TILE_SETTLE_TIME * spheres * end_zones
                                                                           if bed.block_length else 0.0)
    bed_s = 0.0 if bed.file else (prep_time / (BED_FACTOR * limits["max_stable"]) * DEM_SECONDS_PER_SPHERE_STEP)
    moving = spheres * active_fraction(scenario)
    test_s = steps * (moving * DEM_SECONDS_PER_SPHERE_STEP + substeps * elements * FE_SECONDS_PER_ELEMENT_STEP)
    total = bed_s + test_s
    return {"particles": int(particles), "spheres": int(spheres), "active_spheres": int(moving), "dt_s": dt,
            "steps": int(steps),
            "fe_substeps": substeps, "tire_elements": elements, "bed_s": bed_s, "test_s": test_s, "this_machine_s": total,
            "workstation_16_core_s": total / 8.0, "memory_bytes": spheres * BYTES_PER_SPHERE}


def active_fraction(scenario) -> float:
    """The share of the bed inside the moving active box (1 without one): its length, width and
    depth over the bin's, each at most 1."""
    a, b = scenario.active, scenario.bin
    if not a.enabled:
        return 1.0
    f = min(1.0, (a.ahead + a.behind) / b.length)
    if a.side > 0.0:
        f *= min(1.0, 2.0 * a.side / b.width)
    if a.depth > 0.0:
        f *= min(1.0, a.depth / scenario.bed.height)
    return f


def preflight(scenario) -> dict:
    """Check ``scenario`` before any work (module docstring); returns limits, estimate and
    warnings, or raises :class:`InputError` naming the key."""
    if scenario.bed.file and not Path(scenario.bed.file).is_file():
        raise InputError("bed.file", scenario.bed.file, "an existing bed file written by rutlab (relative paths "
                         "are relative to the scenario file), or empty to prepare a bed")
    if scenario.bed.block_file and not scenario.bed.file and not Path(scenario.bed.block_file).is_file():
        raise InputError("bed.block_file", scenario.bed.block_file, "an existing block file (bed-block.h5 of an "
                         "earlier run; relative paths are relative to the scenario file), or empty to prepare one")
    limits = time_step_limits(scenario)
    r = scenario.run
    if r.dt is not None and r.dt > limits["coupled_max_stable"]:
        raise InputError("run.dt", r.dt, f"<= {limits['coupled_max_stable']:.3g} s, the stable limit of the "
                         f"smallest particles (DEM {limits['max_stable']:.3g} s, sphere-tire collision / 10 "
                         f"{limits['surface_collision'] / 10:.3g} s); leave it out for the automatic 0.7 x limit")
    est = estimate(scenario, limits)
    memory = psutil.virtual_memory().total
    if est["memory_bytes"] > memory:
        raise InputError("bin.length", scenario.bin.length, f"a bed that fits this machine's memory: about "
                         f"{est['spheres']:,.0f} spheres need {est['memory_bytes'] / 2**30:.1f} GiB, the machine has "
                         f"{memory / 2**30:.1f} GiB (reduce bin.length, bin.width or bed.height, or use larger "
                         f"gravel.radius_min/radius_max)")
    return {"limits": limits, "estimate": est, "warnings": warnings(scenario, limits, est, memory)}


def passive_zone(scenario) -> float:
    """Length (m) of the zone ahead of the contact that the tire pushes: the Rankine passive
    wedge of a wall of height z, z tan(45 deg + phi / 2) (Terzaghi, Theoretical Soil Mechanics
    1943, ch. 4; the bulldozing zone of Bekker's wheel theory), with z the paper's sinkage
    :data:`PASSIVE_SINKAGE` (at most the bed depth) and phi :data:`PASSIVE_FRICTION_ANGLE`, plus two
    particle diameters."""
    z = min(PASSIVE_SINKAGE, scenario.bed.height)
    return z * math.tan(math.radians(45.0 + 0.5 * PASSIVE_FRICTION_ANGLE)) + 4.0 * scenario.gravel.radius_max


def warnings(scenario, limits: dict, est: dict, memory: float) -> list[str]:
    """Legal but risky settings, one sentence each naming the key."""
    r, g, t, test, bed = scenario.run, scenario.gravel, scenario.tire, scenario.test, scenario.bed
    out = []
    d_max = 2.0 * g.radius_max
    if r.dt is not None and r.dt > STEP_MARGIN * limits["coupled_max_stable"]:
        out.append(f"run.dt = {r.dt:.3g} s is {r.dt / limits['coupled_max_stable']:.0%} of the stable limit "
                   f"{limits['coupled_max_stable']:.3g} s: denser force chains than the estimate assumes can blow up")
    one_substep = est["dt_s"] / tire_test.FE_SUBSTEP_SAFETY
    if t.mass_scaling_time_step > 1.05 * one_substep:       # 5 %: a target rounded up to a sub-step is fine
        out.append(f"tire.mass_scaling_time_step = {t.mass_scaling_time_step:.3g} s is longer than one FE sub-step "
                   f"per coupled step needs ({one_substep:.3g} s, the coupled step {est['dt_s']:.3g} s / "
                   f"{tire_test.FE_SUBSTEP_SAFETY:g}): the tire carries mass scaled for a longer step than it takes "
                   f"(right for a time-step study, which keeps the tire as it was; otherwise {one_substep:.3g} s adds "
                   "less mass at the same cost)")
    if r.output_interval < 10.0 * est["dt_s"]:
        out.append(f"run.output_interval = {r.output_interval:g} s is under 10 steps: writing history.csv "
                   "will dominate the run time")
    if r.vtk_interval > 0.0 and scenario.end_time / r.vtk_interval > 500:
        out.append(f"run.vtk_interval = {r.vtk_interval:g} s gives {scenario.end_time / r.vtk_interval:.0f} "
                   "ParaView frames: check the disk space")
    if r.checkpoint_interval >= scenario.end_time:
        out.append(f"run.checkpoint_interval = {r.checkpoint_interval:g} s is not shorter than the run "
                   f"({scenario.end_time:.3g} s): only the start and the end are checkpointed")
    if g.restitution < 0.05:
        out.append(f"gravel.restitution = {g.restitution:g}: nearly critically damped contacts, far below "
                   "measured values for gravel (0.2-0.6)")
    if g.poisson < 0.0:
        out.append(f"gravel.poisson = {g.poisson:g}: a negative Poisson ratio is not a rock")
    if max(g.friction, t.tread_friction) > 1.5:
        out.append("a friction coefficient above 1.5 (gravel.friction or tire.tread_friction) is outside "
                   "measured values; angular shapes should come from the particle models")
    if g.young < 1e7:
        out.append(f"gravel.young = {g.young:.3g} Pa: under the tire load such soft particles overlap beyond "
                   "run.overlap_bound")
    if bed.height < 5.0 * d_max:
        out.append(f"bed.height = {bed.height:g} m is under 5 particle diameters: the bin floor will carry "
                   "part of the load")
    if scenario.bin.width < t.section_width + 10.0 * d_max:
        out.append(f"bin.width = {scenario.bin.width:g} m leaves under 5 particle diameters each side of the "
                   "tire: the side walls confine the berms")
    zone = passive_zone(scenario)
    if test.end_clearance < zone:
        out.append(f"test.end_clearance = {test.end_clearance:g} m is shorter than the passive zone ahead of the "
                   f"tire (about {zone:.3g} m at {1e3 * PASSIVE_SINKAGE:.1f} mm sinkage, phi "
                   f"{PASSIVE_FRICTION_ANGLE:g} deg): the end wall stands in the gravel the tire pushes")
    contact = 2.0 * math.sqrt(2.0 * t.outer_radius * min(PASSIVE_SINKAGE, bed.height))
    after_ramp = test.velocity * (scenario.end_time - test.drive_end)
    lengths = (f"the run reports steady only with {MIN_CONTACT_LENGTHS:g} measured contact lengths in the window "
               f"and {LEAD_IN_CONTACT_LENGTHS:g} between the drive ramp and the window (estimate: {contact:.3g} m "
               f"at {1e3 * PASSIVE_SINKAGE:.1f} mm sinkage)")
    if test.steady_window < MIN_CONTACT_LENGTHS * contact:
        out.append(f"test.steady_window = {test.steady_window:g} m may be too short: {lengths}")
    if after_ramp - test.steady_window < LEAD_IN_CONTACT_LENGTHS * contact:
        out.append(f"test.steady_window = {test.steady_window:g} m starts {after_ramp - test.steady_window:.3g} m "
                   f"after the drive ramp and may hold its transients: {lengths}")
    act = scenario.active
    if act.enabled:
        half = scenario.contact_half_length()
        if act.ahead < half + ACTIVE_AHEAD_ZONES * zone:
            out.append(f"active.ahead = {act.ahead:g} m does not cover the front half of the contact and "
                       f"{ACTIVE_AHEAD_ZONES:g} passive zones ahead of it (about "
                       f"{half + ACTIVE_AHEAD_ZONES * zone:.3g} m): the frozen gravel ahead holds back what the "
                       "tire pushes, and the tire sinks less")
        if act.behind < half + 2.0 * d_max:
            out.append(f"active.behind = {act.behind:g} m does not cover the rear half of the contact (about "
                       f"{half:.3g} m) and two particle diameters: the rut recovers against frozen gravel")
        if 0.0 < act.side < 0.5 * t.section_width + 5.0 * d_max:
            out.append(f"active.side = {act.side:g} m leaves under 5 particle diameters beside the tire: the "
                       "berms form against frozen gravel")
        if 0.0 < act.depth < 0.5 * bed.height:
            out.append(f"active.depth = {act.depth:g} m is under half the bed depth: the load spreads into "
                       "frozen gravel")
    if bed.deposition_young is not None and bed.deposition_young != g.young and not bed.file:
        out.append(f"bed.deposition_young = {bed.deposition_young:.3g} Pa (gravel.young {g.young:.3g} Pa): the "
                   "deposition modulus changes the bed (a tenth of it packed 0.024 denser, docs/soil-bin.md "
                   "section 1)")
    if bed.insertion_fraction > 0.35:
        out.append(f"bed.insertion_fraction = {bed.insertion_fraction:g}: random insertion may not place "
                   "all particles")
    if test.slip > 0.6:
        out.append(f"test.slip = {test.slip:g} is beyond the paper's 0-60 % range")
    if est["tire_elements"] < 1500:
        out.append(f"tire.elements = {est['tire_elements']}: a coarse tread resolves the contact patch with few "
                   "segments")
    if est["memory_bytes"] > 0.5 * memory:
        out.append(f"the bed needs about {est['memory_bytes'] / 2**30:.1f} GiB, over half of this machine's "
                   f"{memory / 2**30:.1f} GiB")
    if est["this_machine_s"] > 86400.0:
        out.append(f"the run is estimated at {est['this_machine_s'] / 3600:.0f} h on 2 cores: checkpoints "
                   f"every run.checkpoint_interval = {r.checkpoint_interval:g} s; stop with Ctrl-C and continue "
                   "with rutlab resume")
    return out
