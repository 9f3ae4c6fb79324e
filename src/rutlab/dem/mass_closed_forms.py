"""Exact mass properties of sphere unions that have a closed form or a 1-D exact quadrature:
the references of :func:`rutlab.dem.mass_properties.union_mass_properties` (``reference/
verification.md`` §3.1)."""

from __future__ import annotations

import math

import numpy as np

from rutlab.dem.mass_properties import check_spheres

_GL3_X = np.array([-math.sqrt(0.6), 0.0, math.sqrt(0.6)])
_GL3_W = np.array([5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0])


def coaxial_union_exact(axial_positions, radii) -> tuple[float, float, float, float]:
    """Exact union volume and inertia of spheres centred on the z axis (1-D disc quadrature).

    Parameters
    ----------
    axial_positions : array_like (k,)
        Centre heights z_i on the axis [m].
    radii : array_like (k,)
        Radii r_i > 0 [m].

    Returns
    -------
    (V, z_c, I_axial, I_transverse)
        Volume [m^3], centre-of-mass height [m], inertia about the axis and about a transverse
        axis through the centre of mass, per unit density [m^5]:
        V = int pi rho^2 dz, I_axial = int pi/2 rho^4 dz,
        I_transverse = int (pi/4 rho^4 + pi rho^2 z^2) dz - V z_c^2,
        rho(z)^2 = max_i (r_i^2 - (z - z_i)^2)^+.  Exact to round-off: rho^2 is one quadratic
        between breakpoints and 3-point Gauss-Legendre integrates degree <= 5 exactly.
    """
    z = np.asarray(axial_positions, dtype=np.float64).reshape(-1)
    r = np.asarray(radii, dtype=np.float64).reshape(-1)
    check_spheres(np.column_stack([np.zeros_like(z), np.zeros_like(z), z]), r)
    breaks = list(z - r) + list(z + r)
    k = z.size
    for a in range(k):
        for b in range(a + 1, k):
            if z[a] != z[b]:
                # r_a^2 - (t - z_a)^2 = r_b^2 - (t - z_b)^2  (linear in t)
                t = (r[a] ** 2 - r[b] ** 2 + z[b] ** 2 - z[a] ** 2) / (2.0 * (z[b] - z[a]))
                breaks.append(t)
    breaks = np.unique(np.array(breaks))
    breaks = breaks[(breaks >= (z - r).min()) & (breaks <= (z + r).max())]
    v = m1 = i_ax = i_tr0 = 0.0
    for t0, t1 in zip(breaks[:-1], breaks[1:]):
        if t1 <= t0:
            continue
        mid = 0.5 * (t0 + t1)
        rho2_mid = r**2 - (mid - z) ** 2
        s = int(np.argmax(rho2_mid))
        if rho2_mid[s] <= 0.0:
            continue  # gap between disjoint spheres
        t = mid + 0.5 * (t1 - t0) * _GL3_X
        w = 0.5 * (t1 - t0) * _GL3_W
        rho2 = r[s] ** 2 - (t - z[s]) ** 2
        v += np.sum(w * math.pi * rho2)
        m1 += np.sum(w * math.pi * rho2 * t)
        i_ax += np.sum(w * 0.5 * math.pi * rho2**2)
        i_tr0 += np.sum(w * (0.25 * math.pi * rho2**2 + math.pi * rho2 * t**2))
    zc = m1 / v
    return float(v), float(zc), float(i_ax), float(i_tr0 - v * zc**2)


def dimer_exact(distance: float, radius: float = 1.0) -> tuple[float, float, float]:
    """Exact union volume, axial and transverse inertia of two equal spheres (per unit density).

    Centres at z = +-distance/2; returns (V [m^3], I_zz [m^5], I_xx [m^5]) about the centre of
    mass.  For radius 1: d = 1 gives V = 9 pi / 4 = 7.068583, I_zz = 3.004148, I_xx = 5.213080
    (verification.md §3.1).
    """
    v, _, i_ax, i_tr = coaxial_union_exact([-0.5 * distance, 0.5 * distance], [radius, radius])
    return v, i_ax, i_tr
