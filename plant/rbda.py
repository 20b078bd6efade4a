"""Recursive multibody algorithms over 6x6 spatial quantities (compiled with numba).

One function per algorithm, named as in Featherstone's *Rigid Body Dynamics Algorithms* (2008):
``forward_kinematics``, ``rnea`` (recursive Newton-Euler), ``crba`` (composite rigid body),
``aba`` (articulated body), plus ``link_jacobians`` and ``coriolis_matrix``. The link inertias are
6x6 generalised inertias that may include added mass (Schmidt-Didlaukies et al., 2018), so the same
recursions give eq. (1b) of the paper with added mass:

    M(theta) zeta_dot + C(theta, zeta) zeta + D(theta, zeta) zeta + g(eta) = B(theta) u      (1b)

Conventions: see ``uvms.plant.spatial`` ([v; w] order). Body 0 is the floating base with
body-fixed velocity nu; body i >= 1 is attached to ``parent[i] < i`` by revolute joint i, whose
coordinate is ``theta[i-1]`` and generalised-velocity index ``5 + i``. External forces ``f_ext`` are
per-link spatial forces in link coordinates at the link origin (thrust, damping, restoring).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from .spatial import (_JIT, congruence_add, crf_apply_to, crm_apply_to, fbar, joint_xform_to, mtv, mtv_add, mv_add,
                      mv_to, quat_to_rot, spd_solve6)


class ModelArrays(NamedTuple):
    """The multibody model as plain arrays (what the compiled kernels take)."""

    parent: np.ndarray  # (nb,) int64, parent[0] = -1
    E_tree: np.ndarray  # (nb, 3, 3) rotation parent axes -> joint axes at theta = 0
    r_tree: np.ndarray  # (nb, 3) joint origin in parent coordinates
    axis: np.ndarray  # (nb, 3) unit joint axis in child coordinates (row 0 unused)
    I: np.ndarray  # (nb, 6, 6) generalised inertia at link origin (rigid + added mass)
    mass: np.ndarray  # (nb,) rigid-body mass
    cg: np.ndarray  # (nb, 3) centre of gravity in link coordinates
    volume: np.ndarray  # (nb,) displaced volume
    cb: np.ndarray  # (nb, 3) centre of buoyancy in link coordinates
    D_lin: np.ndarray  # (nb, 6, 6) linear damping at r_d (link axes)
    D_quad: np.ndarray  # (nb, 6) quadratic damping coefficients at r_d (link axes)
    r_d: np.ndarray  # (nb, 3) point at which damping acts, link coordinates
    thr_link: np.ndarray  # (m,) int64 link index of each thruster
    thr_pos: np.ndarray  # (m, 3) thruster position, link coordinates
    thr_dir: np.ndarray  # (m, 3) unit thrust direction, link coordinates
    env: np.ndarray  # (2,) [gravity acceleration (NED, +z down), fluid density]


@njit(**_JIT)
def joint_transforms(model: ModelArrays, theta: np.ndarray) -> np.ndarray:
    """Xup[i] = i_X_parent(i) for every joint (Xup[0] is the identity)."""
    nb = model.parent.shape[0]
    Xup = np.zeros((nb, 6, 6))
    for k in range(6):
        Xup[0, k, k] = 1.0
    for i in range(1, nb):
        joint_xform_to(Xup[i], model.axis[i], theta[i - 1], model.E_tree[i], model.r_tree[i])
    return Xup


@njit(**_JIT)
def forward_kinematics(model: ModelArrays, Xup: np.ndarray, p: np.ndarray, quat: np.ndarray):
    """World rotation R[i] (link axes to world axes) and origin position o[i] of every link."""
    nb = model.parent.shape[0]
    R = np.zeros((nb, 3, 3))
    o = np.zeros((nb, 3))
    R[0] = quat_to_rot(quat)
    o[0] = p
    for i in range(1, nb):
        j = model.parent[i]
        for a in range(3):  # R_i = R_j E_i^T, o_i = o_j + R_j r_i
            for b in range(3):
                R[i, a, b] = R[j, a, 0] * Xup[i, b, 0] + R[j, a, 1] * Xup[i, b, 1] + R[j, a, 2] * Xup[i, b, 2]
            o[i, a] = o[j, a] + R[j, a, 0] * model.r_tree[i, 0] + R[j, a, 1] * model.r_tree[i, 1] \
                + R[j, a, 2] * model.r_tree[i, 2]
    return R, o


@njit(**_JIT)
def link_velocities(model: ModelArrays, Xup: np.ndarray, nu: np.ndarray, theta_dot: np.ndarray):
    """Spatial velocity v[i] of every link (link coordinates) and the joint velocities vJ[i]."""
    nb = model.parent.shape[0]
    v = np.zeros((nb, 6))
    vJ = np.zeros((nb, 6))
    v[0] = nu
    for i in range(1, nb):
        vJ[i, 3:6] = model.axis[i] * theta_dot[i - 1]
        mv_to(v[i], Xup[i], v[model.parent[i]])
        v[i, 3:6] += vJ[i, 3:6]
    return v, vJ


@njit(**_JIT)
def centre_of_gravity(model: ModelArrays, R: np.ndarray, o: np.ndarray) -> np.ndarray:
    """sum_i m_i (o_i + R_i c_i) / sum_i m_i: the system's CG in world coordinates, from the link poses."""
    cg = np.zeros(3)
    total = 0.0
    for i in range(model.parent.shape[0]):
        m = model.mass[i]
        for r in range(3):
            cg[r] += m * (o[i, r] + R[i, r, 0] * model.cg[i, 0] + R[i, r, 1] * model.cg[i, 1] + R[i, r, 2] * model.cg[i, 2])
        total += m
    return cg / total


