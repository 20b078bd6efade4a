"""Equations of motion (1a)-(1b) for a state: the terms M, C, D, g, B and forward dynamics.

State conventions (docs/interface.md): configuration ``xi = [p; q; theta]`` (7 + n: base position
in the NED world frame, base attitude quaternion scalar first, joint angles) and velocity
``zeta = [nu; theta_dot]`` (6 + n: body-fixed base velocity [linear; angular], joint rates).
The plant state is ``x = [xi; zeta]``. Inputs ``u = [tau_thr; tau_joint]`` (m + n).

A uniform water current is ``water = [V_c; a_c]`` (a 2 x 3 array, world frame): its velocity and its
acceleration. The dynamics are computed in the water's frame (``uvms.plant.rbda``): with
c = R_0^T V_c the current seen in the base frame, zeta_r = zeta - [c; 0] and

    zeta_dot = zeta_dot_r + [R_0^T a_c - omega x c; 0]      (d/dt of R_0^T V_c in base coordinates)

where zeta_dot_r solves eq. (1b) with the velocities relative to the water (added mass, its Coriolis
terms and damping all on zeta_r) and weight and buoyancy under the apparent gravity g e_z - a_c.

Compiled entry points take the model as six arrays (``Model.packed``, see ``rbda.pack``): that is
what keeps a call from Python near 1 us of overhead.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from . import rbda
from .model import Model
from .rbda import ModelArrays
from .spatial import _INLINE, _JIT, mtv_add, quat_rate_matrix, quat_to_rot

STILL_WATER = np.zeros((2, 3))  # never written


def water(current=None, acceleration=None) -> np.ndarray:
    """The 2 x 3 array [V_c; a_c] (world frame, m/s and m/s^2) of a uniform current; None is zero."""
    if current is None and acceleration is None:
        return STILL_WATER
    w = np.zeros((2, 3))
    if current is not None:
        w[0] = np.asarray(current, float).reshape(3)
    if acceleration is not None:
        w[1] = np.asarray(acceleration, float).reshape(3)
    return w


# ----------------------------------------------------------------------------------------------
# Compiled kernels


@njit(**_INLINE)
def _to_water_frame(xi, zeta, V_c):
    """zeta_r = zeta - [R_0^T V_c; 0] and c = R_0^T V_c (the current in base coordinates)."""
    R0 = quat_to_rot(xi[3:7])
    zeta_r = zeta.copy()
    c = np.empty(3)
    for k in range(3):
        c[k] = R0[0, k] * V_c[0] + R0[1, k] * V_c[1] + R0[2, k] * V_c[2]
        zeta_r[k] -= c[k]
    return zeta_r, c, R0


@njit(**_INLINE)
def _current_rate(R0, omega, c, a_c):
    """d/dt (R_0^T V_c) = R_0^T a_c - omega x c: the current's rate in base coordinates."""
    out = np.empty(3)
    for k in range(3):
        out[k] = R0[0, k] * a_c[0] + R0[1, k] * a_c[1] + R0[2, k] * a_c[2]
    out[0] -= omega[1] * c[2] - omega[2] * c[1]
    out[1] -= omega[2] * c[0] - omega[0] * c[2]
    out[2] -= omega[0] * c[1] - omega[1] * c[0]
    return out


class DerivativeData(NamedTuple):
    """The per-link quantities of one evaluation of eq. (1b), allocated once per interval and reused."""

    E: np.ndarray  # (nb, 3, 3) joint rotations
    gl: np.ndarray  # (nb, 3) apparent gravity in link coordinates
    v: np.ndarray  # (nb, 6) link velocities relative to the water
    vJ: np.ndarray  # (nb, 6) joint velocities
    f: np.ndarray  # (nb, 6) external link forces
    aba: rbda.ABAData


@njit(**_JIT)
def derivative_data(nb: int) -> DerivativeData:
    vec = np.empty((3, nb, 6))
    return DerivativeData(np.empty((nb, 3, 3)), np.empty((nb, 3)), vec[0], vec[1], vec[2], rbda.aba_data(nb))


