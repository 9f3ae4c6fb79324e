"""FemState and the explicit step ``step(model, state, dt, external_force=None)``.

Time integration: central difference (LS-DYNA form) with lumped mass, velocities stored at half
steps::

    a_n       = f_n / m,     f_n = f_int(x_n, v_{n-1/2}) + f_pressure(x_n, t_n) + f_external
                                   - alpha m v_{n-1/2}
    v_{n+1/2} = v_{n-1/2} + (dt_{n-1} + dt_n)/2 a_n
    x_{n+1}   = x_n + dt_n v_{n+1/2}

The step is made of named stages (element forces, stability check, pressure, assemble, rigid
bodies, integrate, energy), each a module-level function timed into ``state.stage_seconds``.

Energy accounting (all at t_n, the time of the forces of the last step; ``state.energy_time``):
kinetic (nodes with v_n = v_{n-1/2} + dt_{n-1}/2 a_n, plus rigid bodies), internal (sum V0 W(F)),
hourglass (sum k/2 |q|^2), damping (bulk viscosity + Rayleigh, accumulated), external work
(external_force + pressure + prescribed-DOF reactions + rigid-body constraint and applied loads,
trapezoidal rule in time).  Balance::

    E_bal = E_kin + E_int + E_hg + E_damp - W_ext - (E_kin + E_int + E_hg)(t_0)
    balance_error = |E_bal| / max over the run of max(E_kin + E_int + E_hg, |W_ext|, E_damp)

Time step: ``stable_time_step`` = safety * min_e L_e / (Q + sqrt(Q^2 + c^2)) at the current
configuration (:mod:`rutlab.fem.kernels`), over the elements that deform (not those that one
rigid body holds).  With ``options.check_time_step`` a step whose dt
exceeds the un-factored limit of the worst element (the Courant limit itself) raises
NumericalError naming that element, and an inverted element (J <= 0 or NaN) raises
NumericalError naming the element; a non-finite node position or velocity raises NumericalError
naming the node (checked first).  The errors carry a structured diagnosis (``error.diagnostic``:
element / node, position, J, time, step, likely cause, hint; see :mod:`rutlab.fem.health`); the
state is left at t_n (unchanged positions and velocities).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import numpy as np

from rutlab.core.errors import InputError, require
from rutlab.core.threads import serial_below
from rutlab.fem import health as H
from rutlab.fem import kernels as K
from rutlab.fem.model import FemModel
from rutlab.fem.records import Assembly, BodyState, ElementOutputs, Loads, NodeUpdate, Viscosity
from rutlab.fem.rigid_bodies import rigid_body_update

STAGES = ("element_forces", "check", "pressure", "assemble", "rigid_bodies", "integrate", "energy")


@dataclass
class FemState:
    """Everything that changes during a run (SI units).

    x (N, 3) m node positions at ``time``; v (N, 3) m/s node velocities at time - dt_prev/2
    (half step; the initial velocity at t = 0); time s; dt_prev s (0 before the first step);
    step_count.
    body_position (B, 3) m reference point (centre of mass), body_rotation (B, 3, 3),
    body_velocity (B, 3) m/s, body_omega (B, 3) rad/s (half-step, spatial).
    Outputs of the last step, at t_n = energy_time:
      node_force (N, 3) N total force on each node (internal + pressure + external + damping);
      node_reaction (N, 3) N constraint force at prescribed components;
      body_force / body_moment (B, 3) N, N m: sum of the tied nodes' forces / moments about the
      body reference point (the load the tire puts on the rim); body_constraint_force /
      body_constraint_moment (B, 3): what the prescribed rim DOFs require;
      body_constraint_impulse / body_constraint_angular_impulse (B, 3), N s and N m s: their
      running sums F_c dtbar since t = 0 (interval averages of the rim reaction: difference / time);
      element_internal_energy, element_hourglass_energy (E,) J; time_step_limit s (the stable step at x_n, safety included);
      energy_* (J) and balance_error (-), see the module docstring.
    Work buffers (element_force (E, 8, 3) etc.) are part of the state so that a step allocates
    nothing large.
    """

    x: np.ndarray
    v: np.ndarray
    time: float
    dt_prev: float
    step_count: int
    body_position: np.ndarray
    body_rotation: np.ndarray
    body_velocity: np.ndarray
    body_omega: np.ndarray
    node_force: np.ndarray
    node_pressure_force: np.ndarray
    node_reaction: np.ndarray
    body_force: np.ndarray
    body_moment: np.ndarray
    body_constraint_force: np.ndarray
    body_constraint_moment: np.ndarray
    body_constraint_impulse: np.ndarray
    body_constraint_angular_impulse: np.ndarray
    element_force: np.ndarray
    element_internal_energy: np.ndarray
    element_hourglass_energy: np.ndarray
    element_viscous_power: np.ndarray
    element_time_step: np.ndarray
    element_jacobian: np.ndarray
    face_force: np.ndarray
    slot_x: np.ndarray
    slot_v: np.ndarray
    node_block_sums: np.ndarray
    body_energy: np.ndarray
    time_step_limit: float = np.inf
    energy_time: float = 0.0
    energy_kinetic: float = 0.0
    energy_internal: float = 0.0
    energy_hourglass: float = 0.0
    energy_damping: float = 0.0
    work_external_force: float = 0.0
    work_pressure: float = 0.0
    work_constraint: float = 0.0
    work_body_load: float = 0.0
    energy_initial: float = np.nan
    energy_scale: float = 0.0
    balance_error: float = 0.0
    _acc: np.ndarray = field(default_factory=lambda: np.zeros(5))
    stage_seconds: dict = field(default_factory=lambda: {s: 0.0 for s in STAGES})

    def upgrade(self) -> None:
        """A state saved by an older rutlab resumes: ``stable_time_step`` (the field shared its
        name with the function) becomes ``time_step_limit``; the rim's constraint impulses,
        missing there, start at zero."""
        if "stable_time_step" in self.__dict__:
            self.time_step_limit = self.__dict__.pop("stable_time_step")
        for name in ("body_constraint_impulse", "body_constraint_angular_impulse"):
            if name not in self.__dict__:                     # impulses count from the resume on
                setattr(self, name, np.zeros_like(self.body_constraint_force))

    @property
    def work_external(self) -> float:
        """Total external work W_ext (J) up to energy_time."""
        return self.work_external_force + self.work_pressure + self.work_constraint + self.work_body_load

    def energies(self) -> dict[str, float]:
        """Energy report at ``energy_time`` (J)."""
        return {"time": self.energy_time, "kinetic": self.energy_kinetic, "internal": self.energy_internal,
                "hourglass": self.energy_hourglass, "damping": self.energy_damping,
                "work_external": self.work_external, "work_external_force": self.work_external_force,
                "work_pressure": self.work_pressure, "work_constraint": self.work_constraint,
                "work_body_load": self.work_body_load, "balance_error": self.balance_error}


def init_state(model: FemModel, velocity: np.ndarray | None = None, *,
               body_velocity: np.ndarray | None = None, body_omega: np.ndarray | None = None,
               time: float = 0.0) -> FemState:
    """State at ``time`` (s, default 0; the tables are read from it on, e.g. to start beside a
    DEM state that has already run): nodes at the reference positions, initial velocity (N, 3)
    m/s (0 if None); rigid bodies at rest or with the given (B, 3) velocities; tied nodes get the
    rigid velocity."""
    require(isinstance(time, (int, float)) and math.isfinite(time), "fem state time", time, "a finite number, s")
    nn, ne, nf, nb = model.node_count, model.element_count, model.face_count, model.body_count
    v = np.zeros((nn, 3)) if velocity is None else np.array(velocity, dtype=np.float64).reshape(nn, 3)
    bv = np.zeros((nb, 3)) if body_velocity is None else np.array(body_velocity, dtype=np.float64).reshape(nb, 3)
    bw = np.zeros((nb, 3)) if body_omega is None else np.array(body_omega, dtype=np.float64).reshape(nb, 3)
    x = np.array(model.node_reference, dtype=np.float64)
    for b in range(nb):
        lo, hi = model.body_node_ptr[b], model.body_node_ptr[b + 1]
        nodes = model.body_node[lo:hi]
        v[nodes] = bv[b] + np.cross(bw[b], x[nodes] - model.body_center[b])
    nslot = model.body_node.shape[0]
    nblock = (nn + K.NODE_BLOCK - 1) // K.NODE_BLOCK
    return FemState(
        x=x, v=v, time=float(time), energy_time=float(time), dt_prev=0.0, step_count=0,
        body_position=np.array(model.body_center, dtype=np.float64).reshape(nb, 3),
        body_rotation=np.broadcast_to(np.eye(3), (nb, 3, 3)).copy(), body_velocity=bv, body_omega=bw,
        node_force=np.zeros((nn, 3)), node_pressure_force=np.zeros((nn, 3)), node_reaction=np.zeros((nn, 3)),
        body_force=np.zeros((nb, 3)), body_moment=np.zeros((nb, 3)), body_constraint_force=np.zeros((nb, 3)),
        body_constraint_moment=np.zeros((nb, 3)), body_constraint_impulse=np.zeros((nb, 3)),
        body_constraint_angular_impulse=np.zeros((nb, 3)), element_force=np.zeros((ne, 8, 3)),
        element_internal_energy=np.zeros(ne), element_hourglass_energy=np.zeros(ne),
        element_viscous_power=np.zeros(ne), element_time_step=np.zeros(ne), element_jacobian=np.ones(ne),
        face_force=np.zeros((nf, 4, 3)), slot_x=np.zeros((nslot, 3)), slot_v=np.zeros((nslot, 3)),
        node_block_sums=np.zeros((nblock, K.NODE_ENERGY_TERMS)), body_energy=np.zeros((nb, 5)),
    )


# stages -----------------------------------------------------------------------------------
def stage_element_forces(model: FemModel, state: FemState) -> None:
    """Element internal, hourglass and bulk-viscosity forces at x_n, v_{n-1/2}."""
    o = model.options
    K.element_forces(state.x, state.v, model.geom(), model.mat(),
                     Viscosity(o.bulk_viscosity_quadratic, o.bulk_viscosity_linear),
                     ElementOutputs(state.element_force, state.element_internal_energy, state.element_hourglass_energy,
                                    state.element_viscous_power, state.element_time_step, state.element_jacobian))


def stage_check(model: FemModel, state: FemState, dt: float, external: np.ndarray = None,
                has_external: bool = False) -> tuple[float, float, float]:
    """Reduce element outputs; raise NumericalError for a non-finite node position / velocity,
    an inverted element or an unstable dt (``rutlab.fem.health``; ``external`` only serves the
    diagnosis).  Returns (internal energy, hourglass energy, viscous power)."""
    node, what = H.first_non_finite_node(state.x, state.v)
    if node >= 0:
        raise H.non_finite_node(model, state, node, what, dt, external, has_external)
    u, h, pw, dmin, idt, jmin, ij = K.reduce_elements(
        state.element_internal_energy, state.element_hourglass_energy, state.element_viscous_power,
        state.element_time_step, state.element_jacobian, model.element_rigid)
    if not jmin > 0.0:
        raise H.inverted_element(model, state, ij, jmin, dt)
    state.time_step_limit = model.options.time_step_safety * dmin
    if model.options.check_time_step and dt > dmin * (1.0 + 1e-12):
        raise H.unstable_time_step(model, state, idt, dt, dmin)
    return u, h, pw


def stage_pressure(model: FemModel, state: FemState) -> None:
    if model.face_count:
        K.pressure_forces(state.x, model.face_nodes, model.face_table, model.face_scale, state.time,
                          model.tables(), state.face_force)


_EMPTY = np.zeros((1, 3))


def stage_assemble(model: FemModel, state: FemState, external: np.ndarray, has_external: bool) -> None:
    K.assemble_forces(Assembly(state.element_force.reshape(-1, 3), model.node_elem_ptr, model.node_elem_entry,
                               state.face_force.reshape(-1, 3), model.node_face_ptr, model.node_face_entry,
                               model.node_mass, state.v, state.node_force, state.node_pressure_force),
                      Loads(external, has_external, model.options.mass_damping))


def stage_rigid_bodies(model: FemModel, state: FemState, dt: float) -> None:
    if model.body_count:
        rigid_body_update(model.body(), BodyState(state.body_position, state.body_rotation, state.body_velocity,
                                                    state.body_omega, state.body_force, state.body_moment,
                                                    state.body_constraint_force, state.body_constraint_moment,
                                                    state.body_constraint_impulse,
                                                    state.body_constraint_angular_impulse,
                                                    state.slot_x, state.slot_v, state.body_energy),
                            state.node_force, state.x, model.tables(), state.time, dt, state.dt_prev)


def stage_integrate(model: FemModel, state: FemState, dt: float, external: np.ndarray, has_external: bool) -> None:
    K.integrate_nodes(NodeUpdate(state.x, state.v, model.node_mass, state.node_force, state.node_pressure_force,
                                 model.node_dof_table, model.node_slot, state.slot_x, state.slot_v,
                                 state.node_reaction, state.node_block_sums),
                      Loads(external, has_external, model.options.mass_damping), model.tables(), state.time, dt,
                      state.dt_prev)


def stage_energy(model: FemModel, state: FemState, dt: float, u: float, h: float, pw: float) -> None:
    """Energies at t_n; accumulators advanced by the forward half interval."""
    s = state.node_block_sums.sum(axis=0)  # fixed block partition: deterministic
    be = state.body_energy.sum(axis=0) if model.body_count else np.zeros(5)
    acc = state._acc  # ext, pressure, constraint, body load, damping
    back = np.array([s[1], s[3], s[7] + be[1], be[3], -s[5] + 0.5 * state.dt_prev * pw])
    fwd = np.array([s[2], s[4], s[8] + be[2], be[4], -s[6] + 0.5 * dt * pw])
    now = acc + back
    state._acc = now + fwd
    state.energy_time = state.time
    state.energy_kinetic = float(s[0] + be[0])
    state.energy_internal = float(u)
    state.energy_hourglass = float(h)
    state.work_external_force, state.work_pressure, state.work_constraint, state.work_body_load = (float(w) for w in now[:4])
    state.energy_damping = float(now[4])
    stored = state.energy_kinetic + state.energy_internal + state.energy_hourglass
    if state.step_count == 0:
        state.energy_initial = stored
    state.energy_scale = max(state.energy_scale, stored, abs(state.work_external), state.energy_damping)
    bal = stored + state.energy_damping - state.work_external - state.energy_initial
    state.balance_error = abs(bal) / state.energy_scale if state.energy_scale > 0.0 else 0.0


def _external(model: FemModel, external_force) -> tuple[np.ndarray, bool]:
    if external_force is None:
        return _EMPTY, False
    f = np.ascontiguousarray(external_force, dtype=np.float64)
    if f.shape != (model.node_count, 3):
        raise InputError("external_force", f.shape, f"shape ({model.node_count}, 3)")
    return f, True


def step(model: FemModel, state: FemState, dt: float, external_force: np.ndarray | None = None) -> FemState:
    """Advance ``state`` in place from t_n to t_n + dt; returns it.

    external_force : optional (N, 3) N nodal forces at t_n (contact, ground, ...), added to the
    internal and pressure forces before the update; their work is counted in
    ``state.work_external_force``.  Raises NumericalError for an inverted element or dt above
    the Courant limit (see module docstring); the state then stays at t_n.
    """
    if not (np.isfinite(dt) and dt > 0.0):
        raise InputError("dt", dt, "> 0 s")
    ext, has_ext = _external(model, external_force)
    with _threads(model):
        return _step(model, state, dt, ext, has_ext)


def _threads(model: FemModel):
    """Run the kernels on one thread for models below ``options.parallel_min_elements``."""
    return serial_below(model.element_count, model.options.parallel_min_elements)


def _step(model, state, dt, ext, has_ext):
    ts = state.stage_seconds
    t0 = _time.perf_counter()
    stage_element_forces(model, state)
    t1 = _time.perf_counter()
    u, h, pw = stage_check(model, state, dt, ext, has_ext)
    t2 = _time.perf_counter()
    stage_pressure(model, state)
    t3 = _time.perf_counter()
    stage_assemble(model, state, ext, has_ext)
    t4 = _time.perf_counter()
    stage_rigid_bodies(model, state, dt)
    t5 = _time.perf_counter()
    stage_integrate(model, state, dt, ext, has_ext)
    t6 = _time.perf_counter()
    stage_energy(model, state, dt, u, h, pw)
    t7 = _time.perf_counter()
    ts["element_forces"] += t1 - t0
    ts["check"] += t2 - t1
    ts["pressure"] += t3 - t2
    ts["assemble"] += t4 - t3
    ts["rigid_bodies"] += t5 - t4
    ts["integrate"] += t6 - t5
    ts["energy"] += t7 - t6
    state.time += dt
    state.dt_prev = dt
    state.step_count += 1
    return state


def stable_time_step(model: FemModel, state: FemState) -> float:
    """Stable time step (s) at the current configuration: safety * min_e L_e/(Q + sqrt(Q^2 + c^2))."""
    with _threads(model):
        stage_element_forces(model, state)
    _, _, _, dmin, _, jmin, ij = K.reduce_elements(
        state.element_internal_energy, state.element_hourglass_energy, state.element_viscous_power,
        state.element_time_step, state.element_jacobian, model.element_rigid)
    if not jmin > 0.0:
        raise H.inverted_element(model, state, ij, jmin, 0.0)
    state.time_step_limit = model.options.time_step_safety * dmin
    return state.time_step_limit


def run(model: FemModel, state: FemState, t_end: float, dt: float | None = None, external_force=None,
        callback=None) -> FemState:
    """Step until ``state.time >= t_end`` (last step shortened to land on t_end).

    dt : fixed step (s), or None for the automatic step (state.time_step_limit, recomputed
    every step at the current configuration).  external_force : None, an (N, 3) array, or a
    callable ``f(model, state) -> (N, 3)`` evaluated before every step.  callback(model, state)
    is called after every step.
    """
    if dt is None:
        stable_time_step(model, state)
    while state.time < t_end * (1.0 - 1e-14):
        h = dt if dt is not None else state.time_step_limit
        h = min(h, t_end - state.time)
        ext = external_force(model, state) if callable(external_force) else external_force
        step(model, state, h, ext)
        if callback is not None:
            callback(model, state)
    return state


def element_stress(model: FemModel, state: FemState) -> tuple[np.ndarray, np.ndarray]:
    """Cauchy stress (E, 3, 3) Pa and deformation gradient (E, 3, 3) of every element at state.x
    (elastic part; bulk viscosity not included)."""
    sig = np.empty((model.element_count, 3, 3))
    F = np.empty((model.element_count, 3, 3))
    with _threads(model):
        K.element_stress(state.x, model.geom(), model.mat(), sig, F)
    return sig, F


def surface_nodes(model: FemModel, surface: str) -> np.ndarray:
    """Sorted unique node indices of a mesh surface (e.g. 'outer' for the contact segments)."""
    if surface not in model.mesh.surfaces:
        raise InputError("surface", surface, f"one of {sorted(model.mesh.surfaces)}")
    return np.unique(model.mesh.surfaces[surface])