@njit(**_JIT)
def base_momentum(model: ModelArrays, Xup: np.ndarray, v: np.ndarray) -> np.ndarray:
    """h_b = sum_i 0_X*_i (I_i v_i): the spatial momentum of all links at the base origin, base
    coordinates, i.e. the first six rows of M zeta (eq. 16 before the shift to the CG), in O(n)."""
    nb = model.parent.shape[0]
    h = np.zeros((nb, 6))
    for i in range(nb):
        mv_to(h[i], model.I[i], v[i])
    for i in range(nb - 1, 0, -1):  # children before parents: accumulate towards the base
        mtv_add(h[model.parent[i]], Xup[i], h[i])
    return h[0].copy()


@njit(**_JIT)
def rnea(model: ModelArrays, Xup: np.ndarray, nu: np.ndarray, theta_dot: np.ndarray,
         zeta_dot: np.ndarray, f_ext: np.ndarray) -> np.ndarray:
    """Recursive Newton-Euler: the generalised force [f_base; tau] that produces zeta_dot.

    With zeta_dot = 0 and f_ext = 0 this is C(theta, zeta) zeta; with f_ext the damping and
    restoring forces it is the full bias C zeta + D zeta + g of eq. (1b).
    """
    nb = model.parent.shape[0]
    v, vJ = link_velocities(model, Xup, nu, theta_dot)
    a = np.zeros((nb, 6))
    f = np.zeros((nb, 6))
    h = np.empty(6)
    a[0] = zeta_dot[0:6]
    for i in range(nb):  # Pass 1: accelerations and link forces f_i = I a_i + v_i x* I v_i - f_ext
        if i > 0:
            mv_to(a[i], Xup[i], a[model.parent[i]])
            a[i, 3:6] += model.axis[i] * zeta_dot[5 + i]
            crm_apply_to(h, v[i], vJ[i])
            a[i] += h
        mv_to(h, model.I[i], v[i])
        crf_apply_to(f[i], v[i], h)
        mv_add(f[i], model.I[i], a[i])
        f[i] -= f_ext[i]
    tau = np.zeros(5 + nb)
    for i in range(nb - 1, 0, -1):  # Pass 2: joint forces, tips to base
        tau[5 + i] = model.axis[i] @ f[i, 3:6]
        mtv_add(f[model.parent[i]], Xup[i], f[i])
    tau[0:6] = f[0]
    return tau


