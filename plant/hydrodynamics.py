"""Hydrodynamic coefficients of slender cylindrical links from geometry (strip theory).

Sources (see shared/hydrodynamics-notes.md):
* Added mass by strip theory (Antonelli, *Underwater Robots*, 2018): lateral rho pi r^2 L each,
  pitch/yaw rho pi r^2 L^3 / 12 about the link centre, axial a fraction of the link mass (0.1 m is
  the common choice), roll zero.
* Quadratic drag by strip integration of 1/2 rho Cd 2r |v_n| v_n: lateral 1/2 rho Cd 2r L,
  pitch/yaw rho Cd r L^4 / 32, axial 1/2 rho Cd_axial pi r^2.
* Linear (skin-friction) damping as in planar snake-robot models (Kelasidi et al., 2014):
  c_t = 1/2 rho pi Cf 2r (L/2); used for every translational direction, c_t L^2/12 for pitch/yaw
  and c_t r^2 for roll.

All matrices are 6x6 in [v; w] order, expressed at the cylinder centre with the link's axes, with
the cylinder axis along the link x axis.
"""

from __future__ import annotations

import numpy as np


def strip_theory_added_mass(radius: float, length: float, rho: float, link_mass: float,
                            axial_fraction: float = 0.1) -> np.ndarray:
    """6x6 added mass of a slender cylinder at its centre (strip theory)."""
    lateral = rho * np.pi * radius**2 * length
    rotational = rho * np.pi * radius**2 * length**3 / 12.0
    return np.diag([axial_fraction * link_mass, lateral, lateral, 0.0, rotational, rotational])


def strip_theory_damping(radius: float, length: float, rho: float, cd_normal: float = 1.1,
                         cd_axial: float = 0.2, cf: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    """Linear 6x6 and quadratic 6-vector damping of a slender cylinder at its centre."""
    c_t = 0.5 * rho * np.pi * cf * 2.0 * radius * (length / 2.0)
    linear = np.diag([c_t, c_t, c_t, c_t * radius**2, c_t * length**2 / 12.0, c_t * length**2 / 12.0])
    lateral = 0.5 * rho * cd_normal * 2.0 * radius * length
    rotational = rho * cd_normal * radius * length**4 / 32.0
    axial = 0.5 * rho * cd_axial * np.pi * radius**2
    quadratic = np.array([axial, lateral, lateral, 0.0, rotational, rotational])
    return linear, quadratic


def shift_inertia(I_c: np.ndarray, c: np.ndarray) -> np.ndarray:
    """A 6x6 inertia given at point c (same axes), expressed at the link origin: X^T I_c X."""
    X = np.eye(6)
    X[0:3, 3:6] = -_skew(c)  # c_X_o: velocity at c from velocity at o
    return X.T @ I_c @ X


def rigid_inertia(mass: float, cg: np.ndarray, inertia_cg: np.ndarray) -> np.ndarray:
    """6x6 rigid-body inertia at the link origin (Fossen's M_RB with r_g = cg)."""
    I_c = np.zeros((6, 6))
    I_c[0:3, 0:3] = mass * np.eye(3)
    I_c[3:6, 3:6] = inertia_cg
    return shift_inertia(I_c, np.asarray(cg, float))


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
