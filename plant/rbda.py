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

from .spatial import (_JIT, congruence, crf_apply, crm, crm_apply, cross, fbar, mm, mtm, mtv, mv, quat_to_rot,
                      rot_axis, xform)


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
        E = mtm(rot_axis(model.axis[i], theta[i - 1]), model.E_tree[i])
        Xup[i] = xform(E, model.r_tree[i])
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
        R[i] = mm(R[j], np.ascontiguousarray(Xup[i, 0:3, 0:3].T))
        o[i] = o[j] + mv(R[j], model.r_tree[i])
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
        v[i] = mv(Xup[i], v[model.parent[i]]) + vJ[i]
    return v, vJ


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
    a[0] = zeta_dot[0:6]
    f[0] = mv(model.I[0], a[0]) + crf_apply(v[0], mv(model.I[0], v[0])) - f_ext[0]
    for i in range(1, nb):  # Pass 1: velocities, accelerations and link forces, base to tips
        aJ = np.zeros(6)
        aJ[3:6] = model.axis[i] * zeta_dot[5 + i]
        a[i] = mv(Xup[i], a[model.parent[i]]) + aJ + crm_apply(v[i], vJ[i])
        f[i] = mv(model.I[i], a[i]) + crf_apply(v[i], mv(model.I[i], v[i])) - f_ext[i]
    tau = np.zeros(5 + nb)
    for i in range(nb - 1, 0, -1):  # Pass 2: joint forces, tips to base
        tau[5 + i] = model.axis[i] @ f[i, 3:6]
        f[model.parent[i]] += mtv(Xup[i], f[i])
    tau[0:6] = f[0]
    return tau


@njit(**_JIT)
def crba(model: ModelArrays, Xup: np.ndarray) -> np.ndarray:
    """Composite rigid body algorithm: the joint-space inertia matrix M(theta) of eq. (1b)-(2)."""
    nb = model.parent.shape[0]
    N = 5 + nb
    IC = model.I.copy()
    for i in range(nb - 1, 0, -1):
        IC[model.parent[i]] += congruence(Xup[i], IC[i])
    M = np.zeros((N, N))
    M[0:6, 0:6] = IC[0]  # M_b
    for i in range(1, nb):
        S = np.zeros(6)
        S[3:6] = model.axis[i]
        F = mv(IC[i], S)
        M[5 + i, 5 + i] = S @ F
        j = i
        while model.parent[j] > 0:
            F = mtv(Xup[j], F)
            j = model.parent[j]
            M[5 + i, 5 + j] = model.axis[j] @ F[3:6]
            M[5 + j, 5 + i] = M[5 + i, 5 + j]
        F = mtv(Xup[j], F)  # to base coordinates: column of M_bm
        M[0:6, 5 + i] = F
        M[5 + i, 0:6] = F
    return M


@njit(**_JIT)
def aba(model: ModelArrays, Xup: np.ndarray, nu: np.ndarray, theta_dot: np.ndarray,
        tau_joint: np.ndarray, f_ext: np.ndarray) -> np.ndarray:
    """Articulated body algorithm for the floating base: zeta_dot = [nu_dot; theta_ddot] in O(n)."""
    nb = model.parent.shape[0]
    v, vJ = link_velocities(model, Xup, nu, theta_dot)
    c = np.zeros((nb, 6))
    IA = model.I.copy()
    pA = np.zeros((nb, 6))
    for i in range(nb):  # Pass 1: velocity-product accelerations and bias forces
        c[i] = crm_apply(v[i], vJ[i])
        pA[i] = crf_apply(v[i], mv(model.I[i], v[i])) - f_ext[i]
    U = np.zeros((nb, 6))
    d = np.zeros(nb)
    u = np.zeros(nb)
    for i in range(nb - 1, 0, -1):  # Pass 2: articulated-body inertias, tips to base
        S = np.zeros(6)
        S[3:6] = model.axis[i]
        U[i] = mv(IA[i], S)
        d[i] = model.axis[i] @ U[i, 3:6]
        u[i] = tau_joint[i - 1] - model.axis[i] @ pA[i, 3:6]
        Ia = IA[i] - np.outer(U[i], U[i] / d[i])
        pa = pA[i] + mv(Ia, c[i]) + U[i] * (u[i] / d[i])
        p = model.parent[i]
        IA[p] += congruence(Xup[i], Ia)
        pA[p] += mtv(Xup[i], pa)
    zeta_dot = np.zeros(5 + nb)
    a = np.zeros((nb, 6))
    a[0] = -np.linalg.solve(IA[0], pA[0])  # Pass 3: accelerations, base to tips
    zeta_dot[0:6] = a[0]
    for i in range(1, nb):
        a[i] = mv(Xup[i], a[model.parent[i]]) + c[i]
        qdd = (u[i] - U[i] @ a[i]) / d[i]
        a[i, 3:6] += model.axis[i] * qdd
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
    J = np.zeros((nb, 6, N))
    Jd = np.zeros((nb, 6, N))
    for k in range(6):
        J[0, k, k] = 1.0
    for i in range(1, nb):
        p = model.parent[i]
        XJp = mm(Xup[i], J[p])
        vJ = np.zeros(6)
        vJ[3:6] = model.axis[i] * theta_dot[i - 1]
        J[i] = XJp
        J[i, 3:6, 5 + i] += model.axis[i]
        Jd[i] = mm(Xup[i], Jd[p]) - mm(crm(vJ), XJp)
    return J, Jd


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
    for i in range(nb):
        v = mv(J[i], zeta)
        C += mtm(J[i], mm(model.I[i], Jd[i]) + mm(fbar(mv(model.I[i], v)), J[i]))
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
    for i in range(nb):
        down = R[i][2, :]  # world z axis in link coordinates
        fg = model.mass[i] * g * down
        fb = -rho * g * model.volume[i] * down
        f[i, 0:3] += fg + fb
        f[i, 3:6] += cross(model.cg[i], fg) + cross(model.cb[i], fb)
        r = model.r_d[i]
        vr = v[i].copy()
        vr[0:3] -= mtv(R[i], current)
        vd = np.empty(6)  # velocity at the damping point
        vd[0:3] = vr[0:3] + cross(vr[3:6], r)
        vd[3:6] = vr[3:6]
        fd = -mv(model.D_lin[i], vd) - model.D_quad[i] * np.abs(vd) * vd
        f[i, 0:3] += fd[0:3]
        f[i, 3:6] += fd[3:6] + cross(r, fd[0:3])
    for k in range(tau_thr.shape[0]):
        i = model.thr_link[k]
        ft = model.thr_dir[k] * tau_thr[k]
        f[i, 0:3] += ft
        f[i, 3:6] += cross(model.thr_pos[k], ft)
    return f