@njit(**_JIT)
def crba(model: ModelArrays, Xup: np.ndarray) -> np.ndarray:
    """Composite rigid body algorithm: the joint-space inertia matrix M(theta) of eq. (1b)-(2)."""
    nb = model.parent.shape[0]
    N = 5 + nb
    IC = model.I.copy()
    work = np.empty((6, 6))
    for i in range(nb - 1, 0, -1):
        congruence_add(IC[model.parent[i]], Xup[i], IC[i], work)
    M = np.zeros((N, N))
    M[0:6, 0:6] = IC[0]  # M_b
    F = np.empty(6)
    for i in range(1, nb):
        S = np.zeros(6)
        S[3:6] = model.axis[i]
        mv_to(F, IC[i], S)
        M[5 + i, 5 + i] = S @ F
        j = i
        while j > 0:
            F = mtv(Xup[j], F)
            j = model.parent[j]
            if j > 0:
                M[5 + i, 5 + j] = model.axis[j] @ F[3:6]
                M[5 + j, 5 + i] = M[5 + i, 5 + j]
        M[0:6, 5 + i] = F  # column of M_bm, in base coordinates
        M[5 + i, 0:6] = F
    return M


@njit(**_JIT)
def aba(model: ModelArrays, Xup: np.ndarray, v: np.ndarray, vJ: np.ndarray, tau_joint: np.ndarray,
        f_ext: np.ndarray) -> np.ndarray:
    """Articulated body algorithm for the floating base: zeta_dot = [nu_dot; theta_ddot] in O(n).

    Takes the link velocities v and joint velocities vJ of ``link_velocities``.
    """
    nb = model.parent.shape[0]
    c = np.zeros((nb, 6))
    IA = model.I.copy()
    pA = np.zeros((nb, 6))
    h = np.empty(6)
    for i in range(nb):  # Pass 1: velocity-product accelerations c_i and bias forces pA_i
        crm_apply_to(c[i], v[i], vJ[i])
        mv_to(h, model.I[i], v[i])
        crf_apply_to(pA[i], v[i], h)
        for k in range(6):
            pA[i, k] -= f_ext[i, k]
    U = np.zeros((nb, 6))
    d = np.zeros(nb)
    u = np.zeros(nb)
    Ia = np.empty((6, 6))
    pa = np.empty(6)
    work = np.empty((6, 6))
    for i in range(nb - 1, 0, -1):  # Pass 2: articulated-body inertias, tips to base
        s = model.axis[i]
        for k in range(6):  # U_i = IA_i S_i with S_i = [0; axis]
            U[i, k] = IA[i, k, 3] * s[0] + IA[i, k, 4] * s[1] + IA[i, k, 5] * s[2]
        d[i] = s[0] * U[i, 3] + s[1] * U[i, 4] + s[2] * U[i, 5]
        u[i] = tau_joint[i - 1] - (s[0] * pA[i, 3] + s[1] * pA[i, 4] + s[2] * pA[i, 5])
        for r in range(6):
            for k in range(6):
                Ia[r, k] = IA[i, r, k] - U[i, r] * U[i, k] / d[i]
        mv_to(pa, Ia, c[i])
        for k in range(6):
            pa[k] += pA[i, k] + U[i, k] * (u[i] / d[i])
        p = model.parent[i]
        congruence_add(IA[p], Xup[i], Ia, work)
        mtv_add(pA[p], Xup[i], pa)
    zeta_dot = np.zeros(5 + nb)
    a = np.zeros((nb, 6))
    a[0] = -spd_solve6(IA[0], pA[0])  # Pass 3: accelerations, base to tips
    zeta_dot[0:6] = a[0]
    for i in range(1, nb):
        mv_to(a[i], Xup[i], a[model.parent[i]])
        qdd = u[i]
        for k in range(6):
            a[i, k] += c[i, k]
            qdd -= U[i, k] * a[i, k]
        qdd /= d[i]
        for k in range(3):
            a[i, 3 + k] += model.axis[i, k] * qdd
        zeta_dot[5 + i] = qdd
    return zeta_dot


