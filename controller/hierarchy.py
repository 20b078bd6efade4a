"""Dynamically consistent task hierarchy (Section 3): eqs. (8)-(15).

``prioritize`` builds the prioritized Jacobians J_bar_i = J_i N_i^T with the projectors of eq. (9),
the stack J_bar (11) and its inverse (12), and the block-diagonal task inertia M_bar (13).
``hierarchy_terms`` adds, at a state (xi, zeta), the time derivative J_bar_dot, the task-space
Coriolis and damping matrices mu and delta (13), and G = J_bar (J_q^aug)^-1 with G_dot (14)-(15).

J_bar_dot and G_dot are central directional derivatives along xi_dot = T(xi) zeta on the
configuration manifold (``terms.retract``), with the configuration moved by eps = 1e-5 rad (or m):
truncation error O(eps^2) and round-off O(1e-16 / eps), i.e. about 1e-10 relative, checked in the tests
against a Richardson-extrapolated derivative and by the momentum identity of Section 4.1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from uvms.plant import Model
from uvms.plant.dynamics import configuration_kernel, kinematics_kernel, velocity_kernel

from .tasks import Task, task_jacobian
from .terms import ConfigurationTerms, _retract

FD_EPS = 1e-5


@dataclass(frozen=True)
class Prioritized:
    """The prioritized quantities at one configuration."""

    dims: tuple[int, ...]
    J_aug: np.ndarray  # J_q^aug = [J_1; ...; J_q] (eq. 7)
    J_bar: np.ndarray  # eq. (11)
    J_bar_inv: np.ndarray  # eq. (12)
    M_bar: np.ndarray  # eq. (13), block-diagonal
    N: tuple[np.ndarray, ...]  # projectors N_1 ... N_q (eq. 9)
    G: np.ndarray  # eq. (14)

    @property
    def slices(self) -> tuple[slice, ...]:
        """Row/column range of each task in task-space vectors and matrices."""
        o = [0]
        for d in self.dims:
            o.append(o[-1] + d)
        return tuple(slice(o[i], o[i + 1]) for i in range(len(self.dims)))

    def block(self, A: np.ndarray, i: int, j: int) -> np.ndarray:
        """Block (i, j) (0-based task indices) of a task-space matrix."""
        sl = self.slices
        return A[sl[i], sl[j]]


def prioritize(M: np.ndarray, J_aug: np.ndarray, dims: tuple[int, ...]) -> Prioritized:
    """Eqs. (8)-(12) and (14): prioritized Jacobians with dynamically consistent projectors."""
    J_bar, J_bar_inv, M_bar, N = _prioritize(M, np.ascontiguousarray(J_aug), np.asarray(dims, dtype=np.int64))
    G = J_bar @ np.linalg.inv(J_aug)  # eq. (14)
    return Prioritized(tuple(dims), J_aug, J_bar, J_bar_inv, M_bar, tuple(N), G)


@njit(cache=True)
def _prioritize(M, J_aug, dims):
    Nn = M.shape[0]
    M_inv = np.linalg.inv(M)
    N_i = np.eye(Nn)
    J_bar = np.empty_like(J_aug)
    J_bar_inv = np.empty_like(J_aug)
    M_bar = np.zeros_like(M)
    projectors = np.empty((dims.shape[0], Nn, Nn))
    r = 0
    for i in range(dims.shape[0]):
        m_i = dims[i]
        projectors[i] = N_i
        Jb = J_aug[r:r + m_i] @ N_i.T  # eq. (8)
        M_inv_JbT = M_inv @ Jb.T
        M_bar_i = np.linalg.inv(Jb @ M_inv_JbT)  # task inertia, block i of eq. (13)
        Jb_pinv = M_inv_JbT @ M_bar_i  # dynamically consistent pseudoinverse J_bar_i^{M+}
        N_i = N_i - Jb.T @ Jb_pinv.T  # eq. (9)
        J_bar[r:r + m_i] = Jb
        J_bar_inv[:, r:r + m_i] = Jb_pinv  # eq. (12)
        M_bar[r:r + m_i, r:r + m_i] = M_bar_i
        r += m_i
    return J_bar, J_bar_inv, M_bar, projectors


def stack_jacobians(tasks: list[Task], s: ConfigurationTerms) -> np.ndarray:
    """J_q^aug (eq. 7)."""
    J = np.empty((s.N, s.N))
    r = 0
    for t in tasks:
        J[r:r + t.dim] = t.jacobian(s)
        r += t.dim
    return J


@dataclass(frozen=True)
class HierarchyTerms:
    """Everything the control law needs at (xi, zeta)."""

    terms: ConfigurationTerms
    p: Prioritized
    J_bar_dot: np.ndarray
    G_dot: np.ndarray
    C: np.ndarray
    D: np.ndarray
    mu: np.ndarray  # eq. (13)
    delta: np.ndarray  # eq. (13)
    v: np.ndarray  # dynamically consistent task velocities v = J_bar zeta (eq. 11)
    x_dot: np.ndarray  # task velocities J_q^aug zeta (eq. 7)


def hierarchy_terms(model: Model, tasks: list[Task], xi: np.ndarray, zeta: np.ndarray) -> HierarchyTerms:
    """Eqs. (8)-(15) at a state; the model is the controller's own (Assumption 4: rigid)."""
    dims = tuple(t.dim for t in tasks)
    specs = [t.spec() for t in tasks]
    codes = np.array([c for c, _, _, _ in specs], dtype=np.int64)
    links = np.array([lk for _, lk, _, _ in specs], dtype=np.int64)
    points = np.array([r for _, _, r, _ in specs], dtype=float)
    joints = np.zeros((len(tasks), max(dims)), dtype=np.int64)
    for i, (_, _, _, jt) in enumerate(specs):
        joints[i, :jt.size] = jt
    xi = np.ascontiguousarray(xi, dtype=float)
    zeta = np.ascontiguousarray(zeta, dtype=float)
    (R, o, J, M, p_cg, g, B, J_aug, J_bar, J_bar_inv, M_bar, N, G, J_bar_dot, G_dot, C, D, mu, delta) = \
        _hierarchy_kernel(model.arrays, xi, zeta, codes, links, points, joints, np.asarray(dims, dtype=np.int64),
                          model.total_mass, FD_EPS)
    s = ConfigurationTerms(model, xi, R, o, J, M, p_cg, g, B)
    p = Prioritized(dims, J_aug, J_bar, J_bar_inv, M_bar, tuple(N), G)
    return HierarchyTerms(s, p, J_bar_dot, G_dot, C, D, mu, delta, J_bar @ zeta, J_aug @ zeta)


