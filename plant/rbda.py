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

The water's frame. Added mass and damping act on the motion relative to the water. In a uniform
current (world velocity V_c(t), acceleration a_c) the recursions therefore run on the velocities
relative to the water, zeta_r = zeta - [R_0^T V_c; 0] (the current is the same translation in every
link's frame, so link_velocities(zeta_r) gives every link's relative velocity). That frame is
inertial when the current is constant (Galilean invariance: eq. (1b) holds there unchanged, which is
Fossen's M_A nu_r_dot + C_A(nu_r) nu_r form for every link in spatial form); when the current
accelerates, the frame's inertial force -m a_c and the Froude-Krylov force rho V a_c of the pressure
gradient that accelerates the water act like gravity: weight and buoyancy under the apparent gravity
g e_z - a_c (``apparent_gravity``).

Transforms: ``Xup[i] = i_X_parent(i)`` is applied by its blocks (E, r) with the value-style helpers of
``uvms.plant.spatial``; the recursions read E from the rotations of ``joint_rotations`` (what the
plant's kernels pass) or from the full 6x6 ``joint_transforms`` alike, and r from ``r_tree``. The
algorithms of an evaluation of eq. (1b) are inlined into the compiled entry points that call them
(``_INLINE``): numba would otherwise reference-count every array of the model at each call.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from .spatial import (_INLINE, _JIT, add6, add_row6, crf6, crm6, cross3, fbar, inertia6, matvec6, mv_to, quat_to_rot,
                      row6, scale6, set_row6, spd_solve6, sub6, xforce_t, xinertia_t_add, xmotion)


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
    I_rb: np.ndarray  # (nb, 6, 6) the rigid-body part of I (I - I_rb is the added mass)


# ----------------------------------------------------------------------------------------------
# The model across the Python/compiled boundary. numba's dispatcher types a named tuple of 17 arrays
# in Python (about 2.5 us a call); a plain tuple of six arrays grouped by shape is typed in C, and
# ``unpack`` gives the named arrays back as slices of them (no copy, no reshape) in compiled code.


def pack(a: ModelArrays) -> tuple:
    """ModelArrays as six arrays: the (k, 6, 6) blocks [I; D_lin; I_rb], E_tree, D_quad, the (k, 3)
    rows [r_tree; axis; cg; cb; r_d; thr_pos; thr_dir], the scalars [mass; volume; env] and the
    integers [parent; thr_link]."""
    f = lambda x: np.ascontiguousarray(x, dtype=float)  # noqa: E731
    return (f(np.concatenate([a.I, a.D_lin, a.I_rb])), f(a.E_tree), f(a.D_quad),
            f(np.concatenate([a.r_tree, a.axis, a.cg, a.cb, a.r_d, a.thr_pos.reshape(-1, 3), a.thr_dir.reshape(-1, 3)])),
            f(np.concatenate([a.mass, a.volume, a.env])),
            np.ascontiguousarray(np.concatenate([a.parent, a.thr_link]), dtype=np.int64))


@njit(**_JIT)
def unpack(packed) -> ModelArrays:
    """The ModelArrays of a ``pack`` tuple (slices of its arrays)."""
    b66, E_tree, D_quad, b3, b1, ints = packed
    nb = E_tree.shape[0]
    m = ints.shape[0] - nb
    return ModelArrays(ints[0:nb], E_tree, b3[0:nb], b3[nb:2 * nb], b66[0:nb], b1[0:nb], b3[2 * nb:3 * nb],
                       b1[nb:2 * nb], b3[3 * nb:4 * nb], b66[nb:2 * nb], D_quad, b3[4 * nb:5 * nb], ints[nb:nb + m],
                       b3[5 * nb:5 * nb + m], b3[5 * nb + m:5 * nb + 2 * m], b1[2 * nb:2 * nb + 2], b66[2 * nb:3 * nb])


# ----------------------------------------------------------------------------------------------
# Kinematics


@njit(**_INLINE)
def joint_rotations(model: ModelArrays, theta: np.ndarray, E=None) -> np.ndarray:
    """E[i]: the rotation block of i_X_parent(i), E = Rot(axis, theta)^T E_tree (Rodrigues); E[0] = 1.

    The recursions below read a transform by its blocks (E[i], r_tree[i]), so they take this array or
    the full (nb, 6, 6) ``joint_transforms`` alike (``Xup`` in their signatures)."""
    nb = model.parent.shape[0]
    if E is None:
        E = np.empty((nb, 3, 3))
    for a in range(3):
        for b in range(3):
            E[0, a, b] = 1.0 if a == b else 0.0
    for i in range(1, nb):
        x, y, z = model.axis[i, 0], model.axis[i, 1], model.axis[i, 2]
        c, s = np.cos(theta[i - 1]), np.sin(theta[i - 1])
        t = 1.0 - c
        R = ((c + t * x * x, t * x * y - s * z, t * x * z + s * y),  # Rot(axis, theta), rows
             (t * x * y + s * z, c + t * y * y, t * y * z - s * x),
             (t * x * z - s * y, t * y * z + s * x, c + t * z * z))
        for a in range(3):  # E[a, b] = sum_k R[k][a] E_tree[k, b]
            for b in range(3):
                E[i, a, b] = R[0][a] * model.E_tree[i, 0, b] + R[1][a] * model.E_tree[i, 1, b] \
                    + R[2][a] * model.E_tree[i, 2, b]
    return E


@njit(**_JIT)
def joint_transforms(model: ModelArrays, theta: np.ndarray) -> np.ndarray:
    """Xup[i] = i_X_parent(i) = [[E, -E r^], [0, E]] for every joint (Xup[0] is the identity), with
    E of ``joint_rotations`` and r = r_tree[i]."""
    nb = model.parent.shape[0]
    E = joint_rotations(model, theta)
    Xup = np.zeros((nb, 6, 6))
    for i in range(nb):
        rx, ry, rz = model.r_tree[i, 0], model.r_tree[i, 1], model.r_tree[i, 2]
        for a in range(3):
            e0, e1, e2 = E[i, a, 0], E[i, a, 1], E[i, a, 2]
            Xup[i, a, 0], Xup[i, a, 1], Xup[i, a, 2] = e0, e1, e2
            Xup[i, 3 + a, 3], Xup[i, 3 + a, 4], Xup[i, 3 + a, 5] = e0, e1, e2
            Xup[i, a, 3] = e2 * ry - e1 * rz  # -E r^: row a is r x E[a]
            Xup[i, a, 4] = e0 * rz - e2 * rx
            Xup[i, a, 5] = e1 * rx - e0 * ry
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


@njit(**_INLINE)
def apparent_gravity(model: ModelArrays, Xup: np.ndarray, quat: np.ndarray, a_c: np.ndarray, gl=None) -> np.ndarray:
    """g_i: the apparent gravity g e_z - a_c (NED, m/s^2) in every link's coordinates, a_c the water's
    acceleration (zero in still water or a constant current). g_0 = R_0^T (g e_z - a_c), g_i = E_i g_p."""
    nb = model.parent.shape[0]
    if gl is None:
        gl = np.empty((nb, 3))
    w, x, y, z = quat[0], quat[1], quat[2], quat[3]
    gw0, gw1, gw2 = -a_c[0], -a_c[1], model.env[0] - a_c[2]
    # g_0 = R_0^T g_w (R_0 = quat_to_rot(q), written out to allocate nothing)
    gl[0, 0] = (1 - 2 * (y * y + z * z)) * gw0 + 2 * (x * y + w * z) * gw1 + 2 * (x * z - w * y) * gw2
    gl[0, 1] = 2 * (x * y - w * z) * gw0 + (1 - 2 * (x * x + z * z)) * gw1 + 2 * (y * z + w * x) * gw2
    gl[0, 2] = 2 * (x * z + w * y) * gw0 + 2 * (y * z - w * x) * gw1 + (1 - 2 * (x * x + y * y)) * gw2
    for i in range(1, nb):
        p = model.parent[i]
        for a in range(3):
            gl[i, a] = Xup[i, a, 0] * gl[p, 0] + Xup[i, a, 1] * gl[p, 1] + Xup[i, a, 2] * gl[p, 2]
    return gl


@njit(**_INLINE)
def link_velocities(model: ModelArrays, Xup: np.ndarray, nu: np.ndarray, theta_dot: np.ndarray, v=None, vJ=None):
    """Spatial velocity v[i] of every link (link coordinates) and the joint velocities vJ[i]:
    v_i = i_X_p v_p + S_i theta_dot_i, vJ_i = S_i theta_dot_i = [0; axis_i theta_dot_i]."""
    nb = model.parent.shape[0]
    if v is None:
        v = np.empty((nb, 6))
    if vJ is None:
        vJ = np.empty((nb, 6))
    for k in range(6):
        v[0, k] = nu[k]
        vJ[0, k] = 0.0
    for i in range(1, nb):
        for k in range(3):
            vJ[i, k] = 0.0
            vJ[i, 3 + k] = model.axis[i, k] * theta_dot[i - 1]
        set_row6(v, i, add6(xmotion(Xup, model.r_tree, i, row6(v, model.parent[i])), row6(vJ, i)))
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
def base_momentum_of(model: ModelArrays, Xup: np.ndarray, v: np.ndarray, I: np.ndarray) -> np.ndarray:
    """h_b = sum_i 0_X*_i (I[i] v_i): the spatial momentum of the links with inertias I, at the base
    origin, base coordinates, in O(n)."""
    nb = model.parent.shape[0]
    h = np.empty((nb, 6))
    for i in range(nb):
        set_row6(h, i, inertia6(I, i, row6(v, i)))
    for i in range(nb - 1, 0, -1):  # children before parents: accumulate towards the base
        add_row6(h, model.parent[i], xforce_t(Xup, model.r_tree, i, row6(h, i)))
    return h[0].copy()


@njit(**_JIT)
def base_momentum(model: ModelArrays, Xup: np.ndarray, v: np.ndarray) -> np.ndarray:
    """h_b of all links with their generalised inertias: the first six rows of M zeta (eq. 16 before
    the shift to the CG)."""
    return base_momentum_of(model, Xup, v, model.I)


# ----------------------------------------------------------------------------------------------
# Dynamics


@njit(**_JIT)
def rnea(model: ModelArrays, Xup: np.ndarray, nu: np.ndarray, theta_dot: np.ndarray,
         zeta_dot: np.ndarray, f_ext: np.ndarray) -> np.ndarray:
    """Recursive Newton-Euler: the generalised force [f_base; tau] that produces zeta_dot.

    With zeta_dot = 0 and f_ext = 0 this is C(theta, zeta) zeta; with f_ext the damping and
    restoring forces it is the full bias C zeta + D zeta + g of eq. (1b).
    """
    nb = model.parent.shape[0]
    v, vJ = link_velocities(model, Xup, nu, theta_dot)
    a = np.empty((nb, 6))
    f = np.empty((nb, 6))
    for k in range(6):
        a[0, k] = zeta_dot[k]
    for i in range(nb):  # Pass 1: a_i = X_i a_p + S_i qdd_i + v_i x vJ_i;  f_i = I a_i + v_i x* I v_i - f_ext
        if i > 0:
            ai = add6(xmotion(Xup, model.r_tree, i, row6(a, model.parent[i])), crm6(row6(v, i), row6(vJ, i)))
            qdd = zeta_dot[5 + i]
            set_row6(a, i, (ai[0], ai[1], ai[2], ai[3] + model.axis[i, 0] * qdd, ai[4] + model.axis[i, 1] * qdd,
                            ai[5] + model.axis[i, 2] * qdd))
        vi = row6(v, i)
        fi = add6(inertia6(model.I, i, row6(a, i)), crf6(vi, inertia6(model.I, i, vi)))
        set_row6(f, i, sub6(fi, row6(f_ext, i)))
    tau = np.zeros(5 + nb)
    for i in range(nb - 1, 0, -1):  # Pass 2: tau_i = S_i^T f_i, f_p += X_i^T f_i, tips to base
        tau[5 + i] = model.axis[i, 0] * f[i, 3] + model.axis[i, 1] * f[i, 4] + model.axis[i, 2] * f[i, 5]
        add_row6(f, model.parent[i], xforce_t(Xup, model.r_tree, i, row6(f, i)))
    for k in range(6):
        tau[k] = f[0, k]
    return tau


@njit(**_JIT)
def crba(model: ModelArrays, Xup: np.ndarray) -> np.ndarray:
    """Composite rigid body algorithm: the joint-space inertia matrix M(theta) of eq. (1b)-(2)."""
    nb = model.parent.shape[0]
    N = 5 + nb
    IC = model.I.copy()
    work = np.empty((6, 3, 3))
    for i in range(nb - 1, 0, -1):  # I^c_p += X_i^T I^c_i X_i
        xinertia_t_add(IC, model.parent[i], Xup, model.r_tree, i, IC[i], work)
    M = np.zeros((N, N))
    for r in range(6):
        for c in range(6):
            M[r, c] = IC[0, r, c]  # M_b
    for i in range(1, nb):
        s0, s1, s2 = model.axis[i, 0], model.axis[i, 1], model.axis[i, 2]
        F = (IC[i, 0, 3] * s0 + IC[i, 0, 4] * s1 + IC[i, 0, 5] * s2,  # F = I^c_i S_i
             IC[i, 1, 3] * s0 + IC[i, 1, 4] * s1 + IC[i, 1, 5] * s2,
             IC[i, 2, 3] * s0 + IC[i, 2, 4] * s1 + IC[i, 2, 5] * s2,
             IC[i, 3, 3] * s0 + IC[i, 3, 4] * s1 + IC[i, 3, 5] * s2,
             IC[i, 4, 3] * s0 + IC[i, 4, 4] * s1 + IC[i, 4, 5] * s2,
             IC[i, 5, 3] * s0 + IC[i, 5, 4] * s1 + IC[i, 5, 5] * s2)
        M[5 + i, 5 + i] = s0 * F[3] + s1 * F[4] + s2 * F[5]
        j = i
        while j > 0:  # F = X_j^T F up the path; M_ij = S_j^T F
            F = xforce_t(Xup, model.r_tree, j, F)
            j = model.parent[j]
            if j > 0:
                M[5 + i, 5 + j] = model.axis[j, 0] * F[3] + model.axis[j, 1] * F[4] + model.axis[j, 2] * F[5]
                M[5 + j, 5 + i] = M[5 + i, 5 + j]
        for k in range(6):  # column of M_bm, in base coordinates
            M[k, 5 + i] = F[k]
            M[5 + i, k] = F[k]
    return M


class ABAData(NamedTuple):
    """The articulated-body algorithm's per-link quantities (Pinocchio's Model/Data split): allocated once
    by ``aba_data`` and reused, so that an integrator's evaluations allocate nothing."""

    c: np.ndarray  # (nb, 6) velocity-product accelerations v_i x vJ_i
    IA: np.ndarray  # (nb, 6, 6) articulated-body inertias
    pA: np.ndarray  # (nb, 6) articulated bias forces
    U: np.ndarray  # (nb, 6) IA_i S_i
    d: np.ndarray  # (nb,) S_i^T U_i
    u: np.ndarray  # (nb,) tau_i - S_i^T pA_i
    a: np.ndarray  # (nb, 6) link accelerations
    Ia: np.ndarray  # (6, 6) IA_i - U_i U_i^T / d_i, passed to the parent
    work: np.ndarray  # (6, 3, 3) scratch of the inertia transform
    zeta_dot: np.ndarray  # (5 + nb,) the result


@njit(**_JIT)
def aba_data(nb: int) -> ABAData:
    """The work arrays of ``aba`` for nb bodies, in four allocations (each costs more than the views)."""
    vec = np.empty((4, nb, 6))
    mat = np.empty((nb + 1, 6, 6))
    num = np.empty(3 * nb + 5)
    return ABAData(vec[0], mat[0:nb], vec[1], vec[2], num[0:nb], num[nb:2 * nb], vec[3], mat[nb],
                   np.empty((6, 3, 3)), num[2 * nb:3 * nb + 5])


@njit(**_INLINE)
def aba(model: ModelArrays, Xup: np.ndarray, v: np.ndarray, vJ: np.ndarray, tau_joint: np.ndarray,
        f_ext: np.ndarray, data=None) -> np.ndarray:
    """Articulated body algorithm for the floating base: zeta_dot = [nu_dot; theta_ddot] in O(n).

    Takes the link velocities v and joint velocities vJ of ``link_velocities``; ``data`` (``aba_data``)
    holds the per-link quantities, and the result is ``data.zeta_dot`` when it is given.
    """
    nb = model.parent.shape[0]
    if data is None:
        data = aba_data(nb)
    c, IA, pA, U, d, u, a, Ia, work, zeta_dot = data
    for i in range(nb):  # Pass 1: c_i = v_i x vJ_i, pA_i = v_i x* I_i v_i - f_ext_i, IA_i = I_i
        vi = row6(v, i)
        set_row6(c, i, crm6(vi, row6(vJ, i)))
        set_row6(pA, i, sub6(crf6(vi, inertia6(model.I, i, vi)), row6(f_ext, i)))
        for r in range(6):
            for k in range(6):
                IA[i, r, k] = model.I[i, r, k]
    for i in range(nb - 1, 0, -1):  # Pass 2: articulated-body inertias, tips to base
        s0, s1, s2 = model.axis[i, 0], model.axis[i, 1], model.axis[i, 2]
        for k in range(6):  # U_i = IA_i S_i with S_i = [0; axis]
            U[i, k] = IA[i, k, 3] * s0 + IA[i, k, 4] * s1 + IA[i, k, 5] * s2
        d[i] = s0 * U[i, 3] + s1 * U[i, 4] + s2 * U[i, 5]
        u[i] = tau_joint[i - 1] - (s0 * pA[i, 3] + s1 * pA[i, 4] + s2 * pA[i, 5])
        inv_d = 1.0 / d[i]
        for r in range(6):  # Ia = IA_i - U_i U_i^T / d_i
            Ur = U[i, r] * inv_d
            for k in range(6):
                Ia[r, k] = IA[i, r, k] - Ur * U[i, k]
        # pa = pA_i + Ia c_i + U_i u_i / d_i
        pa = add6(add6(row6(pA, i), matvec6(Ia, row6(c, i))), scale6(row6(U, i), u[i] * inv_d))
        p = model.parent[i]
        xinertia_t_add(IA, p, Xup, model.r_tree, i, Ia, work)  # IA_p += X_i^T Ia X_i
        add_row6(pA, p, xforce_t(Xup, model.r_tree, i, pa))  # pA_p += X_i^T pa
    for k in range(6):  # Pass 3: accelerations, base to tips: IA_0 a_0 = -pA_0
        pA[0, k] = -pA[0, k]
    spd_solve6(IA[0], pA[0], Ia, a[0])
    for k in range(6):
        zeta_dot[k] = a[0, k]
    for i in range(1, nb):  # qdd_i = (u_i - U_i^T a'_i) / d_i, a'_i = X_i a_p + c_i, a_i = a'_i + S_i qdd_i
        ai = add6(xmotion(Xup, model.r_tree, i, row6(a, model.parent[i])), row6(c, i))
        qdd = (u[i] - (U[i, 0] * ai[0] + U[i, 1] * ai[1] + U[i, 2] * ai[2] + U[i, 3] * ai[3] + U[i, 4] * ai[4]
                       + U[i, 5] * ai[5])) / d[i]
        set_row6(a, i, (ai[0], ai[1], ai[2], ai[3] + model.axis[i, 0] * qdd, ai[4] + model.axis[i, 1] * qdd,
                        ai[5] + model.axis[i, 2] * qdd))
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
        w0, w1, w2 = model.axis[i, 0] * theta_dot[i - 1], model.axis[i, 1] * theta_dot[i - 1], \
            model.axis[i, 2] * theta_dot[i - 1]  # joint angular velocity; crm([0; w]) = [[w^, 0], [0, w^]]
        for c in range(5 + i):  # (i_X_p J_p)[:, c] = J_i[:, c] for c < 5 + i
            col = xmotion(Xup, model.r_tree, i, (Jd[p, 0, c], Jd[p, 1, c], Jd[p, 2, c], Jd[p, 3, c], Jd[p, 4, c],
                                                 Jd[p, 5, c]))
            for b in (0, 3):  # - crm(vJ) J_i[:, c], blockwise w x (.)
                x0, x1, x2 = J[i, b, c], J[i, b + 1, c], J[i, b + 2, c]
                Jd[i, b + 0, c] = col[b + 0] - (w1 * x2 - w2 * x1)
                Jd[i, b + 1, c] = col[b + 1] - (w2 * x0 - w0 * x2)
                Jd[i, b + 2, c] = col[b + 2] - (w0 * x1 - w1 * x0)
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
        for c in range(5 + i):  # J_p has no entries past column 5 + p < 5 + i (tree order)
            col = xmotion(Xup, model.r_tree, i, (J[p, 0, c], J[p, 1, c], J[p, 2, c], J[p, 3, c], J[p, 4, c], J[p, 5, c]))
            for r in range(6):
                J[i, r, c] = col[r]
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


# ----------------------------------------------------------------------------------------------
# External forces: thrust, damping, restoring


@njit(**_INLINE)
def link_forces(model: ModelArrays, gl: np.ndarray, v: np.ndarray, tau_thr: np.ndarray, f=None) -> np.ndarray:
    """Per-link spatial forces (link coordinates, at the link origin): thrust, damping, restoring.

    ``v`` are the link velocities relative to the water, ``gl`` the apparent gravity in link
    coordinates (``apparent_gravity``): weight m g_i at the CG and buoyancy -rho V g_i at the centre of
    buoyancy; damping -(D_lin + D_quad |v_d|) v_d at the damping point r_d.
    """
    nb = model.parent.shape[0]
    if f is None:
        f = np.empty((nb, 6))
    rho = model.env[1]
    for i in range(nb):
        # restoring: weight m g at the CG, buoyancy -rho V g at the CB (g the apparent gravity)
        g = (gl[i, 0], gl[i, 1], gl[i, 2])
        mw, mb = model.mass[i], -rho * model.volume[i]
        cw = cross3((model.cg[i, 0], model.cg[i, 1], model.cg[i, 2]), g)
        cb = cross3((model.cb[i, 0], model.cb[i, 1], model.cb[i, 2]), g)
        f_r = ((mw + mb) * g[0], (mw + mb) * g[1], (mw + mb) * g[2],
               mw * cw[0] + mb * cb[0], mw * cw[1] + mb * cb[1], mw * cw[2] + mb * cb[2])
        # damping: -(D_lin + D_quad |v_d|) v_d at the damping point, v_d = v + w x r_d
        r = (model.r_d[i, 0], model.r_d[i, 1], model.r_d[i, 2])
        w = (v[i, 3], v[i, 4], v[i, 5])
        wr = cross3(w, r)
        vd = (v[i, 0] + wr[0], v[i, 1] + wr[1], v[i, 2] + wr[2], w[0], w[1], w[2])
        fd = sub6(scale6(inertia6(model.D_lin, i, vd), -1.0),
                  (model.D_quad[i, 0] * abs(vd[0]) * vd[0], model.D_quad[i, 1] * abs(vd[1]) * vd[1],
                   model.D_quad[i, 2] * abs(vd[2]) * vd[2], model.D_quad[i, 3] * abs(vd[3]) * vd[3],
                   model.D_quad[i, 4] * abs(vd[4]) * vd[4], model.D_quad[i, 5] * abs(vd[5]) * vd[5]))
        rf = cross3(r, (fd[0], fd[1], fd[2]))  # the force at r_d, at the link origin
        set_row6(f, i, add6(f_r, (fd[0], fd[1], fd[2], fd[3] + rf[0], fd[4] + rf[1], fd[5] + rf[2])))
    for k in range(tau_thr.shape[0]):  # thrust tau_k along its direction d at its position r
        t = tau_thr[k]
        d = (model.thr_dir[k, 0], model.thr_dir[k, 1], model.thr_dir[k, 2])
        rd = cross3((model.thr_pos[k, 0], model.thr_pos[k, 1], model.thr_pos[k, 2]), d)
        add_row6(f, model.thr_link[k], (t * d[0], t * d[1], t * d[2], t * rd[0], t * rd[1], t * rd[2]))
    return f


@njit(**_JIT)
def external_forces(model: ModelArrays, R: np.ndarray, v: np.ndarray, tau_thr: np.ndarray,
                    a_c: np.ndarray) -> np.ndarray:
    """``link_forces`` from the link rotations R: v relative to the water, a_c the water's acceleration
    (world, m/s^2; zero in still water or a constant current)."""
    nb = model.parent.shape[0]
    gl = np.empty((nb, 3))
    gw0, gw1, gw2 = -a_c[0], -a_c[1], model.env[0] - a_c[2]
    for i in range(nb):
        for k in range(3):
            gl[i, k] = R[i, 0, k] * gw0 + R[i, 1, k] * gw1 + R[i, 2, k] * gw2
    return link_forces(model, gl, v, tau_thr)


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