@njit(**_JIT)
def link_jacobians(model: ModelArrays, Xup: np.ndarray, theta_dot: np.ndarray):
    """Body Jacobians J[i] (v_i = J[i] zeta, link coordinates) and their time derivatives.

    J_i = i_X_p J_p + S_i e_i, and since d/dt(i_X_p) = -(S_i theta_dot_i) x i_X_p,
    Jdot_i = i_X_p Jdot_p - crm(S_i theta_dot_i) i_X_p J_p.
    """
    nb = model.parent.shape[0]
    N = 5 + nb
    J = body_jacobians(model, Xup)
    Jd = np.zeros((nb, 6, N))
    for i in range(1, nb):
        p = model.parent[i]
        w = model.axis[i] * theta_dot[i - 1]  # joint angular velocity; crm([0; w]) = [[w^, 0], [0, w^]]
        for c in range(5 + i):
            XJ = np.empty(6)  # (i_X_p J_p)[:, c] = J_i[:, c] for c < 5 + i
            for r in range(6):
                XJ[r] = J[i, r, c]
            for r in range(6):
                acc = 0.0
                for k in range(6):
                    acc += Xup[i, r, k] * Jd[p, k, c]
                Jd[i, r, c] = acc
            for b in (0, 3):  # - crm(vJ) XJ, blockwise w x (.)
                Jd[i, b + 0, c] -= w[1] * XJ[b + 2] - w[2] * XJ[b + 1]
                Jd[i, b + 1, c] -= w[2] * XJ[b + 0] - w[0] * XJ[b + 2]
                Jd[i, b + 2, c] -= w[0] * XJ[b + 1] - w[1] * XJ[b + 0]
    return J, Jd


@njit(**_JIT)
def body_jacobians(model: ModelArrays, Xup: np.ndarray) -> np.ndarray:
    """Body Jacobians J[i] alone (``link_jacobians`` without the time derivatives)."""
    nb = model.parent.shape[0]
    N = 5 + nb
    J = np.zeros((nb, 6, N))
    for k in range(6):
        J[0, k, k] = 1.0
    for i in range(1, nb):
        p = model.parent[i]
        for r in range(6):
            for c in range(5 + i):  # J_p has no entries past column 5 + p < 5 + i (tree order)
                acc = 0.0
                for k in range(6):
                    acc += Xup[i, r, k] * J[p, k, c]
                J[i, r, c] = acc
        for k in range(3):
            J[i, 3 + k, 5 + i] += model.axis[i, k]
    return J


