"""Mass properties of a rigid clump of overlapping spheres, from the union volume.

The naive sum over member spheres (sum of masses, parallel-axis theorem on each member) counts
every overlap twice: +18.5 % volume for two unit spheres at d = R (``reference/verification.md``
§3.1, Yade's old ``Clump::updateProperties``).  Here the *union* volume is integrated instead.

Per unit density (rho = 1), for the union U of the spheres:

    V      = int_U dV                                   [m^3]
    c      = (1/V) int_U x dV                           [m]      centre of mass
    I_c    = int_U (|x - c|^2 1 - (x - c)(x - c)^T) dV  [m^5]    inertia tensor about c

so a clump of density rho has mass m = rho V and inertia rho I_c.  ``I_c = R diag(I_1, I_2, I_3)
R^T`` with I_1 <= I_2 <= I_3 (ascending) and R a proper rotation (det R = +1) whose columns are
the principal axes in the input frame; a point x_p given in the principal frame sits at
``x = c + R x_p`` in the input frame.  ``R`` is also returned as the unit quaternion
q = (w, x, y, z), scalar first, w >= 0.

Integration scheme (:func:`union_mass_properties`)
--------------------------------------------------
A voxel grid of spacing h = min(radius) / resolution covers the bounding box of the spheres,
centred on the box centre (so a shape symmetric about the box centre gives a grid with the same
symmetry, and its products of inertia cancel to round-off).  The midpoint rule is applied in x and
y: every column (i, j) of cells is represented by its centre line, and along that line the union
of the member spheres is a union of intervals ``[z_c - sqrt(r^2 - rho^2), z_c + sqrt(r^2 - rho^2)]``.
Each column counts the cells whose *midpoints* lie inside that union (the 3-D midpoint rule,
evaluated exactly per column by merging the integer index ranges, with the sums over cell
centres in closed form).  The result is identical to testing every voxel midpoint against every
sphere, at O(n_x n_y k log k) cost instead of O(n_x n_y n_z k), and without any n_x n_y n_z array,
so memory stays O(n_x) however fine the grid.  The Numba kernel runs one x-slice per ``prange``
iteration into its own row of partial sums that are added afterwards in a fixed order, so the
result does not depend on the thread count (DESIGN principle 5).

Accuracy.  The midpoint rule on the indicator function of a smooth body has an O(h) worst-case
error bound (cells cut by the surface); in practice the errors from different boundary cells
largely cancel.  Observed errors against the exact dimer values of ``verification.md`` §3.1
(two unit spheres, d = R), grid centred on the box centre, relative error of V / I_zz / I_xx:

    resolution  25: +0.41 % / +0.73 % / +0.63 %
    resolution  50: +0.071 % / +0.127 % / +0.103 %
    resolution 100: +0.002 % / +0.003 % / +0.003 %

and over d/R = 0.5, 1.0, 1.5, 2.0 the worst error is 0.13 % at resolution 50 and 0.008 % at
resolution 100, well inside the 0.5 % acceptance of §3.1 (see ``tests/dem/test_mass_properties.py``).  The default resolution
100 keeps volume errors <= 0.012 % and principal-moment errors <= 0.024 % over all the gravel
templates of ``rutlab.dem.templates`` (worst case: long rods aligned with a grid axis).

A single sphere takes the exact analytic shortcut V = 4/3 pi r^3, I = 2/5 V r^2, R = 1.

Reference solution (``rutlab.dem.mass_closed_forms``: ``coaxial_union_exact``, ``dimer_exact``)
-------------------------------------------------------------------------------------------------
For spheres whose centres lie on one axis (z) the cross-section of the union at height z is a
disc of radius rho(z) = max_i sqrt(r_i^2 - (z - z_i)^2) (concentric discs), so

    V = int pi rho^2 dz,   I_zz = int (pi/2) rho^4 dz,   I_xx(0) = int (pi/4 rho^4 + pi rho^2 z^2) dz

(1-D disc quadrature, verification.md §3.1).  Between the breakpoints (sphere ends and the
heights where two profiles cross) rho^2 is one quadratic in z, so 3-point Gauss-Legendre on each
piece is exact up to round-off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from rutlab.core.errors import InputError
from rutlab.dem.quaternion import quaternion_from_rotation

__all__ = [
    "DEFAULT_RESOLUTION",
    "MassProperties",
    "naive_mass_properties",
    "union_mass_properties",
]

DEFAULT_RESOLUTION = 100
"""Default voxel resolution: cells per smallest member radius (h = min radius / 100)."""

# Products of inertia below this fraction of trace(I) are round-off of a symmetric grid and are
# set to zero, so a shape with mirror symmetry keeps its construction axes as principal axes.
_OFFDIAG_ROUNDOFF = 1e-12


@dataclass(frozen=True, eq=False)
class MassProperties:
    """Union-volume mass properties of a sphere set, per unit density.

    Attributes
    ----------
    volume : float
        Union volume V [m^3]; mass = rho V.
    centre_of_mass : ndarray (3,)
        Centre of mass c in the input frame [m].
    inertia : ndarray (3, 3)
        Inertia tensor about c in the input frame, per unit density [m^5].
    principal_moments : ndarray (3,)
        Eigenvalues of ``inertia``, ascending [m^5].
    rotation : ndarray (3, 3)
        Proper rotation R (det +1); column k is principal axis k in the input frame, so
        ``inertia = R diag(principal_moments) R^T`` and ``x_input = c + R x_principal``.
    quaternion : ndarray (4,)
        ``rotation`` as a unit quaternion (w, x, y, z), scalar first, w >= 0.
    cell_size : float
        Voxel spacing h used [m]; 0.0 for the exact single-sphere shortcut.
    """

    volume: float
    centre_of_mass: np.ndarray
    inertia: np.ndarray
    principal_moments: np.ndarray
    rotation: np.ndarray
    quaternion: np.ndarray
    cell_size: float


# ----------------------------------------------------------------------------------------------
# input checks
# ----------------------------------------------------------------------------------------------


def check_spheres(centres, radii) -> tuple[np.ndarray, np.ndarray]:
    """Return (centres (k,3), radii (k,)) as float64, or raise InputError naming the field."""
    c = np.asarray(centres, dtype=np.float64)
    r = np.asarray(radii, dtype=np.float64)
    if c.ndim == 1 and c.shape == (3,):
        c = c.reshape(1, 3)
    if r.ndim == 0:
        r = r.reshape(1)
    if c.ndim != 2 or c.shape[1] != 3 or c.shape[0] == 0:
        raise InputError("sphere_centres", c.shape, "an array of shape (k, 3) with k >= 1 [m]")
    if r.ndim != 1 or r.shape[0] != c.shape[0]:
        raise InputError("sphere_radius", r.shape, f"an array of shape ({c.shape[0]},), one radius per centre [m]")
    if not np.all(np.isfinite(c)):
        raise InputError("sphere_centres", c.tolist(), "finite coordinates [m]")
    if not np.all(np.isfinite(r)) or not np.all(r > 0.0):
        raise InputError("sphere_radius", r.tolist(), "finite radii > 0 [m]")
    return np.ascontiguousarray(c), np.ascontiguousarray(r)


def _principal_frame(inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ascending principal moments, proper rotation R (columns = axes) and quaternion.

    Products of inertia below 1e-12 trace(I) are zeroed first (grid round-off).  Each axis is
    signed so its largest component is positive; the third is flipped if needed for det R = +1.
    """
    tensor = np.array(inertia, dtype=np.float64)
    tensor = 0.5 * (tensor + tensor.T)
    scale = np.trace(tensor)
    off = ~np.eye(3, dtype=bool)
    tensor[off & (np.abs(tensor) < _OFFDIAG_ROUNDOFF * scale)] = 0.0
    moments, axes = np.linalg.eigh(tensor)
    for k in range(3):
        col = axes[:, k]
        if col[np.argmax(np.abs(col))] < 0.0:
            axes[:, k] = -col
    if np.linalg.det(axes) < 0.0:
        axes[:, 2] = -axes[:, 2]
    return moments, axes, quaternion_from_rotation(axes)


