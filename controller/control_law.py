"""Tracking control law in dynamically consistent task coordinates (Section 4.1): eqs. (25)-(35).

The gains, references and outputs of the law; the law itself runs over the whole stack in the
compiled core (``controller/core/control_law.c``), on the hierarchy of the same update. Task 1
(CG/momentum) enters as in the paper's remark after (35); for a momentum-like first task its rows of
mu v, which vanish without external forces, are not cancelled (Section 4.1), so that (34) gives (41a)
exactly, as in Garofalo et al. (2015) and Giordano et al. (2018); with another first task F_mu* runs
over all tasks, which recovers Saebo et al. (2022).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np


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


class LawOutput(NamedTuple):
    """What the law computed in one update (a named tuple: built every update)."""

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


def stack_references(refs: list[TaskReference]) -> np.ndarray:
    """[x_d; x_d_dot^aug; x_d_ddot^aug] in one array (what the compiled update reads)."""
    return np.concatenate([r.x for r in refs] + [r.xd for r in refs] + [r.xdd for r in refs])
