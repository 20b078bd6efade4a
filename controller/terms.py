"""Model terms at a configuration, computed once per controller update and shared by the tasks."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uvms.plant import Model

from . import ccontroller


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
    """The terms at xi (the compiled motion terms at zeta = 0); ``with_inputs=False`` leaves g and B out."""
    xi = np.array(xi, dtype=float)
    core = ccontroller.terms_core(model)
    core.set_state(xi)
    core.call("motion_terms", "configuration terms")
    extra = (core.g.copy(), core.B.copy()) if with_inputs else ()
    return ConfigurationTerms(model, xi, core.R.copy(), core.o.copy(), core.J.copy(), core.M.copy(), core.p_cg.copy(),
                              *extra)


def retract(model: Model, xi: np.ndarray, zeta: np.ndarray, s: float) -> np.ndarray:
    """A point of the configuration manifold along xi_dot = T(xi) zeta (eq. 1a), at parameter s.

    Used for directional derivatives: the quaternion stays unit, and (f(retract(s)) - f(retract(-s)))/2s
    is the derivative of f along the motion, with an O(s^2) error.
    """
    return ccontroller.retract(xi, zeta, s)
