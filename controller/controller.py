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
from uvms.plant.rbda import ModelArrays

from .allocation import Saturation, allocation_kernel
from .clock import monotonic_ns
from .control_law import (LawOutput, StackedGains, TaskGains, TaskReference, law_kernel, split_references,
                          stack_references)
from .errors import ControllerError, SaturationError
from .hierarchy import HierarchyTerms, hierarchy_kernel, hierarchy_terms
from .task_kinematics import TaskArrays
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
def update_kernel(model_fields, task_fields, xi, zeta, references, settings_fields):
    """Eqs. (7)-(15), (25)-(35) and (37)-(38) at (xi, zeta) for the references (``stack_references``):
    [x; F; x_tilde; s; u] (task values, eq. 25's F, errors, sliding variables, commands) in one array,
    the saturation flags, and the clock at the stage boundaries (ns).

    The model (``ModelArrays``), the tasks (``TaskArrays``) and the settings (``UpdateSettings``, gains
    included) come as plain tuples of their fields: numba takes a plain tuple from Python in about
    half the time of a NamedTuple, and this call is made at every update."""
    clock = np.empty(4, np.int64)
    clock[0] = monotonic_ns()
    model, tasks = ModelArrays(*model_fields), TaskArrays(*task_fields)
    gains, momentum_first, lower, upper, clip = settings_fields
    settings = UpdateSettings(StackedGains(*gains), momentum_first, lower, upper, clip)
    h = hierarchy_kernel(model, tasks, xi, zeta)  # eqs. (7)-(15)
    clock[1] = monotonic_ns()
    ref = split_references(references, tasks.value_offset[-1])
    F, x_tilde, s = law_kernel(tasks, h, ref, settings)  # eqs. (25)-(35)
    clock[2] = monotonic_ns()
    u, flags = allocation_kernel(h.J_bar, h.s.g, h.s.B, F, settings)  # eqs. (37)-(38)
    clock[3] = monotonic_ns()
    return np.concatenate((h.x, F, x_tilde, s, u)), flags, clock


@dataclass(frozen=True)
class _OutputLayout:
    """Where each output lies in the array ``update_kernel`` returns: [x; F; x_tilde; s; u]."""

    x: list[slice]  # per task
    F: slice
    x_tilde: list[slice]  # per task; the CG task's is p_cg_tilde (3)
    s: list[slice]
    u: slice
    tau_thr: slice
    tau_joint: slice

    @staticmethod
    def of(arrays: TaskArrays, tasks: list[Task], model: Model) -> "_OutputLayout":
        o, vo, N, m = arrays.offset, arrays.value_offset, model.dof, model.m
        F, e, s, u = (int(vo[-1]) + k * N for k in range(4))
        return _OutputLayout([slice(vo[i], vo[i + 1]) for i in range(len(tasks))], slice(F, F + N),
                             [slice(e + o[i], e + o[i] + (t.value_size if t.kind == "cg-momentum" else t.dim))
                              for i, t in enumerate(tasks)],
                             [slice(s + o[i], s + o[i + 1]) for i in range(len(tasks))],
                             slice(u, u + m + model.n), slice(u, u + m), slice(u + m, u + m + model.n))


def _fields(settings: UpdateSettings) -> tuple:
    """``settings`` as the plain tuples ``update_kernel`` takes."""
    return (tuple(settings.gains), settings.momentum_first, settings.lower, settings.upper, settings.clip)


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
        self._settings = UpdateSettings(
            StackedGains.of(gains, tuple(t.dim for t in tasks), isinstance(tasks[0], CGMomentumTask)),
            isinstance(tasks[0], CGMomentumTask),
            np.array([t.thrust_min for t in v.thrusters] + [-j.torque_limit for j in v.joints], dtype=float),
            np.array([t.thrust_max for t in v.thrusters] + [j.torque_limit for j in v.joints], dtype=float), bool(clip))
        self._settings_fields = _fields(self._settings)
        self.task_arrays = task_arrays(tasks)
        self._model_fields, self._task_fields = tuple(model.arrays), tuple(self.task_arrays)
        self._value_size = int(self.task_arrays.value_offset[-1])
        self._out = _OutputLayout.of(self.task_arrays, tasks, model)

    # Gains (the controller FMU sets them), limits and clipping are read by the compiled update from
    # one settings tuple, rebuilt whenever one of them is set.

    @property
    def stacked_gains(self) -> StackedGains:
        return self._settings.gains

    @stacked_gains.setter
    def stacked_gains(self, gains: StackedGains) -> None:
        self._set(gains=StackedGains(*(np.ascontiguousarray(a, dtype=float) for a in gains)))

    @property
    def lower(self) -> np.ndarray:
        return self._settings.lower

    @lower.setter
    def lower(self, value: np.ndarray) -> None:
        self._set(lower=np.array(value, dtype=float))

    @property
    def upper(self) -> np.ndarray:
        return self._settings.upper

    @upper.setter
    def upper(self, value: np.ndarray) -> None:
        self._set(upper=np.array(value, dtype=float))

    @property
    def clip(self) -> bool:
        return self._settings.clip

    @clip.setter
    def clip(self, value: bool) -> None:
        self._set(clip=bool(value))

    def _set(self, **changes) -> None:
        self._settings = self._settings._replace(**changes)
        self._settings_fields = _fields(self._settings)

    def update(self, xi: np.ndarray, zeta: np.ndarray, refs: list[TaskReference]) -> ControlOutput:
        t0 = time.perf_counter()
        xi = np.array(xi, dtype=float)  # copies: the output's ``terms`` are computed from them on demand
        zeta = np.array(zeta, dtype=float)
        if xi.shape != (7 + self.model.n,) or zeta.shape != (self.model.dof,):
            raise ControllerError(f"state: xi and zeta must have {7 + self.model.n} and {self.model.dof} values, "
                                  f"got shapes {xi.shape} and {zeta.shape}")
        values, flags, clock = update_kernel(self._model_fields, self._task_fields, xi, zeta, self._stacked(refs),
                                             self._settings_fields)
        o, m = self._out, self.model.m
        law = LawOutput(values[o.F], [values[sl] for sl in o.x_tilde], [values[sl] for sl in o.s],
                        [values[sl] for sl in o.x])
        sat = Saturation(flags[:m], flags[m:])
        if self.stop_on_saturation and sat.count:
            self._refuse(values[o.u], sat)
        c = clock.tolist()
        timings = {"hierarchy": (c[1] - c[0]) * 1e-9, "law": (c[2] - c[1]) * 1e-9, "allocation": (c[3] - c[2]) * 1e-9,
                   "overhead": time.perf_counter() - t0 - (c[3] - c[0]) * 1e-9}
        return ControlOutput(values[o.tau_thr], values[o.tau_joint], sat, law, timings, (self, xi, zeta))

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
