"""Equations of motion (1a)-(1b) for a state: the terms M, C, D, g, B and forward dynamics.

State conventions (docs/interface.md): configuration ``xi = [p; q; theta]`` (7 + n: base position
in the NED world frame, base attitude quaternion scalar first, joint angles) and velocity
``zeta = [nu; theta_dot]`` (6 + n: body-fixed base velocity [linear; angular], joint rates).
The plant state is ``x = [xi; zeta]``. Inputs ``u = [tau_thr; tau_joint]`` (m + n).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import rbda
from .model import Model
from .rbda import ModelArrays
from .spatial import _JIT, mtv_add, mv, quat_rate_matrix, quat_to_rot

_NO_CURRENT = np.zeros(3)


def _split(model: Model, xi: np.ndarray):
    n = model.n
    return xi[0:3], xi[3:7], xi[7:7 + n]


@njit(**_JIT)
def _external(model: ModelArrays, xi, zeta, tau_thr, current):
    n = model.parent.shape[0] - 1
    Xup = rbda.joint_transforms(model, xi[7:7 + n])
    R, _ = rbda.forward_kinematics(model, Xup, xi[0:3], xi[3:7])
    v, vJ = rbda.link_velocities(model, Xup, zeta[0:6], zeta[6:])
    return Xup, v, vJ, rbda.external_forces(model, R, v, tau_thr, current)


@njit(**_JIT)
def _forward_dynamics(model: ModelArrays, xi, zeta, tau_thr, tau_joint, current):
    Xup, v, vJ, f_ext = _external(model, xi, zeta, tau_thr, current)
    return rbda.aba(model, Xup, v, vJ, tau_joint, f_ext)


@njit(**_JIT)
def _bias_forces(model: ModelArrays, xi, zeta, tau_thr, current):
    Xup, _, _, f_ext = _external(model, xi, zeta, tau_thr, current)
    return rbda.rnea(model, Xup, zeta[0:6], zeta[6:], np.zeros_like(zeta), f_ext)


@njit(**_JIT)
def state_derivative(model: ModelArrays, x: np.ndarray, tau_thr: np.ndarray, tau_joint: np.ndarray,
                     current: np.ndarray) -> np.ndarray:
    """x_dot = [T(xi) zeta; zeta_dot] with zeta_dot from the articulated-body algorithm (1a)-(1b)."""
    n = model.parent.shape[0] - 1
    xi, zeta = x[0:7 + n], x[7 + n:]
    Xup, v, vJ, f_ext = _external(model, xi, zeta, tau_thr, current)
    xdot = np.empty_like(x)
    xdot[0:7 + n] = _T_times(xi, zeta, n)  # eq. (1a)
    xdot[7 + n:] = rbda.aba(model, Xup, v, vJ, tau_joint, f_ext)  # eq. (1b)
    return xdot


@njit(**_JIT)
def _T_times(xi, zeta, n):
    """T(xi) zeta of eq. (1a) without forming T."""
    out = np.empty(7 + n)
    quat = xi[3:7]
    out[0:3] = mv(quat_to_rot(quat), zeta[0:3])
    out[3:7] = mv(quat_rate_matrix(quat), zeta[3:6])
    out[7:] = zeta[6:]
    return out


@njit(**_JIT)
def rk4_interval(model: ModelArrays, x: np.ndarray, tau_thr: np.ndarray, tau_joint: np.ndarray,
                 current: np.ndarray, dt: float, substeps: int) -> np.ndarray:
    """Advance x by dt under held inputs: ``substeps`` classical RK4 steps, quaternion renormalised."""
    h = dt / substeps
    x = x.copy()
    for _ in range(substeps):
        k1 = state_derivative(model, x, tau_thr, tau_joint, current)
        k2 = state_derivative(model, x + 0.5 * h * k1, tau_thr, tau_joint, current)
        k3 = state_derivative(model, x + 0.5 * h * k2, tau_thr, tau_joint, current)
        k4 = state_derivative(model, x + h * k3, tau_thr, tau_joint, current)
        x += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        x[3:7] /= np.sqrt(x[3] ** 2 + x[4] ** 2 + x[5] ** 2 + x[6] ** 2)
    return x


# ----------------------------------------------------------------------------------------------
# Public API: the terms of eq. (1b) at a state


def T_matrix(model: Model, xi: np.ndarray) -> np.ndarray:
    """T(xi) of eq. (1a): xi_dot = T(xi) zeta, (7 + n) x (6 + n)."""
    n = model.n
    _, quat, _ = _split(model, xi)
    T = np.zeros((7 + n, 6 + n))
    T[0:3, 0:3] = quat_to_rot(np.ascontiguousarray(quat))
    T[3:7, 3:6] = quat_rate_matrix(np.ascontiguousarray(quat))
    T[7:, 6:] = np.eye(n)
    return T


@njit(**_JIT)
def _mass_matrix(model: ModelArrays, theta):
    return rbda.crba(model, rbda.joint_transforms(model, theta))


def mass_matrix(model: Model, theta: np.ndarray) -> np.ndarray:
    """M(theta), (6 + n) x (6 + n), rigid plus added mass, by the composite rigid body algorithm."""
    return _mass_matrix(model.arrays, np.asarray(theta, float))


def coriolis_matrix(model: Model, theta: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """C(theta, zeta), with M_dot - 2C skew-symmetric, including the added-mass terms."""
    theta, zeta = np.asarray(theta, float), np.asarray(zeta, float)
    Xup = rbda.joint_transforms(model.arrays, theta)
    J, Jd = rbda.link_jacobians(model.arrays, Xup, zeta[6:])
    return rbda.coriolis_matrix(model.arrays, J, Jd, zeta)


def damping_matrix(model: Model, theta: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """D(theta, zeta) of eq. (1b) (still water): D(theta, zeta) zeta = damping_forces(model, xi, zeta)."""
    theta, zeta = np.asarray(theta, float), np.asarray(zeta, float)
    Xup = rbda.joint_transforms(model.arrays, theta)
    J, _ = rbda.link_jacobians(model.arrays, Xup, zeta[6:])
    return rbda.damping_matrix(model.arrays, J, zeta)


def coriolis_forces(model: Model, theta: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """C(theta, zeta) zeta by recursive Newton-Euler."""
    theta, zeta = np.asarray(theta, float), np.asarray(zeta, float)
    nb = model.n + 1
    Xup = rbda.joint_transforms(model.arrays, theta)
    return rbda.rnea(model.arrays, Xup, zeta[0:6], zeta[6:], np.zeros(6 + model.n), np.zeros((nb, 6)))


def _generalised_external(model: Model, xi, zeta, tau_thr, current) -> np.ndarray:
    """-sum_i J_i^T f_i for the per-link external forces f_i (by RNEA with no motion)."""
    xi, zeta = np.asarray(xi, float), np.asarray(zeta, float)
    cur = _NO_CURRENT if current is None else np.asarray(current, float)
    Xup, _, _, f_ext = _external(model.arrays, xi, zeta, np.asarray(tau_thr, float), cur)
    z = np.zeros(6 + model.n)
    return rbda.rnea(model.arrays, Xup, z[0:6], z[6:], z, f_ext)


def damping_forces(model: Model, xi: np.ndarray, zeta: np.ndarray, current=None) -> np.ndarray:
    """D(theta, zeta) zeta: linear plus quadratic damping on velocities relative to the current."""
    no_restoring = Model(model.vehicle, model.arrays._replace(env=np.array([0.0, model.arrays.env[1]])),
                         model.added_mass, model.damping, False)
    return _generalised_external(no_restoring, xi, zeta, np.zeros(model.m), current)


def restoring_forces(model: Model, xi: np.ndarray) -> np.ndarray:
    """g(eta): gravity at each link's CG and buoyancy at its centre of buoyancy."""
    return _generalised_external(model, xi, np.zeros(6 + model.n), np.zeros(model.m), None)


