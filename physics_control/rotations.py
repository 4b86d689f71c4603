"""Small quaternion helpers (x y z w) for the per-step loop, where scipy's Rotation costs more
than the arithmetic."""

from __future__ import annotations

import numpy as np
from numba import njit


def quaternion_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion x y z w."""
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def quaternion_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The quaternion a * b (x y z w)."""
    x1, y1, z1, w1 = a
    x2, y2, z2, w2 = b
    return np.array([w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
                     w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2])


@njit(cache=True)
def rotation_error(q_ref: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Rotation vector (3,) of q_ref * q^-1 (quaternions x y z w), the shorter way round."""
    x1, y1, z1, w1 = q_ref[0], q_ref[1], q_ref[2], q_ref[3]
    x2, y2, z2, w2 = -q[0], -q[1], -q[2], q[3]
    w = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2
    v = np.array([w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                  w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                  w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])
    if w < 0:
        w, v = -w, -v
    s = np.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2)
    return v * (2.0 * np.arctan2(s, w) / s) if s > 1e-12 else 2.0 * v
