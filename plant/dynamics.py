"""Equations of motion (1a)-(1b) for a state: the terms M, C, D, g, B and forward dynamics, computed
by the compiled core (plant/core, ``uvms.plant.binding``).

State conventions (docs/interface.md): configuration ``xi = [p; q; theta]`` (7 + n: base position
in the NED world frame, base attitude quaternion scalar first, joint angles) and velocity
``zeta = [nu; theta_dot]`` (6 + n: body-fixed base velocity [linear; angular], joint rates).
The plant state is ``x = [xi; zeta]``. Inputs ``u = [tau_thr; tau_joint]`` (m + n).

A uniform water current is ``water = [V_c; a_c]`` (a 2 x 3 array, world frame): its velocity and its
acceleration. The dynamics are computed in the water's frame: with c = R_0^T V_c the current seen in
the base frame, zeta_r = zeta - [c; 0] and

    zeta_dot = zeta_dot_r + [R_0^T a_c - omega x c; 0]      (d/dt of R_0^T V_c in base coordinates)

where zeta_dot_r solves eq. (1b) with the velocities relative to the water (added mass, its Coriolis
terms and damping all on zeta_r) and weight and buoyancy under the apparent gravity g e_z - a_c.
That frame is inertial when the current is constant (Galilean invariance); when it accelerates, the
frame's inertial force -m a_c and the Froude-Krylov force rho V a_c act like gravity.
"""

from __future__ import annotations

import numpy as np

from .errors import StateError
from .model import Model, ModelArrays, core_of
from .spatial import quat_rate_matrix, quat_to_rot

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


def _water_or_none(current, acceleration):
    if current is None and acceleration is None:
        return None
    return water(current, acceleration)


def rk4_interval(model: Model, x: np.ndarray, tau_thr: np.ndarray, tau_joint: np.ndarray, current=None,
                 dt: float = 0.01, substeps: int = 3, current_acceleration=None) -> np.ndarray:
    """x after dt under held inputs: ``substeps`` RK4 steps of the state relative to the water
    (``uvms_plant_advance``; ``Plant.advance`` chooses the substeps)."""
    u = np.concatenate([np.asarray(tau_thr, float).reshape(-1), np.asarray(tau_joint, float).reshape(-1)])
    status, x_new = model.core.advance(np.asarray(x, float), u, _water_or_none(current, current_acceleration),
                                       float(dt), int(substeps))
    if status != 0:
        raise StateError(f"rk4_interval: the integration failed (core status {status})")
    return x_new


# ----------------------------------------------------------------------------------------------
# Public API: the terms of eq. (1b) at a state


def T_matrix(model: Model, xi: np.ndarray) -> np.ndarray:
    """T(xi) of eq. (1a): xi_dot = T(xi) zeta, (7 + n) x (6 + n)."""
    n = model.n
    q = np.asarray(xi, float)[3:7]
    T = np.zeros((7 + n, 6 + n))
    T[0:3, 0:3] = quat_to_rot(q)
    T[3:7, 3:6] = quat_rate_matrix(q)  # q_dot = 1/2 q (x) [0; w]
    T[7:, 6:] = np.eye(n)
    return T


def mass_matrix(model: Model, theta: np.ndarray) -> np.ndarray:
    """M(theta), (6 + n) x (6 + n), rigid plus added mass, by the composite rigid body algorithm."""
    return model.core.mass_matrix(theta)


def coriolis_matrix(model: Model, theta: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """C(theta, zeta), with M_dot - 2C skew-symmetric, including the added-mass terms (still water:
    in a current, evaluate it at the velocity relative to the water)."""
    return model.core.velocity_terms(theta, zeta, C=True, D=False)[0]


def damping_matrix(model: Model, theta: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """D(theta, zeta) of eq. (1b) (still water): D(theta, zeta) zeta = damping_forces(model, xi, zeta)."""
    return model.core.velocity_terms(theta, zeta, C=False, D=True)[1]


def coriolis_forces(model: Model, theta: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """C(theta, zeta) zeta by recursive Newton-Euler."""
    return model.core.coriolis_forces(theta, zeta)


def damping_forces(model: Model, xi: np.ndarray, zeta: np.ndarray, current=None) -> np.ndarray:
    """D(theta, zeta_r) zeta_r: linear plus quadratic damping on the velocities relative to the current."""
    return model.core.link_force_terms(xi, zeta, _water_or_none(current, None), True, False)


def restoring_forces(model: Model, xi: np.ndarray, current_acceleration=None) -> np.ndarray:
    """g(eta): gravity at each link's CG and buoyancy at its centre of buoyancy (under the apparent
    gravity g e_z - a_c when the water accelerates)."""
    return model.core.link_force_terms(xi, np.zeros(6 + model.n), _water_or_none(None, current_acceleration),
                                       False, True)


def bias_forces(model: Model, xi: np.ndarray, zeta: np.ndarray, current=None, current_acceleration=None) -> np.ndarray:
    """C zeta + D zeta + g of eq. (1b), so that M zeta_dot + bias = B u; in a current, the terms of the
    water's frame (see the module docstring)."""
    return model.core.bias_forces(xi, zeta, _water_or_none(current, current_acceleration))


def input_matrix(model: Model, theta: np.ndarray) -> np.ndarray:
    """B(theta) of eq. (3): [[B_thr, 0], [B_theta, I_n]], (6 + n) x (m + n)."""
    return model.core.input_matrix(theta)


def forward_dynamics(model: Model, xi: np.ndarray, zeta: np.ndarray, u: np.ndarray, current=None,
                     current_acceleration=None) -> np.ndarray:
    """zeta_dot from eq. (1b) by the articulated-body algorithm (O(n)), in a uniform current
    (world velocity, m/s; its acceleration, m/s^2) if given."""
    return model.core.forward_dynamics(xi, zeta, u, _water_or_none(current, current_acceleration))


def inverse_dynamics(model: Model, xi: np.ndarray, zeta: np.ndarray, zeta_dot: np.ndarray, current=None,
                     current_acceleration=None) -> np.ndarray:
    """M zeta_dot + C zeta + D zeta + g: the generalised force B u that produces zeta_dot."""
    return model.core.inverse_dynamics(xi, zeta, zeta_dot, _water_or_none(current, current_acceleration))


# ----------------------------------------------------------------------------------------------
# Fused evaluations for the controller: everything at a configuration, and the velocity terms, in one
# call of the core each. They take a Model or its ``arrays``.


def _core(model):
    return model.core if isinstance(model, Model) else core_of(model)


def configuration_kernel(model: Model | ModelArrays, xi: np.ndarray):
    """R, o (link poses), J (body Jacobians), M, p_cg, g(eta) and B(theta) at xi."""
    return _core(model).configuration(xi, full=True)


def kinematics_kernel(model: Model | ModelArrays, xi: np.ndarray):
    """R, o, J, M and p_cg at xi (``configuration_kernel`` without g and B)."""
    return _core(model).configuration(xi, full=False)


def velocity_kernel(model: Model | ModelArrays, theta: np.ndarray, zeta: np.ndarray):
    """C(theta, zeta) and D(theta, zeta) (still water) in one call."""
    return _core(model).velocity_terms(theta, zeta)


def link_jacobians(model: Model | ModelArrays, theta: np.ndarray, theta_dot: np.ndarray):
    """Body Jacobians J[i] (v_i = J[i] zeta, link coordinates) and their time derivatives Jd[i]:
    J_i = i_X_p J_p + S_i e_i, Jdot_i = i_X_p Jdot_p - crm(S_i theta_dot_i) i_X_p J_p."""
    return _core(model).jacobians(theta, theta_dot)
