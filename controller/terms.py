"""Model terms at a configuration, computed once per controller update and shared by the tasks."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uvms.plant import Model, mass_matrix
from uvms.plant.kinematics import link_jacobians, link_poses
from uvms.plant.spatial import quat_rate_matrix, quat_to_rot


@dataclass(frozen=True)
class ConfigurationTerms:
    """Link poses R, o (world), body Jacobians J (nb x 6 x N), M(theta) and the CG at xi."""

    model: Model
    xi: np.ndarray
    R: np.ndarray
    o: np.ndarray
    J: np.ndarray
    M: np.ndarray
    p_cg: np.ndarray

    @property
    def N(self) -> int:
        return self.model.dof


def configuration_terms(model: Model, xi: np.ndarray) -> ConfigurationTerms:
    xi = np.ascontiguousarray(xi, dtype=float)
    R, o = link_poses(model, xi)
    a = model.arrays
    p_cg = np.einsum("i,ij->j", a.mass, o + np.einsum("ijk,ik->ij", R, a.cg)) / model.total_mass
    return ConfigurationTerms(model, xi, R, o, link_jacobians(model, xi[7:]), mass_matrix(model, xi[7:]), p_cg)


def retract(model: Model, xi: np.ndarray, zeta: np.ndarray, s: float) -> np.ndarray:
    """A point of the configuration manifold along xi_dot = T(xi) zeta (eq. 1a), at parameter s.

    Used for directional derivatives: the quaternion stays unit, and (f(retract(s)) - f(retract(-s)))/2s
    is the derivative of f along the motion, with an O(s^2) error.
    """
    n = model.n
    q = xi[3:7]
    out = xi.copy()
    out[0:3] += s * quat_to_rot(np.ascontiguousarray(q)) @ zeta[0:3]
    qn = q + s * quat_rate_matrix(np.ascontiguousarray(q)) @ zeta[3:6]
    out[3:7] = qn / np.linalg.norm(qn)
    out[7:7 + n] += s * zeta[6:]
    return out
