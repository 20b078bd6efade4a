"""Feasibility of a scenario's references (Assumption 3), checked before a run.

A kinematic pre-simulation follows the references with the augmented Jacobian, zeta =
(J_q^aug)^-1 (x_d_dot - k x_tilde) (closed-loop inverse kinematics on the configuration manifold),
and at every step requires the smallest singular value of the row-normalised J_i^aug, i = 1..q, to
stay above a threshold (row normalisation makes it dimensionless: the momentum rows are in
kg m^2/s, the others in m/s or rad/s). The first i below it names the task that fails.
The paper (Section 5) notes that such planning is needed: the GJM workspace is small.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from uvms.plant import Model

from .errors import InfeasibleError
from .hierarchy import stack_jacobians
from .references import TaskTrajectory
from .tasks import Task
from .terms import configuration_terms, retract

log = logging.getLogger(__name__)

IK_GAIN = 2.0  # 1/s, error feedback of the pre-simulation


@dataclass(frozen=True)
class FeasibilityReport:
    min_singular_value: float  # smallest row-normalised sigma_min(J_q^aug) along the references
    time_of_min: float
    max_joint_angle: float


def normalised_sigma_min(J: np.ndarray) -> float:
    Jn = J / np.linalg.norm(J, axis=1, keepdims=True)
    return float(np.linalg.svd(Jn, compute_uv=False)[-1])


def check_feasibility(model: Model, tasks: list[Task], trajectories: list[TaskTrajectory], xi0: np.ndarray,
                      duration: float, step: float, threshold: float, source: str = "scenario",
                      joint_limits: bool = True) -> FeasibilityReport:
    """Raise InfeasibleError naming the time and the task where Assumption 3 fails."""
    dims = np.cumsum([t.dim for t in tasks])
    lo = np.array([j.limits[0] for j in model.vehicle.joints])
    hi = np.array([j.limits[1] for j in model.vehicle.joints])
    xi = np.asarray(xi0, float).copy()
    worst, t_worst, max_angle = np.inf, 0.0, 0.0
    steps = int(round(duration / step))
    for k in range(steps + 1):
        t = k * step
        s = configuration_terms(model, xi)
        J = stack_jacobians(tasks, s)
        sigma = normalised_sigma_min(J)
        if sigma < worst:
            worst, t_worst = sigma, t
        if sigma < threshold:
            i = next(i for i in range(len(tasks)) if normalised_sigma_min(J[:dims[i]]) < threshold)
            raise InfeasibleError(
                f"{source}: t = {t:.2f} s: the references are not feasible (Assumption 3): task "
                f"{tasks[i].name!r} (priority {i + 1}) becomes singular, sigma_min = {sigma:.2e} < {threshold:g}")
        theta = xi[7:]
        max_angle = max(max_angle, float(np.abs(theta).max()) if theta.size else 0.0)
        if joint_limits and ((theta < lo) | (theta > hi)).any():
            j = int(np.flatnonzero((theta < lo) | (theta > hi))[0])
            raise InfeasibleError(
                f"{source}: t = {t:.2f} s: the references drive joint {model.vehicle.joints[j].name!r} to "
                f"{theta[j]:.3f} rad, outside its limits [{lo[j]:.3f}, {hi[j]:.3f}]")
        if k == steps:
            break
        xdot = []
        for task, traj in zip(tasks, trajectories):
            ref = traj.at(t)
            e = task.error(task.value(s), ref.x)
            if task.kind == "cg-momentum":
                xdot.append(np.r_[ref.xd[0:3] - IK_GAIN * e, np.zeros(3)])
            else:
                xdot.append(ref.xd - IK_GAIN * e)
        zeta = np.linalg.solve(J, np.concatenate(xdot))
        xi = retract(model, xi, zeta, step)
    log.info("%s: references feasible, min sigma %.3g at t = %.2f s", source, worst, t_worst)
    return FeasibilityReport(worst, t_worst, max_angle)
