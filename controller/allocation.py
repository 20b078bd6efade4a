"""Structure-preserving thrust allocation (Section 4.2): eqs. (36)-(38).

u = (J_bar^-T B)^{double dagger} F = B^{double dagger} J_bar^T F, with the block (1,2,3)-inverse of
Meyer (1970) for the lower block-triangular B = [[B_thr, 0], [B_theta, I_n]] (eq. 3): thrusters
realise only the generalised force on the base, i.e. only the primary task, and the joints the
rest, including countering the thrusters' torques on the joints (Remark 6).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .linalg import spd_inverse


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
    """u = B^{double dagger} tau for tau = J_bar^T F (eq. 37-38), exploiting A22 = I_n."""
    return _allocate(np.ascontiguousarray(B, dtype=float), np.ascontiguousarray(tau, dtype=float), m)


@njit(cache=True)
def _allocate(B, tau, m):
    """B_thr has full row rank (Assumption 1), so B_thr^+ = B_thr^T (B_thr B_thr^T)^-1; A22 = I_n."""
    B_thr, B_theta = np.ascontiguousarray(B[0:6, 0:m]), np.ascontiguousarray(B[6:, 0:m])
    u = np.empty(B.shape[1])
    u[0:m] = B_thr.T @ (spd_inverse(B_thr @ B_thr.T) @ tau[0:6])  # tau_thr
    u[m:] = tau[6:] - B_theta @ u[0:m]  # tau_joint
    return u


@njit(cache=True, inline="always")
def allocation_kernel(J_bar, g, B, F, settings):
    """u = B^{double dagger} (g + J_bar^T F) (eqs. 37-38: J_bar^-T g need not be transformed), the
    saturation flags of u against [lower, upper], and u clipped to them if ``clip`` (``settings``:
    ``controller.UpdateSettings``)."""
    lower, upper = settings.lower, settings.upper
    u = _allocate(B, g + J_bar.T @ F, B.shape[1] - (B.shape[0] - 6))
    flags = (u < lower) | (u > upper)
    if settings.clip:
        u = np.minimum(np.maximum(u, lower), upper)
    return u, flags


@dataclass(frozen=True)
class Saturation:
    """Per-actuator saturation flags (u outside its limits) of one update, before any clipping."""

    thr: np.ndarray  # bool (m,)
    joint: np.ndarray  # bool (n,)

    @property
    def count(self) -> int:
        return int(self.thr.sum() + self.joint.sum())
