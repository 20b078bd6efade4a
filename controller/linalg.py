"""Two small dense inverses for the compiled hierarchy.

numba's ``np.linalg.inv`` takes about 4 µs on a 14 x 14 matrix (LAPACK getrf/getri behind copies
and checks), more than all the products of an update's prioritization together; the hierarchy needs
only inverses of symmetric positive-definite matrices (M and the task inertias' inverses) and of a
unit lower-triangular one (eq. 14-15), which these loops give in well under a microsecond.
A matrix that is not positive definite raises ``np.linalg.LinAlgError``, as numpy does.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def spd_inverse(A):
    """A^-1 = L^-T L^-1 with the Cholesky factor A = L L^T."""
    n = A.shape[0]
    L = np.zeros((n, n))
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            raise np.linalg.LinAlgError("matrix is not positive definite (a singular task stack)")
        L[j, j] = np.sqrt(s)
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    L_inv = np.zeros((n, n))
    for c in range(n):  # columns of L^-1 by forward substitution
        L_inv[c, c] = 1.0 / L[c, c]
        for i in range(c + 1, n):
            s = 0.0
            for k in range(c, i):
                s -= L[i, k] * L_inv[k, c]
            L_inv[i, c] = s / L[i, i]
    return L_inv.T @ L_inv


@njit(cache=True)
def unit_lower_inverse(L):
    """L^-1 of a unit lower-triangular L (ones on the diagonal), by forward substitution."""
    n = L.shape[0]
    X = np.zeros((n, n))
    for c in range(n):
        X[c, c] = 1.0
        for i in range(c + 1, n):
            s = 0.0
            for k in range(c, i):
                s -= L[i, k] * X[k, c]
            X[i, c] = s
    return X
