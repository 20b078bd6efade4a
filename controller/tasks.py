"""Tasks x_i = f_i(xi) with Jacobians J_i (eq. 5-6): x_i_dot = J_i zeta.

A task gives its value, its Jacobian and its error against a reference, from the shared
``ConfigurationTerms``; the compiled functions behind them (``controller/core/task_kinematics.c``)
also give the time derivative J_i_dot, and the controller runs them over the whole stack in one call. Velocities of
orientation tasks are angular velocities in the world frame, and their errors are quaternion-based
(``rotations.orientation_error``).

The first task of a stack may be the momentum-like CG task (eq. 16-17, 23), whose velocity is
v_1 = X h = [p_cg_dot; h_rot] and whose only position-like variable is p_cg (Section 4).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from uvms.plant import Model
from uvms.plant.kinematics import frame_of

from . import ccontroller
from . import task_kinematics as tk
from .task_kinematics import TaskArrays
from .rotations import orientation_error
from .terms import ConfigurationTerms

@dataclass
class Task:
    """Base class: ``name``, task dimension ``dim``, and the size of the value representation."""

    name: str
    dim: int = field(init=False)
    value_size: int = field(init=False)
    kind: str = field(init=False, default="")

    def value(self, s: ConfigurationTerms) -> np.ndarray:
        raise NotImplementedError

    def jacobian(self, s: ConfigurationTerms) -> np.ndarray:
        raise NotImplementedError

    def error(self, x: np.ndarray, x_d: np.ndarray) -> np.ndarray:
        """x_tilde = x - x_d (eq. 31)."""
        return x - x_d

    def labels(self) -> list[str]:
        """Names of the task-velocity components, for results files."""
        return [str(k + 1) for k in range(self.dim)]

    def spec(self) -> tuple[int, int, np.ndarray, np.ndarray, np.ndarray]:
        """The compiled description (kind code, link, frame origin, frame axes, joints) that
        ``task_arrays`` stacks for the compiled hierarchy."""
        raise NotImplementedError

    def _compiled(self, s: ConfigurationTerms) -> tuple[np.ndarray, np.ndarray]:
        """x_i and J_i of the compiled task kinematics at the terms s (a one-task core per model)."""
        core = _core_of(self, s.model)
        core.xi[:], core.R[:], core.o[:], core.J[:], core.M[:], core.p_cg[:] = s.xi, s.R, s.o, s.J, s.M, s.p_cg
        for a in (core.zeta, core.Jd, core.M_dot, core.p_cg_dot):
            a[:] = 0.0
        core.call("task_stack", f"task {self.name!r}")
        return core.x.copy(), core.J_aug.copy()


_NO_JOINTS = np.zeros(0, dtype=np.int64)


def _core_of(task: Task, model: Model) -> ccontroller.CoreController:
    """The compiled core of the one-task stack [task] on ``model``, built once per task and model."""
    cores = task.__dict__.setdefault("_cores", {})
    entry = cores.get(id(model))
    if entry is None or entry[0] is not model:
        entry = cores[id(model)] = (model, ccontroller.CoreController(model, task_arrays([task])))
    return entry[1]


@dataclass
class CGMomentumTask(Task):
    """Primary task: CG position and total rotational momentum about the CG, v_1 = X h (eq. 17, 23)."""

    def __post_init__(self):
        self.dim, self.value_size, self.kind = 6, 3, "cg-momentum"

    def value(self, s: ConfigurationTerms) -> np.ndarray:
        return s.p_cg.copy()

    def jacobian(self, s: ConfigurationTerms) -> np.ndarray:
        """J_1 = X Ad_cb^{-T} [M_b M_bm] (eq. 18), X = blkdiag(I_3 / m_tot, I_3) (eq. 23)."""
        return self._compiled(s)[1]

    def spec(self):
        return tk.CG_MOMENTUM, 0, np.zeros(3), np.eye(3), _NO_JOINTS

    def error(self, x: np.ndarray, x_d: np.ndarray) -> np.ndarray:
        return x - x_d  # p_cg_tilde (3): the momentum part has no position (Section 4)

    def labels(self) -> list[str]:
        return ["pcg_x", "pcg_y", "pcg_z", "hrot_x", "hrot_y", "hrot_z"]


@dataclass
class FramePoseTask(Task):
    """Pose of a named frame (6): value [p; q] (7), velocity [p_dot; omega] in the world frame."""

    frame: str = ""
    model: Model | None = None

    def __post_init__(self):
        self.dim, self.value_size, self.kind = 6, 7, "frame-pose"
        self._link, self._r, self._Rf = frame_of(self.model, self.frame)
        self._r = np.ascontiguousarray(self._r, dtype=float)
        self._Rf = np.ascontiguousarray(self._Rf, dtype=float)

    def value(self, s: ConfigurationTerms) -> np.ndarray:
        return self._compiled(s)[0]

    def jacobian(self, s: ConfigurationTerms) -> np.ndarray:
        return self._compiled(s)[1]

    def spec(self):
        return tk.FRAME_POSE, self._link, self._r, self._Rf, _NO_JOINTS

    def error(self, x: np.ndarray, x_d: np.ndarray) -> np.ndarray:
        x, x_d = np.asarray(x, float), np.asarray(x_d, float)
        return np.r_[x[0:3] - x_d[0:3], orientation_error(x[3:7], x_d[3:7])]

    def labels(self) -> list[str]:
        return ["x", "y", "z", "rx", "ry", "rz"]


@dataclass
class FramePositionTask(Task):
    """Position of a named frame (3), world frame."""

    frame: str = ""
    model: Model | None = None

    def __post_init__(self):
        self.dim, self.value_size, self.kind = 3, 3, "frame-position"
        self._link, self._r, _ = frame_of(self.model, self.frame)
        self._r = np.ascontiguousarray(self._r, dtype=float)

    def value(self, s: ConfigurationTerms) -> np.ndarray:
        return s.o[self._link] + s.R[self._link] @ self._r

    def jacobian(self, s: ConfigurationTerms) -> np.ndarray:
        return self._compiled(s)[1]

    def spec(self):
        return tk.FRAME_POSITION, self._link, self._r, np.eye(3), _NO_JOINTS

    def labels(self) -> list[str]:
        return ["x", "y", "z"]


@dataclass
class LinkPointingTask(Task):
    """Pitch and yaw (2) of a link's x axis in the NED world frame (pitch positive nose up)."""

    frame: str = ""
    model: Model | None = None

    def __post_init__(self):
        self.dim, self.value_size, self.kind = 2, 2, "link-pointing"
        self._link, _, _ = frame_of(self.model, self.frame)

    def value(self, s: ConfigurationTerms) -> np.ndarray:
        return self._compiled(s)[0]

    def jacobian(self, s: ConfigurationTerms) -> np.ndarray:
        return self._compiled(s)[1]

    def spec(self):
        return tk.LINK_POINTING, self._link, np.zeros(3), np.eye(3), _NO_JOINTS

    def error(self, x: np.ndarray, x_d: np.ndarray) -> np.ndarray:
        e = np.asarray(x, float) - np.asarray(x_d, float)  # the yaw difference wrapped to [-pi, pi)
        e[1] = (e[1] + np.pi) % (2 * np.pi) - np.pi
        return e

    def labels(self) -> list[str]:
        return ["pitch", "yaw"]


