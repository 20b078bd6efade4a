"""Spatial (6D) vector algebra, compiled with numba.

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

The functions take and return plain float64 arrays and are small enough to be inlined.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_JIT = dict(cache=True, nogil=True, fastmath=False)


@njit(**_JIT)
def skew(a: np.ndarray) -> np.ndarray:
    """Cross-product matrix a^ with a^ b = a x b."""
    S = np.zeros((3, 3))
    S[0, 1] = -a[2]
    S[0, 2] = a[1]
    S[1, 0] = a[2]
    S[1, 2] = -a[0]
    S[2, 0] = -a[1]
    S[2, 1] = a[0]
    return S


@njit(**_JIT)
def crm(m: np.ndarray) -> np.ndarray:
    """Motion cross product m x = [[w^, v^], [0, w^]]."""
    X = np.zeros((6, 6))
    W = skew(m[3:6])
    V = skew(m[0:3])
    X[0:3, 0:3] = W
    X[0:3, 3:6] = V
    X[3:6, 3:6] = W
    return X


@njit(**_JIT)
def crf(m: np.ndarray) -> np.ndarray:
    """Force cross product m x* = -crm(m)^T = [[w^, 0], [v^, w^]]."""
    X = np.zeros((6, 6))
    W = skew(m[3:6])
    V = skew(m[0:3])
    X[0:3, 0:3] = W
    X[3:6, 0:3] = V
    X[3:6, 3:6] = W
    return X


@njit(**_JIT)
def fbar(f: np.ndarray) -> np.ndarray:
    """Skew-symmetric 6x6 with fbar(f) m = m x* f = [[0, -f^], [-f^, -n^]] m."""
    X = np.zeros((6, 6))
    F = skew(f[0:3])
    N = skew(f[3:6])
    X[0:3, 3:6] = -F
    X[3:6, 0:3] = -F
    X[3:6, 3:6] = -N
    return X


@njit(**_JIT)
def rot_axis(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix of a rotation by ``angle`` about the unit ``axis`` (Rodrigues)."""
    c = np.cos(angle)
    s = np.sin(angle)
    t = 1.0 - c
    x, y, z = axis[0], axis[1], axis[2]
    R = np.empty((3, 3))
    R[0, 0] = c + t * x * x
    R[0, 1] = t * x * y - s * z
    R[0, 2] = t * x * z + s * y
    R[1, 0] = t * x * y + s * z
    R[1, 1] = c + t * y * y
    R[1, 2] = t * y * z - s * x
    R[2, 0] = t * x * z - s * y
    R[2, 1] = t * y * z + s * x
    R[2, 2] = c + t * z * z
    return R


