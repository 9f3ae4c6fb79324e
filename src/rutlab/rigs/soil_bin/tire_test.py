"""The soil-bin tire test (seed paper Section 4): inflate, load, drive at a set slip.

Set-up (``build_rig``): the prepared bed (``rutlab.rigs.soil_bin.bed``) and the FE tire, generated
or read from ``tire.mesh`` (``tire_mesh``, ``rutlab.fem.tire``), with its axle along y at x0 = ``Scenario.start_x()``, its lowest point
``test.start_gap`` above the bed surface h_s. The rim is a rigid body holding the bead nodes:

* inflation pressure 0 -> ``pressure`` over 0..``inflation_time``, then held (follower load on
  the cavity wall);
* vertical DOF free, with the load F_z = -``load`` ramped over ``load_start``..``load_end``
  and then held; the tire's own weight is not added (the FE model has no gravity), so
  ``load`` is the whole wheel load;
* forward velocity v_x and spin omega_y prescribed, 0 until ``drive_start``, ramped linearly to
  ``velocity`` and omega = v / ((1 - s) R) at ``drive_end``, then held;
  y, rotation about x and z fixed.

The tire's deformation is damped by relative mass damping (``rutlab.fem.damping``, rigid rim
motion undamped): ``tire.inflation_damping`` through inflation, loading and the drive ramp (the
3 ms ramp to full speed rings the tread ring against the rim), ``tire.damping`` after it.
The coupled step is ``rutlab.coupling`` with FE sub-cycling (k = ceil(dt / (0.8 dt_FE))) and
the optional selective mass scaling of the cord layers; both are stated in the summary.  With
``tire.tread_layer`` the gravel-tread Hertz contact is that of the rubber layer on the cord
layers (the orthotropic sets, ``TireMesh.cord_sets``), its thickness measured under every segment
(``rutlab.contact.laws.bonded_layer``, ``rutlab.coupling.layer``).

Measured every ``run.output_interval`` (``HISTORY_COLUMNS``):

* vertical reaction: the z component of the total sphere force on the tire surface (N, up),
  averaged over the output interval like the terrain's x force;
* tractive force (drawbar pull): minus the x force the prescribed rim DOF needs to hold the
  forward velocity (N, positive when the tire pulls forward), averaged over the output
  interval (its impulse, every FE sub-step, over the interval's length; the running impulses
  are the columns ``rim_impulse_x_Ns`` and ``rim_angular_impulse_y_Nms``); beside it, averaged
  over the same interval, the terrain's x force on the tire (``terrain_force_x_N``).  Their
  running impulses (``IMPULSE_COLUMNS``, from the nodal forces the FE step applies, times the
  step) and the x momentum of tire and rim ``tire_momentum_x_Ns`` (nodes and rim, half-step
  velocities) close the x momentum balance: over any interval, tractive force = terrain x force
  - (change of momentum) / span.  The tire's relative damping is internal (its reaction acts
  on the rim, ``rutlab.fem.damping``), so it takes no part in the balance;
* driving torque: the y moment the prescribed spin needs (N m), averaged likewise; beside it the
  interval average of the moment it balances in a steady state, that of the sphere forces on
  the tire about the rim centre (``terrain_torque_Nm``);
* sinkage: z_ref - z_rim with z_ref the rim height at which the undeformed tire mesh touches
  the undisturbed bed surface h_s (h_s + R when a node lies at the bottom) (m);
* deflection: R - (z_rim - lowest outer node z) (m; negative when inflation grew the tire);
* slip: 1 - v_x / (omega R) from the rim's actual motion;
* active particles: the clumps integrated (all, unless the moving active region
  ``rutlab.rigs.soil_bin.active_region`` is enabled), and the tire's contacts on frozen ones (0
  in a large enough box);
* damper force: the rig's vertical damper on the rim, -c v_z with c = ``test.vertical_damping``
  (N; 0 by default). It damps the loaded tire's bounce on the bed (a dashpot in the loading
  carriage, as a soil-bin rig's vertical guidance has) and vanishes in the steady state, where
  v_z = 0: its steady-window mean is reported to show that it does not carry load; with
  ``test.damper_release`` it is released (0) from that time on, so that the whole load goes
  through the gravel in the steady window;
* overlap peaks: the deepest sphere-tire overlap / sphere radius (``tire_overlap_peak``) and the
  deepest sphere-sphere or sphere-wall overlap / smaller radius (``overlap_peak``) that the health
  checks saw during the output interval (every ``rutlab.dem.health.CHECK_EVERY`` steps), against
  ``tire.overlap_bound`` and ``run.overlap_bound``: how close the run came to stopping.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numba import njit

from rutlab.core.errors import InputError
from rutlab.coupling import CouplingBuilder, current_forces
from rutlab.coupling.timestep import estimates as coupling_time_step_limits
from rutlab.fem import FemOptions, init_state, stable_time_step
from rutlab.fem.damping import relative_damping_force
from rutlab.fem.tire import (
    SetMaterial,
    TireMesh,
    TireParameters,
    build_tire_model,
    generate_tire,
    read_tire,
)
from rutlab.fem.tire.materials import BEAD, BELT, CARCASS, SIDEWALL, TREAD
from rutlab.rigs.soil_bin import active_region
from rutlab.rigs.soil_bin.steadiness import mean_interval

HISTORY_COLUMNS = (
    "time_s", "pressure_Pa", "rim_x_m", "rim_z_m", "rim_vx_m_s", "rim_vz_m_s", "spin_rad_s", "slip",
    "vertical_force_N", "tractive_force_N", "terrain_force_x_N", "torque_Nm", "damper_force_N", "sinkage_m",
    "deflection_m",
    "contacts", "kinetic_energy_J", "rim_impulse_x_Ns", "rim_angular_impulse_y_Nms",
    "active_particles", "frozen_tire_contacts", "terrain_torque_Nm",
    "terrain_impulse_x_Ns", "terrain_impulse_z_Ns", "terrain_angular_impulse_y_Nms", "damper_impulse_z_Ns",
    "tire_momentum_x_Ns", "tire_overlap_peak", "overlap_peak",
)
"""Columns of history.csv (name_unit): physics only, so that the file is bit-identical between
runs of the same scenario (the wall time per step goes to timing.csv)."""

IMPULSE_COLUMNS = ("terrain_impulse_x_Ns", "terrain_impulse_z_Ns", "terrain_angular_impulse_y_Nms",
                   "damper_impulse_z_Ns")
"""The running impulses of :func:`add_impulses` (the angular one: of the moment about the axle that
``terrain_torque_Nm`` reports, i.e. minus the y moment of the spheres' force on the tire), in the
order of its ``impulses`` array."""

PEAK_COLUMNS = ("tire_overlap_peak", "overlap_peak")
"""History columns of the health checks' overlap peaks over each output interval, in the order of
the ``peaks`` array of ``rutlab.coupling.health.check``; the bound of each is in :data:`PEAK_BOUNDS`."""

PEAK_BOUNDS = ("tire.overlap_bound", "run.overlap_bound")
"""The scenario key that bounds each of :data:`PEAK_COLUMNS`."""

AVERAGED = (("terrain_force_x_N", 0), ("vertical_force_N", 1), ("terrain_torque_Nm", 2), ("damper_force_N", 3))
"""History columns that are interval averages of an impulse (its index in ``IMPULSE_COLUMNS``)."""

TIME_STEP_FACTOR = 0.7
"""Automatic coupled time step as a fraction of the coupled stable limit."""
FE_SUBSTEP_SAFETY = 0.8
"""The FE sub-step is at most this fraction of the FE stable step at the start."""


@dataclass
class Rig:
    """What the run loop needs besides the coupled Model and State (all fixed at set-up).

    surface_height (m), reference_height z_ref (m), start_x (m), dt (s), fe_substeps,
    body_start (P, 3) clump centres at the start (for the displacement map), outer_nodes (indices
    of the tire's outer-surface nodes), time_step (dict of the limits), mass_scaling (dict).
    """

    surface_height: float
    reference_height: float
    start_x: float
    dt: float
    fe_substeps: int
    body_start: np.ndarray
    outer_nodes: np.ndarray
    time_step: dict
    mass_scaling: dict


def tire_parameters(scenario) -> TireParameters:
    """The generated tire's parameters: about ``tire.elements`` hexahedra, or that count's
    cross-section with ``tire.circumferential_elements`` round the tire when it is set."""
    t = scenario.tire
    p = TireParameters.for_element_count(t.elements, outer_radius=t.outer_radius, section_width=t.section_width,
                                         lug_count=t.lug_count, lug_height=t.lug_height, lug_width=t.lug_width,
                                         lug_angle=math.radians(t.lug_angle))
    return replace(p, circumferential_elements=t.circumferential_elements) if t.circumferential_elements else p


def set_materials(scenario) -> dict[str, SetMaterial] | None:
    """The ``[[tire.materials]]`` tables as set name -> :class:`SetMaterial` (the built-in material
    with the given constants replaced, cord angles in rad); None without tables."""
    if not scenario.tire.materials:
        return None
    base = {"tread": TREAD, "sidewall": SIDEWALL, "bead": BEAD, "carcass": CARCASS, "belt": BELT}
    angle = {"carcass": 90.0, "belt": math.degrees(TireParameters().belt_angle)}
    out = {}
    for entry in scenario.tire.materials:
        given = {k: v for k, v in entry.model_dump().items() if v is not None and k not in ("set", "material",
                                                                                              "cord_angle", "orientation")}
        material = replace(base[entry.material], **given)
        if entry.material not in angle:
            out[entry.set] = SetMaterial(material)
        elif entry.orientation == "file":
            out[entry.set] = SetMaterial(material, frames_from_file=True)
        else:
            deg = entry.cord_angle if entry.cord_angle is not None else angle[entry.material]
            out[entry.set] = SetMaterial(material, math.radians(deg))
    return out


def tire_mesh(scenario) -> TireMesh:
    """The scenario's tire: generated (``tire_parameters``) or read from ``tire.mesh``
    (``rutlab.fem.tire.from_file``); a file tire must match ``tire.outer_radius`` (the largest radius of
    its outer surface) and ``tire.section_width`` (its width along the axle) within 1 %, the sizes the
    scenario's checks of the bin and the start position use."""
    t = scenario.tire
    if not t.mesh:
        return generate_tire(tire_parameters(scenario))
    tire = read_tire(t.mesh, set_materials(scenario), scale=t.mesh_scale, bead_set=t.bead_set,
                     inner_surface=t.inner_surface, outer_surface=t.outer_surface or None)
    x = tire.mesh.node_position
    found = {"outer_radius": float(np.hypot(x[tire.mesh.surfaces["outer"], 0], x[tire.mesh.surfaces["outer"], 2]).max()),
             "section_width": float(np.ptp(x[:, 1]))}
    for key, value in found.items():
        if abs(getattr(t, key) - value) > 0.01 * value:
            raise InputError(f"tire.{key}", getattr(t, key), f"{value:.4g} m, the {key.replace('_', ' ')} of "
                             f"tire.mesh {Path(t.mesh).name} (x tire.mesh_scale {t.mesh_scale:g}) within 1 %")
    if t.tread_layer and not tire.cord_sets():
        raise InputError("tire.tread_layer", True, "false for a tire mesh without orthotropic (carcass, belt) sets, "
                         "the substrate of the layer contact")
    if t.mass_scaling_time_step and not set(t.mass_scaling_sets) & set(tire.materials):
        raise InputError("tire.mass_scaling_sets", t.mass_scaling_sets, f"sets of tire.materials: {sorted(tire.materials)}")
    return tire


def mesh_digest(scenario) -> str:
    """SHA-256 of the ``tire.mesh`` file's content ('' for the generated tire): what a cache of a
    file tire's results depends on, wherever the file lies."""
    return hashlib.sha256(Path(scenario.tire.mesh).read_bytes()).hexdigest() if scenario.tire.mesh else ""


def _tables(scenario) -> tuple[dict, dict]:
    t = scenario.test
    ramp = lambda top: [(0.0, 0.0), (t.drive_start, 0.0), (t.drive_end, top)]  # noqa: E731
    velocity = {"x": ramp(t.velocity), "ry": ramp(scenario.spin), "y": 0.0, "rx": 0.0, "rz": 0.0}
    load = {"z": [(0.0, 0.0), (t.load_start, 0.0), (t.load_end, -t.load)]}
    return velocity, load


def build_rig(scenario, bed):
    """The coupled model and state of the test, and the :class:`Rig` (module docstring)."""
    tire_cfg, test = scenario.tire, scenario.test
    dm, ds = bed.model, bed.state
    h_s = float(bed.report["surface_height_m"])
    tire = tire_mesh(scenario)
    mesh = tire.mesh
    x0 = scenario.start_x()
    z_axle = h_s + test.start_gap - float(mesh.node_position[:, 2].min())
    mesh.node_position[:, 0] += x0
    mesh.node_position[:, 2] += z_axle
    velocity, load = _tables(scenario)
    opts = FemOptions(hourglass_coefficient=tire_cfg.hourglass, hourglass_form=tire_cfg.hourglass_form)
    fm = build_tire_model(tire, pressure_table=[(0.0, 0.0), (test.inflation_time, test.pressure)], options=opts,
                          mass_scaling_time_step=tire_cfg.mass_scaling_time_step or None,
                          mass_scaling_sets=tuple(n for n in tire_cfg.mass_scaling_sets if n in tire.materials),
                          rim_mass=tire_cfg.rim_mass, rim_velocity=velocity, rim_load=load,
                          rim_center=(x0, 0.0, z_axle))
    fs = init_state(fm)
    dt_fe = stable_time_step(fm, fs)
    tread = scenario.tread_material()
    def coupling(fe_substeps=1):
        # the tread keys are the gravel-tire pair's own values, not mixed with the gravel's
        return CouplingBuilder(dm, fm, surface="outer", material=tread, fe_substeps=fe_substeps,
                               layer_substrate=tire.cord_sets() if tire_cfg.tread_layer else None).set_pair(
            scenario.gravel.material().name, friction=tire_cfg.tread_friction,
            restitution=tire_cfg.tread_restitution)

    first = coupling()
    pairs = first.surface_pairs()
    limits = coupling_time_step_limits(dm, pairs["pair_e_star"], pairs["pair_contact_law"],
                                       pairs["pair_normal_stiffness"], first.thinnest_layer())
    dt = scenario.run.dt or TIME_STEP_FACTOR * limits["coupled_max_stable"]
    if dt > limits["coupled_max_stable"]:
        raise InputError("run.dt", dt, f"<= {limits['coupled_max_stable']:.3g} s (the coupled stable limit: "
                         f"DEM {limits['max_stable']:.3g} s, sphere-tire collision / 10 "
                         f"{limits['surface_collision'] / 10:.3g} s)")
    substeps = max(1, math.ceil(dt / (FE_SUBSTEP_SAFETY * dt_fe)))
    model, state = coupling(substeps).build(ds, fs)
    state.fe_applied_force = np.zeros((fm.node_count, 3))
    limits.update({"fe_stable": dt_fe, "fe_substep": dt / substeps})
    # z_ref: the rim height at which the undeformed mesh's lowest point touches the surface
    # (the mesh's lowest node may lie slightly above R below the axle on a coarse mesh)
    rig = Rig(surface_height=h_s, reference_height=z_axle - test.start_gap, start_x=x0, dt=dt,
              fe_substeps=substeps, body_start=ds.body_position.copy(),
              outer_nodes=np.unique(mesh.surfaces["outer"]), time_step=limits,
              mass_scaling=dict(fm.mass_scaling))
    active_region.update(scenario, model, state, h_s)
    return model, state, rig


def damper_force(scenario, model, state) -> float:
    """Force of the rig's vertical damper on the rim, -c v_z (N); 0 from ``test.damper_release``."""
    release = scenario.test.damper_release
    if release is not None and state.time >= release:
        return 0.0
    b = model.fem.body_index("rim")
    return -scenario.test.vertical_damping * float(state.fem.body_velocity[b, 2])


def apply_damping(scenario, model, state) -> None:
    """Set the tire's relative damping force (its reaction on the rim's tied nodes,
    ``rutlab.fem.damping``) and the rig's vertical damper force for the next step (module
    docstring); the damper force is shared by the rim's tied nodes."""
    cfg = scenario.tire
    alpha = cfg.inflation_damping if state.time < scenario.test.drive_end else cfg.damping
    f = relative_damping_force(model.fem, state.fem, "rim", alpha, out=state.fe_applied_force)
    if scenario.test.vertical_damping > 0.0:
        fm = model.fem
        b = fm.body_index("rim")
        tied = fm.body_node[fm.body_node_ptr[b]:fm.body_node_ptr[b + 1]]
        f[tied, 2] += damper_force(scenario, model, state) / tied.size


def pressure_at(scenario, t: float) -> float:
    test = scenario.test
    return test.pressure * min(1.0, t / test.inflation_time)


def measure(scenario, model, state, rig: Rig, previous: dict | None = None,
            impulses: np.ndarray | None = None, peaks: np.ndarray | None = None) -> dict:
    """One history row (``HISTORY_COLUMNS``) at the current state.

    With ``previous`` (the last row, or :func:`previous_row`) the drawbar pull and the torque are
    the averages over the interval since it: the rim's constraint impulse over the interval
    divided by its length (``FemState.body_constraint_impulse``, every FE sub-step counted),
    not the sample of the last sub-step; with ``impulses`` too (the running impulses of
    :func:`add_impulses`) the loads they balance (``AVERAGED``) are averaged likewise.  Where
    ``previous`` lacks a running value (none given, or a row of an older rutlab) the row holds the
    sample at the current step instead.  ``peaks``: the health checks' overlap peaks over the
    interval (``PEAK_COLUMNS``; NaN where none was seen or none given)."""
    fs, cs, ds, dm = state.fem, state.coupling, state.dem, model.dem
    b = model.fem.body_index("rim")
    impulse_x = float(fs.body_constraint_impulse[b, 0])
    impulse_y = float(fs.body_constraint_angular_impulse[b, 1])
    tractive = -float(fs.body_constraint_force[b, 0])
    torque = float(fs.body_constraint_moment[b, 1])
    span = state.time - previous["time_s"] if previous is not None else 0.0
    if span > 0.0 and math.isfinite(previous["rim_impulse_x_Ns"] + previous["rim_angular_impulse_y_Nms"]):
        tractive = -(impulse_x - previous["rim_impulse_x_Ns"]) / span
        torque = (impulse_y - previous["rim_angular_impulse_y_Nms"]) / span
    x_rim = fs.body_position[b]
    v_rim = fs.body_velocity[b]
    omega = float(fs.body_omega[b, 1])
    R = scenario.reference_radius
    slip = 1.0 - float(v_rim[0]) / (omega * R) if omega > 1e-9 else math.nan
    z_low = float(fs.x[rig.outer_nodes, 2].min())
    ke_dem = float(ds.body_kinetic_energy(dm).sum())
    row = {
        "time_s": state.time, "pressure_Pa": pressure_at(scenario, state.time),
        "rim_x_m": float(x_rim[0]), "rim_z_m": float(x_rim[2]),
        "rim_vx_m_s": float(v_rim[0]), "rim_vz_m_s": float(v_rim[2]), "spin_rad_s": omega, "slip": slip,
        "vertical_force_N": float(cs.surface_force[2]),
        "tractive_force_N": tractive,
        "terrain_force_x_N": float(cs.surface_force[0]),
        "torque_Nm": torque,
        "damper_force_N": damper_force(scenario, model, state),
        "sinkage_m": rig.reference_height - float(x_rim[2]),
        "deflection_m": R - (float(x_rim[2]) - z_low),
        "contacts": int(cs.contact_count), "kinetic_energy_J": ke_dem + fs.energy_kinetic,
        "rim_impulse_x_Ns": impulse_x, "rim_angular_impulse_y_Nms": impulse_y,
        "active_particles": int(ds.body_active.sum()) if ds.body_active is not None else dm.body_count,
        "frozen_tire_contacts": active_region.frozen_tire_contacts(model, state),
        "tire_momentum_x_Ns": tire_momentum_x(model, state),
    }
    row.update(zip(IMPULSE_COLUMNS, map(float, impulses)) if impulses is not None
               else ((c, math.nan) for c in IMPULSE_COLUMNS))
    row.update((c, float(v) if peaks is not None and math.isfinite(v) else math.nan)
               for c, v in zip(PEAK_COLUMNS, peaks if peaks is not None else [math.nan] * len(PEAK_COLUMNS)))
    before = [previous.get(c, math.nan) for c in IMPULSE_COLUMNS] if span > 0.0 else [math.nan]
    if impulses is not None and all(map(math.isfinite, before)):
        for name, i in AVERAGED:
            row[name] = (float(impulses[i]) - before[i]) / span
    else:
        row.update(axle_moments(state, x_rim))
    return row


@njit(cache=True)
def _force_and_axle_moment(x, f, cx, cz):
    """Sum over the nodes of the x and z components of the nodal forces ``f`` (N, 3) and minus
    their y moment about the axle through (cx, ., cz), at the positions ``x`` (N, 3)."""
    fx = 0.0
    fz = 0.0
    m = 0.0
    for n in range(x.shape[0]):
        fx += f[n, 0]
        fz += f[n, 2]
        m -= (x[n, 2] - cz) * f[n, 0] - (x[n, 0] - cx) * f[n, 2]
    return fx, fz, m


def add_impulses(scenario, model, state, dt: float, impulses: np.ndarray) -> None:
    """Add to ``impulses`` (``IMPULSE_COLUMNS``) the impulses over the coming step of dt (s) of the
    loads on the tire that the FE step applies: the spheres' nodal forces
    (``state.coupling.node_force``), held over the step's FE sub-steps (moment about the rim
    centre at the step's start), and the rig damper's force.  Call it after
    :func:`apply_damping` and before the step.

    The central-difference update gives a force at x_k the weight dtbar_k = (dt_{k-1} + dt_k) / 2
    in the velocity (``rutlab.fem.rigid_bodies``), so the loads are weighted by the sum of that
    over the sub-steps, dt + (dt_prev - dt / n) / 2 (dt_prev the last FE sub-step; dt itself but
    at the first step, where dt_prev = 0): the impulses then close the momentum balance exactly."""
    current_forces(model, state)                    # the first step's forces are computed by now
    fs = state.fem
    weight = dt + 0.5 * (fs.dt_prev - dt / model.fe_substeps)
    c = fs.body_position[model.fem.body_index("rim")]
    gx, gz, gm = _force_and_axle_moment(fs.x, state.coupling.node_force, c[0], c[2])
    for i, v in enumerate((gx, gz, gm, damper_force(scenario, model, state))):
        impulses[i] += v * weight


def tire_momentum_x(model, state) -> float:
    """x momentum of the tire and rim (N s): the free nodes' m v_x and the rigid bodies'
    M v_x (their tied nodes' masses included), at the half-step velocities of the FE state."""
    fm, fs = model.fem, state.fem
    free = np.ones(fm.node_count, bool)
    free[fm.body_node] = False
    return float(fm.node_mass[free] @ fs.v[free, 0] + fm.body_mass @ fs.body_velocity[:, 0])


def axle_moments(state, x_rim) -> dict:
    """``terrain_torque_Nm``, minus the y moment about the axle of the sphere forces on the tire (a
    sample at the current step), the moment the driving torque balances in a steady state, up to
    the change of the tire's angular momentum."""
    c = state.coupling.contacts()
    arm = c["point"] - x_rim
    return {"terrain_torque_Nm": float(np.sum(arm[:, 2] * c["force"][:, 0] - arm[:, 0] * c["force"][:, 2]))}


def previous_row(history: dict) -> dict | None:
    """The running values of the last row of ``history`` (time, rim impulses,
    ``IMPULSE_COLUMNS``) as the start of the next interval (:func:`measure`), or the start of the
    test (t = 0, nothing accumulated yet) when there is none; NaN for a column an older rutlab did
    not write (the next row then holds that quantity's sample)."""
    names = ("time_s", "rim_impulse_x_Ns", "rim_angular_impulse_y_Nms") + IMPULSE_COLUMNS
    if not history["time_s"]:
        return dict.fromkeys(names, 0.0)
    return {c: history[c][-1] if c in history else math.nan for c in names}


def steady_window(scenario, history: dict) -> tuple[float, float]:
    """(t0, t1): the times of the last ``test.steady_window`` m of travel."""
    x = np.asarray(history["rim_x_m"])
    t = np.asarray(history["time_s"])
    x_end = x[-1]
    inside = x >= x_end - scenario.test.steady_window
    return float(t[inside][0]), float(t[-1])


def _window_rows(scenario, history: dict) -> tuple[tuple[float, float], np.ndarray]:
    """The steady window (t0, t1) and the mask of its history rows."""
    t0, t1 = steady_window(scenario, history)
    t = np.asarray(history["time_s"])
    return (t0, t1), (t >= t0) & (t <= t1)


def steady_statistics(scenario, history: dict) -> dict:
    """Over the steady window, for each reported quantity: its mean, the standard deviation of its
    rows (the signal's fluctuation) and ``ci95``, the half-width of the 95 % confidence interval
    of the mean (batch means of the correlated rows, :func:`steadiness.mean_interval`)."""
    (t0, t1), sel = _window_rows(scenario, history)
    out = {"window_s": [t0, t1], "window_travel_m": scenario.test.steady_window, "samples": int(sel.sum())}
    for key in ("vertical_force_N", "tractive_force_N", "terrain_force_x_N", "torque_Nm", "terrain_torque_Nm",
                "damper_force_N", "sinkage_m", "deflection_m", "slip"):
        if key not in history:                      # a resumed run of an older version
            continue
        v = np.asarray(history[key], dtype=float)[sel]
        out[key] = {"mean": float(np.nanmean(v)), "std": float(np.nanstd(v)),
                    "ci95": mean_interval(v)["half_width"]}
    return out


def traction_ratios(scenario, history: dict) -> dict:
    """The tractive performance over the steady window, in the dimensionless forms of the
    traction literature (ASAE/ASABE D497 and Brixius 1987, as used by Wong, Theory of Ground
    Vehicles, 4th ed. 2008, ch. 3 and 5), with W the window mean of the measured vertical
    force (the dynamic load), DP the drawbar pull, T the drive torque and R the radius of the
    slip's definition (``Scenario.reference_radius``):

    * net traction ratio NTR = DP / W;
    * gross traction ratio GTR = T / (R W) (the torque's traction at R);
    * motion resistance ratio MRR = GTR - NTR (the resistance of the rolling wheel, from the
      torque balance GT = DP + MR);
    * tractive efficiency TE = P_out / P_in = mean(DP v) / mean(T omega) over the window rows,
      v and omega the rim's measured forward velocity and spin (None where the input power is
      not positive, e.g. a towed wheel).  At steady v and omega, TE = (NTR / GTR)(1 - s)
      with s = 1 - v / (omega R).
    """
    _, sel = _window_rows(scenario, history)
    col = lambda k: np.asarray(history[k], dtype=float)[sel]  # noqa: E731
    w, dp, torque = np.nanmean(col("vertical_force_N")), np.nanmean(col("tractive_force_N")), np.nanmean(col("torque_Nm"))
    r = scenario.reference_radius
    p_in = float(np.nanmean(col("torque_Nm") * col("spin_rad_s")))
    p_out = float(np.nanmean(col("tractive_force_N") * col("rim_vx_m_s")))
    ntr, gtr = (float(dp / w), float(torque / (r * w))) if w > 0 else (None, None)
    return {"load_N": float(w), "radius_m": r, "net_traction_ratio": ntr, "gross_traction_ratio": gtr,
            "motion_resistance_ratio": None if ntr is None else gtr - ntr,
            "tractive_efficiency": p_out / p_in if p_in > 0 else None,
            "input_power_W": p_in, "output_power_W": p_out}
