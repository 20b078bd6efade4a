"""Kinematics: link and frame poses, Jacobians, the centre of gravity and the total momentum.

World frame: NED (z down), inertial. Frame Jacobians map zeta to [linear velocity; angular velocity]
in world coordinates, as the task Jacobians of eq. (5)-(6) need.
"""

from __future__ import annotations

import numpy as np

from . import rbda
from .model import Model
from .spatial import skew


def link_poses(model: Model, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World rotations R[i] (link to world) and origins o[i] of all links, base first."""
    xi = np.asarray(xi, float)
    Xup = rbda.joint_transforms(model.arrays, xi[7:7 + model.n])
    return rbda.forward_kinematics(model.arrays, Xup, xi[0:3], np.ascontiguousarray(xi[3:7]))


def link_jacobians(model: Model, theta: np.ndarray) -> np.ndarray:
    """Body Jacobians J[i] (6 x (6 + n)): link i's spatial velocity in its own coordinates is J[i] zeta."""
    theta = np.asarray(theta, float)
    Xup = rbda.joint_transforms(model.arrays, theta)
    J, _ = rbda.link_jacobians(model.arrays, Xup, np.zeros(model.n))
    return J


def frame_of(model: Model, name: str) -> tuple[int, np.ndarray, np.ndarray]:
    """(link index, position, rotation) of a named frame; every link name is also a frame at its origin."""
    v = model.vehicle
    if name in v.frames:
        f = v.frames[name]
        return f.link, f.position, f.rotation
    for i, link in enumerate(v.links):
        if link.name == name:
            return i, np.zeros(3), np.eye(3)
    known = sorted(v.frames) + [lk.name for lk in v.links]
    raise KeyError(f"vehicle {v.name!r} has no frame {name!r} (frames: {', '.join(known)})")


def frame_pose(model: Model, xi: np.ndarray, name: str) -> tuple[np.ndarray, np.ndarray]:
    """World rotation and position of a named frame."""
    i, r, Rf = frame_of(model, name)
    R, o = link_poses(model, xi)
    return R[i] @ Rf, o[i] + R[i] @ r


def frame_jacobian(model: Model, xi: np.ndarray, name: str) -> np.ndarray:
    """6 x (6 + n) Jacobian of a named frame: [p_dot (world); omega (world)] = J zeta."""
    xi = np.asarray(xi, float)
    i, r, _ = frame_of(model, name)
    R, _ = link_poses(model, xi)
    J = link_jacobians(model, xi[7:])[i]
    W = np.zeros((6, 6))
    W[0:3, 0:3] = R[i]
    W[0:3, 3:6] = -R[i] @ skew(r)
    W[3:6, 3:6] = R[i]
    return W @ J


def cg_position(model: Model, xi: np.ndarray, poses: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Position of the system's centre of gravity in the world frame (``poses``: link_poses(xi) if known)."""
    R, o = link_poses(model, xi) if poses is None else poses
    return rbda.centre_of_gravity(model.arrays, np.ascontiguousarray(R), np.ascontiguousarray(o))


def momentum(model: Model, xi: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """Total momentum h about frame c (origin at the CG, world axes), eq. (16):
    h = Ad_cb^{-T} [M_b M_bm] zeta, ordered [linear; angular].

    With added mass in the model, h includes the fluid impulse (Kirchhoff); for a rigid model the
    linear part is m_tot p_cg_dot.
    """
    xi, zeta = np.asarray(xi, float), np.asarray(zeta, float)
    a, n = model.arrays, model.n
    Xup = rbda.joint_transforms(a, np.ascontiguousarray(xi[7:]))
    v, _ = rbda.link_velocities(a, Xup, np.ascontiguousarray(zeta[0:6]), np.ascontiguousarray(zeta[6:6 + n]))
    hb = rbda.base_momentum(a, Xup, v)  # [M_b M_bm] zeta: momentum at the base origin, base coordinates
    R0, p = _base_rotation(xi), xi[0:3]
    r = R0.T @ (cg_position(model, xi) - p)  # CG in base coordinates
    lin = hb[0:3]
    r_x_lin = np.array([r[1] * lin[2] - r[2] * lin[1], r[2] * lin[0] - r[0] * lin[2], r[0] * lin[1] - r[1] * lin[0]])
    return np.concatenate([R0 @ lin, R0 @ (hb[3:6] - r_x_lin)])  # the shift to the CG: h_c = Ad_cb^{-T} h_b


def _base_rotation(xi: np.ndarray) -> np.ndarray:
    from .spatial import quat_to_rot
    return quat_to_rot(np.ascontiguousarray(xi[3:7]))
