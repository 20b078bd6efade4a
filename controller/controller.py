"""The prioritized task-space controller with structure-preserving allocation (Sections 3-4).

One update: hierarchy terms at the measured state (eqs. 8-15), the control law (25)-(35), and the
allocation u = B^{double dagger} (g + J_bar^T F) of eqs. (37)-(38). The controller's model is its
own vehicle description (Assumption 4: by default without added mass), not the plant's.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np

from uvms.plant import Model

from .allocation import Saturation, allocate, saturation
from .control_law import LawOutput, StackedGains, TaskGains, TaskReference, control_forces
from .errors import ControllerError, SaturationError
from .hierarchy import HierarchyTerms, hierarchy_terms
from .tasks import CGMomentumTask, Task

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ControlOutput:
    tau_thr: np.ndarray
    tau_joint: np.ndarray
    saturation: Saturation
    law: LawOutput
    terms: HierarchyTerms
    timings: dict[str, float]  # seconds spent in hierarchy, law, allocation


def check_stack(tasks: list[Task], model: Model) -> None:
    """Assumption 2 (sum of m_i = 6 + n) and the primary task's place; errors name the tasks."""
    total = sum(t.dim for t in tasks)
    if total != model.dof:
        listing = ", ".join(f"{t.name} ({t.dim})" for t in tasks)
        raise ControllerError(f"tasks: Assumption 2 violated: the task dimensions {listing} sum to {total}, "
                              f"but {model.vehicle.name} has 6 + n = {model.dof} DOF")
    for i, t in enumerate(tasks[1:], start=2):
        if isinstance(t, CGMomentumTask):
            raise ControllerError(f"tasks: {t.name!r} (the CG/momentum task) can only be the first task, "
                                  f"not task {i}")
    names = [t.name for t in tasks]
    dup = sorted({x for x in names if names.count(x) > 1})
    if dup:
        raise ControllerError(f"tasks: duplicate task name(s) {', '.join(dup)}")


class TaskPriorityController:
    """u = controller.update(xi, zeta, references): thruster forces and joint torques."""

    def __init__(self, model: Model, tasks: list[Task], gains: list[TaskGains], clip: bool = False,
                 stop_on_saturation: bool = False):
        check_stack(tasks, model)
        if len(gains) != len(tasks):
            raise ControllerError(f"gains: {len(gains)} given for {len(tasks)} tasks")
        self.model, self.tasks, self.gains, self.clip = model, tasks, gains, clip
        self.stop_on_saturation = stop_on_saturation
        self.stacked_gains = StackedGains.of(gains, tuple(t.dim for t in tasks), isinstance(tasks[0], CGMomentumTask))
        v = model.vehicle
        self.lower = np.array([t.thrust_min for t in v.thrusters] + [-j.torque_limit for j in v.joints])
        self.upper = np.array([t.thrust_max for t in v.thrusters] + [j.torque_limit for j in v.joints])

    def update(self, xi: np.ndarray, zeta: np.ndarray, refs: list[TaskReference]) -> ControlOutput:
        t0 = time.perf_counter()
        h = hierarchy_terms(self.model, self.tasks, xi, zeta)
        t1 = time.perf_counter()
        law = control_forces(h, self.tasks, self.stacked_gains, refs)
        t2 = time.perf_counter()
        m = self.model.m
        tau = h.terms.g + h.p.J_bar.T @ law.F  # J_bar^T F with F of eq. (25): g need not be transformed
        u = allocate(h.terms.B, tau, m)  # eq. (37)-(38)
        sat = saturation(u, self.lower, self.upper, m)
        if self.stop_on_saturation and sat.count:
            self._refuse(u, sat)
        if self.clip:
            u = np.clip(u, self.lower, self.upper)
        t3 = time.perf_counter()
        return ControlOutput(u[:m], u[m:], sat, law, h,
                             {"hierarchy": t1 - t0, "law": t2 - t1, "allocation": t3 - t2})

    def _refuse(self, u: np.ndarray, sat: Saturation) -> None:
        """stop_on_saturation: the first saturating actuator, its command and its limits."""
        v, m = self.model.vehicle, self.model.m
        i = int(np.flatnonzero(np.concatenate([sat.thr, sat.joint]))[0])
        name, unit = (f"thruster {v.thrusters[i].name}", "N") if i < m else (f"joint {v.joints[i - m].name}", "N m")
        raise SaturationError(f"{name} saturated: command {u[i]:.4g} {unit} beyond [{self.lower[i]:.4g}, "
                              f"{self.upper[i]:.4g}] {unit} (stop_on_saturation)")