@njit(**_INLINE)
def _link_terms(model: ModelArrays, xi, zeta_r, tau_thr, a_c, data: DerivativeData):
    """The joint rotations, the link velocities relative to the water and the per-link external forces."""
    n = model.parent.shape[0] - 1
    E = rbda.joint_rotations(model, xi[7:7 + n], data.E)
    gl = rbda.apparent_gravity(model, E, xi[3:7], a_c, data.gl)
    v, vJ = rbda.link_velocities(model, E, zeta_r[0:6], zeta_r[6:], data.v, data.vJ)
    return E, v, vJ, rbda.link_forces(model, gl, v, tau_thr, data.f)


@njit(**_INLINE)
def water_frame_acceleration(model: ModelArrays, xi, zeta_r, tau_thr, tau_joint, a_c, data=None) -> np.ndarray:
    """zeta_dot_r: eq. (1b) in the water's frame by the articulated-body algorithm (O(n))."""
    if data is None:
        data = derivative_data(model.parent.shape[0])
    E, v, vJ, f_ext = _link_terms(model, xi, zeta_r, tau_thr, a_c, data)
    return rbda.aba(model, E, v, vJ, tau_joint, f_ext, data.aba)


@njit(**_JIT)
def _forward_dynamics(buf, xi, zeta, u, water):
    model = rbda.unpack(buf)
    m = model.thr_link.shape[0]
    zeta_r, c, R0 = _to_water_frame(xi, zeta, water[0])
    zeta_dot = water_frame_acceleration(model, xi, zeta_r, u[0:m], u[m:], water[1])
    zeta_dot[0:3] += _current_rate(R0, zeta[3:6], c, water[1])
    return zeta_dot


@njit(**_JIT)
def _inverse_dynamics(buf, xi, zeta, zeta_dot, tau_thr, water):
    """RNEA in the water's frame: M (zeta_dot - zeta_dot_c) + C(zeta_r) zeta_r + D zeta_r + g - B_thr tau_thr."""
    model = rbda.unpack(buf)
    zeta_r, c, R0 = _to_water_frame(xi, zeta, water[0])
    acc = zeta_dot.copy()
    acc[0:3] -= _current_rate(R0, zeta[3:6], c, water[1])
    E, _, _, f_ext = _link_terms(model, xi, zeta_r, tau_thr, water[1], derivative_data(model.parent.shape[0]))
    return rbda.rnea(model, E, zeta_r[0:6], zeta_r[6:], acc, f_ext)


@njit(**_JIT)
def _generalised_link_forces(buf, xi, zeta, water, damping: bool, restoring: bool):
    """-sum_i J_i^T f_i for the damping (on velocities relative to the water) or restoring link forces."""
    model = rbda.unpack(buf)
    n = model.parent.shape[0] - 1
    zeta_r, _, _ = _to_water_frame(xi, zeta, water[0])
    E = rbda.joint_rotations(model, xi[7:7 + n])
    gl = rbda.apparent_gravity(model, E, xi[3:7], water[1])
    if not restoring:
        gl[:] = 0.0
    v, _ = rbda.link_velocities(model, E, zeta_r[0:6], zeta_r[6:])
    if not damping:
        v[:] = 0.0
    f = rbda.link_forces(model, gl, v, np.zeros(model.thr_link.shape[0]))
    z = np.zeros(6 + n)
    return rbda.rnea(model, E, z[0:6], z[6:], z, f)


