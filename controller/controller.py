"""The prioritized task-space controller with structure-preserving allocation (Sections 3-4).

One update: hierarchy terms at the measured state (eqs. 8-15), the control law (25)-(35), and the
allocation u = B^{double dagger} (g + J_bar^T F) of eqs. (37)-(38), each one compiled call. The
controller's model is its own vehicle description (Assumption 4: by default without added mass),
not the plant's.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from uvms.plant import Model

from .allocation import Saturation, allocation_kernel
from .control_law import LawOutput, StackedGains, StackedReference, TaskGains, TaskReference, law_kernel
from .errors import ControllerError, SaturationError
from .hierarchy import HierarchyTerms, UpdateTerms, hierarchy_terms, hierarchy_update
from .tasks import CGMomentumTask, Task, task_arrays

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ControlOutput:
    tau_thr: np.ndarray
    tau_joint: np.ndarray
    saturation: Saturation
    law: LawOutput
    timings: dict[str, float]  # seconds spent in hierarchy, law, allocation
    state: tuple = field(repr=False, compare=False)  # (controller, xi, zeta) of the update

    @cached_property
    def terms(self) -> HierarchyTerms:
        """The hierarchy terms at the update's state (eqs. 8-15): computed again on first access, since
        the update itself keeps only what it returns."""
        controller, xi, zeta = self.state
        return hierarchy_terms(controller.model, controller.tasks, xi, zeta, controller.task_arrays)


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
        self.momentum_first = isinstance(tasks[0], CGMomentumTask)
        self.stacked_gains = StackedGains.of(gains, tuple(t.dim for t in tasks), self.momentum_first)
        v = model.vehicle
        self.lower = np.array([t.thrust_min for t in v.thrusters] + [-j.torque_limit for j in v.joints])
        self.upper = np.array([t.thrust_max for t in v.thrusters] + [j.torque_limit for j in v.joints])
        self.task_arrays = task_arrays(tasks)
        self._terms = UpdateTerms.empty(model, tasks)
        o, vo = self.task_arrays.offset, self.task_arrays.value_offset
        self._slices = [(slice(o[i], o[i] + (t.value_size if i == 0 and self.momentum_first else t.dim)),
                         slice(o[i], o[i + 1]), slice(vo[i], vo[i + 1])) for i, t in enumerate(tasks)]

    def update(self, xi: np.ndarray, zeta: np.ndarray, refs: list[TaskReference]) -> ControlOutput:
        xi = np.array(xi, dtype=float)  # copies: the output's ``terms`` are computed from them on demand
        zeta = np.array(zeta, dtype=float)
        t0 = time.perf_counter()
        hierarchy_update(self.model.arrays, self.task_arrays, xi, zeta, self._terms)  # eqs. (7)-(15)
        t1 = time.perf_counter()
        F, x_tilde, s = law_kernel(self.task_arrays, self._terms, StackedReference.of(refs), self.stacked_gains,
                                   self.momentum_first)  # eqs. (25)-(35)
        x = self._terms.x.copy()
        law = LawOutput(F, [x_tilde[e] for e, _, _ in self._slices], [s[r] for _, r, _ in self._slices],
                        [x[v] for _, _, v in self._slices])
        t2 = time.perf_counter()
        m = self.model.m
        h = self._terms
        u, flags = allocation_kernel(h.J_bar, h.g, h.B, F, m, self.lower, self.upper, self.clip)  # eqs. (37)-(38)
        sat = Saturation(flags[:m], flags[m:])
        if self.stop_on_saturation and sat.count:
            self._refuse(u, sat)
        t3 = time.perf_counter()
        return ControlOutput(u[:m], u[m:], sat, law, {"hierarchy": t1 - t0, "law": t2 - t1, "allocation": t3 - t2},
                             (self, xi, zeta))

    def _refuse(self, u: np.ndarray, sat: Saturation) -> None:
        """stop_on_saturation: the first saturating actuator, its command and its limits."""
        v, m = self.model.vehicle, self.model.m
        i = int(np.flatnonzero(np.concatenate([sat.thr, sat.joint]))[0])
        name, unit = (f"thruster {v.thrusters[i].name}", "N") if i < m else (f"joint {v.joints[i - m].name}", "N m")
        raise SaturationError(f"{name} saturated: command {u[i]:.4g} {unit} beyond [{self.lower[i]:.4g}, "
                              f"{self.upper[i]:.4g}] {unit} (stop_on_saturation)")
