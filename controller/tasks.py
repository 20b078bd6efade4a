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


def skew(a: np.ndarray) -> np.ndarray:
    """Cross-product matrix a^ (a^ b = a x b)."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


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
        return _cg_momentum_jacobian(s.R[0], s.o[0], s.p_cg, s.M, s.model.total_mass)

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


def _frame_jacobian(s: ConfigurationTerms, link: int, r: np.ndarray) -> np.ndarray:
    return _frame_jacobian_kernel(s.R[link], s.J[link], r)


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
        J_omega = _frame_jacobian_kernel(R, s.J[self._link], np.zeros(3))[3:6]  # world angular velocity
        return (grad @ -skew(d)) @ J_omega  # d_dot = omega x d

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
