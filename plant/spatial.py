"""Spatial (6D) vector algebra, compiled with numba (transitional, issue #19: the plant runs on the C
core's plant/core/spatial.h; these stay while the controller's numba kernels call them).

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

from . import compiled  # noqa: F401  (the numba kernels' disk cache checked before any is loaded)

_JIT = dict(cache=True, nogil=True, fastmath={"contract"})  # fused multiply-add; no other fast-math licence
_INLINE = dict(_JIT, inline="always")  # the small helpers of the recursions: inlined into them (numba IR)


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


# In-place variants: they write into preallocated outputs.

@njit(**_JIT)
def mv_to(out: np.ndarray, A: np.ndarray, x: np.ndarray) -> None:
    """out = A @ x."""
    for i in range(A.shape[0]):
        s = 0.0
        for j in range(A.shape[1]):
            s += A[i, j] * x[j]
        out[i] = s


@njit(**_JIT)
def mtv_add(out: np.ndarray, A: np.ndarray, x: np.ndarray) -> None:
    """out += A.T @ x."""
    for j in range(A.shape[0]):
        xj = x[j]
        for i in range(A.shape[1]):
            out[i] += A[j, i] * xj


@njit(**_JIT)
def spd_solve6(A: np.ndarray, b: np.ndarray, L=None, x=None) -> np.ndarray:
    """Solve A x = b for a symmetric positive-definite 6x6 A by Cholesky (no LAPACK call); ``L`` (6x6)
    and ``x`` (6) may be given to allocate nothing (x may be b)."""
    if L is None:
        L = np.empty((6, 6))
    if x is None:
        x = np.empty(6)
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
    for i in range(6):  # L y = b, y kept in x
        s = b[i]
        for k in range(i):
            s -= L[i, k] * x[k]
        x[i] = s / L[i, i]
    for i in range(5, -1, -1):  # L^T x = y
        s = x[i]
        for k in range(i + 1, 6):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]
    return x


# Spatial vectors as values. In the O(n) recursions a 6-vector is a tuple of six floats: it lives in
# registers (no allocation, no reference count), and a transform is applied by its blocks (E, r)
# rather than as a dense 6x6 (Featherstone, RBDA, Table 2.5), so the loops of rbda.py read like the
# algorithms in the book and run several times faster than with array views. ``row6``/``set_row6``
# move vectors in and out of the (nb, 6) arrays that hold one per link. A transform i_X_p is the
# array ``X`` whose [i, 0:3, 0:3] block is E (the (nb, 3, 3) rotations or the (nb, 6, 6) transforms)
# and the joint offset ``r[i]``.

@njit(**_INLINE)
def row6(a: np.ndarray, i: int):
    """a[i] as a 6-tuple."""
    return (a[i, 0], a[i, 1], a[i, 2], a[i, 3], a[i, 4], a[i, 5])


@njit(**_INLINE)
def set_row6(a: np.ndarray, i: int, m) -> None:
    """a[i] = m."""
    a[i, 0], a[i, 1], a[i, 2], a[i, 3], a[i, 4], a[i, 5] = m


@njit(**_INLINE)
def add_row6(a: np.ndarray, i: int, m) -> None:
    """a[i] += m."""
    a[i, 0] += m[0]
    a[i, 1] += m[1]
    a[i, 2] += m[2]
    a[i, 3] += m[3]
    a[i, 4] += m[4]
    a[i, 5] += m[5]


@njit(**_INLINE)
def add6(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3], a[4] + b[4], a[5] + b[5])


@njit(**_INLINE)
def sub6(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2], a[3] - b[3], a[4] - b[4], a[5] - b[5])


@njit(**_INLINE)
def scale6(a, s: float):
    return (a[0] * s, a[1] * s, a[2] * s, a[3] * s, a[4] * s, a[5] * s)


@njit(**_INLINE)
def cross3(a, b):
    """a x b for 3-tuples."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(**_INLINE)
def crm6(m, u):
    """m x u = [w x u_v + v x u_w; w x u_w] (motion cross product)."""
    vx, vy, vz, wx, wy, wz = m
    ax, ay, az, bx, by, bz = u
    return (wy * az - wz * ay + vy * bz - vz * by, wz * ax - wx * az + vz * bx - vx * bz,
            wx * ay - wy * ax + vx * by - vy * bx, wy * bz - wz * by, wz * bx - wx * bz, wx * by - wy * bx)


@njit(**_INLINE)
def crf6(m, f):
    """m x* f = [w x f; v x f + w x n] (force cross product)."""
    vx, vy, vz, wx, wy, wz = m
    fx, fy, fz, nx, ny, nz = f
    return (wy * fz - wz * fy, wz * fx - wx * fz, wx * fy - wy * fx,
            vy * fz - vz * fy + wy * nz - wz * ny, vz * fx - vx * fz + wz * nx - wx * nz,
            vx * fy - vy * fx + wx * ny - wy * nx)


