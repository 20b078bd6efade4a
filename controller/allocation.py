"""Structure-preserving thrust allocation (Section 4.2): eqs. (36)-(38).

u = (J_bar^-T B)^{double dagger} F = B^{double dagger} J_bar^T F, with the block (1,2,3)-inverse of
Meyer (1970) for the lower block-triangular B = [[B_thr, 0], [B_theta, I_n]] (eq. 3): thrusters
realise only the generalised force on the base, i.e. only the primary task, and the joints the
rest, including countering the thrusters' torques on the joints (Remark 6).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from . import ccontroller


def block_pinv(A: np.ndarray, rows1: int, cols1: int) -> np.ndarray:
    """A^{double dagger} of eq. (36) for A = [[A11, 0], [A21, A22]] with A11 of size rows1 x cols1."""
    A11, A21, A22 = A[:rows1, :cols1], A[rows1:, :cols1], A[rows1:, cols1:]
    A11p, A22p = np.linalg.pinv(A11), np.linalg.pinv(A22)
    out = np.zeros((A.shape[1], A.shape[0]))
    out[:cols1, :rows1] = A11p
    out[cols1:, :rows1] = -A22p @ A21 @ A11p
    out[cols1:, rows1:] = A22p
    return out


def allocate(B: np.ndarray, tau: np.ndarray, m: int) -> np.ndarray:
    """u = B^{double dagger} tau for tau = J_bar^T F (eq. 37-38), exploiting A22 = I_n: B_thr has full row
    rank (Assumption 1), so B_thr^+ = B_thr^T (B_thr B_thr^T)^-1 (the compiled core's uvms_allocate)."""
    return ccontroller.allocate(B, tau, m)


class Saturation(NamedTuple):
    """Per-actuator saturation flags (u outside its limits) of one update, before any clipping (a named
    tuple: built every update, at a fraction of a frozen dataclass's cost)."""

    thr: np.ndarray  # bool (m,)
    joint: np.ndarray  # bool (n,)

    @property
    def count(self) -> int:
        return int(self.thr.sum() + self.joint.sum())