def bias_forces(model: Model, xi: np.ndarray, zeta: np.ndarray, current=None) -> np.ndarray:
    """C zeta + D zeta + g of eq. (1b)."""
    xi, zeta = np.asarray(xi, float), np.asarray(zeta, float)
    cur = _NO_CURRENT if current is None else np.asarray(current, float)
    return _bias_forces(model.arrays, xi, zeta, np.zeros(model.m), cur)


def input_matrix(model: Model, theta: np.ndarray) -> np.ndarray:
    """B(theta) of eq. (3): [[B_thr, 0], [B_theta, I_n]], (6 + n) x (m + n)."""
    theta = np.asarray(theta, float)
    a = model.arrays
    n, m = model.n, model.m
    Xup = rbda.joint_transforms(a, theta)
    J, _ = rbda.link_jacobians(a, Xup, np.zeros(n))
    B = np.zeros((6 + n, m + n))
    for k in range(m):
        f = np.concatenate([a.thr_dir[k], np.cross(a.thr_pos[k], a.thr_dir[k])])
        B[:, k] = J[a.thr_link[k]].T @ f
    B[6:, m:] = np.eye(n)
    return B


def forward_dynamics(model: Model, xi: np.ndarray, zeta: np.ndarray, u: np.ndarray, current=None) -> np.ndarray:
    """zeta_dot from eq. (1b) by the articulated-body algorithm (O(n))."""
    xi, zeta, u = np.asarray(xi, float), np.asarray(zeta, float), np.asarray(u, float)
    m, n = model.m, model.n
    cur = _NO_CURRENT if current is None else np.asarray(current, float)
    return _forward_dynamics(model.arrays, xi, zeta, u[:m], u[m:m + n], cur)