@njit(**_INLINE)
def inertia6(I: np.ndarray, i: int, m):
    """I[i] m for a (nb, 6, 6) array of inertias."""
    m0, m1, m2, m3, m4, m5 = m
    return (I[i, 0, 0] * m0 + I[i, 0, 1] * m1 + I[i, 0, 2] * m2 + I[i, 0, 3] * m3 + I[i, 0, 4] * m4 + I[i, 0, 5] * m5,
            I[i, 1, 0] * m0 + I[i, 1, 1] * m1 + I[i, 1, 2] * m2 + I[i, 1, 3] * m3 + I[i, 1, 4] * m4 + I[i, 1, 5] * m5,
            I[i, 2, 0] * m0 + I[i, 2, 1] * m1 + I[i, 2, 2] * m2 + I[i, 2, 3] * m3 + I[i, 2, 4] * m4 + I[i, 2, 5] * m5,
            I[i, 3, 0] * m0 + I[i, 3, 1] * m1 + I[i, 3, 2] * m2 + I[i, 3, 3] * m3 + I[i, 3, 4] * m4 + I[i, 3, 5] * m5,
            I[i, 4, 0] * m0 + I[i, 4, 1] * m1 + I[i, 4, 2] * m2 + I[i, 4, 3] * m3 + I[i, 4, 4] * m4 + I[i, 4, 5] * m5,
            I[i, 5, 0] * m0 + I[i, 5, 1] * m1 + I[i, 5, 2] * m2 + I[i, 5, 3] * m3 + I[i, 5, 4] * m4 + I[i, 5, 5] * m5)


@njit(**_INLINE)
def matvec6(A: np.ndarray, m):
    """A m for a 6x6 array A."""
    m0, m1, m2, m3, m4, m5 = m
    return (A[0, 0] * m0 + A[0, 1] * m1 + A[0, 2] * m2 + A[0, 3] * m3 + A[0, 4] * m4 + A[0, 5] * m5,
            A[1, 0] * m0 + A[1, 1] * m1 + A[1, 2] * m2 + A[1, 3] * m3 + A[1, 4] * m4 + A[1, 5] * m5,
            A[2, 0] * m0 + A[2, 1] * m1 + A[2, 2] * m2 + A[2, 3] * m3 + A[2, 4] * m4 + A[2, 5] * m5,
            A[3, 0] * m0 + A[3, 1] * m1 + A[3, 2] * m2 + A[3, 3] * m3 + A[3, 4] * m4 + A[3, 5] * m5,
            A[4, 0] * m0 + A[4, 1] * m1 + A[4, 2] * m2 + A[4, 3] * m3 + A[4, 4] * m4 + A[4, 5] * m5,
            A[5, 0] * m0 + A[5, 1] * m1 + A[5, 2] * m2 + A[5, 3] * m3 + A[5, 4] * m4 + A[5, 5] * m5)


@njit(**_INLINE)
def xmotion(X: np.ndarray, r: np.ndarray, i: int, m):
    """X_i m = [E (v - r x w); E w] for X_i = [[E, -E r^], [0, E]] (E = X[i, 0:3, 0:3], r = r[i])."""
    v0, v1, v2, w0, w1, w2 = m
    rx, ry, rz = r[i, 0], r[i, 1], r[i, 2]
    u0 = v0 - (ry * w2 - rz * w1)
    u1 = v1 - (rz * w0 - rx * w2)
    u2 = v2 - (rx * w1 - ry * w0)
    return (X[i, 0, 0] * u0 + X[i, 0, 1] * u1 + X[i, 0, 2] * u2,
            X[i, 1, 0] * u0 + X[i, 1, 1] * u1 + X[i, 1, 2] * u2,
            X[i, 2, 0] * u0 + X[i, 2, 1] * u1 + X[i, 2, 2] * u2,
            X[i, 0, 0] * w0 + X[i, 0, 1] * w1 + X[i, 0, 2] * w2,
            X[i, 1, 0] * w0 + X[i, 1, 1] * w1 + X[i, 1, 2] * w2,
            X[i, 2, 0] * w0 + X[i, 2, 1] * w1 + X[i, 2, 2] * w2)


