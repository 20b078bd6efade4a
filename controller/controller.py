"""The prioritized task-space controller with structure-preserving allocation (Sections 3-4).

One update: hierarchy terms at the measured state (eqs. 7-15), the control law (25)-(35), and the
allocation u = B^{double dagger} (g + J_bar^T F) of eqs. (37)-(38), in one compiled call
(``update_kernel``). The controller's model is its own vehicle description (Assumption 4: by default
without added mass), not the plant's.

The functions of the stages are inlined into ``update_kernel`` when it is compiled (numba's
``inline="always"``): compiling one function, rather than a chain of separately compiled and linked
ones, takes about a third less time and gives slightly faster code. They stay callable on their own.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

import numpy as np
from numba import njit

from uvms.plant import Model

from .allocation import Saturation, allocation_kernel
from .clock import monotonic_ns
from .control_law import (LawOutput, StackedGains, TaskGains, TaskReference, law_kernel, split_references,
                          stack_references)
from .errors import ControllerError, SaturationError
from .hierarchy import HierarchyTerms, hierarchy_kernel, hierarchy_terms
from .tasks import CGMomentumTask, Task, task_arrays

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ControlOutput:
    """One update's commands and what the law computed on the way.

    ``timings`` (seconds): the compiled stages ``hierarchy``, ``law``, ``allocation`` (read from the
    monotonic clock inside the call, see ``clock``), and ``overhead``, the rest of ``update``: passing
    the state and references into compiled code and the results back. They sum to the update's time.
    """

    tau_thr: np.ndarray
    tau_joint: np.ndarray
    saturation: Saturation
    law: LawOutput
    timings: dict[str, float]
    state: tuple = field(repr=False, compare=False)  # (controller, xi, zeta) of the update

    @cached_property
    def terms(self) -> HierarchyTerms:
        """The hierarchy terms at the update's state (eqs. 8-15): computed again on first access, since
        the update itself keeps only what it returns."""
        controller, xi, zeta = self.state
        return hierarchy_terms(controller.model, controller.tasks, xi, zeta, controller.task_arrays)


class UpdateSettings(NamedTuple):
    """What the compiled update takes besides the model, the tasks, the state and the references."""

    gains: StackedGains
    momentum_first: bool  # the first task is the CG/momentum task (Section 4.1)
    lower: np.ndarray  # actuator limits, [thrusters; joints]
    upper: np.ndarray
    clip: bool


@njit(cache=True)
def update_kernel(model, tasks, xi, zeta, references, settings):
    """Eqs. (7)-(15), (25)-(35) and (37)-(38) at (xi, zeta) for the references (``stack_references``):
    the task values x, F, x_tilde, s, u, the saturation flags, and the clock at the stage boundaries (ns)."""
    clock = np.empty(4, np.int64)
    clock[0] = monotonic_ns()
    h = hierarchy_kernel(model, tasks, xi, zeta)  # eqs. (7)-(15)
    clock[1] = monotonic_ns()
    ref = split_references(references, tasks.value_offset[-1])
    F, x_tilde, s = law_kernel(tasks, h, ref, settings)  # eqs. (25)-(35)
    clock[2] = monotonic_ns()
    u, flags = allocation_kernel(h.J_bar, h.s.g, h.s.B, F, settings)  # eqs. (37)-(38)
    clock[3] = monotonic_ns()
    return h.x.copy(), F, x_tilde, s, u, flags, clock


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
        self.model, self.tasks, self.gains = model, tasks, gains
        self.stop_on_saturation = stop_on_saturation
        v = model.vehicle
        self.lower = np.array([t.thrust_min for t in v.thrusters] + [-j.torque_limit for j in v.joints])
        self.upper = np.array([t.thrust_max for t in v.thrusters] + [j.torque_limit for j in v.joints])
        self._momentum_first = isinstance(tasks[0], CGMomentumTask)
        self._clip = clip
        self.stacked_gains = StackedGains.of(gains, tuple(t.dim for t in tasks), self._momentum_first)
        self.task_arrays = task_arrays(tasks)
        o, vo = self.task_arrays.offset, self.task_arrays.value_offset
        self._value_size = int(vo[-1])
        self._slices = [(slice(o[i], o[i] + (t.value_size if i == 0 and self._momentum_first else t.dim)),
                         slice(o[i], o[i + 1]), slice(vo[i], vo[i + 1])) for i, t in enumerate(tasks)]

    @property
    def stacked_gains(self) -> StackedGains:
        return self._settings.gains

    @stacked_gains.setter
    def stacked_gains(self, gains: StackedGains) -> None:
        self._settings = UpdateSettings(gains, self._momentum_first, self.lower, self.upper, self._clip)

    @property
    def clip(self) -> bool:
        return self._clip

    @clip.setter
    def clip(self, value: bool) -> None:
        self._clip = bool(value)
        self._settings = self._settings._replace(clip=self._clip)

    def update(self, xi: np.ndarray, zeta: np.ndarray, refs: list[TaskReference]) -> ControlOutput:
        t0 = time.perf_counter()
        xi = np.array(xi, dtype=float)  # copies: the output's ``terms`` are computed from them on demand
        zeta = np.array(zeta, dtype=float)
        if xi.shape != (7 + self.model.n,) or zeta.shape != (self.model.dof,):
            raise ControllerError(f"state: xi and zeta must have {7 + self.model.n} and {self.model.dof} values, "
                                  f"got shapes {xi.shape} and {zeta.shape}")
        x, F, x_tilde, s, u, flags, clock = update_kernel(self.model.arrays, self.task_arrays, xi, zeta,
                                                          self._stacked(refs), self._settings)
        law = LawOutput(F, [x_tilde[e] for e, _, _ in self._slices], [s[r] for _, r, _ in self._slices],
                        [x[v] for _, _, v in self._slices])
        m = self.model.m
        sat = Saturation(flags[:m], flags[m:])
        if self.stop_on_saturation and sat.count:
            self._refuse(u, sat)
        c = clock.tolist()
        timings = {"hierarchy": (c[1] - c[0]) * 1e-9, "law": (c[2] - c[1]) * 1e-9, "allocation": (c[3] - c[2]) * 1e-9,
                   "overhead": time.perf_counter() - t0 - (c[3] - c[0]) * 1e-9}
        return ControlOutput(u[:m], u[m:], sat, law, timings, (self, xi, zeta))

    def _stacked(self, refs: list[TaskReference]) -> np.ndarray:
        """``stack_references``, refused with the task named if the references have the wrong size."""
        if len(refs) != len(self.tasks):
            raise ControllerError(f"references: {len(refs)} given for {len(self.tasks)} tasks")
        stacked = stack_references(refs)
        if stacked.size != self._value_size + 2 * self.model.dof:
            for t, r in zip(self.tasks, refs):
                if np.size(r.x) != t.value_size or np.size(r.xd) != t.dim or np.size(r.xdd) != t.dim:
                    raise ControllerError(f"references: task {t.name!r} takes x_d of {t.value_size} values and "
                                          f"x_d_dot, x_d_ddot of {t.dim}, got {np.size(r.x)}, {np.size(r.xd)}, "
                                          f"{np.size(r.xdd)}")
        return stacked

    def _refuse(self, u: np.ndarray, sat: Saturation) -> None:
        """stop_on_saturation: the first saturating actuator, its command and its limits."""
        v, m = self.model.vehicle, self.model.m
        i = int(np.flatnonzero(np.concatenate([sat.thr, sat.joint]))[0])
        name, unit = (f"thruster {v.thrusters[i].name}", "N") if i < m else (f"joint {v.joints[i - m].name}", "N m")
        raise SaturationError(f"{name} saturated: command {u[i]:.4g} {unit} beyond [{self.lower[i]:.4g}, "
                              f"{self.upper[i]:.4g}] {unit} (stop_on_saturation)")
