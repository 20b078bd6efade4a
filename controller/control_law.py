"""Tracking control law in dynamically consistent task coordinates (Section 4.1): eqs. (25)-(35)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from .task_kinematics import stack_errors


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


class StackedGains(NamedTuple):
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


class StackedReference(NamedTuple):
    """The references of all tasks at one time, stacked: x_d (values), x_d_dot^aug, x_d_ddot^aug."""

    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray


def stack_references(refs: list[TaskReference]) -> np.ndarray:
    """[x_d; x_d_dot^aug; x_d_ddot^aug] in one array (``split_references`` takes it apart)."""
    return np.concatenate([r.x for r in refs] + [r.xd for r in refs] + [r.xdd for r in refs])


@njit(cache=True, inline="always")
def split_references(stacked, value_size):
    """The ``StackedReference`` of ``stack_references``; x_d has ``value_size`` entries."""
    N = (stacked.shape[0] - value_size) // 2
    return StackedReference(stacked[:value_size], stacked[value_size:value_size + N], stacked[value_size + N:])


@njit(cache=True, inline="always")
def law_kernel(tasks, h, ref, settings):
    """F - J_bar^-T g of eq. (25) with the errors x_tilde (31) and sliding variables s (33), from the
    hierarchy terms h (``hierarchy.HierarchyArrays``); ``settings.gains`` and ``settings.momentum_first``
    (``controller.UpdateSettings``)."""
    x_tilde = stack_errors(tasks, h.x, ref.x)
    g = settings.gains
    F, s = _stacked_law(h.M_bar, h.mu, h.delta, h.G, h.G_dot, h.v, h.x_dot, x_tilde, ref.xd, ref.xdd,
                        g.Lambda, g.K, g.D, tasks.offset, settings.momentum_first)
    return F, x_tilde, s


@njit(cache=True, inline="always")
def _stacked_law(M_bar, mu, delta, G, G_dot, v, x_dot, x_tilde, xd, xdd, Lam, K, D, offsets, momentum_first):
    """Eqs. (26), (27), (30)-(35) over the whole stack (block matrices by task offsets)."""
    md_full = mu + delta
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
        md_full[offsets[0]:offsets[1]] = delta[offsets[0]:offsets[1]]
    md = np.zeros_like(mu)  # block diagonal of mu + delta: mu_ii + delta_ii
    for i in range(offsets.shape[0] - 1):
        a, b = offsets[i], offsets[i + 1]
        md[a:b, a:b] = md_full[a:b, a:b]
    F_coupling = md_full @ v - md @ v  # F_mu* + F_delta: the off-diagonal blocks times v (26)-(27)
    # gamma_i [x_d_dot^aug; x_d_ddot^aug] of (31) for all i: with G_ii = I and G_ij = 0 for j > i (15),
    # G - I and G_dot are strictly lower block-triangular, and with md and M_bar block-diagonal the
    # blocks (i, j < i) of md (G - I) + M_bar G_dot and M_bar (G - I) are Gamma_ij and Psi_ij (30b).
    G_strict_xd = G @ xd - xd
    gamma = md @ G_strict_xd + M_bar @ (G_dot @ xd) + M_bar @ (G @ xdd - xdd)  # Gamma xd + Psi xdd
    xr_dot = xd - Lam @ x_tilde  # eq. (32), (35)
    xr_ddot = xdd - Lam @ (x_dot - xd)
    s = x_dot - xr_dot  # eq. (33); s_1 = [p_cg_dot - p_cg_r_dot; h_rot] (Section 4.3)
    F_ctrl = M_bar @ xr_ddot + md @ xr_dot - D @ s - K @ x_tilde + gamma  # (31), (34)
    return F_coupling + F_ctrl, s