@njit(cache=True)
def _stack(codes, links, points, joints, dims, R, o, J, M, p_cg, m_tot):
    """J_q^aug (eq. 7) from the compiled task descriptions."""
    N = M.shape[0]
    J_aug = np.empty((N, N))
    r = 0
    for i in range(codes.shape[0]):
        J_aug[r:r + dims[i]] = task_jacobian(codes[i], links[i], points[i], joints[i], dims[i], R, o, J, M, p_cg, m_tot)
        r += dims[i]
    return J_aug


@njit(cache=True)
def _hierarchy_kernel(model, xi, zeta, codes, links, points, joints, dims, m_tot, eps):
    """All of eqs. (8)-(15) at (xi, zeta) in one compiled call (see ``hierarchy_terms``)."""
    R, o, J, M, p_cg, g, B = configuration_kernel(model, xi)
    J_aug = _stack(codes, links, points, joints, dims, R, o, J, M, p_cg, m_tot)
    J_bar, J_bar_inv, M_bar, N = _prioritize(M, J_aug, dims)
    J_aug_inv = np.linalg.inv(J_aug)
    G = J_bar @ J_aug_inv  # eq. (14)
    scale = np.abs(zeta).max()
    J_bar_dot = np.zeros_like(J_bar)
    G_dot = np.zeros_like(G)
    if scale > 0:  # central directional derivatives along xi_dot = T(xi) zeta
        h = eps / scale
        xp, xm = _retract(xi, zeta, h), _retract(xi, zeta, -h)
        Rp, op, Jp, Mp, pp = kinematics_kernel(model, xp)
        Rm, om, Jm, Mm, pm = kinematics_kernel(model, xm)
        J_aug_p = _stack(codes, links, points, joints, dims, Rp, op, Jp, Mp, pp, m_tot)
        J_aug_m = _stack(codes, links, points, joints, dims, Rm, om, Jm, Mm, pm, m_tot)
        J_bar_dot = (_prioritize(Mp, J_aug_p, dims)[0] - _prioritize(Mm, J_aug_m, dims)[0]) / (2 * h)
        J_aug_dot = (J_aug_p - J_aug_m) / (2 * h)
        G_dot = (J_bar_dot - G @ J_aug_dot) @ J_aug_inv  # from G = J_bar (J^aug)^-1, eq. (14)
    C, D = velocity_kernel(model, np.ascontiguousarray(xi[7:]), zeta)
    mu, delta = _task_space_coriolis_damping(M, C, D, J_bar_inv, J_bar_dot)  # eq. (13)
    return R, o, J, M, p_cg, g, B, J_aug, J_bar, J_bar_inv, M_bar, N, G, J_bar_dot, G_dot, C, D, mu, delta


@njit(cache=True)
def _task_space_coriolis_damping(M, C, D, J_bar_inv, J_bar_dot):
    """mu = J_bar^-T (C - M J_bar^-1 J_bar_dot) J_bar^-1 and delta = J_bar^-T D J_bar^-1 (eq. 13)."""
    JiT = np.ascontiguousarray(J_bar_inv.T)
    mu = JiT @ (C - M @ J_bar_inv @ J_bar_dot) @ J_bar_inv
    delta = JiT @ D @ J_bar_inv
    return mu, delta
