"""Model terms at a configuration, computed once per controller update and shared by the tasks."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from uvms.plant import Model
from uvms.plant.dynamics import configuration_kernel, kinematics_kernel
from uvms.plant.spatial import quat_rate_matrix, quat_to_rot


@dataclass(frozen=True)
class ConfigurationTerms:
    """At xi: link poses R, o (world), body Jacobians J (nb x 6 x N), M(theta), the CG p_cg,
    the restoring forces g(eta) and the input matrix B(theta) of eq. (3)."""

    model: Model
    xi: np.ndarray
    R: np.ndarray
    o: np.ndarray
    J: np.ndarray
    M: np.ndarray
    p_cg: np.ndarray
    g: np.ndarray | None = None
    B: np.ndarray | None = None

    @property
    def N(self) -> int:
        return self.model.dof


def configuration_terms(model: Model, xi: np.ndarray, with_inputs: bool = True) -> ConfigurationTerms:
    """The terms at xi; ``with_inputs=False`` skips g and B (for the directional derivatives)."""
    xi = np.ascontiguousarray(xi, dtype=float)
    if with_inputs:
        return ConfigurationTerms(model, xi, *configuration_kernel(model.arrays, xi))
    return ConfigurationTerms(model, xi, *kinematics_kernel(model.arrays, xi))


def retract(model: Model, xi: np.ndarray, zeta: np.ndarray, s: float) -> np.ndarray:
    """A point of the configuration manifold along xi_dot = T(xi) zeta (eq. 1a), at parameter s.

    Used for directional derivatives: the quaternion stays unit, and (f(retract(s)) - f(retract(-s)))/2s
    is the derivative of f along the motion, with an O(s^2) error.
    """
    return _retract(np.ascontiguousarray(xi, dtype=float), np.ascontiguousarray(zeta, dtype=float), float(s))


@njit(cache=True)
def _retract(xi, zeta, s):
    out = xi.copy()
    q = np.ascontiguousarray(xi[3:7])
    out[0:3] += s * (quat_to_rot(q) @ zeta[0:3])
    qn = q + s * (quat_rate_matrix(q) @ zeta[3:6])
    out[3:7] = qn / np.sqrt(qn @ qn)
    out[7:] += s * zeta[6:]
    return out
