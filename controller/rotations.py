"""Unit quaternions (scalar first, body to world) for orientation tasks and references.

The controller's update uses their C versions (``controller/core/rotations.c``); these are the same
formulas for Python callers (references, scenarios, tests), in plain floating point.
"""

from __future__ import annotations

import math

import numpy as np

from uvms.plant.spatial import rot_to_quat  # noqa: F401  (re-exported: the plant publishes link attitudes too)


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a (x) b."""
    aw, ax, ay, az = float(a[0]), float(a[1]), float(a[2]), float(a[3])
    bw, bx, by, bz = float(b[0]), float(b[1]), float(b[2]), float(b[3])
    return np.array([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw])


def quat_conj(q: np.ndarray) -> np.ndarray:
    return np.array([q[0], -q[1], -q[2], -q[3]], dtype=float)


def quat_from_rpy(rpy) -> np.ndarray:
    """Quaternion of fixed-axis roll, pitch, yaw (R = Rz Ry Rx)."""
    r, p, y = (0.5 * float(a) for a in rpy)
    qx = np.array([np.cos(r), np.sin(r), 0, 0])
    qy = np.array([np.cos(p), 0, np.sin(p), 0])
    qz = np.array([np.cos(y), 0, 0, np.sin(y)])
    return quat_mul(qz, quat_mul(qy, qx))


def quat_exp(v: np.ndarray) -> np.ndarray:
    """Quaternion of the rotation vector v (angle |v| about v/|v|)."""
    v = np.asarray(v, dtype=float)
    a = math.sqrt(float(v @ v))
    if a < 1e-12:
        return np.array([1.0, 0.5 * v[0], 0.5 * v[1], 0.5 * v[2]]) / math.sqrt(1 + 0.25 * a * a)
    return np.r_[math.cos(a / 2), math.sin(a / 2) * v / a]


def quat_log(q: np.ndarray) -> np.ndarray:
    """Rotation vector of a unit quaternion (shortest rotation)."""
    q = np.asarray(q, dtype=float)
    if q[0] < 0:
        q = -q
    s = math.sqrt(float(q[1:] @ q[1:]))
    if s < 1e-12:
        return 2.0 * q[1:]
    return 2.0 * math.atan2(s, q[0]) * q[1:] / s


def orientation_error(q: np.ndarray, q_d: np.ndarray) -> np.ndarray:
    """World-frame orientation error 2 sgn(e_w) e_vec of e = q (x) q_d^-1; its rate is ~ omega - omega_d."""
    e = quat_mul(q, quat_conj(q_d))
    return (2.0 if e[0] >= 0 else -2.0) * e[1:]
