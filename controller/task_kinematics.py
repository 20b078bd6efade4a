"""Task values x_i = f_i(xi), Jacobians J_i (eq. 5-6) and their time derivatives J_i_dot, compiled.

One short function per kind of task and quantity, in the notation of the paper; the stack functions
at the end run over a compiled description of the whole stack (``TaskArrays``) and give x, J_q^aug
(eq. 7) and its rate J_q^aug_dot at a state, from the model terms of ``terms.MotionTerms``.

Rates are exact time derivatives along xi_dot = T(xi) zeta (eq. 1a), by the product rule: link
rotations move as R_dot = omega^ R (omega in world axes), body Jacobians as Jd (``rbda.link_jacobians``),
M as M_dot = C + C^T. Velocities of orientation tasks are world angular velocities.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from uvms.plant.spatial import skew

from .rotations import orientation_error, rot_to_quat

CG_MOMENTUM, FRAME_POSE, FRAME_POSITION, LINK_POINTING, JOINT_ANGLES = 0, 1, 2, 3, 4
KIND_CODES = {"cg-momentum": CG_MOMENTUM, "frame-pose": FRAME_POSE, "frame-position": FRAME_POSITION,
              "link-pointing": LINK_POINTING, "joint-angles": JOINT_ANGLES}


class TaskArrays(NamedTuple):
    """A stack of q tasks as arrays: what the compiled hierarchy takes (built by ``tasks.task_arrays``)."""

    code: np.ndarray  # (q,) int64, KIND_CODES
    link: np.ndarray  # (q,) int64, the link a frame task is fixed to
    point: np.ndarray  # (q, 3) the frame's origin, link coordinates
    rotation: np.ndarray  # (q, 3, 3) the frame's axes, link coordinates (link_R_frame)
    joints: np.ndarray  # (q, max m_i) int64, the joints of a joint-angles task
    offset: np.ndarray  # (q + 1,) int64, first row of each task in task-velocity vectors
    value_offset: np.ndarray  # (q + 1,) int64, first entry of each task's value in x


@njit(cache=True)
def cross_columns(w, A):
    """w^ A: the cross product of w with each column of the 3 x N matrix A."""
    out = np.empty((3, A.shape[1]))
    for c in range(A.shape[1]):
        out[0, c] = w[1] * A[2, c] - w[2] * A[1, c]
        out[1, c] = w[2] * A[0, c] - w[0] * A[2, c]
        out[2, c] = w[0] * A[1, c] - w[1] * A[0, c]
    return out


# ------------------------------------------------------------------------------------------------
# CG position and rotational momentum about the CG (eqs. 16-18, 23)


@njit(cache=True)
def cg_momentum_transform(R0, r, m_tot):
    """X Ad_cb^{-T} = [[R0 / m_tot, 0], [-R0 r^, R0]] (eqs. 16, 23), r the CG in base coordinates."""
    T = np.zeros((6, 6))
    for a in range(3):
        for b in range(3):
            T[a, b] = R0[a, b] / m_tot
            T[3 + a, 3 + b] = R0[a, b]
        T[3 + a, 0] = R0[a, 2] * r[1] - R0[a, 1] * r[2]  # -R0 r^ = rows of (r x R0^T)^T
        T[3 + a, 1] = R0[a, 0] * r[2] - R0[a, 2] * r[0]
        T[3 + a, 2] = R0[a, 1] * r[0] - R0[a, 0] * r[1]
    return T


@njit(cache=True)
def cg_momentum_jacobian(R0, o0, p_cg, M, m_tot):
    """J_1 = X Ad_cb^{-T} [M_b M_bm] (eq. 18), the first six rows of M."""
    return cg_momentum_transform(R0, R0.T @ (p_cg - o0), m_tot) @ M[0:6]


@njit(cache=True, inline="always")
def cg_momentum_jacobians(R0, o0, nu, p_cg, p_cg_dot, M, M_dot, m_tot):
    """J_1 of eq. (18) and J_1_dot = (X Ad_cb^{-T})_dot [M_b M_bm] + X Ad_cb^{-T} [M_b M_bm]_dot. With
    nu = [v; w], R0_dot = R0 w^ and r_dot = R0^T p_cg_dot - v - w x r, the transform's rate is
    [[R0 w^ / m_tot, 0], [-(R0 w^) r^ - R0 r_dot^, R0 w^]], i.e. that of the transform of R0 w^ and r,
    plus the transform of R0 and r_dot with its diagonal blocks removed."""
    v, w = nu[0:3], nu[3:6]
    r = R0.T @ (p_cg - o0)
    r_dot = R0.T @ p_cg_dot - v - np.cross(w, r)
    T = cg_momentum_transform(R0, r, m_tot)
    T_dot = cg_momentum_transform(R0 @ skew(w), r, m_tot)
    T_dot[3:6, 0:3] += cg_momentum_transform(R0, r_dot, m_tot)[3:6, 0:3]
    return T @ M[0:6], T_dot @ M[0:6] + T @ M_dot[0:6]


# ------------------------------------------------------------------------------------------------
# A frame fixed to a link: pose (6), position (3), pointing of its x axis (2)


@njit(cache=True)
def frame_jacobian(R, J_link, r):
    """[p_dot; omega] (world) of the point r of a link: W J_link with W = [[R, -R r^], [0, R]]."""
    N = J_link.shape[1]
    out = np.empty((6, N))
    for c in range(N):
        v0, v1, v2 = J_link[0, c], J_link[1, c], J_link[2, c]
        w0, w1, w2 = J_link[3, c], J_link[4, c], J_link[5, c]
        u0 = v0 + w1 * r[2] - w2 * r[1]  # v + w x r
        u1 = v1 + w2 * r[0] - w0 * r[2]
        u2 = v2 + w0 * r[1] - w1 * r[0]
        for k in range(3):
            out[k, c] = R[k, 0] * u0 + R[k, 1] * u1 + R[k, 2] * u2
            out[3 + k, c] = R[k, 0] * w0 + R[k, 1] * w1 + R[k, 2] * w2
    return out


@njit(cache=True, inline="always")
def frame_jacobians(R, J_link, Jd_link, r, zeta):
    """J = W J_link and its rate blkdiag(omega^, omega^) J + W Jd_link, since W_dot = blkdiag(omega^, omega^) W."""
    J = frame_jacobian(R, J_link, r)
    omega = J[3:6] @ zeta  # world
    J_dot = frame_jacobian(R, Jd_link, r)
    J_dot[0:3] += cross_columns(omega, J[0:3])
    J_dot[3:6] += cross_columns(omega, J[3:6])
    return J, J_dot


@njit(cache=True, inline="always")
def frame_pose_value(R, o, r, R_f):
    """[p; q] of the frame: p = o + R r, q the quaternion of R R_f."""
    x = np.empty(7)
    x[0:3] = o + R @ r
    x[3:7] = rot_to_quat(R @ R_f)
    return x


@njit(cache=True, inline="always")
def pointing_value(R):
    """Pitch (nose up positive, NED) and yaw of the link's x axis d = R e_x."""
    d = R[:, 0]
    return np.array([np.arctan2(-d[2], np.hypot(d[0], d[1])), np.arctan2(d[1], d[0])])


