"""Dynamically consistent task hierarchy (Section 3): eqs. (8)-(15) and their time derivatives.

``prioritize`` builds the prioritized Jacobians J_bar_i = J_i N_i^T with the projectors of eq. (9),
the stack J_bar (11) and its inverse (12), and the block-diagonal task inertia M_bar (13).
``hierarchy_terms`` adds, at a state (xi, zeta), the time derivative J_bar_dot, the task-space
Coriolis and damping matrices mu and delta (13), and G = J_bar (J_q^aug)^-1 with G_dot (14)-(15).

The recursion (8)-(12) is computed by the compiled core (``controller/core/hierarchy.c``) as the
block LDL^T factorisation it amounts to, and J_bar_dot and G_dot are exact: the rates of that
factorisation along the motion, from J_q^aug_dot and M_dot = C + C^T, without moving the
configuration. The tests compare the factorisation with the literal recursion of projectors (8)-(12),
the rates with Richardson-extrapolated central differences, and check the momentum identity of
Section 4.1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uvms.plant import Model

from . import ccontroller
from .motion_terms import of_core
from .task_kinematics import TaskArrays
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
    J_bar, _, J_bar_inv, M_bar, G, _ = ccontroller.prioritize(M, zero, J_aug, zero, dims)
    return Prioritized(tuple(dims), J_aug, J_bar, J_bar_inv, M_bar, projectors(J_bar, J_bar_inv, dims), G)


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
    core = _core(model, tasks, arrays)
    core.set_state(np.asarray(xi, dtype=float), np.asarray(zeta, dtype=float))
    core.call("hierarchy", "hierarchy")
    return of_hierarchy(core, model, tasks)


_cores: dict[tuple, tuple] = {}  # (model, tasks) -> the core of that stack, the last few stacks used


def _core(model: Model, tasks: list[Task], arrays: TaskArrays | None) -> ccontroller.CoreController:
    """The compiled core of a model and task stack, kept for the next call on the same objects."""
    key = (id(model), tuple(id(t) for t in tasks))
    entry = _cores.get(key)
    if entry is None or entry[0] is not model or any(a is not b for a, b in zip(entry[1], tasks)):
        if len(_cores) >= 16:
            _cores.pop(next(iter(_cores)))
        entry = _cores[key] = (model, list(tasks), ccontroller.CoreController(
            model, task_arrays(tasks) if arrays is None else arrays))
    return entry[2]


def of_hierarchy(core: ccontroller.CoreController, model: Model, tasks: list[Task]) -> HierarchyTerms:
    """The dataclasses of ``hierarchy_terms`` around copies of the arrays in a core's data."""
    s = of_core(core)
    c = {k: getattr(core, k).copy() for k in ("J_aug", "J_aug_dot", "J_bar", "J_bar_dot", "J_bar_inv", "M_bar", "G",
                                                "G_dot", "mu", "delta", "v", "x_dot")}
    dims = tuple(t.dim for t in tasks)
    terms = ConfigurationTerms(model, core.xi.copy(), s.R, s.o, s.J, s.M, s.p_cg, s.g, s.B)
    p = Prioritized(dims, c["J_aug"], c["J_bar"], c["J_bar_inv"], c["M_bar"],
                    projectors(c["J_bar"], c["J_bar_inv"], dims), c["G"])
    return HierarchyTerms(terms, p, c["J_bar_dot"], c["G_dot"], s.C, s.D, c["mu"], c["delta"], c["v"], c["x_dot"],
                          s.M_dot, c["J_aug_dot"])