@njit(**_INLINE)
def _T_times_to(out, xi, zeta, n):
    """out = T(xi) zeta of eq. (1a) without forming T: [R(q) v; T_q(q) omega; theta_dot]."""
    w, x, y, z = xi[3], xi[4], xi[5], xi[6]
    v0, v1, v2, o0, o1, o2 = zeta[0], zeta[1], zeta[2], zeta[3], zeta[4], zeta[5]
    out[0] = (1 - 2 * (y * y + z * z)) * v0 + 2 * (x * y - w * z) * v1 + 2 * (x * z + w * y) * v2
    out[1] = 2 * (x * y + w * z) * v0 + (1 - 2 * (x * x + z * z)) * v1 + 2 * (y * z - w * x) * v2
    out[2] = 2 * (x * z - w * y) * v0 + 2 * (y * z + w * x) * v1 + (1 - 2 * (x * x + y * y)) * v2
    out[3] = 0.5 * (-x * o0 - y * o1 - z * o2)  # q_dot = 1/2 q (x) [0; omega]
    out[4] = 0.5 * (w * o0 - z * o1 + y * o2)
    out[5] = 0.5 * (z * o0 + w * o1 - x * o2)
    out[6] = 0.5 * (-y * o0 + x * o1 + w * o2)
    for j in range(n):
        out[7 + j] = zeta[6 + j]


@njit(**_INLINE)
def water_frame_derivative(model: ModelArrays, x_r: np.ndarray, u: np.ndarray, water: np.ndarray, s: float,
                           xdot: np.ndarray, data: DerivativeData) -> None:
    """xdot = d/dt [p; q; theta; nu_r; theta_dot] at s seconds into a piece of current (water = [V_0; a_c],
    V_c = V_0 + a_c s): eq. (1a) with p_dot = R_0 nu_r + V_c, and eq. (1b) in the water's frame. p is the
    world position, nu_r the base velocity relative to the water; u = [tau_thr; tau_joint]."""
    n = model.parent.shape[0] - 1
    m = model.thr_link.shape[0]
    xi, zeta_r = x_r[0:7 + n], x_r[7 + n:]
    _T_times_to(xdot, xi, zeta_r, n)  # eq. (1a), relative to the water,
    for k in range(3):
        xdot[k] += water[0, k] + water[1, k] * s  # plus the water's own motion
    zeta_dot = water_frame_acceleration(model, xi, zeta_r, u[0:m], u[m:], water[1], data)  # eq. (1b)
    for k in range(6 + n):
        xdot[7 + n + k] = zeta_dot[k]


@njit(**_JIT)
def rk4_water(model: ModelArrays, x: np.ndarray, u: np.ndarray, water: np.ndarray, dt: float,
              substeps: int) -> np.ndarray:
    """Advance x = [xi; zeta] by dt under held inputs u in a current V_c(s) = V_0 + a_c s (water = [V_0; a_c]):
    ``substeps`` classical RK4 steps of the state relative to the water, quaternion renormalised.

    Integrating in the water's frame makes the discrete trajectory Galilean-invariant too: a vehicle
    in a uniform current moves, relative to the water, exactly as in still water (to rounding).
    """
    nb = model.parent.shape[0]
    n, N = nb - 1, x.shape[0]
    zeta_r, _, _ = _to_water_frame(x[0:7 + n], x[7 + n:], water[0])
    xr = x.copy()
    xr[7 + n:] = zeta_r
    data = derivative_data(nb)
    k = np.empty((4, N))
    xs = np.empty(N)
    h = dt / substeps
    for step in range(substeps):
        s = step * h
        for stage in range(4):  # classical RK4: stages at s, s + h/2, s + h/2, s + h from xr + c h k_prev
            c = 0.0 if stage == 0 else (0.5 if stage < 3 else 1.0)
            for j in range(N):
                xs[j] = xr[j] if stage == 0 else xr[j] + c * h * k[stage - 1, j]
            water_frame_derivative(model, xs, u, water, s + c * h, k[stage], data)
        for j in range(N):
            xr[j] += (h / 6.0) * (k[0, j] + 2.0 * k[1, j] + 2.0 * k[2, j] + k[3, j])
        norm = np.sqrt(xr[3] ** 2 + xr[4] ** 2 + xr[5] ** 2 + xr[6] ** 2)
        for j in range(3, 7):
            xr[j] /= norm
    R0 = quat_to_rot(xr[3:7])  # back to absolute velocities, with the current at the end of the interval
    for j in range(3):
        V1 = water[0, j] + water[1, j] * dt
        for i in range(3):
            xr[7 + n + i] += R0[j, i] * V1
    return xr