@njit(**_JIT)
def quat_to_rot(q: np.ndarray) -> np.ndarray:
    """Rotation matrix (body to world) of the unit quaternion q = [w, x, y, z]."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    R = np.empty((3, 3))
    R[0, 0] = 1 - 2 * (y * y + z * z)
    R[0, 1] = 2 * (x * y - w * z)
    R[0, 2] = 2 * (x * z + w * y)
    R[1, 0] = 2 * (x * y + w * z)
    R[1, 1] = 1 - 2 * (x * x + z * z)
    R[1, 2] = 2 * (y * z - w * x)
    R[2, 0] = 2 * (x * z - w * y)
    R[2, 1] = 2 * (y * z + w * x)
    R[2, 2] = 1 - 2 * (x * x + y * y)
    return R


@njit(**_JIT)
def rot_to_quat(R: np.ndarray) -> np.ndarray:
    """Quaternion of a rotation matrix (Shepperd's method), with w >= 0."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = 2.0 * np.sqrt(1.0 + tr)
        q = np.array([0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s])
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = np.empty(4)
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


@njit(**_JIT)
def rots_to_quats(R: np.ndarray) -> np.ndarray:
    """rot_to_quat of each R[i] (N x 3 x 3 -> N x 4), in one compiled call."""
    out = np.empty((R.shape[0], 4))
    for i in range(R.shape[0]):
        out[i] = rot_to_quat(np.ascontiguousarray(R[i]))
    return out


@njit(**_JIT)
def quat_rate_matrix(q: np.ndarray) -> np.ndarray:
    """4x3 matrix T_q with q_dot = T_q w, w the body angular velocity (q_dot = 1/2 q (x) [0; w])."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    T = np.empty((4, 3))
    T[0, 0] = -x
    T[0, 1] = -y
    T[0, 2] = -z
    T[1, 0] = w
    T[1, 1] = -z
    T[1, 2] = y
    T[2, 0] = z
    T[2, 1] = w
    T[2, 2] = -x
    T[3, 0] = -y
    T[3, 1] = x
    T[3, 2] = w
    return 0.5 * T


# Small dense products as explicit loops: for 3x3 and 6x6 operands they are several times faster
# than a BLAS call from compiled code, and they allocate only the result.

@njit(**_JIT)
def mv(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """A @ x."""
    out = np.zeros(A.shape[0])
    for i in range(A.shape[0]):
        s = 0.0
        for j in range(A.shape[1]):
            s += A[i, j] * x[j]
        out[i] = s
    return out


@njit(**_JIT)
def mtv(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """A.T @ x."""
    out = np.zeros(A.shape[1])
    for j in range(A.shape[0]):
        xj = x[j]
        for i in range(A.shape[1]):
            out[i] += A[j, i] * xj
    return out


# In-place variants for the O(n) recursions: they write into preallocated outputs, so that the
# per-link loops of ABA and RNEA allocate nothing.

@njit(**_JIT)
def mv_to(out: np.ndarray, A: np.ndarray, x: np.ndarray) -> None:
    """out = A @ x."""
    for i in range(A.shape[0]):
        s = 0.0
        for j in range(A.shape[1]):
            s += A[i, j] * x[j]
        out[i] = s


@njit(**_JIT)
def mv_add(out: np.ndarray, A: np.ndarray, x: np.ndarray) -> None:
    """out += A @ x."""
    for i in range(A.shape[0]):
        s = 0.0
        for j in range(A.shape[1]):
            s += A[i, j] * x[j]
        out[i] += s


@njit(**_JIT)
def mtv_add(out: np.ndarray, A: np.ndarray, x: np.ndarray) -> None:
    """out += A.T @ x."""
    for j in range(A.shape[0]):
        xj = x[j]
        for i in range(A.shape[1]):
            out[i] += A[j, i] * xj


@njit(**_JIT)
def congruence_add(out: np.ndarray, X: np.ndarray, I: np.ndarray, work: np.ndarray) -> None:
    """out += X.T @ I @ X, with a 6x6 work array."""
    for i in range(6):
        for j in range(6):
            s = 0.0
            for k in range(6):
                s += I[i, k] * X[k, j]
            work[i, j] = s
    for i in range(6):
        for j in range(6):
            s = 0.0
            for k in range(6):
                s += X[k, i] * work[k, j]
            out[i, j] += s


@njit(**_JIT)
def crf_apply_to(out: np.ndarray, m: np.ndarray, f: np.ndarray) -> None:
    """out = m x* f = [w x f; v x f + w x n]."""
    vx, vy, vz, wx, wy, wz = m[0], m[1], m[2], m[3], m[4], m[5]
    fx, fy, fz, nx, ny, nz = f[0], f[1], f[2], f[3], f[4], f[5]
    out[0] = wy * fz - wz * fy
    out[1] = wz * fx - wx * fz
    out[2] = wx * fy - wy * fx
    out[3] = vy * fz - vz * fy + wy * nz - wz * ny
    out[4] = vz * fx - vx * fz + wz * nx - wx * nz
    out[5] = vx * fy - vy * fx + wx * ny - wy * nx


@njit(**_JIT)
def joint_xform_to(X: np.ndarray, axis: np.ndarray, angle: float, E_tree: np.ndarray, r: np.ndarray) -> None:
    """X = i_X_parent for a revolute joint: E = Rot(axis, angle)^T E_tree, translation r."""
    Rj = rot_axis(axis, angle)
    E = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            E[i, j] = Rj[0, i] * E_tree[0, j] + Rj[1, i] * E_tree[1, j] + Rj[2, i] * E_tree[2, j]
    X[:, :] = 0.0
    for i in range(3):
        for j in range(3):
            X[i, j] = E[i, j]
            X[3 + i, 3 + j] = E[i, j]
        X[i, 3] = E[i, 2] * r[1] - E[i, 1] * r[2]
        X[i, 4] = E[i, 0] * r[2] - E[i, 2] * r[0]
        X[i, 5] = E[i, 1] * r[0] - E[i, 0] * r[1]


@njit(**_JIT)
def crm_apply_to(out: np.ndarray, m: np.ndarray, u: np.ndarray) -> None:
    """out = m x u = [w x u_v + v x u_w; w x u_w] for motion vectors m = [v; w], u."""
    vx, vy, vz, wx, wy, wz = m[0], m[1], m[2], m[3], m[4], m[5]
    ax, ay, az, bx, by, bz = u[0], u[1], u[2], u[3], u[4], u[5]
    out[0] = wy * az - wz * ay + vy * bz - vz * by
    out[1] = wz * ax - wx * az + vz * bx - vx * bz
    out[2] = wx * ay - wy * ax + vx * by - vy * bx
    out[3] = wy * bz - wz * by
    out[4] = wz * bx - wx * bz
    out[5] = wx * by - wy * bx


@njit(**_JIT)
def spd_solve6(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve A x = b for a symmetric positive-definite 6x6 A by Cholesky (no LAPACK call)."""
    L = np.zeros((6, 6))
    for j in range(6):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            raise ZeroDivisionError("matrix is not positive definite")
        L[j, j] = np.sqrt(s)
        for i in range(j + 1, 6):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    y = np.empty(6)
    for i in range(6):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]
    x = np.empty(6)
    for i in range(5, -1, -1):
        s = y[i]
        for k in range(i + 1, 6):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]
    return x