@njit(cache=True)
def _pointing_rows(d, d_dot):
    """A = grad(d) (-d^), whose rows are d x grad_k, and A_dot, for pitch and yaw of the unit vector d
    (rho = |(d_x, d_y)|): grad pitch = [d_z d_x / rho, d_z d_y / rho, -rho], grad yaw = [-d_y, d_x, 0] / rho^2."""
    rho = np.sqrt(d[0] ** 2 + d[1] ** 2)
    rho_dot = (d[0] * d_dot[0] + d[1] * d_dot[1]) / rho
    g = np.empty((2, 3))  # the gradients and their rates
    g_dot = np.empty((2, 3))
    g[0, 0], g[0, 1], g[0, 2] = d[2] * d[0] / rho, d[2] * d[1] / rho, -rho
    g[1, 0], g[1, 1], g[1, 2] = -d[1] / rho**2, d[0] / rho**2, 0.0
    g_dot[0, 0] = (d_dot[2] * d[0] + d[2] * d_dot[0]) / rho - g[0, 0] * rho_dot / rho
    g_dot[0, 1] = (d_dot[2] * d[1] + d[2] * d_dot[1]) / rho - g[0, 1] * rho_dot / rho
    g_dot[0, 2] = -rho_dot
    g_dot[1, 0] = -d_dot[1] / rho**2 - 2 * g[1, 0] * rho_dot / rho
    g_dot[1, 1] = d_dot[0] / rho**2 - 2 * g[1, 1] * rho_dot / rho
    g_dot[1, 2] = 0.0
    A, A_dot = np.empty((2, 3)), np.empty((2, 3))
    for k in range(2):  # g (-d^) = (d x g)^T for a row g; its rate d_dot x g + d x g_dot
        for a in range(3):
            b, c = (a + 1) % 3, (a + 2) % 3
            A[k, a] = d[b] * g[k, c] - d[c] * g[k, b]
            A_dot[k, a] = d_dot[b] * g[k, c] - d_dot[c] * g[k, b] + d[b] * g_dot[k, c] - d[c] * g_dot[k, b]
    return A, A_dot


@njit(cache=True)
def pointing_jacobian(R, J_link):
    """Rows d(pitch, yaw)/dt = grad(d) d_dot with d_dot = omega x d = -d^ J_omega zeta."""
    A, _ = _pointing_rows(np.ascontiguousarray(R[:, 0]), np.zeros(3))
    return A @ (R @ J_link[3:6])


