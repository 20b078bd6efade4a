"""Tracking control law in dynamically consistent task coordinates (Section 4.1): eqs. (25)-(35)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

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


@dataclass(frozen=True)
class StackedGains:
    """Block-diagonal Lambda, K, D over the whole stack. Task 1 (CG/momentum) enters as in the
    paper's remark after (35): x_tilde_1 = [p_cg_tilde; 0], Lambda_1 = blkdiag(Lambda_p, 0),
    K_1 = blkdiag(K_p, 0), D_1 = blkdiag(D_p, D_h), so that (31) reduces to (34) for i = 1."""

    Lambda: np.ndarray
    K: np.ndarray
    D: np.ndarray

    @staticmethod
    def of(gains: list[TaskGains], dims: tuple[int, ...], primary_is_cg: bool) -> "StackedGains":
        N = sum(dims)
        L, K, D = np.zeros((N, N)), np.zeros((N, N)), np.zeros((N, N))
        r = 0
        for i, (g, m_i) in enumerate(zip(gains, dims)):
            if i == 0 and primary_is_cg:
                L[0:3, 0:3], K[0:3, 0:3], D[0:3, 0:3], D[3:6, 3:6] = g.Lambda, g.K, g.D, g.D_h
            else:
                sl = slice(r, r + m_i)
                L[sl, sl], K[sl, sl], D[sl, sl] = g.Lambda, g.K, g.D
            r += m_i
        return StackedGains(L, K, D)


def control_forces(h: HierarchyTerms, tasks: list[Task], gains: StackedGains,
                   refs: list[TaskReference]) -> LawOutput:
    """F_mu* + F_delta + [F_1,ctrl; ...; F_q,ctrl] of eq. (25); J_bar^-T g is added by the caller."""
    p = h.p
    xs = [t.value(h.terms) for t in tasks]
    errors = [t.error(x, r.x) for t, x, r in zip(tasks, xs, refs)]
    x_tilde = np.concatenate([np.concatenate([e, np.zeros(3)]) if t.kind == "cg-momentum" else e
                              for t, e in zip(tasks, errors)])
    xd = np.concatenate([r.xd for r in refs])  # x_dot_d^aug (for task 1: [p_cg_d_dot; h_rot_d = 0])
    xdd = np.concatenate([r.xdd for r in refs])
    offsets = np.cumsum([0] + [t.dim for t in tasks])
    F, s = _stacked_law(p.M_bar, h.mu, h.delta, p.G, h.G_dot, h.v, h.x_dot, x_tilde, xd, xdd,
                        gains.Lambda, gains.K, gains.D, offsets, tasks[0].kind == "cg-momentum")
    return LawOutput(F, errors, [s[sl] for sl in p.slices], xs)


@njit(cache=True)
def _stacked_law(M_bar, mu, delta, G, G_dot, v, x_dot, x_tilde, xd, xdd, Lam, K, D, offsets, momentum_first):
    """Eqs. (26), (27), (30)-(35) over the whole stack (block matrices by task offsets)."""
    q = offsets.shape[0] - 1
    if momentum_first:
        # Section 4.1: for a momentum-like first task with constant X, the first rows of mu v vanish
        # (momentum is conserved without external forces), so they need no cancellation and are
        # represented by zero rows: the factorisation in which the CG obeys m p_cg_ddot = f, as in
        # Garofalo et al. (2015) and Giordano et al. (2018), for which the paper states that the
        # upper-left block of mu_11 is zero. Dropping rows whose product with v is zero leaves (13)
        # exact, and (34) then gives (41a) exactly; with another factorisation mu_11 [p_cg_r_dot; 0]
        # would act as a disturbance on the first task whenever its reference moves. F_mu* is then
        # the sum over i >= 2 of eq. (27); with another first task it runs over all i, which
        # recovers Saebo et al. (2022).
        mu = mu.copy()
        mu[offsets[0]:offsets[1], :] = 0.0
    md = np.zeros_like(mu)  # block diagonal of mu + delta: mu_ii + delta_ii
    F_coupling = np.zeros_like(v)  # F_mu* + F_delta: the off-diagonal blocks times v (26)-(27)
    Gamma = np.zeros_like(G)  # strictly lower blocks (30b)
    Psi = np.zeros_like(G)
    for i in range(q):
        a, b = offsets[i], offsets[i + 1]
        md[a:b, a:b] = mu[a:b, a:b] + delta[a:b, a:b]
        for j in range(q):
            c, d = offsets[j], offsets[j + 1]
            if j != i:
                F_coupling[a:b] += np.ascontiguousarray(mu[a:b, c:d] + delta[a:b, c:d]) @ np.ascontiguousarray(v[c:d])
            if j < i:
                M_i = np.ascontiguousarray(M_bar[a:b, a:b])
                G_ij = np.ascontiguousarray(G[a:b, c:d])
                Psi[a:b, c:d] = M_i @ G_ij  # Psi_ij = M_bar_i G_ij
                Gamma[a:b, c:d] = np.ascontiguousarray(md[a:b, a:b]) @ G_ij + M_i @ np.ascontiguousarray(G_dot[a:b, c:d])
    xr_dot = xd - Lam @ x_tilde  # eq. (32), (35)
    xr_ddot = xdd - Lam @ (x_dot - xd)
    s = x_dot - xr_dot  # eq. (33); s_1 = [p_cg_dot - p_cg_r_dot; h_rot] (Section 4.3)
    F_ctrl = M_bar @ xr_ddot + md @ xr_dot - D @ s - K @ x_tilde + Gamma @ xd + Psi @ xdd  # (31), (34)
    return F_coupling + F_ctrl, s
