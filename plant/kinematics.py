"""Kinematics: link and frame poses, Jacobians, the centre of gravity and the total momentum (by the
compiled core, ``uvms.plant.binding``).

World frame: NED (z down), inertial. Frame Jacobians map zeta to [linear velocity; angular velocity]
in world coordinates, as the task Jacobians of eq. (5)-(6) need.
"""

from __future__ import annotations

import numpy as np

from .model import Model
from .spatial import skew


def link_poses(model: Model, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World rotations R[i] (link to world) and origins o[i] of all links, base first."""
    return model.core.poses(xi)


def pose_signals(model: Model, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The link origins o[i], the links' quaternions and the CG, in one compiled call (the poses the
    plant publishes after every step)."""
    return model.core.poses(xi, signals=True)


def link_jacobians(model: Model, theta: np.ndarray) -> np.ndarray:
    """Body Jacobians J[i] (6 x (6 + n)): link i's spatial velocity in its own coordinates is J[i] zeta."""
    return model.core.jacobians(theta)[0]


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
    if poses is None:
        return model.core.centre_of_gravity(xi)
    R, o = poses
    a = model.arrays
    return np.einsum("i,ik->k", a.mass, o + np.einsum("ikl,il->ik", R, a.cg)) / a.mass.sum()


def momentum(model: Model, xi: np.ndarray, zeta: np.ndarray, current=None) -> np.ndarray:
    """Total momentum h about frame c (origin at the CG, world axes), eq. (16):
    h = Ad_cb^{-T} [M_b M_bm] zeta, ordered [linear; angular], with the model's generalised inertias.

    With added mass in the model, h includes the fluid's impulse (Kirchhoff), which is carried by the
    motion relative to the water: in a ``current`` (m/s, world) the added-mass part is taken on the
    relative velocities. ``rigid_body_momentum`` is the bodies' own momentum.
    """
    return momenta(model, xi, zeta, current)[1]


def rigid_body_momentum(model: Model, xi: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """The rigid bodies' momentum about the CG, world axes, [m_tot p_cg_dot; rotational] (eq. 16 with
    the rigid-body inertias only, no fluid impulse): what the first task (cg-momentum) drives."""
    return momenta(model, xi, zeta, None, with_fluid=False)[0]


def momenta(model: Model, xi: np.ndarray, zeta: np.ndarray, current=None,
            with_fluid: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """(rigid_body_momentum, momentum) in one compiled call, sharing the kinematics (the plant publishes
    both after every step); without ``with_fluid`` the second is not computed (zeros)."""
    V_c = None if current is None else np.asarray(current, float).reshape(3)
    return model.core.momenta(xi, zeta, V_c, with_fluid)
