"""Kinematics: link and frame poses, Jacobians, the centre of gravity and the total momentum.

World frame: NED (z down), inertial. Frame Jacobians map zeta to [linear velocity; angular velocity]
in world coordinates, as the task Jacobians of eq. (5)-(6) need.
"""

from __future__ import annotations

import numpy as np

from numba import njit

from . import rbda
from .model import Model
from .spatial import _JIT, rots_to_quats, skew


def link_poses(model: Model, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World rotations R[i] (link to world) and origins o[i] of all links, base first."""
    return _link_poses(model.packed, np.ascontiguousarray(xi, dtype=float))


@njit(**_JIT)
def _link_poses(buf, xi):
    a = rbda.unpack(buf)
    return rbda.forward_kinematics(a, rbda.joint_rotations(a, xi[7:]), xi[0:3], xi[3:7])


def pose_signals(model: Model, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The link origins o[i], the links' quaternions and the CG, in one compiled call (the poses the
    plant publishes after every step)."""
    return _pose_signals(model.packed, np.ascontiguousarray(xi, dtype=float))


@njit(**_JIT)
def _pose_signals(buf, xi):
    a = rbda.unpack(buf)
    R, o = rbda.forward_kinematics(a, rbda.joint_rotations(a, xi[7:]), xi[0:3], xi[3:7])
    return o, rots_to_quats(R), rbda.centre_of_gravity(a, R, o)


def link_jacobians(model: Model, theta: np.ndarray) -> np.ndarray:
    """Body Jacobians J[i] (6 x (6 + n)): link i's spatial velocity in its own coordinates is J[i] zeta."""
    return _body_jacobians(model.packed, np.ascontiguousarray(theta, dtype=float))


@njit(**_JIT)
def _body_jacobians(buf, theta):
    a = rbda.unpack(buf)
    return rbda.body_jacobians(a, rbda.joint_rotations(a, theta))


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
        return _cg_position(model.packed, np.ascontiguousarray(xi, dtype=float))
    R, o = poses
    return rbda.centre_of_gravity(model.arrays, np.ascontiguousarray(R), np.ascontiguousarray(o))


@njit(**_JIT)
def _cg_position(buf, xi):
    a = rbda.unpack(buf)
    R, o = rbda.forward_kinematics(a, rbda.joint_rotations(a, xi[7:]), xi[0:3], xi[3:7])
    return rbda.centre_of_gravity(a, R, o)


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
    V_c = np.zeros(3) if current is None else np.asarray(current, float).reshape(3)
    return _momenta_about_cg(model.packed, np.ascontiguousarray(xi, dtype=float),
                             np.ascontiguousarray(zeta, dtype=float), V_c, with_fluid)


@njit(**_JIT)
def _momenta_about_cg(buf, xi, zeta, V_c, with_fluid: bool):
    a = rbda.unpack(buf)
    n = a.parent.shape[0] - 1
    E = rbda.joint_rotations(a, xi[7:7 + n])
    R, o = rbda.forward_kinematics(a, E, xi[0:3], xi[3:7])
    v, _ = rbda.link_velocities(a, E, zeta[0:6], zeta[6:])
    hb = rbda.base_momentum_of(a, E, v, a.I_rb)  # momentum at the base origin, base coordinates
    cg = rbda.centre_of_gravity(a, R, o)
    d = cg - xi[0:3]
    r = np.empty(3)  # the CG in base coordinates; the shift to the CG is h_c = Ad_cb^{-T} h_b
    for k in range(3):
        r[k] = R[0, 0, k] * d[0] + R[0, 1, k] * d[1] + R[0, 2, k] * d[2]
    h_fluid = np.zeros(6)
    if with_fluid:  # + the fluid's impulse, on the velocities relative to the water
        zeta_r = zeta.copy()
        for k in range(3):
            zeta_r[k] -= R[0, 0, k] * V_c[0] + R[0, 1, k] * V_c[1] + R[0, 2, k] * V_c[2]
        v_r, _ = rbda.link_velocities(a, E, zeta_r[0:6], zeta_r[6:])
        h_fluid = _about_cg(R, r, hb + rbda.base_momentum_of(a, E, v_r, a.I - a.I_rb))
    return _about_cg(R, r, hb), h_fluid


@njit(**_JIT)
def _about_cg(R, r, hb):
    """A momentum at the base origin in base coordinates, about the CG (base coordinates r) in world axes."""
    lin = hb[0:3]
    ang = hb[3:6] - np.array([r[1] * lin[2] - r[2] * lin[1], r[2] * lin[0] - r[0] * lin[2],
                              r[0] * lin[1] - r[1] * lin[0]])
    h = np.empty(6)
    for k in range(3):
        h[k] = R[0, k, 0] * lin[0] + R[0, k, 1] * lin[1] + R[0, k, 2] * lin[2]
        h[3 + k] = R[0, k, 0] * ang[0] + R[0, k, 1] * ang[1] + R[0, k, 2] * ang[2]
    return h