# ----------------------------------------------------------------------------------------------
# voxel kernel
# ----------------------------------------------------------------------------------------------


@njit(cache=True)
def _sum_k(a, b):
    """Sum of the integers a..b (inclusive), as float."""
    return 0.5 * (a + b) * (b - a + 1.0)


@njit(cache=True)
def _sum_k2(a, b):
    """Sum of k^2 for integers k = a..b (inclusive), a <= b, as float."""
    hi = b * (b + 1.0) * (2.0 * b + 1.0) / 6.0
    lo = (a - 1.0) * a * (2.0 * a - 1.0) / 6.0
    return hi - lo


@njit(cache=True, parallel=True)
def _union_moments_kernel(centres, radii, cell, counts, partial):
    """Raw voxel moments of a sphere union, one row of ``partial`` per x-slice.

    Grid: cell centres at ``x_i = (i - (n_x - 1)/2) h`` (likewise y, z) relative to the box
    centre; ``centres`` (k, 3) are already relative to that centre [m], ``radii`` (k,) [m],
    ``cell`` = h [m], ``counts`` = (n_x, n_y, n_z).

    Output ``partial`` (n_x, 10): per slice, over cells whose midpoint lies in the union, the
    sums of 1, x, y, z, xx, yy, zz, xy, xz, yz (not yet multiplied by h^3).
    """
    nx, ny, nz = counts[0], counts[1], counts[2]
    k = radii.shape[0]
    half_x = 0.5 * (nx - 1)
    half_y = 0.5 * (ny - 1)
    half_z = 0.5 * (nz - 1)
    for i in prange(nx):
        lo = np.empty(k, dtype=np.int64)
        hi = np.empty(k, dtype=np.int64)
        x = (i - half_x) * cell
        s0 = 0.0
        sx = 0.0
        sy = 0.0
        sz = 0.0
        sxx = 0.0
        syy = 0.0
        szz = 0.0
        sxy = 0.0
        sxz = 0.0
        syz = 0.0
        for j in range(ny):
            y = (j - half_y) * cell
            # index ranges of the cell midpoints inside each sphere along this column
            m = 0
            for s in range(k):
                dx = x - centres[s, 0]
                dy = y - centres[s, 1]
                d2 = radii[s] * radii[s] - dx * dx - dy * dy
                if d2 < 0.0:
                    continue
                w = math.sqrt(d2)
                a = math.ceil((centres[s, 2] - w) / cell + half_z)
                b = math.floor((centres[s, 2] + w) / cell + half_z)
                if a < 0:
                    a = 0
                if b > nz - 1:
                    b = nz - 1
                if a > b:
                    continue
                # insertion sort by lower end
                p = m
                while p > 0 and lo[p - 1] > a:
                    lo[p] = lo[p - 1]
                    hi[p] = hi[p - 1]
                    p -= 1
                lo[p] = a
                hi[p] = b
                m += 1
            if m == 0:
                continue
            # merge overlapping / adjacent integer ranges and add their closed-form sums
            c0 = 0.0
            c1 = 0.0
            c2 = 0.0
            ra = lo[0]
            rb = hi[0]
            for p in range(1, m + 1):
                if p < m and lo[p] <= rb + 1:
                    if hi[p] > rb:
                        rb = hi[p]
                    continue
                n = rb - ra + 1.0
                # k' = k - half_z ; z = k' h
                sk = _sum_k(ra, rb) - n * half_z
                sk2 = _sum_k2(ra, rb) - 2.0 * half_z * _sum_k(ra, rb) + n * half_z * half_z
                c0 += n
                c1 += sk * cell
                c2 += sk2 * cell * cell
                if p < m:
                    ra = lo[p]
                    rb = hi[p]
            s0 += c0
            sx += x * c0
            sy += y * c0
            sz += c1
            sxx += x * x * c0
            syy += y * y * c0
            szz += c2
            sxy += x * y * c0
            sxz += x * c1
            syz += y * c1
        partial[i, 0] = s0
        partial[i, 1] = sx
        partial[i, 2] = sy
        partial[i, 3] = sz
        partial[i, 4] = sxx
        partial[i, 5] = syy
        partial[i, 6] = szz
        partial[i, 7] = sxy
        partial[i, 8] = sxz
        partial[i, 9] = syz