@njit(**_JIT)
def coriolis_matrix(model: ModelArrays, J: np.ndarray, Jd: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """C(theta, zeta) with M_dot - 2C skew-symmetric (Section 2 of the paper).

    C = sum_i J_i^T (I_i Jdot_i + fbar(I_i v_i) J_i): fbar is skew, so
    M_dot - 2C = sum_i (Jdot_i^T I_i J_i - J_i^T I_i Jdot_i) - 2 sum_i J_i^T fbar J_i is skew.
    For added mass, fbar(I v) is Fossen's C_A(nu) (Kirchhoff's equations).
    """
    nb = J.shape[0]
    N = J.shape[2]
    C = np.zeros((N, N))
    v = np.empty(6)
    h = np.empty(6)
    W = np.empty((6, N))
    for i in range(nb):
        mv_to(v, J[i], zeta)
        mv_to(h, model.I[i], v)
        Fb = fbar(h)
        for r in range(6):  # W = I_i Jdot_i + fbar(I_i v_i) J_i
            for c in range(N):
                acc = 0.0
                for k in range(6):
                    acc += model.I[i, r, k] * Jd[i, k, c] + Fb[r, k] * J[i, k, c]
                W[r, c] = acc
        for r in range(N):  # C += J_i^T W
            for c in range(N):
                acc = 0.0
                for k in range(6):
                    acc += J[i, k, r] * W[k, c]
                C[r, c] += acc
    return C


@njit(**_JIT)
def external_forces(model: ModelArrays, R: np.ndarray, v: np.ndarray, tau_thr: np.ndarray,
                    current: np.ndarray) -> np.ndarray:
    """Per-link spatial forces (link coordinates, at the link origin): thrust, damping, restoring.

    Damping acts on the velocity relative to a constant current (world frame); restoring forces
    are gravity at the CG and buoyancy rho g V at the centre of buoyancy (NED, z down).
    """
    nb = model.parent.shape[0]
    f = np.zeros((nb, 6))
    g, rho = model.env[0], model.env[1]
    fd = np.empty(6)
    vd = np.empty(6)
    for i in range(nb):
        # restoring: weight m g at the CG, buoyancy -rho g V at the CB, along world z (down)
        w, b = model.mass[i] * g, -rho * g * model.volume[i]
        down = R[i, 2]  # world z axis in link coordinates
        cg, cb = model.cg[i], model.cb[i]
        for k in range(3):
            f[i, k] += (w + b) * down[k]
        f[i, 3] += w * (cg[1] * down[2] - cg[2] * down[1]) + b * (cb[1] * down[2] - cb[2] * down[1])
        f[i, 4] += w * (cg[2] * down[0] - cg[0] * down[2]) + b * (cb[2] * down[0] - cb[0] * down[2])
        f[i, 5] += w * (cg[0] * down[1] - cg[1] * down[0]) + b * (cb[0] * down[1] - cb[1] * down[0])
        # damping: -(D_lin + D_quad |v_r|) v_r at the damping point, v_r relative to the current
        r = model.r_d[i]
        for k in range(3):
            vd[k] = v[i, k] - (R[i, 0, k] * current[0] + R[i, 1, k] * current[1] + R[i, 2, k] * current[2])
            vd[3 + k] = v[i, 3 + k]
        wx, wy, wz = vd[3], vd[4], vd[5]
        vd[0] += wy * r[2] - wz * r[1]
        vd[1] += wz * r[0] - wx * r[2]
        vd[2] += wx * r[1] - wy * r[0]
        mv_to(fd, model.D_lin[i], vd)
        for k in range(6):
            fd[k] = -fd[k] - model.D_quad[i, k] * abs(vd[k]) * vd[k]
            f[i, k] += fd[k]
        f[i, 3] += r[1] * fd[2] - r[2] * fd[1]
        f[i, 4] += r[2] * fd[0] - r[0] * fd[2]
        f[i, 5] += r[0] * fd[1] - r[1] * fd[0]
    for k in range(tau_thr.shape[0]):  # thrust tau_k along its direction at its position
        i = model.thr_link[k]
        d, pos, t = model.thr_dir[k], model.thr_pos[k], tau_thr[k]
        f[i, 0] += t * d[0]
        f[i, 1] += t * d[1]
        f[i, 2] += t * d[2]
        f[i, 3] += t * (pos[1] * d[2] - pos[2] * d[1])
        f[i, 4] += t * (pos[2] * d[0] - pos[0] * d[2])
        f[i, 5] += t * (pos[0] * d[1] - pos[1] * d[0])
    return f


@njit(**_JIT)
def damping_matrix(model: ModelArrays, J: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """D(theta, zeta) with D(theta, zeta) zeta the damping forces of eq. (1b) in still water.

    Per link, the damping point velocity is v_d = T_d v_i with T_d = [[I, -r^], [0, I]], the force
    there -(D_lin + diag(D_quad |v_d|)) v_d, so D = sum_i J_i^T T_d^T (D_lin + diag(D_quad |v_d|)) T_d J_i.
    """
    nb = J.shape[0]
    N = J.shape[2]
    D = np.zeros((N, N))
    TJ = np.empty((6, N))
    DTJ = np.empty((6, N))
    vd = np.empty(6)
    for i in range(nb):
        r = model.r_d[i]
        for c in range(N):  # T_d J_i: linear rows v - r x w = v + w x r
            w0, w1, w2 = J[i, 3, c], J[i, 4, c], J[i, 5, c]
            TJ[0, c] = J[i, 0, c] + w1 * r[2] - w2 * r[1]
            TJ[1, c] = J[i, 1, c] + w2 * r[0] - w0 * r[2]
            TJ[2, c] = J[i, 2, c] + w0 * r[1] - w1 * r[0]
            TJ[3, c], TJ[4, c], TJ[5, c] = w0, w1, w2
        mv_to(vd, TJ, zeta)
        for k in range(6):
            for c in range(N):
                acc = model.D_quad[i, k] * abs(vd[k]) * TJ[k, c]
                for l in range(6):
                    acc += model.D_lin[i, k, l] * TJ[l, c]
                DTJ[k, c] = acc
        for a in range(N):
            for c in range(N):
                acc = 0.0
                for k in range(6):
                    acc += TJ[k, a] * DTJ[k, c]
                D[a, c] += acc
    return D
