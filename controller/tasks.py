"""Tasks x_i = f_i(xi) with Jacobians J_i (eq. 5-6): x_i_dot = J_i zeta.

A task gives its value, its Jacobian and its error against a reference, from the shared
``ConfigurationTerms``. Velocities of orientation tasks are angular velocities in the world frame,
and their errors are quaternion-based (``rotations.orientation_error``). J_i_dot zeta is the
directional derivative of J_i along the motion (``jacobian_dot_zeta``).

The first task of a stack may be the momentum-like CG task (eq. 16-17, 23), whose velocity is
v_1 = X h = [p_cg_dot; h_rot] and whose only position-like variable is p_cg (Section 4).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from uvms.plant import Model
from uvms.plant.kinematics import frame_of
from uvms.plant.spatial import skew

from .rotations import orientation_error, rot_to_quat
from .terms import ConfigurationTerms, configuration_terms, retract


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


@dataclass
class CGMomentumTask(Task):
    """Primary task: CG position and total rotational momentum about the CG, v_1 = X h (eq. 17, 23)."""

    def __post_init__(self):
        self.dim, self.value_size, self.kind = 6, 3, "cg-momentum"

    def value(self, s: ConfigurationTerms) -> np.ndarray:
        return s.p_cg.copy()

    def jacobian(self, s: ConfigurationTerms) -> np.ndarray:
        """J_1 = X Ad_cb^{-T} [M_b M_bm] (eq. 18), X = blkdiag(I_3 / m_tot, I_3) (eq. 23)."""
        R0 = s.R[0]
        r = R0.T @ (s.p_cg - s.o[0])  # CG in base coordinates
        Ad_cb_invT = np.zeros((6, 6))  # force transform from the base frame b to frame c (eq. 16)
        Ad_cb_invT[0:3, 0:3] = R0
        Ad_cb_invT[3:6, 0:3] = -R0 @ skew(r)
        Ad_cb_invT[3:6, 3:6] = R0
        X = np.diag(np.r_[np.full(3, 1.0 / s.model.total_mass), np.ones(3)])
        return X @ Ad_cb_invT @ s.M[0:6, :]

    def error(self, x: np.ndarray, x_d: np.ndarray) -> np.ndarray:
        return x - x_d  # p_cg_tilde (3): the momentum part has no position (Section 4)

    def labels(self) -> list[str]:
        return ["pcg_x", "pcg_y", "pcg_z", "hrot_x", "hrot_y", "hrot_z"]


def _frame_jacobian(s: ConfigurationTerms, link: int, r: np.ndarray) -> np.ndarray:
    W = np.zeros((6, 6))
    W[0:3, 0:3] = s.R[link]
    W[0:3, 3:6] = -s.R[link] @ skew(r)
    W[3:6, 3:6] = s.R[link]
    return W @ s.J[link]


@dataclass
class FramePoseTask(Task):
    """Pose of a named frame (6): value [p; q] (7), velocity [p_dot; omega] in the world frame."""

    frame: str = ""
    model: Model | None = None

    def __post_init__(self):
        self.dim, self.value_size, self.kind = 6, 7, "frame-pose"
        self._link, self._r, self._Rf = frame_of(self.model, self.frame)

    def value(self, s: ConfigurationTerms) -> np.ndarray:
        R = s.R[self._link]
        return np.concatenate([s.o[self._link] + R @ self._r, rot_to_quat(R @ self._Rf)])

    def jacobian(self, s: ConfigurationTerms) -> np.ndarray:
        return _frame_jacobian(s, self._link, self._r)

    def error(self, x: np.ndarray, x_d: np.ndarray) -> np.ndarray:
        return np.concatenate([x[0:3] - x_d[0:3], orientation_error(x[3:7], x_d[3:7])])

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

    def value(self, s: ConfigurationTerms) -> np.ndarray:
        return s.o[self._link] + s.R[self._link] @ self._r

    def jacobian(self, s: ConfigurationTerms) -> np.ndarray:
        return _frame_jacobian(s, self._link, self._r)[0:3]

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
        d = s.R[self._link][:, 0]
        return np.array([np.arctan2(-d[2], np.hypot(d[0], d[1])), np.arctan2(d[1], d[0])])

    def jacobian(self, s: ConfigurationTerms) -> np.ndarray:
        R = s.R[self._link]
        d = R[:, 0]
        rho = np.hypot(d[0], d[1])
        grad = np.array([[d[2] * d[0] / rho, d[2] * d[1] / rho, -rho],  # d pitch / d d
                         [-d[1] / rho**2, d[0] / rho**2, 0.0]])  # d yaw / d d
        J_omega = R @ s.J[self._link][3:6]  # world angular velocity
        return grad @ (-skew(d)) @ J_omega  # d_dot = omega x d

    def error(self, x: np.ndarray, x_d: np.ndarray) -> np.ndarray:
        e = x - x_d
        e[1] = (e[1] + np.pi) % (2 * np.pi) - np.pi  # yaw wraps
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

    def labels(self) -> list[str]:
        return [self.model.vehicle.joints[j].name for j in self.joints]


def jacobian_dot_zeta(task: Task, model: Model, xi: np.ndarray, zeta: np.ndarray, eps: float = 1e-5) -> np.ndarray:
    """J_i_dot zeta by a central directional derivative along xi_dot = T(xi) zeta (error O(eps^2))."""
    scale = np.abs(zeta).max()
    if scale == 0.0:
        return np.zeros(task.dim)
    h = eps / scale
    Jp = task.jacobian(configuration_terms(model, retract(model, xi, zeta, h)))
    Jm = task.jacobian(configuration_terms(model, retract(model, xi, zeta, -h)))
    return (Jp - Jm) @ zeta / (2 * h)
