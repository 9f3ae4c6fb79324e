"""Servo-controlled walls of the calibration rigs (the triaxial cell, the shear-box platen): the
PFC wall servo (``reference/verification.md`` 6.3) with integral action.

Every ``SERVO_INTERVAL`` steps a wall is given the velocity that moves it, over the interval
(away from the specimen when the measured stress is too high), by

    dx_k = p_k + c_k,   p_k = alpha (sigma_k - sigma_target) A / K_k,   c_k = c_{k-1} + beta p_k,

A the wall area, K the sum of the normal contact stiffnesses of the particles on it (Hertz
S_n = 2 E* sqrt(r delta), or the linear law's k_n, ``rutlab.contact.laws.PAIR_LAWS``), alpha
the gain.  p is the PFC servo's proportional move.  Alone it holds a specimen that dilates or
contracts at a steady rate only with a standing error, the one whose move keeps up with the
specimen (measured: sigma_3 4 % above target on average during a triaxial shear, 5-6 % in
its second half); the carried move c (the integral term of a PI controller in velocity form,
beta = 1 / ``INTEGRAL_INTERVALS``) learns that rate, so the mean error goes to zero.  With
e_k the error in stress and a specimen drift D per interval, e_{k+1} = (1 - alpha) e_k - w_k + D,
w_k = w_{k-1} + alpha beta e_k: the closed loop's poles are the roots of
z^2 - (2 - alpha - alpha beta) z + (1 - alpha) = 0, real and inside the unit circle for the
default alpha = 0.5, beta = 0.1 (0.89 and 0.56: no overshoot).  The move is capped so that one
interval changes the wall force by at most ``FORCE_STEP`` of the target force (otherwise a stiff
specimen makes the servo bang between its limits) and moves the wall by at most ``APPROACH`` of
the mean particle diameter per step (the approach speed while the wall has few contacts); while
capped, c does not grow (conditional integration, no wind-up), and with no contact it is
dropped.
"""

from __future__ import annotations

import numpy as np

FORCE_STEP = 0.05
"""Largest change of a servo wall's force per step, as a fraction of its target force."""

APPROACH = 1e-3
"""Largest servo wall displacement per step, as a fraction of the mean particle diameter."""

SERVO_INTERVAL = 20
"""Steps between servo updates; the wall velocity is held in between, so the viscous part of the
contact forces stays steady and the servo reads the elastic response (updating every step,
the damping force of the changing wall velocity made it oscillate)."""


INTEGRAL_INTERVALS = 10.0
"""Servo intervals over which the carried move learns the specimen's drift (1 / beta)."""


class ContactStiffness:
    """Normal contact stiffness of the particles of every material against one wall's material."""

    def __init__(self, model, wall: int):
        w = model.wall_material[wall]
        coeff = model.pairs.coefficients(against=w)
        self.model = model
        self.e_star = coeff.e_star
        self.linear_stiffness = np.array([coeff.normal_stiffness[m] if model.pairs.law_of(m, w).uses_stiffness
                                          else 0.0 for m in range(len(model.materials))])

    def total(self, spheres: np.ndarray, gap: np.ndarray) -> float:
        """Sum of the normal stiffnesses (N/m) of ``spheres`` at centre gaps ``gap`` from the wall."""
        r = self.model.sphere_radius[spheres]
        delta = np.clip(r - gap, 0.0, None)
        mat = self.model.sphere_material[spheres]
        k = self.linear_stiffness[mat]
        hertz = 2.0 * self.e_star[mat] * np.sqrt(r * delta)
        return float(np.where(k > 0.0, np.where(delta > 0.0, k, 0.0), hertz).sum())


def wall_contacts(model, state, wall: int) -> tuple[np.ndarray, np.ndarray]:
    """(spheres, forces on them) of the touching contacts of ``wall``."""
    rows = np.repeat(np.arange(model.sphere_count), np.diff(state.wall_start))
    sel = (state.wall_col == wall) & np.any(state.wall_force != 0.0, axis=1)
    return rows[sel], state.wall_force[sel]


class WallServo:
    """One servo wall's controller (module docstring); keeps the carried move between calls."""

    def __init__(self, gain: float, integral_intervals: float = INTEGRAL_INTERVALS):
        self.gain = gain
        self.beta = 1.0 / integral_intervals
        self.carried = 0.0

    def displacement(self, sigma: float, target: float, area: float, k: float, cap: float) -> float:
        """Wall displacement over one servo interval (m, positive away from the specimen);
        ``cap`` the approach limit of the interval (m)."""
        if k <= 0.0:
            self.carried = 0.0
            return -cap                                  # no contact yet: close in
        p = self.gain * (sigma - target) * area / k
        cap = min(cap, FORCE_STEP * target * area / k)
        carried = self.carried + self.beta * p
        dx = p + carried
        if abs(dx) < cap:
            self.carried = carried
        return min(max(dx, -cap), cap)
