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
from numba import njit

from uvms.plant import Model
from uvms.plant.kinematics import frame_of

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

    def error(self, x: np.ndarray, x_d: np.ndarray) -> np.ndarray:
        """x_tilde = x - x_d (eq. 31)."""
        return x - x_d

    def labels(self) -> list[str]:
        """Names of the task-velocity components, for results files."""
        return [str(k + 1) for k in range(self.dim)]

    def spec(self) -> tuple[int, int, np.ndarray, np.ndarray]:
        """The compiled description (kind code, link, point, joints) shared by ``jacobian`` and the
        compiled hierarchy (``hierarchy._hierarchy_kernel``)."""
        raise NotImplementedError

    def jacobian(self, s: ConfigurationTerms) -> np.ndarray:
        code, link, r, joints = self.spec()
        return task_jacobian(code, link, r, joints, self.dim, s.R, s.o, s.J, s.M, s.p_cg, s.model.total_mass)


KIND_CODES = {"cg-momentum": 0, "frame-pose": 1, "frame-position": 2, "link-pointing": 3, "joint-angles": 4}
_NO_JOINTS = np.zeros(0, dtype=np.int64)


@dataclass
class CGMomentumTask(Task):
    """Primary task: CG position and total rotational momentum about the CG, v_1 = X h (eq. 17, 23)."""

    def __post_init__(self):
        self.dim, self.value_size, self.kind = 6, 3, "cg-momentum"

    def value(self, s: ConfigurationTerms) -> np.ndarray:
        return s.p_cg.copy()

    def spec(self):
        """J_1 = X Ad_cb^{-T} [M_b M_bm] (eq. 18), X = blkdiag(I_3 / m_tot, I_3) (eq. 23)."""
        return 0, 0, np.zeros(3), _NO_JOINTS

    def error(self, x: np.ndarray, x_d: np.ndarray) -> np.ndarray:
        return x - x_d  # p_cg_tilde (3): the momentum part has no position (Section 4)

    def labels(self) -> list[str]:
        return ["pcg_x", "pcg_y", "pcg_z", "hrot_x", "hrot_y", "hrot_z"]


@njit(cache=True)
def _cg_momentum_jacobian(R0, o0, p_cg, M, m_tot):
    r = R0.T @ (p_cg - o0)  # CG in base coordinates
    # Ad_cb^{-T} = [[R0, 0], [-R0 r^, R0]] (force transform from the base frame to frame c, eq. 16)
    # and X = blkdiag(I_3 / m_tot, I_3) (eq. 23), applied block by block to [M_b M_bm] = M[0:6]
    N = M.shape[1]
    lin = M[0:3, :].copy()
    ang = M[3:6, :].copy()  # a copy: M itself must not change
    for c in range(N):  # ang - r x lin, column by column
        lx, ly, lz = lin[0, c], lin[1, c], lin[2, c]
        ang[0, c] -= r[1] * lz - r[2] * ly
        ang[1, c] -= r[2] * lx - r[0] * lz
        ang[2, c] -= r[0] * ly - r[1] * lx
    J = np.empty((6, N))
    J[0:3] = (R0 / m_tot) @ lin
    J[3:6] = R0 @ ang
    return J


@njit(cache=True)
def _frame_jacobian_kernel(R, J_link, r):
    """[p_dot; omega] (world) of a point r of a link: [[R, -R r^], [0, R]] J_link."""
    N = J_link.shape[1]
    out = np.empty((6, N))
    for c in range(N):
        v0, v1, v2 = J_link[0, c], J_link[1, c], J_link[2, c]
        w0, w1, w2 = J_link[3, c], J_link[4, c], J_link[5, c]
        u0 = v0 + w1 * r[2] - w2 * r[1]  # v + w x r
        u1 = v1 + w2 * r[0] - w0 * r[2]
        u2 = v2 + w0 * r[1] - w1 * r[0]
        for k in range(3):
            out[k, c] = R[k, 0] * u0 + R[k, 1] * u1 + R[k, 2] * u2
            out[3 + k, c] = R[k, 0] * w0 + R[k, 1] * w1 + R[k, 2] * w2
    return out


@njit(cache=True)
def _pointing_jacobian(R, J_link):
    """Rows d(pitch, yaw)/dt of a link's x axis d = R e_x, with d_dot = omega x d."""
    d = R[:, 0]
    rho = np.sqrt(d[0] ** 2 + d[1] ** 2)
    grad = np.array([[d[2] * d[0] / rho, d[2] * d[1] / rho, -rho],  # d pitch / d d
                     [-d[1] / rho**2, d[0] / rho**2, 0.0]])  # d yaw / d d
    minus_d_hat = np.array([[0.0, d[2], -d[1]], [-d[2], 0.0, d[0]], [d[1], -d[0], 0.0]])  # -d^
    J_omega = np.ascontiguousarray(_frame_jacobian_kernel(R, J_link, np.zeros(3))[3:6])
    return (grad @ minus_d_hat) @ J_omega


@njit(cache=True)
def task_jacobian(code, link, r, joints, dim, R, o, J, M, p_cg, m_tot):
    """J_i (dim x N) of a task given by its compiled description (see ``Task.spec``)."""
    if code == 0:
        return _cg_momentum_jacobian(R[0], o[0], p_cg, M, m_tot)
    if code == 1:
        return _frame_jacobian_kernel(R[link], J[link], r)
    if code == 2:
        return np.ascontiguousarray(_frame_jacobian_kernel(R[link], J[link], r)[0:3])
    if code == 3:
        return _pointing_jacobian(R[link], J[link])
    out = np.zeros((dim, M.shape[0]))
    for k in range(dim):
        out[k, 6 + joints[k]] = 1.0
    return out


@dataclass
class FramePoseTask(Task):
    """Pose of a named frame (6): value [p; q] (7), velocity [p_dot; omega] in the world frame."""

    frame: str = ""
    model: Model | None = None

    def __post_init__(self):
        self.dim, self.value_size, self.kind = 6, 7, "frame-pose"
        self._link, self._r, self._Rf = frame_of(self.model, self.frame)
        self._r = np.ascontiguousarray(self._r, dtype=float)

    def value(self, s: ConfigurationTerms) -> np.ndarray:
        R = s.R[self._link]
        return np.concatenate([s.o[self._link] + R @ self._r, rot_to_quat(R @ self._Rf)])

    def spec(self):
        return 1, self._link, self._r, _NO_JOINTS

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
        self._r = np.ascontiguousarray(self._r, dtype=float)

    def value(self, s: ConfigurationTerms) -> np.ndarray:
        return s.o[self._link] + s.R[self._link] @ self._r

    def spec(self):
        return 2, self._link, self._r, _NO_JOINTS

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

    def spec(self):
        return 3, self._link, np.zeros(3), _NO_JOINTS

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

    def spec(self):
        return 4, 0, np.zeros(3), np.asarray(self.joints, dtype=np.int64)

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