@njit(**_JIT)
def advance_kernel(buf: tuple, x: np.ndarray, u: np.ndarray, water: np.ndarray, dt: float,
                   substeps: int) -> np.ndarray:
    """``rk4_water`` for a packed model and u = [tau_thr; tau_joint]: one compiled call per interval."""
    return rk4_water(rbda.unpack(buf), x, u, water, dt, substeps)


def rk4_interval(model: Model, x: np.ndarray, tau_thr: np.ndarray, tau_joint: np.ndarray, current=None,
                 dt: float = 0.01, substeps: int = 3, current_acceleration=None) -> np.ndarray:
    """x after dt under held inputs: ``substeps`` RK4 steps (``Plant.advance`` chooses them)."""
    u = np.concatenate([np.asarray(tau_thr, float), np.asarray(tau_joint, float)])
    return advance_kernel(model.packed, np.asarray(x, float), u, water(current, current_acceleration),
                          float(dt), int(substeps))


# ----------------------------------------------------------------------------------------------
# Public API: the terms of eq. (1b) at a state


def _f(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float)


def T_matrix(model: Model, xi: np.ndarray) -> np.ndarray:
    """T(xi) of eq. (1a): xi_dot = T(xi) zeta, (7 + n) x (6 + n)."""
    n = model.n
    quat = _f(np.asarray(xi, float)[3:7])
    T = np.zeros((7 + n, 6 + n))
    T[0:3, 0:3] = quat_to_rot(quat)
    T[3:7, 3:6] = quat_rate_matrix(quat)
    T[7:, 6:] = np.eye(n)
    return T


@njit(**_JIT)
def _mass_matrix(buf, theta):
    model = rbda.unpack(buf)
    return rbda.crba(model, rbda.joint_rotations(model, theta))


def mass_matrix(model: Model, theta: np.ndarray) -> np.ndarray:
    """M(theta), (6 + n) x (6 + n), rigid plus added mass, by the composite rigid body algorithm."""
    return _mass_matrix(model.packed, _f(theta))