def inverse_dynamics(model: Model, xi: np.ndarray, zeta: np.ndarray, zeta_dot: np.ndarray, current=None) -> np.ndarray:
    """M zeta_dot + C zeta + D zeta + g: the generalised force B u that produces zeta_dot."""
    xi, zeta = np.asarray(xi, float), np.asarray(zeta, float)
    cur = _NO_CURRENT if current is None else np.asarray(current, float)
    Xup, _, _, f_ext = _external(model.arrays, xi, zeta, np.zeros(model.m), cur)
    return rbda.rnea(model.arrays, Xup, zeta[0:6], zeta[6:], np.asarray(zeta_dot, float), f_ext)


# ----------------------------------------------------------------------------------------------
# Fused kernels for the controller: everything at a configuration, and the velocity terms, in one
# compiled call each (the controller evaluates them several times per update).


@njit(**_JIT)
def configuration_kernel(model: ModelArrays, xi: np.ndarray):
    """R, o (link poses), J (body Jacobians), M, p_cg, g(eta) and B(theta) at xi."""
    n = model.parent.shape[0] - 1
    N = 6 + n
    m = model.thr_link.shape[0]
    Xup = rbda.joint_transforms(model, xi[7:7 + n])
    R, o = rbda.forward_kinematics(model, Xup, xi[0:3], xi[3:7])
    J = rbda.body_jacobians(model, Xup)
    M = rbda.crba(model, Xup)
    total = model.mass.sum()
    p_cg = np.zeros(3)
    for i in range(n + 1):
        p_cg += model.mass[i] * (o[i] + mv(R[i], model.cg[i]))
    p_cg /= total
    zero = np.zeros((n + 1, 6))
    f_rest = rbda.external_forces(model, R, zero, np.zeros(m), np.zeros(3))  # restoring only at rest
    g = np.zeros(N)
    for i in range(n + 1):
        mtv_add(g, J[i], -f_rest[i])
    B = np.zeros((N, m + n))
    for k in range(m):
        d, r = model.thr_dir[k], model.thr_pos[k]
        f = np.array([d[0], d[1], d[2], r[1] * d[2] - r[2] * d[1], r[2] * d[0] - r[0] * d[2], r[0] * d[1] - r[1] * d[0]])
        col = np.zeros(N)
        mtv_add(col, J[model.thr_link[k]], f)
        B[:, k] = col
    for j in range(n):
        B[6 + j, m + j] = 1.0
    return R, o, J, M, p_cg, g, B


@njit(**_JIT)
def kinematics_kernel(model: ModelArrays, xi: np.ndarray):
    """R, o, J, M and p_cg at xi (``configuration_kernel`` without g and B)."""
    n = model.parent.shape[0] - 1
    Xup = rbda.joint_transforms(model, xi[7:7 + n])
    R, o = rbda.forward_kinematics(model, Xup, xi[0:3], xi[3:7])
    J = rbda.body_jacobians(model, Xup)
    M = rbda.crba(model, Xup)
    p_cg = np.zeros(3)
    for i in range(n + 1):
        p_cg += model.mass[i] * (o[i] + mv(R[i], model.cg[i]))
    return R, o, J, M, p_cg / model.mass.sum()


@njit(**_JIT)
def velocity_kernel(model: ModelArrays, theta: np.ndarray, zeta: np.ndarray):
    """C(theta, zeta) and D(theta, zeta) (still water) in one call."""
    Xup = rbda.joint_transforms(model, theta)
    J, Jd = rbda.link_jacobians(model, Xup, zeta[6:])
    return rbda.coriolis_matrix(model, J, Jd, zeta), rbda.damping_matrix(model, J, zeta)
