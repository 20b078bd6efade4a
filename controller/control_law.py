"""Tracking control law in dynamically consistent task coordinates (Section 4.1): eqs. (25)-(35)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .hierarchy import HierarchyTerms
from .tasks import Task


@dataclass(frozen=True)
class TaskGains:
    """Positive-definite gains of one task: Lambda, K, D (eq. 31-33); D_h for the momentum (eq. 34)."""

    Lambda: np.ndarray
    K: np.ndarray
    D: np.ndarray
    D_h: np.ndarray | None = None


@dataclass(frozen=True)
class TaskReference:
    """x_d (value representation), x_d_dot and x_d_ddot (task velocity size) of one task at time t.
    For the CG task, x_d is p_cg_d (3) and the derivatives are [p_cg_d_dot; 0] (6): h_rot_d = 0."""

    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray


@dataclass(frozen=True)
class LawOutput:
    F: np.ndarray  # F - J_bar^-T g: the task-space input besides gravity/restoring (eq. 25)
    x_tilde: list[np.ndarray]  # task errors (for the CG task, p_cg_tilde)
    s: list[np.ndarray]  # sliding variables s_i (eq. 33; s_1 of Section 4.3)
    x: list[np.ndarray]  # task values


def _offdiag(A: np.ndarray, dims: tuple[int, ...]) -> np.ndarray:
    out = A.copy()
    o = np.cumsum((0,) + dims)
    for i in range(len(dims)):
        out[o[i]:o[i + 1], o[i]:o[i + 1]] = 0.0
    return out


def control_forces(h: HierarchyTerms, tasks: list[Task], gains: list[TaskGains],
                   refs: list[TaskReference]) -> LawOutput:
    """F_mu* + F_delta + [F_1,ctrl; ...; F_q,ctrl] of eq. (25); J_bar^-T g is added by the caller."""
    p = h.p
    dims = p.dims
    o = np.cumsum((0,) + dims)
    v = h.v
    F_delta = _offdiag(h.delta, dims) @ v  # eq. (26)
    F_mu = _offdiag(h.mu, dims) @ v  # eq. (27), rows of task 1 dropped below
    F_mu[o[0]:o[1]] = 0.0
    F_ctrl = np.zeros_like(v)
    xs, errors, slides = [], [], []
    xd_aug = np.concatenate([r.xd for r in refs])  # desired x_dot^aug and x_ddot^aug (eq. 31)
    xdd_aug = np.concatenate([r.xdd for r in refs])
    for i, (task, g, ref) in enumerate(zip(tasks, gains, refs)):
        sl = slice(o[i], o[i + 1])
        M_i = p.block(p.M_bar, i, i)
        md_ii = p.block(h.mu, i, i) + p.block(h.delta, i, i)
        x = task.value(h.terms)
        x_dot = h.x_dot[sl]
        if i == 0:  # eq. (34)-(35): CG position and rotational momentum
            p_tilde = task.error(x, ref.x)
            pcg_dot, h_rot = x_dot[0:3], x_dot[3:6]
            pr_dot = ref.xd[0:3] - g.Lambda @ p_tilde  # eq. (35)
            pr_ddot = ref.xdd[0:3] - g.Lambda @ (pcg_dot - ref.xd[0:3])
            r_dot, r_ddot = np.r_[pr_dot, 0, 0, 0], np.r_[pr_ddot, 0, 0, 0]
            s1 = np.r_[pcg_dot - pr_dot, h_rot]
            F_ctrl[sl] = M_i @ r_ddot + md_ii @ r_dot + np.r_[-g.D @ s1[0:3] - g.K @ p_tilde, -g.D_h @ h_rot]
            xs.append(x), errors.append(p_tilde), slides.append(s1)
            continue
        x_tilde = task.error(x, ref.x)
        xr_dot = ref.xd - g.Lambda @ x_tilde  # eq. (32)
        xr_ddot = ref.xdd - g.Lambda @ (x_dot - ref.xd)
        s_i = x_dot - xr_dot  # eq. (33)
        gamma = np.zeros(dims[i])  # gamma_i [x_dot_d^aug; x_ddot_d^aug] of the higher tasks (eq. 30)
        for j in range(i):
            G_ij, Gd_ij = p.block(p.G, i, j), p.block(h.G_dot, i, j)
            Gamma = md_ii @ G_ij + M_i @ Gd_ij  # eq. (30b)
            Psi = M_i @ G_ij
            gamma += Gamma @ xd_aug[o[j]:o[j + 1]] + Psi @ xdd_aug[o[j]:o[j + 1]]
        F_ctrl[sl] = M_i @ xr_ddot + md_ii @ xr_dot - g.D @ s_i - g.K @ x_tilde + gamma  # eq. (31)
        xs.append(x), errors.append(x_tilde), slides.append(s_i)
    return LawOutput(F_mu + F_delta + F_ctrl, errors, slides, xs)