def _inertia_from_second_moments(s: np.ndarray) -> np.ndarray:
    """I = tr(S) 1 - S for the second-moment matrix S = int x x^T dV about a point."""
    return np.trace(s) * np.eye(3) - s


def union_mass_properties(centres, radii, resolution: int = DEFAULT_RESOLUTION) -> MassProperties:
    """Volume, centre of mass and inertia of the union of spheres, per unit density.

    Parameters
    ----------
    centres : array_like (k, 3)
        Sphere centres [m], any frame.
    radii : array_like (k,)
        Sphere radii [m], > 0.
    resolution : int
        Voxel cells per smallest radius, h = min(radii) / resolution; 4 <= resolution <= 1000.
        Error: see the module docstring (resolution 50: <= 0.13 % on the dimer table of
        verification.md §3.1; default 100: <= 0.01 % there, <= 0.025 % on the gravel templates).

    Returns
    -------
    MassProperties
        In the input frame; multiply volume and inertia by the density for mass and inertia.
        A single sphere is exact (V = 4/3 pi r^3, I = 2/5 V r^2, identity rotation).
    """
    c, r = check_spheres(centres, radii)
    if isinstance(resolution, bool) or not isinstance(resolution, (int, np.integer)) or not 4 <= resolution <= 1000:
        raise InputError("resolution", resolution, "an integer 4 <= resolution <= 1000 (cells per smallest radius)")
    if c.shape[0] == 1:
        vol = 4.0 / 3.0 * math.pi * r[0] ** 3
        moment = 0.4 * vol * r[0] ** 2
        return MassProperties(
            volume=vol,
            centre_of_mass=c[0].copy(),
            inertia=moment * np.eye(3),
            principal_moments=np.full(3, moment),
            rotation=np.eye(3),
            quaternion=np.array([1.0, 0.0, 0.0, 0.0]),
            cell_size=0.0,
        )
    h = float(r.min()) / int(resolution)
    box_lo = (c - r[:, None]).min(axis=0)
    box_hi = (c + r[:, None]).max(axis=0)
    box_mid = 0.5 * (box_lo + box_hi)
    counts = np.ceil((box_hi - box_lo) / h - 1e-9).astype(np.int64)
    counts = np.maximum(counts, 1)
    if float(counts[0]) * float(counts[1]) > 1.0e8:
        raise InputError(
            "resolution", resolution,
            f"a grid of at most 1e8 columns (n_x n_y); this sphere set spans {(box_hi - box_lo).tolist()} m "
            f"with smallest radius {r.min()} m",
        )
    partial = np.zeros((int(counts[0]), 10))
    _union_moments_kernel(np.ascontiguousarray(c - box_mid), r, h, counts, partial)
    sums = partial.sum(axis=0) * h**3
    vol = sums[0]
    if not vol > 0.0:
        raise InputError("resolution", resolution, "a grid fine enough to resolve the spheres")
    first = sums[1:4] / vol
    second = np.array(
        [
            [sums[4], sums[7], sums[8]],
            [sums[7], sums[5], sums[9]],
            [sums[8], sums[9], sums[6]],
        ]
    )
    second_com = second - vol * np.outer(first, first)
    inertia = _inertia_from_second_moments(second_com)
    moments, axes, quat = _principal_frame(inertia)
    return MassProperties(
        volume=float(vol),
        centre_of_mass=box_mid + first,
        inertia=inertia,
        principal_moments=moments,
        rotation=axes,
        quaternion=quat,
        cell_size=h,
    )


def naive_mass_properties(centres, radii) -> MassProperties:
    """The naive sum over member spheres (overlaps counted twice), for comparison only.

    V = sum 4/3 pi r_i^3; c = sum V_i x_i / V; I = sum [2/5 V_i r_i^2 1 + V_i (|d_i|^2 1 - d_i d_i^T)]
    with d_i = x_i - c.  Wrong for overlapping spheres (verification.md §3.1); never use it for a
    clump's mass.
    """
    c, r = check_spheres(centres, radii)
    vi = 4.0 / 3.0 * math.pi * r**3
    vol = vi.sum()
    com = (vi[:, None] * c).sum(axis=0) / vol
    d = c - com
    inertia = np.eye(3) * (0.4 * vi * r**2).sum()
    inertia += _inertia_from_second_moments((vi[:, None, None] * d[:, :, None] * d[:, None, :]).sum(axis=0))
    moments, axes, quat = _principal_frame(inertia)
    return MassProperties(float(vol), com, inertia, moments, axes, quat, 0.0)