@njit(cache=True, inline="always")
def pointing_jacobians(R, J_link, Jd_link, zeta):
    """J = A J_omega and its rate A_dot J_omega + A J_omega_dot, J_omega = R J_link[3:6] the world angular
    Jacobian and J_omega_dot = omega^ J_omega + R Jd_link[3:6]."""
    d = np.ascontiguousarray(R[:, 0])
    J_omega = R @ J_link[3:6]
    omega = J_omega @ zeta
    J_omega_dot = cross_columns(omega, J_omega) + R @ Jd_link[3:6]
    A, A_dot = _pointing_rows(d, np.cross(omega, d))
    return A @ J_omega, A_dot @ J_omega + A @ J_omega_dot


@njit(cache=True, inline="always")
def pointing_error(x, x_d):
    """x - x_d with the yaw difference wrapped to [-pi, pi)."""
    e = x - x_d
    e[1] = (e[1] + np.pi) % (2 * np.pi) - np.pi
    return e


@njit(cache=True, inline="always")
def pose_error(x, x_d):
    """[p - p_d; orientation error of q against q_d] (``rotations.orientation_error``)."""
    e = np.empty(6)
    e[0:3] = x[0:3] - x_d[0:3]
    e[3:6] = orientation_error(np.ascontiguousarray(x[3:7]), np.ascontiguousarray(x_d[3:7]))
    return e


# ------------------------------------------------------------------------------------------------
# The stack


@njit(cache=True, inline="always")
def stack_values(tasks, s, xi):
    """x = [x_1; ...; x_q] (values, each in its task's representation) at the terms s."""
    q = tasks.code.shape[0]
    x = np.empty(tasks.value_offset[q])
    for i in range(q):
        a, b, k = tasks.value_offset[i], tasks.value_offset[i + 1], tasks.link[i]
        code = tasks.code[i]
        if code == CG_MOMENTUM:
            x[a:b] = s.p_cg
        elif code == FRAME_POSE:
            x[a:b] = frame_pose_value(s.R[k], s.o[k], tasks.point[i], tasks.rotation[i])
        elif code == FRAME_POSITION:
            x[a:b] = s.o[k] + s.R[k] @ tasks.point[i]
        elif code == LINK_POINTING:
            x[a:b] = pointing_value(s.R[k])
        else:
            for j in range(b - a):
                x[a + j] = xi[7 + tasks.joints[i, j]]
    return x


@njit(cache=True, inline="always")
def stack_errors(tasks, x, x_d):
    """x_tilde = [x_tilde_1; ...; x_tilde_q] (eq. 31), task-velocity sized: for the CG task
    [p_cg_tilde; 0], as in the remark after (35)."""
    q = tasks.code.shape[0]
    x_tilde = np.zeros(tasks.offset[q])
    for i in range(q):
        a, b = tasks.value_offset[i], tasks.value_offset[i + 1]
        r = tasks.offset[i]
        code = tasks.code[i]
        if code == FRAME_POSE:
            x_tilde[r:r + 6] = pose_error(x[a:b], x_d[a:b])
        elif code == LINK_POINTING:
            x_tilde[r:r + 2] = pointing_error(x[a:b], x_d[a:b])
        else:  # CG (p_cg_tilde, the momentum rows stay 0), position, joint angles
            x_tilde[r:r + b - a] = x[a:b] - x_d[a:b]
    return x_tilde


@njit(cache=True, inline="always")
def task_jacobians(tasks, i, s, zeta):
    """J_i and J_i_dot (m_i x N) of task i at the terms s (``motion_terms.MotionTerms``)."""
    N = s.M.shape[0]
    k, code = tasks.link[i], tasks.code[i]
    if code == CG_MOMENTUM:
        return cg_momentum_jacobians(s.R[0], s.o[0], zeta[0:6], s.p_cg, s.p_cg_dot, s.M, s.M_dot, s.m_tot)
    if code == FRAME_POSE:
        return frame_jacobians(s.R[k], s.J[k], s.Jd[k], tasks.point[i], zeta)
    if code == FRAME_POSITION:
        J, J_dot = frame_jacobians(s.R[k], s.J[k], s.Jd[k], tasks.point[i], zeta)
        return np.ascontiguousarray(J[0:3]), np.ascontiguousarray(J_dot[0:3])
    if code == LINK_POINTING:
        return pointing_jacobians(s.R[k], s.J[k], s.Jd[k], zeta)
    m_i = tasks.offset[i + 1] - tasks.offset[i]  # joint angles: a constant selection
    J = np.zeros((m_i, N))
    for j in range(m_i):
        J[j, 6 + tasks.joints[i, j]] = 1.0
    return J, np.zeros((m_i, N))


@njit(cache=True, inline="always")
def stack_jacobians(tasks, s, zeta):
    """J_q^aug = [J_1; ...; J_q] (eq. 7) and its rate J_q^aug_dot."""
    N = s.M.shape[0]
    J_aug = np.empty((N, N))
    J_aug_dot = np.empty((N, N))
    for i in range(tasks.code.shape[0]):
        a, b = tasks.offset[i], tasks.offset[i + 1]
        J_aug[a:b], J_aug_dot[a:b] = task_jacobians(tasks, i, s, zeta)
    return J_aug, J_aug_dot
