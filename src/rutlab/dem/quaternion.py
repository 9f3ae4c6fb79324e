"""Unit-quaternion helpers (scalar first: q = (w, x, y, z)): Numba scalar functions, and the
NumPy conversions between quaternions and rotation matrices.

A quaternion q maps body-frame vectors to the world frame: v_world = R(q) v_body.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rutlab.core.errors import InputError


@njit(cache=True, inline="always")
def rotate(w, x, y, z, vx, vy, vz):
    """R(q) v for a unit quaternion (w, x, y, z)."""
    # t = 2 (q_vec x v);  v' = v + w t + q_vec x t
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (vx + w * tx + (y * tz - z * ty),
            vy + w * ty + (z * tx - x * tz),
            vz + w * tz + (x * ty - y * tx))


@njit(cache=True, inline="always")
def rotate_inverse(w, x, y, z, vx, vy, vz):
    """R(q)^T v."""
    return rotate(w, -x, -y, -z, vx, vy, vz)


@njit(cache=True, inline="always")
def multiply(aw, ax, ay, az, bw, bx, by, bz):
    """Hamilton product a b."""
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


@njit(cache=True, inline="always")
def normalise(w, x, y, z):
    s = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
    return w * s, x * s, y * s, z * s


@njit(cache=True, inline="always")
def renormalise(w, x, y, z):
    """q / |q| for a quaternion of unit norm up to round-off (a product of unit quaternions):
    with e = |q|^2 - 1, 1/|q| = 1 - e/2 + 3 e^2/8 - ..., so for |e| < 1e-8 the factor 1 - e/2
    is exact to round-off (error below 4e-17) without a square root or a division; otherwise
    :func:`normalise`."""
    e = w * w + x * x + y * y + z * z - 1.0
    if abs(e) < 1e-8:
        s = 1.0 - 0.5 * e
        return w * s, x * s, y * s, z * s
    return normalise(w, x, y, z)


def to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices of quaternions, shape (..., 4) -> (..., 3, 3)."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = np.moveaxis(q, -1, 0)
    r = np.empty(q.shape[:-1] + (3, 3))
    r[..., 0, 0] = 1 - 2 * (y * y + z * z)
    r[..., 0, 1] = 2 * (x * y - z * w)
    r[..., 0, 2] = 2 * (x * z + y * w)
    r[..., 1, 0] = 2 * (x * y + z * w)
    r[..., 1, 1] = 1 - 2 * (x * x + z * z)
    r[..., 1, 2] = 2 * (y * z - x * w)
    r[..., 2, 0] = 2 * (x * z - y * w)
    r[..., 2, 1] = 2 * (y * z + x * w)
    r[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return r


def random_unit(n: int, rng: np.random.Generator) -> np.ndarray:
    """n uniformly distributed unit quaternions (Shoemake 1992), shape (n, 4)."""
    u1, u2, u3 = rng.random(n), rng.random(n), rng.random(n)
    a, b = np.sqrt(1 - u1), np.sqrt(u1)
    return np.column_stack([b * np.cos(2 * np.pi * u3), a * np.sin(2 * np.pi * u2),
                            a * np.cos(2 * np.pi * u2), b * np.sin(2 * np.pi * u3)])


def quaternion_from_rotation(rotation) -> np.ndarray:
    """Unit quaternion q = (w, x, y, z) of a proper rotation matrix R (3, 3), with w >= 0.

    Shepperd's method (pick the largest of 1 + tr R, 1 + 2 R_ii - tr R to avoid cancellation).
    Convention: R = rotation_from_quaternion(q), i.e. ``x_world = R x_body`` (active rotation).
    """
    m = np.asarray(rotation, dtype=np.float64)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    cand = (tr, m[0, 0], m[1, 1], m[2, 2])
    k = int(np.argmax(cand))
    if k == 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = (0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s)
    elif k == 1:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = ((m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s)
    elif k == 2:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = ((m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = ((m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s)
    qa = np.array(q, dtype=np.float64)
    qa /= np.linalg.norm(qa)
    if qa[0] < 0.0:
        qa = -qa
    return qa


def rotation_from_quaternion(quaternion) -> np.ndarray:
    """Rotation matrix (3, 3) of a quaternion (w, x, y, z) (normalised first)."""
    q = np.asarray(quaternion, dtype=np.float64)
    n = np.linalg.norm(q)
    if q.shape != (4,) or not np.isfinite(n) or n == 0.0:
        raise InputError("quaternion", q.tolist(), "4 finite numbers (w, x, y, z), not all zero")
    return to_matrix(q / n)
