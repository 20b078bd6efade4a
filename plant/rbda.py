"""The numba kernels the controller's own numba kernels still call (issue #19, transitional): joint
rotations and transforms, forward kinematics, the CG, body Jacobians and their rates, the external link
forces. The plant itself runs on the compiled C core (plant/core: ``uvms_joint_rotations``,
``uvms_forward_kinematics``, ``uvms_link_jacobians``, ``uvms_link_forces``, ... with the same
formulas); this module and ``uvms.plant.spatial`` go when the controller's port to C (helper
ctrl-core) no longer imports them.

Conventions: see ``uvms.plant.spatial`` ([v; w] order). Body 0 is the floating base; body i >= 1 is
attached to ``parent[i] < i`` by revolute joint i (coordinate ``theta[i-1]``, velocity index 5 + i).
``Xup[i] = i_X_parent(i)`` is applied by its blocks (E, r): the rotations of ``joint_rotations`` or
the full 6x6 ``joint_transforms`` alike, and r from ``r_tree``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .model import ModelArrays  # noqa: F401  (the controller's kernels take it from here)
from .spatial import _INLINE, _JIT, add6, add_row6, cross3, inertia6, quat_to_rot, scale6, set_row6, sub6, xmotion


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

