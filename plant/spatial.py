"""Spatial (6D) vector algebra in numpy, for people and tests; the plant's recursions run on the same
operators in C (plant/core/spatial.h).

Notation (stated once for the whole project)
--------------------------------------------
* Motion vectors are ``m = [v; w]`` (linear first, then angular), forces ``f = [f; n]``:
  the marine convention of Fossen and of the paper (nu = [linear; angular], Section 2),
  not Featherstone's [w; v]. Every 6x6 operator below is written for this order.
* ``B_X_A`` is the motion transform from A coordinates to B coordinates. With ``E`` the rotation
  that maps A-axes components to B-axes components and ``r`` the origin of B in A coordinates,
  ``B_X_A = [[E, -E r^], [0, E]]``; forces transform with ``B_X_A^{-T} = [[E, 0], [-E r^, E]]``.
* ``crm(m)`` is the motion cross product ``m x``, ``crf(m) = -crm(m)^T`` the force cross product ``m x*``,
  and ``fbar(f)`` the skew matrix with ``fbar(f) m = crf(m) f`` (Fossen's C_A/C_RB parameterisation).
* Spatial inertias are 6x6 symmetric and may include added mass (Kirchhoff): ``f = I a + v x* I v``.
* Quaternions are ``q = [w, x, y, z]`` (scalar first) and rotate body to world.
"""

from __future__ import annotations

import numpy as np


def skew(a: np.ndarray) -> np.ndarray:
    """Cross-product matrix a^ with a^ b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def crm(m: np.ndarray) -> np.ndarray:
    """Motion cross product m x = [[w^, v^], [0, w^]]."""
    X = np.zeros((6, 6))
    X[0:3, 0:3] = X[3:6, 3:6] = skew(m[3:6])
    X[0:3, 3:6] = skew(m[0:3])
    return X


def crf(m: np.ndarray) -> np.ndarray:
    """Force cross product m x* = -crm(m)^T = [[w^, 0], [v^, w^]]."""
    X = np.zeros((6, 6))
    X[0:3, 0:3] = X[3:6, 3:6] = skew(m[3:6])
    X[3:6, 0:3] = skew(m[0:3])
    return X


def fbar(f: np.ndarray) -> np.ndarray:
    """Skew-symmetric 6x6 with fbar(f) m = m x* f = [[0, -f^], [-f^, -n^]] m."""
    X = np.zeros((6, 6))
    X[0:3, 3:6] = X[3:6, 0:3] = -skew(f[0:3])
    X[3:6, 3:6] = -skew(f[3:6])
    return X


def rot_axis(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix of a rotation by ``angle`` about the unit ``axis`` (Rodrigues)."""
    c, s = np.cos(angle), np.sin(angle)
    a = np.asarray(axis, float)
    return c * np.eye(3) + s * skew(a) + (1.0 - c) * np.outer(a, a)


def quat_to_rot(q: np.ndarray) -> np.ndarray:
    """Rotation matrix (body to world) of the unit quaternion q = [w, x, y, z]."""
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def rot_to_quat(R: np.ndarray) -> np.ndarray:
    """Quaternion of a rotation matrix (Shepperd's method), with w >= 0 (as uvms_rot_to_quat)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    q = np.empty(4)
    if tr > 0:
        s = 2.0 * np.sqrt(1.0 + tr)
        q[:] = 0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def rots_to_quats(R: np.ndarray) -> np.ndarray:
    """rot_to_quat of each R[i] (N x 3 x 3 -> N x 4)."""
    return np.array([rot_to_quat(Ri) for Ri in np.asarray(R, float)]).reshape(-1, 4)


def quat_rate_matrix(q: np.ndarray) -> np.ndarray:
    """4x3 matrix T_q with q_dot = T_q w, w the body angular velocity (q_dot = 1/2 q (x) [0; w])."""
    w, x, y, z = q
    return 0.5 * np.array([[-x, -y, -z], [w, -z, y], [z, w, -x], [-y, x, w]])