@njit(**_INLINE)
def xforce_t(X: np.ndarray, r: np.ndarray, i: int, f):
    """X_i^T f = [E^T f; r x (E^T f) + E^T n]: a force in child coordinates, in parent coordinates."""
    f0, f1, f2, n0, n1, n2 = f
    a0 = X[i, 0, 0] * f0 + X[i, 1, 0] * f1 + X[i, 2, 0] * f2
    a1 = X[i, 0, 1] * f0 + X[i, 1, 1] * f1 + X[i, 2, 1] * f2
    a2 = X[i, 0, 2] * f0 + X[i, 1, 2] * f1 + X[i, 2, 2] * f2
    rx, ry, rz = r[i, 0], r[i, 1], r[i, 2]
    return (a0, a1, a2,
            ry * a2 - rz * a1 + X[i, 0, 0] * n0 + X[i, 1, 0] * n1 + X[i, 2, 0] * n2,
            rz * a0 - rx * a2 + X[i, 0, 1] * n0 + X[i, 1, 1] * n1 + X[i, 2, 1] * n2,
            rx * a1 - ry * a0 + X[i, 0, 2] * n0 + X[i, 1, 2] * n1 + X[i, 2, 2] * n2)


@njit(**_INLINE)
def xinertia_t_add(out: np.ndarray, p: int, X: np.ndarray, r: np.ndarray, i: int, I: np.ndarray,
                   work: np.ndarray) -> None:
    """out[p] += X_i^T I X_i for a symmetric 6x6 I = [[A, B], [B^T, C]], by blocks: with
    A' = E^T A E, B' = E^T B E, C' = E^T C E and W = B' - A' r^,
    X_i^T I X_i = [[A', W], [W^T, C' + r^ W - B'^T r^]] (A', C' and the last block symmetric).
    ``work``: a (6, 3, 3) scratch array."""
    for k in range(3):  # work[0..2] = A E, B E, C E
        for b in range(3):
            e0, e1, e2 = X[i, 0, b], X[i, 1, b], X[i, 2, b]
            work[0, k, b] = I[k, 0] * e0 + I[k, 1] * e1 + I[k, 2] * e2
            work[1, k, b] = I[k, 3] * e0 + I[k, 4] * e1 + I[k, 5] * e2
            work[2, k, b] = I[3 + k, 3] * e0 + I[3 + k, 4] * e1 + I[3 + k, 5] * e2
    for a in range(3):  # work[3..5] = A', B', C' (A', C' upper triangles only)
        e0, e1, e2 = X[i, 0, a], X[i, 1, a], X[i, 2, a]
        for b in range(3):
            work[4, a, b] = e0 * work[1, 0, b] + e1 * work[1, 1, b] + e2 * work[1, 2, b]
            if b >= a:
                work[3, a, b] = e0 * work[0, 0, b] + e1 * work[0, 1, b] + e2 * work[0, 2, b]
                work[5, a, b] = e0 * work[2, 0, b] + e1 * work[2, 1, b] + e2 * work[2, 2, b]
    for a in range(3):
        for b in range(a):
            work[3, a, b] = work[3, b, a]
    rx, ry, rz = r[i, 0], r[i, 1], r[i, 2]
    for a in range(3):  # work[0] = W = B' - A' r^ (row a of A' r^ is A'[a] x r)
        a0, a1, a2 = work[3, a, 0], work[3, a, 1], work[3, a, 2]
        W0 = work[4, a, 0] - (a1 * rz - a2 * ry)
        W1 = work[4, a, 1] - (a2 * rx - a0 * rz)
        W2 = work[4, a, 2] - (a0 * ry - a1 * rx)
        work[0, a, 0], work[0, a, 1], work[0, a, 2] = W0, W1, W2
        out[p, a, 3] += W0
        out[p, a, 4] += W1
        out[p, a, 5] += W2
        out[p, 3, a] += W0
        out[p, 4, a] += W1
        out[p, 5, a] += W2
        for b in range(3):
            out[p, a, b] += work[3, a, b]
    for b in range(3):  # C' + r^ W - B'^T r^: column b of r^ W is r x W[:, b]; row a of B'^T r^ is B'[:, a] x r
        w0, w1, w2 = work[0, 0, b], work[0, 1, b], work[0, 2, b]
        rw = (ry * w2 - rz * w1, rz * w0 - rx * w2, rx * w1 - ry * w0)
        for a in range(b + 1):
            b0, b1, b2 = work[4, 0, a], work[4, 1, a], work[4, 2, a]
            if b == 0:
                bxr = b1 * rz - b2 * ry
            elif b == 1:
                bxr = b2 * rx - b0 * rz
            else:
                bxr = b0 * ry - b1 * rx
            # (r^ W)[a, b] - (B'^T r^)[a, b]; the block is symmetric, so its (b, a) entry is the same
            v = work[5, a, b] + rw[a] - bxr
            out[p, 3 + a, 3 + b] += v
            if a != b:
                out[p, 3 + b, 3 + a] += v
