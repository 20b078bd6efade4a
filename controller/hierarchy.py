"""Dynamically consistent task hierarchy (Section 3): eqs. (8)-(15) and their time derivatives.

``prioritize`` builds the prioritized Jacobians J_bar_i = J_i N_i^T with the projectors of eq. (9),
the stack J_bar (11) and its inverse (12), and the block-diagonal task inertia M_bar (13).
``hierarchy_terms`` adds, at a state (xi, zeta), the time derivative J_bar_dot, the task-space
Coriolis and damping matrices mu and delta (13), and G = J_bar (J_q^aug)^-1 with G_dot (14)-(15).

The recursion (8)-(12) is computed as the block LDL^T factorisation it amounts to (``_prioritize``),
and J_bar_dot and G_dot are exact: the rates of that factorisation along the motion, from
J_q^aug_dot (``task_kinematics``) and M_dot = C + C^T (``motion_terms``), without moving the
configuration. The tests compare the factorisation with the literal recursion of projectors (8)-(12),
the rates with Richardson-extrapolated central differences, and check the momentum identity of
Section 4.1.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from uvms.plant import Model

from .linalg import spd_inverse, unit_lower_inverse
from .motion_terms import MotionTerms, motion_terms_kernel
from .task_kinematics import TaskArrays, stack_jacobians as _stack_jacobians, stack_values
from .tasks import Task, task_arrays
from .terms import ConfigurationTerms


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
    J_aug = np.ascontiguousarray(J_aug, dtype=float)
    zero = np.zeros_like(J_aug)
    J_bar, _, J_bar_inv, M_bar, G, _ = _prioritize(np.ascontiguousarray(M, dtype=float), zero, J_aug, zero,
                                                   np.cumsum((0,) + tuple(dims)).astype(np.int64))
    return Prioritized(tuple(dims), J_aug, J_bar, J_bar_inv, M_bar, projectors(J_bar, J_bar_inv, dims), G)


@njit(cache=True, inline="always")
def _prioritize(M, M_dot, J_aug, J_aug_dot, offset):
    """Eqs. (8)-(14) and the rates of J_bar and G along the motion.

    Unrolled, eq. (9) reads N_i^T = I - sum_{j<i} J_bar_j^{M+} J_bar_j, so that eq. (8) becomes
    J_bar_i = J_i - L_i J_bar_{<i} with L_i = J_i [J_bar_1^{M+} ... J_bar_{i-1}^{M+}] and J_bar_{<i} the
    prioritized Jacobians of the tasks before i: J_q^aug = L J_bar with L unit lower block-triangular,
    and G = J_bar (J_q^aug)^-1 = L^-1 (14), with G_ii = I and G_ij = 0 for j > i (15). No N x N
    projector is formed. Since J_bar M^-1 J_bar^T = M_bar^-1 is block-diagonal (13), this is the block
    LDL^T factorisation Phi = J_q^aug M^-1 J_q^aug^T = L M_bar^-1 L^T, and its rate gives those of G
    and J_bar: Psi = G Phi_dot G^T = X M_bar^-1 + (M_bar^-1)_dot + M_bar^-1 X^T with X = L^-1 L_dot
    strictly lower block-triangular, so X is the strictly lower block part of Psi times M_bar,
    G_dot = -X G and J_bar_dot = G J_q^aug_dot - X J_bar.
    """
    q = offset.shape[0] - 1
    M_inv = spd_inverse(M)
    J_bar, P = np.empty_like(J_aug), np.empty_like(J_aug)  # P = J_bar^-T: rows of task i, (J_bar_i^{M+})^T (12)
    Q = np.empty_like(J_aug)  # M^-1 J_bar^T
    L, M_bar = np.eye(M.shape[0]), np.zeros_like(M)
    for i in range(q):
        a, b = offset[i], offset[i + 1]
        J_i = J_aug[a:b]
        if i == 0:  # N_1 = I
            Jb = J_i.copy()
        else:  # eq. (8) with the projector (9)
            L_i = J_i @ P[:a].T
            Jb = J_i - L_i @ J_bar[:a]
            L[a:b, :a] = L_i
        A = M_inv @ Jb.T  # M^-1 J_bar_i^T
        M_bar_i = spd_inverse(Jb @ A)  # block i of eq. (13): (J_bar_i M^-1 J_bar_i^T)^-1
        P[a:b] = (A @ M_bar_i).T  # J_bar_i^{M+} = M^-1 J_bar_i^T M_bar_i, eq. (12)
        J_bar[a:b], Q[:, a:b] = Jb, A
        M_bar[a:b, a:b] = M_bar_i
    G = unit_lower_inverse(L)  # eq. (14)
    Y = G @ J_aug_dot
    YQ = Y @ Q
    Psi = YQ + YQ.T - Q.T @ (M_dot @ Q)  # G Phi_dot G^T
    for i in range(q):  # the strictly lower blocks of Psi
        Psi[offset[i]:offset[i + 1], offset[i]:] = 0.0
    X = Psi @ M_bar
    G_dot = -X @ G
    J_bar_dot = Y - X @ J_bar
    return J_bar, J_bar_dot, np.ascontiguousarray(P.T), M_bar, G, G_dot


def projectors(J_bar: np.ndarray, J_bar_inv: np.ndarray, dims: tuple[int, ...]) -> tuple[np.ndarray, ...]:
    """N_1 ... N_q of eq. (9): N_1 = I, N_i = N_{i-1} - J_bar_{i-1}^T J_bar_{i-1}^{M+,T}."""
    N = [np.eye(J_bar.shape[0])]
    r = 0
    for m_i in dims[:-1]:
        sl = slice(r, r + m_i)
        N.append(N[-1] - J_bar[sl].T @ J_bar_inv[:, sl].T)
        r += m_i
    return tuple(N)


def stack_jacobians(tasks: list[Task], s: ConfigurationTerms) -> np.ndarray:
    """J_q^aug (eq. 7)."""
    J = np.empty((s.N, s.N))
    r = 0
    for t in tasks:
        J[r:r + t.dim] = t.jacobian(s)
        r += t.dim
    return J


class HierarchyArrays(NamedTuple):
    """What ``hierarchy_kernel`` computes at (xi, zeta)."""

    s: MotionTerms
    x: np.ndarray  # task values [x_1; ...; x_q] (``task_kinematics.stack_values``)
    J_aug: np.ndarray
    J_aug_dot: np.ndarray
    J_bar: np.ndarray
    J_bar_dot: np.ndarray
    J_bar_inv: np.ndarray
    M_bar: np.ndarray
    G: np.ndarray
    G_dot: np.ndarray
    mu: np.ndarray
    delta: np.ndarray
    v: np.ndarray  # v = J_bar zeta (eq. 11)
    x_dot: np.ndarray  # x_dot^aug = J_q^aug zeta (eq. 7)


@njit(cache=True, inline="always")
def hierarchy_kernel(model, tasks, xi, zeta):
    """All of eqs. (7)-(15) at (xi, zeta) in one compiled call."""
    s = motion_terms_kernel(model, xi, zeta)
    J_aug, J_aug_dot = _stack_jacobians(tasks, s, zeta)  # eq. (7) and its rate
    J_bar, J_bar_dot, J_bar_inv, M_bar, G, G_dot = _prioritize(s.M, s.M_dot, J_aug, J_aug_dot, tasks.offset)
    mu, delta = task_space_coriolis_damping(s.M, s.C, s.D, J_bar_inv, J_bar_dot)  # eq. (13)
    return HierarchyArrays(s, stack_values(tasks, s, xi), J_aug, J_aug_dot, J_bar, J_bar_dot, J_bar_inv, M_bar,
                           G, G_dot, mu, delta, J_bar @ zeta, J_aug @ zeta)


@njit(cache=True, inline="always")
def task_space_coriolis_damping(M, C, D, J_bar_inv, J_bar_dot):
    """mu = J_bar^-T (C - M J_bar^-1 J_bar_dot) J_bar^-1 and delta = J_bar^-T D J_bar^-1 (eq. 13)."""
    JiT = np.ascontiguousarray(J_bar_inv.T)
    mu = JiT @ (C - M @ J_bar_inv @ J_bar_dot) @ J_bar_inv
    delta = JiT @ D @ J_bar_inv
    return mu, delta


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
    M_dot: np.ndarray | None = None  # dM/dt along the motion (= C + C^T)
    J_aug_dot: np.ndarray | None = None  # dJ_q^aug/dt along the motion


def hierarchy_terms(model: Model, tasks: list[Task], xi: np.ndarray, zeta: np.ndarray,
                    arrays: TaskArrays | None = None) -> HierarchyTerms:
    """Eqs. (8)-(15) at a state; the model is the controller's own (Assumption 4: rigid).
    ``arrays``: ``task_arrays(tasks)`` if already built."""
    xi = np.ascontiguousarray(xi, dtype=float)
    zeta = np.ascontiguousarray(zeta, dtype=float)
    h = hierarchy_kernel(model.arrays, task_arrays(tasks) if arrays is None else arrays, xi, zeta)
    return as_terms(model, tasks, xi, h)


def as_terms(model: Model, tasks: list[Task], xi: np.ndarray, h: HierarchyArrays) -> HierarchyTerms:
    """The dataclasses of ``hierarchy_terms`` around the arrays of ``hierarchy_kernel``."""
    s = h.s
    dims = tuple(t.dim for t in tasks)
    terms = ConfigurationTerms(model, xi, s.R, s.o, s.J, s.M, s.p_cg, s.g, s.B)
    p = Prioritized(dims, h.J_aug, h.J_bar, h.J_bar_inv, h.M_bar, projectors(h.J_bar, h.J_bar_inv, dims), h.G)
    return HierarchyTerms(terms, p, h.J_bar_dot, h.G_dot, s.C, s.D, h.mu, h.delta, h.v, h.x_dot, s.M_dot, h.J_aug_dot)
