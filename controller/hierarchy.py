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
from uvms.plant.dynamics import velocity_kernel

from .tasks import Task
from .terms import ConfigurationTerms, configuration_terms, retract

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
    J_bar, J_bar_inv, M_bar, N, G = _prioritize(M, np.ascontiguousarray(J_aug), np.asarray(dims, dtype=np.int64))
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
    G = J_bar @ np.linalg.inv(J_aug)  # eq. (14)
    return J_bar, J_bar_inv, M_bar, projectors, G


def stack_jacobians(tasks: list[Task], s: ConfigurationTerms) -> np.ndarray:
    """J_q^aug (eq. 7)."""
    return np.vstack([t.jacobian(s) for t in tasks])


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
    s = configuration_terms(model, xi)
    p = prioritize(s.M, stack_jacobians(tasks, s), dims)
    scale = np.abs(zeta).max()
    if scale > 0:
        h = FD_EPS / scale
        plus = [configuration_terms(model, retract(model, s.xi, zeta, sign * h)) for sign in (1.0, -1.0)]
        pp, pm = (prioritize(t.M, stack_jacobians(tasks, t), dims) for t in plus)
        J_bar_dot = (pp.J_bar - pm.J_bar) / (2 * h)
        G_dot = (pp.G - pm.G) / (2 * h)
    else:
        J_bar_dot = np.zeros_like(p.J_bar)
        G_dot = np.zeros_like(p.G)
    C, D = velocity_kernel(model.arrays, np.ascontiguousarray(s.xi[7:]), np.ascontiguousarray(zeta, dtype=float))
    Jinv = p.J_bar_inv
    mu = Jinv.T @ (C - s.M @ Jinv @ J_bar_dot) @ Jinv  # eq. (13)
    delta = Jinv.T @ D @ Jinv  # eq. (13)
    return HierarchyTerms(s, p, J_bar_dot, G_dot, C, D, mu, delta, p.J_bar @ zeta, p.J_aug @ zeta)
