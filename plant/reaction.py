"""The reaction of a free-floating vehicle to its own joint motion, thrusters off (the paper's Fig. 1).

With no external force the total momentum is conserved, so it is the centre of gravity that stays
where it is while the joint motion moves the base relative to it (Section 1): the lighter the base is
against the arm, the more it moves. This module makes one joint motion that any vehicle can perform
(whatever its number of joints), has a vehicle perform it with its thrusters off and its joints
under a computed-torque servo, and records the base, the CG and the momentum; the fixed-base case is
the same joint motion with the base held (kinematics only). Under water the CG is not exactly held:
damping, the fluid's added mass (the conserved quantity is then the impulse of body and fluid) and
any net weight are external to the body.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import Model, Plant, bias_forces, cg_position, mass_matrix, momentum
from .errors import UvmsError


def min_jerk(tau: float) -> tuple[float, float, float]:
    """s(tau), ds/dtau, d2s/dtau2 of the min-jerk profile from 0 to 1 over tau in [0, 1]."""
    tau = min(max(tau, 0.0), 1.0)
    return (10 * tau**3 - 15 * tau**4 + 6 * tau**5, 30 * tau**2 - 60 * tau**3 + 30 * tau**4,
            60 * tau - 180 * tau**2 + 120 * tau**3)


@dataclass(frozen=True)
class JointMotion:
    """theta_d(t) = theta0 + s(t / duration) delta, s the min-jerk profile: every joint starts and ends
    at rest and moves on the same normalised profile."""

    theta0: np.ndarray
    delta: np.ndarray
    duration: float

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """theta_d, theta_d_dot, theta_d_ddot at time t (held at the end after ``duration``)."""
        s, ds, dds = min_jerk(t / self.duration)
        if t >= self.duration:
            ds = dds = 0.0
        return (self.theta0 + s * self.delta, ds / self.duration * self.delta,
                dds / self.duration**2 * self.delta)


def same_joint_motion(model: Model, angle: float = 0.6, duration: float = 4.0,
                      theta0: np.ndarray | None = None) -> JointMotion:
    """One joint motion for vehicles of any joint count: every joint turns by the same ``angle`` (rad),
    in the positive sense, on the same min-jerk profile over ``duration`` seconds. A joint whose upper
    limit is closer than ``angle`` turns by 90 % of the room left to it."""
    if not (math.isfinite(angle) and angle > 0):
        raise UvmsError(f"angle: must be a positive number of radians (got {angle})")
    if not (math.isfinite(duration) and duration > 0):
        raise UvmsError(f"duration: must be a positive number of seconds (got {duration})")
    v = model.vehicle
    theta0 = np.zeros(v.n) if theta0 is None else np.asarray(theta0, float)
    upper = np.array([j.limits[1] for j in v.joints])
    delta = np.minimum(angle, 0.9 * np.maximum(upper - theta0, 0.0))
    return JointMotion(theta0, delta, float(duration))


@dataclass(frozen=True)
class Reaction:
    """What a vehicle did while performing a joint motion: samples over time of the configuration xi,
    the CG and the momentum about it (zero rows for a held base, whose momentum is not conserved)."""

    vehicle: str
    fixed_base: bool
    t: np.ndarray
    xi: np.ndarray
    p_cg: np.ndarray
    h: np.ndarray
    tracking_error: float  # max |theta - theta_d| over the run, rad

    @property
    def base_path(self) -> np.ndarray:
        """Base origin relative to its start, world frame, at each sample."""
        return self.xi[:, 0:3] - self.xi[0, 0:3]

    @property
    def cg_path(self) -> np.ndarray:
        return self.p_cg - self.p_cg[0]

    @property
    def base_displacement(self) -> float:
        """Largest distance of the base origin from its start, m."""
        return float(np.linalg.norm(self.base_path, axis=1).max())

    @property
    def cg_displacement(self) -> float:
        """Largest distance of the CG from its start, m."""
        return float(np.linalg.norm(self.cg_path, axis=1).max())

    @property
    def base_rotation(self) -> float:
        """Largest rotation angle of the base from its start attitude, rad."""
        q0 = self.xi[0, 3:7]
        dots = np.clip(np.abs(self.xi[:, 3:7] @ q0), 0.0, 1.0)
        return float(2 * np.arccos(dots).max())


def perform_joint_motion(model: Model, motion: JointMotion, hold: float = 1.0, step: float = 0.002,
                         fixed_base: bool = False, record_every: float = 0.02, bandwidth: float = 20.0) -> Reaction:
    """The vehicle performs ``motion`` and holds the end for ``hold`` seconds, thrusters off.

    Free-floating: the plant (uvms.plant.Plant, the model's full dynamics) is stepped at ``step``
    with joint torques from a computed-torque servo on the free-floating joint dynamics (base
    acceleration eliminated with M_b, eq. (2)), desired acceleration plus a PD correction of
    ``bandwidth`` rad/s, critically damped: tau = M_red a + b_m - M_bm^T M_b^-1 b_b. Fixed base: the
    base is held at the start pose and the joints follow ``motion`` exactly (kinematics only).
    """
    n = model.n
    if n == 0:
        raise UvmsError(f"{model.vehicle.name}: no joints, no joint motion")
    xi0 = np.concatenate([np.zeros(3), [1.0, 0.0, 0.0, 0.0], motion.theta0])
    t_end = motion.duration + hold
    K = int(round(t_end / step))
    every = max(1, int(round(record_every / step)))
    ts, xis, cgs, hs = [], [], [], []
    worst = 0.0
    if fixed_base:
        for k in range(0, K + 1, every):
            xi = xi0.copy()
            xi[7:] = motion.at(k * step)[0]
            ts.append(k * step), xis.append(xi), cgs.append(cg_position(model, xi)), hs.append(np.zeros(6))
        return Reaction(model.vehicle.name, True, np.array(ts), np.array(xis), np.array(cgs), np.array(hs), 0.0)
    plant = Plant(model)
    plant.set_state(theta=motion.theta0)
    kp, kd = bandwidth**2, 2 * bandwidth
    zero_thrust = np.zeros(model.m)
    for k in range(K + 1):
        t = k * step
        xi, zeta = plant.xi, plant.zeta
        theta_d, theta_d_dot, _ = motion.at(t)
        worst = max(worst, float(np.abs(xi[7:] - theta_d).max()))
        if k % every == 0:
            ts.append(t), xis.append(xi), cgs.append(cg_position(model, xi)), hs.append(momentum(model, xi, zeta))
        if k == K:
            break
        a = motion.at(t + step / 2)[2] + kd * (theta_d_dot - zeta[6:]) + kp * (theta_d - xi[7:])
        M, b = mass_matrix(model, xi[7:]), bias_forces(model, xi, zeta)
        Mb_inv_Mbm = np.linalg.solve(M[:6, :6], np.column_stack([M[:6, 6:], b[:6]]))
        M_red = M[6:, 6:] - M[6:, :6] @ Mb_inv_Mbm[:, :n]
        tau = M_red @ a + b[6:] - M[6:, :6] @ Mb_inv_Mbm[:, n]
        plant.advance(step, zero_thrust, tau)
    return Reaction(model.vehicle.name, False, np.array(ts), np.array(xis), np.array(cgs), np.array(hs), worst)