def coriolis_matrix(model: Model, theta: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """C(theta, zeta), with M_dot - 2C skew-symmetric, including the added-mass terms (still water:
    in a current, evaluate it at the velocity relative to the water)."""
    C, _ = velocity_kernel(model.arrays, _f(theta), _f(zeta))
    return C


def damping_matrix(model: Model, theta: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """D(theta, zeta) of eq. (1b) (still water): D(theta, zeta) zeta = damping_forces(model, xi, zeta)."""
    _, D = velocity_kernel(model.arrays, _f(theta), _f(zeta))
    return D


def coriolis_forces(model: Model, theta: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """C(theta, zeta) zeta by recursive Newton-Euler."""
    theta, zeta = _f(theta), _f(zeta)
    a = model.arrays
    E = rbda.joint_rotations(a, theta)
    return rbda.rnea(a, E, zeta[0:6], zeta[6:], np.zeros(6 + model.n), np.zeros((model.n + 1, 6)))


def damping_forces(model: Model, xi: np.ndarray, zeta: np.ndarray, current=None) -> np.ndarray:
    """D(theta, zeta_r) zeta_r: linear plus quadratic damping on the velocities relative to the current."""
    return _generalised_link_forces(model.packed, _f(xi), _f(zeta), water(current), True, False)


def restoring_forces(model: Model, xi: np.ndarray, current_acceleration=None) -> np.ndarray:
    """g(eta): gravity at each link's CG and buoyancy at its centre of buoyancy (under the apparent
    gravity g e_z - a_c when the water accelerates)."""
    xi = _f(xi)
    return _generalised_link_forces(model.packed, xi, np.zeros(6 + model.n), water(None, current_acceleration),
                                    False, True)


def bias_forces(model: Model, xi: np.ndarray, zeta: np.ndarray, current=None, current_acceleration=None) -> np.ndarray:
    """C zeta + D zeta + g of eq. (1b), so that M zeta_dot + bias = B u; in a current, the terms of the
    water's frame (see the module docstring)."""
    z = np.zeros(6 + model.n)
    return _inverse_dynamics(model.packed, _f(xi), _f(zeta), z, np.zeros(model.m), water(current, current_acceleration))


def input_matrix(model: Model, theta: np.ndarray) -> np.ndarray:
    """B(theta) of eq. (3): [[B_thr, 0], [B_theta, I_n]], (6 + n) x (m + n)."""
    theta = _f(theta)
    a = model.arrays
    n, m = model.n, model.m
    J = rbda.body_jacobians(a, rbda.joint_rotations(a, theta))
    B = np.zeros((6 + n, m + n))
    for k in range(m):
        f = np.concatenate([a.thr_dir[k], np.cross(a.thr_pos[k], a.thr_dir[k])])
        B[:, k] = J[a.thr_link[k]].T @ f
    B[6:, m:] = np.eye(n)
    return B


def forward_dynamics(model: Model, xi: np.ndarray, zeta: np.ndarray, u: np.ndarray, current=None,
                     current_acceleration=None) -> np.ndarray:
    """zeta_dot from eq. (1b) by the articulated-body algorithm (O(n)), in a uniform current
    (world velocity, m/s; its acceleration, m/s^2) if given."""
    w = STILL_WATER if current is None and current_acceleration is None else water(current, current_acceleration)
    return _forward_dynamics(model.packed, _f(xi), _f(zeta), _f(u), w)


def inverse_dynamics(model: Model, xi: np.ndarray, zeta: np.ndarray, zeta_dot: np.ndarray, current=None,
                     current_acceleration=None) -> np.ndarray:
    """M zeta_dot + C zeta + D zeta + g: the generalised force B u that produces zeta_dot."""
    return _inverse_dynamics(model.packed, _f(xi), _f(zeta), _f(zeta_dot), np.zeros(model.m),
                             water(current, current_acceleration))


# ----------------------------------------------------------------------------------------------
# Fused kernels for the controller: everything at a configuration, and the velocity terms, in one
# compiled call each (the controller evaluates them several times per update). They take
# ``model.arrays``; inside compiled code ``rbda.unpack(model.packed)`` gives the same arrays.


@njit(**_JIT)
def configuration_kernel(model: ModelArrays, xi: np.ndarray):
    """R, o (link poses), J (body Jacobians), M, p_cg, g(eta) and B(theta) at xi."""
    n = model.parent.shape[0] - 1
    N = 6 + n
    m = model.thr_link.shape[0]
    E = rbda.joint_rotations(model, xi[7:7 + n])
    R, o = rbda.forward_kinematics(model, E, xi[0:3], xi[3:7])
    J = rbda.body_jacobians(model, E)
    M = rbda.crba(model, E)
    p_cg = rbda.centre_of_gravity(model, R, o)
    f_rest = rbda.external_forces(model, R, np.zeros((n + 1, 6)), np.zeros(m), np.zeros(3))  # restoring only at rest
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
    E = rbda.joint_rotations(model, xi[7:7 + n])
    R, o = rbda.forward_kinematics(model, E, xi[0:3], xi[3:7])
    J = rbda.body_jacobians(model, E)
    M = rbda.crba(model, E)
    return R, o, J, M, rbda.centre_of_gravity(model, R, o)


@njit(**_JIT)
def velocity_kernel(model: ModelArrays, theta: np.ndarray, zeta: np.ndarray):
    """C(theta, zeta) and D(theta, zeta) (still water) in one call."""
    E = rbda.joint_rotations(model, theta)
    J, Jd = rbda.link_jacobians(model, E, zeta[6:])
    return rbda.coriolis_matrix(model, J, Jd, zeta), rbda.damping_matrix(model, J, zeta)
