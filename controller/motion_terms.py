"""The terms of eq. (1b) at a state, and their rates along the motion, in one compiled call.

What the controller's hierarchy needs at (xi, zeta), from its own model (Assumption 4): link poses,
body Jacobians J_i and their time derivatives Jd_i, M, C and D of eq. (1b) as sums over the links,
M_dot = C + C^T, g(eta), B(theta) of eq. (3), the CG and its velocity. The link recursions come from
``uvms.plant.rbda`` (joint transforms, forward kinematics, forces); the sums over the links are here
because the controller needs C and D as matrices and Jd for the rates, at every update.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from uvms.plant import Model, rbda
from uvms.plant.spatial import mtv_add, mv_to


class MotionTerms(NamedTuple):
    """At a state (xi, zeta); N = 6 + n, nb = n + 1 links."""

    R: np.ndarray  # (nb, 3, 3) link rotations, link to world
    o: np.ndarray  # (nb, 3) link origins, world
    J: np.ndarray  # (nb, 6, N) body Jacobians: v_i = J[i] zeta, link coordinates
    Jd: np.ndarray  # (nb, 6, N) their time derivatives along the motion
    M: np.ndarray  # eq. (1b)-(2)
    M_dot: np.ndarray  # dM/dt along the motion
    C: np.ndarray  # eq. (1b), with M_dot - 2C skew-symmetric
    D: np.ndarray  # eq. (1b), still water
    p_cg: np.ndarray  # CG, world
    p_cg_dot: np.ndarray
    g: np.ndarray  # g(eta), eq. (1b)
    B: np.ndarray  # B(theta), eq. (3)
    m_tot: float


def motion_terms(model: Model, xi: np.ndarray, zeta: np.ndarray) -> MotionTerms:
    """The terms at a state (xi, zeta) of the model."""
    return motion_terms_kernel(model.arrays, np.ascontiguousarray(xi, dtype=float),
                               np.ascontiguousarray(zeta, dtype=float))


@njit(cache=True, inline="always")
def motion_terms_kernel(model, xi, zeta):
    """M_dot = C + C^T: M_dot - 2C is skew-symmetric (Section 2) and M_dot is symmetric."""
    n = model.parent.shape[0] - 1
    Xup = rbda.joint_transforms(model, xi[7:7 + n])
    R, o = rbda.forward_kinematics(model, Xup, xi[0:3], xi[3:7])
    J, Jd = link_jacobians(model, Xup, zeta[6:])
    V = np.empty((n + 1, 6))  # link velocities v_i = J_i zeta
    for i in range(n + 1):
        mv_to(V[i], J[i], zeta)
    M, C, D = joint_space_terms(model, J, Jd, V, zeta)
    g, B = restoring_and_input(model, R, J)
    m_tot = model.mass.sum()
    return MotionTerms(R, o, J, Jd, M, C + C.T, C, D, rbda.centre_of_gravity(model, R, o),
                       cg_velocity(model, R, V, m_tot), g, B, m_tot)


@njit(cache=True, inline="always")
def link_jacobians(model, Xup, theta_dot):
    """Body Jacobians and their rates: J_i = i_X_p J_p + S_i e_i and, since d/dt i_X_p = -crm(S_i theta_dot_i) i_X_p
    and crm(S_i theta_dot_i) S_i = 0, Jd_i = i_X_p Jd_p - crm(S_i theta_dot_i) J_i."""
    nb = model.parent.shape[0]
    N = 5 + nb
    J = np.zeros((nb, 6, N))
    Jd = np.zeros((nb, 6, N))
    for k in range(6):
        J[0, k, k] = 1.0
    for i in range(1, nb):
        p = model.parent[i]
        for c in range(5 + i):  # J_p, Jd_p have no entries past column 5 + p < 5 + i (tree order)
            for r in range(6):
                a = 0.0
                b = 0.0
                for k in range(6):
                    a += Xup[i, r, k] * J[p, k, c]
                    b += Xup[i, r, k] * Jd[p, k, c]
                J[i, r, c] = a
                Jd[i, r, c] = b
        for k in range(3):
            J[i, 3 + k, 5 + i] = model.axis[i, k]
        w = model.axis[i] * theta_dot[i - 1]  # crm([0; w]) = blkdiag(w^, w^)
        for c in range(5 + i):
            for b in (0, 3):
                x, y, z = J[i, b, c], J[i, b + 1, c], J[i, b + 2, c]
                Jd[i, b, c] -= w[1] * z - w[2] * y
                Jd[i, b + 1, c] -= w[2] * x - w[0] * z
                Jd[i, b + 2, c] -= w[0] * y - w[1] * x
    return J, Jd


@njit(cache=True, inline="always")
def joint_space_terms(model, J, Jd, V, zeta):
    """M, C and D of eq. (1b) as sums over the links, with v_i = J_i zeta = V[i]:
    M = sum_i J_i^T I_i J_i, C = sum_i J_i^T (I_i Jd_i + fbar(I_i v_i) J_i), D = sum_i T_i^T D_i(v_i) T_i
    with T_i = T_d J_i the Jacobian of link i's damping point. fbar(.) is skew, so
    M_dot - 2C = sum_i (Jd_i^T I_i J_i - J_i^T I_i Jd_i) - 2 sum_i J_i^T fbar J_i is skew-symmetric.
    The per-link factors are stacked over the links, W = [I_i J_i, I_i Jd_i + fbar J_i] and
    W_D = D_i T_i, so that [M, C] = J_cat^T W and D = T_cat^T W_D are one product each. Link i moves
    with the base and the joints up to its own (tree order): its Jacobians vanish past column 5 + i."""
    nb, N = J.shape[0], J.shape[2]
    W, W_D = np.zeros((6 * nb, 2 * N)), np.zeros((6 * nb, N))
    T = np.zeros((nb, 6, N))
    h, v_d, F_i, D_i = np.empty(6), np.empty(6), np.empty((6, 6)), np.empty((6, 6))
    for i in range(nb):
        J_i, Jd_i, I_i, T_i = J[i], Jd[i], model.I[i], T[i]
        mv_to(h, I_i, V[i])
        fbar_to(F_i, h)
        damping_point_jacobian(T_i, J_i, model.r_d[i], 6 + i)
        mv_to(v_d, T_i, zeta)
        D_i[:] = model.D_lin[i]  # D_lin + diag(D_quad |v_d|): the damping point's force is -D_i v_d
        for k in range(6):
            D_i[k, k] += model.D_quad[i, k] * abs(v_d[k])
        for c in range(6 + i):
            for k in range(6):
                a = b = d = 0.0
                for l in range(6):
                    a += I_i[k, l] * J_i[l, c]
                    b += I_i[k, l] * Jd_i[l, c] + F_i[k, l] * J_i[l, c]
                    d += D_i[k, l] * T_i[l, c]
                W[6 * i + k, c], W[6 * i + k, N + c], W_D[6 * i + k, c] = a, b, d
    MC = J.reshape(6 * nb, N).T @ W
    return (np.ascontiguousarray(MC[:, 0:N]), np.ascontiguousarray(MC[:, N:]),
            T.reshape(6 * nb, N).T @ W_D)


@njit(cache=True)
def fbar_to(out, h):
    """out = fbar(h) = [[0, -f^], [-f^, -n^]] for h = [f; n] (``uvms.plant.spatial.fbar``, in place)."""
    f0, f1, f2, n0, n1, n2 = h[0], h[1], h[2], h[3], h[4], h[5]
    out[:] = 0.0
    out[0, 4], out[0, 5], out[1, 3], out[1, 5], out[2, 3], out[2, 4] = f2, -f1, -f2, f0, f1, -f0
    out[3, 1], out[3, 2], out[4, 0], out[4, 2], out[5, 0], out[5, 1] = f2, -f1, -f2, f0, f1, -f0
    out[3, 4], out[3, 5], out[4, 3], out[4, 5], out[5, 3], out[5, 4] = n2, -n1, -n2, n0, n1, -n0


@njit(cache=True)
def damping_point_jacobian(out, J_i, r, s):
    """T_d J_i for the damping point r: linear rows v + w x r (the first s columns; out's others stay)."""
    for c in range(s):
        w0, w1, w2 = J_i[3, c], J_i[4, c], J_i[5, c]
        out[0, c] = J_i[0, c] + w1 * r[2] - w2 * r[1]
        out[1, c] = J_i[1, c] + w2 * r[0] - w0 * r[2]
        out[2, c] = J_i[2, c] + w0 * r[1] - w1 * r[0]
        out[3, c], out[4, c], out[5, c] = w0, w1, w2


@njit(cache=True, inline="always")
def restoring_and_input(model, R, J):
    """g(eta) = -sum_i J_i^T f_i (weight and buoyancy of each link) and B(theta) of eq. (3), whose
    thruster columns are J_link^T [d; r x d]."""
    nb, N = J.shape[0], J.shape[2]
    m = model.thr_link.shape[0]
    f_rest = rbda.external_forces(model, R, np.zeros((nb, 6)), np.zeros(m), np.zeros(3))  # at rest: restoring only
    g = np.zeros(N)
    for i in range(nb):
        mtv_add(g, J[i], -f_rest[i])
    B = np.zeros((N, m + N - 6))
    col, f = np.zeros(N), np.empty(6)
    for k in range(m):
        d, r = model.thr_dir[k], model.thr_pos[k]
        f[0], f[1], f[2] = d[0], d[1], d[2]
        f[3], f[4], f[5] = r[1] * d[2] - r[2] * d[1], r[2] * d[0] - r[0] * d[2], r[0] * d[1] - r[1] * d[0]
        col[:] = 0.0
        mtv_add(col, J[model.thr_link[k]], f)
        B[:, k] = col
    for j in range(N - 6):
        B[6 + j, m + j] = 1.0
    return g, B


@njit(cache=True, inline="always")
def cg_velocity(model, R, V, m_tot):
    """p_cg_dot = sum_i m_i R_i (v_i + omega_i x c_i) / m_tot for the link velocities V[i] = [v_i; omega_i]."""
    p_cg_dot = np.zeros(3)
    for i in range(R.shape[0]):
        c = model.cg[i]
        u0 = V[i, 0] + V[i, 4] * c[2] - V[i, 5] * c[1]
        u1 = V[i, 1] + V[i, 5] * c[0] - V[i, 3] * c[2]
        u2 = V[i, 2] + V[i, 3] * c[1] - V[i, 4] * c[0]
        for k in range(3):
            p_cg_dot[k] += model.mass[i] * (R[i, k, 0] * u0 + R[i, k, 1] * u1 + R[i, k, 2] * u2)
    return p_cg_dot / m_tot