@dataclass
class JointAnglesTask(Task):
    """A subset of the joint angles."""

    joints: tuple[int, ...] = ()
    model: Model | None = None

    def __post_init__(self):
        self.dim = self.value_size = len(self.joints)
        self.kind = "joint-angles"

    def value(self, s: ConfigurationTerms) -> np.ndarray:
        return s.xi[7 + np.asarray(self.joints)]

    def jacobian(self, s: ConfigurationTerms) -> np.ndarray:
        J = np.zeros((self.dim, s.N))
        J[np.arange(self.dim), 6 + np.asarray(self.joints)] = 1.0
        return J

    def spec(self):
        return tk.JOINT_ANGLES, 0, np.zeros(3), np.eye(3), np.asarray(self.joints, dtype=np.int64)

    def labels(self) -> list[str]:
        return [self.model.vehicle.joints[j].name for j in self.joints]


def task_arrays(tasks: list[Task]) -> TaskArrays:
    """The compiled description of a stack of tasks (``task_kinematics.TaskArrays``)."""
    specs = [t.spec() for t in tasks]
    q = len(tasks)
    joints = np.zeros((q, max(t.dim for t in tasks)), dtype=np.int64)
    for i, (*_, jt) in enumerate(specs):
        joints[i, :jt.size] = jt
    return TaskArrays(code=np.array([sp[0] for sp in specs], dtype=np.int64),
                      link=np.array([sp[1] for sp in specs], dtype=np.int64),
                      point=np.array([sp[2] for sp in specs], dtype=float).reshape(q, 3),
                      rotation=np.array([sp[3] for sp in specs], dtype=float).reshape(q, 3, 3),
                      joints=joints,
                      offset=np.cumsum([0] + [t.dim for t in tasks]).astype(np.int64),
                      value_offset=np.cumsum([0] + [t.value_size for t in tasks]).astype(np.int64))


def jacobian_rate(task: Task, model: Model, xi: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """J_i_dot: the time derivative of task i's Jacobian along xi_dot = T(xi) zeta (exact)."""
    core = _core_of(task, model)
    core.set_state(np.asarray(xi, dtype=float), np.asarray(zeta, dtype=float))
    core.call("motion_terms", f"task {task.name!r}")
    core.call("task_stack", f"task {task.name!r}")
    return core.J_aug_dot.copy()


def jacobian_dot_zeta(task: Task, model: Model, xi: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """J_i_dot zeta (the task acceleration at zeta_dot = 0)."""
    return jacobian_rate(task, model, xi, zeta) @ np.asarray(zeta, float)
