"""The models the plant's golden data and equality tests run over: every shipped vehicle (with its
hydrodynamics and rigid), synthetic serial chains of 4-64 links and a branched vehicle with tilted
joint axes, all built deterministically from fixed seeds."""

from __future__ import annotations

import numpy as np

from uvms.plant import build_model, load_vehicle, shipped_vehicles
from uvms.plant.model import Model
from uvms.plant.vehicle import Frame, Joint, Link, Thruster, Vehicle

CHAIN_LENGTHS = (4, 8, 16, 32, 64)  # links, base included


def _unit(rng: np.random.Generator, size: int = 3) -> np.ndarray:
    v = rng.normal(size=size)
    return v / np.linalg.norm(v)


def _rotation(rng: np.random.Generator) -> np.ndarray:
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q * np.sign(np.diag(R))
    return Q if np.linalg.det(Q) > 0 else -Q


def _spd(rng: np.random.Generator, k: int, scale: float) -> np.ndarray:
    A = rng.normal(size=(k, k))
    return scale * (A @ A.T / k + 0.5 * np.eye(k))


def _link(rng: np.random.Generator, name: str, mass: float) -> Link:
    cg = 0.2 * rng.normal(size=3)
    return Link(name=name, mass=mass, cg=cg, inertia_cg=_spd(rng, 3, 0.05 * mass), volume=mass / 1000.0 * 1.02,
                cb=cg + 0.02 * rng.normal(size=3), added_mass=_spd(rng, 6, 0.2 * mass),
                damping_linear=_spd(rng, 6, 2.0), damping_quadratic=rng.uniform(0.5, 5.0, 6),
                damping_point=0.1 * rng.normal(size=3))


def synthetic_vehicle(parents: list[int], seed: int, name: str, tilted: bool) -> Vehicle:
    """A vehicle of len(parents) + 1 links, link k + 1 attached to link parents[k] by a revolute joint:
    random (fixed-seed) inertias, added mass, damping and buoyancy; joint axes along z, or tilted."""
    rng = np.random.default_rng(seed)
    links = [_link(rng, "base", 200.0)] + [_link(rng, f"link{k + 1}", rng.uniform(2.0, 20.0))
                                           for k in range(len(parents))]
    joints = tuple(Joint(name=f"joint{k + 1}", parent=p, child=k + 1,
                         axis=_unit(rng) if tilted else np.array([0.0, 0.0, 1.0]),
                         origin=0.3 * rng.normal(size=3), rotation=_rotation(rng), torque_limit=100.0,
                         limits=(-3.0, 3.0)) for k, p in enumerate(parents))
    owners = [0, 0, 0, 0, len(parents) // 2, len(parents)]
    thrusters = tuple(Thruster(name=f"thr{k}", link=owners[k], position=0.5 * rng.normal(size=3),
                               direction=_unit(rng), thrust_min=-50.0, thrust_max=50.0) for k in range(len(owners)))
    tip = len(parents)
    frames = {"tip": Frame("tip", tip, np.array([0.1, 0.02, -0.03]), _rotation(rng))}
    return Vehicle(name=name, description="synthetic", source=f"<{name}>", gravity=9.81, fluid_density=1025.0,
                   links=tuple(links), joints=joints, thrusters=thrusters, frames=frames)


def chain_vehicle(nb: int) -> Vehicle:
    """A serial chain of nb links (nb - 1 joints), axes tilted."""
    return synthetic_vehicle(list(range(nb - 1)), seed=1000 + nb, name=f"chain{nb}", tilted=True)


def branched_vehicle() -> Vehicle:
    """Two arms and a tail on one base, with branches inside the arms, joint axes tilted."""
    parents = [0, 1, 2, 2, 0, 5, 6, 6, 0, 9]
    return synthetic_vehicle(parents, seed=4242, name="branched", tilted=True)


def golden_models() -> dict[str, Model]:
    """Every model the golden data covers, by a name that is also its data file's stem."""
    out: dict[str, Model] = {}
    for name in shipped_vehicles():
        v = load_vehicle(name)
        out[name] = build_model(v)
        out[f"{name}+rigid"] = build_model(v, added_mass=False, damping=False)
    for nb in CHAIN_LENGTHS:
        out[f"chain{nb}"] = build_model(chain_vehicle(nb))
    b = branched_vehicle()
    out["branched"] = build_model(b)
    out["branched+rigid"] = build_model(b, added_mass=False, damping=False, restoring=False)
    return out


# ----------------------------------------------------------------------------------------------
# The recorded quantities: every public output of uvms.plant and the kernels the controller uses


def random_states(model: Model, count: int, seed: int) -> dict[str, np.ndarray]:
    """``count`` random states and inputs (fixed seed): xi (unit quaternion), zeta, u, zeta_dot, per-link
    external forces, a current and its acceleration, and a current profile's knots."""
    rng = np.random.default_rng(seed)
    n, m, nb = model.n, model.m, model.n + 1
    q = rng.normal(size=(count, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return {"xi": np.hstack([rng.normal(size=(count, 3)), q, rng.uniform(-1.2, 1.2, (count, n))]),
            "zeta": 0.5 * rng.normal(size=(count, 6 + n)),
            "u": np.hstack([20.0 * rng.normal(size=(count, m)), 5.0 * rng.normal(size=(count, n))]),
            "zeta_dot": rng.normal(size=(count, 6 + n)),
            "f_ext": 10.0 * rng.normal(size=(count, nb, 6)),
            "current": 0.5 * rng.normal(size=(count, 3)),
            "current_acceleration": 0.1 * rng.normal(size=(count, 3)),
            "profile": 0.5 * rng.normal(size=(count, 3, 3))}


PROFILE_TIMES = np.array([0.0, 0.004, 0.02])  # knots of the current profile (s): a piece ends inside the interval


def evaluate(model: Model, s: dict[str, np.ndarray], k: int) -> dict[str, np.ndarray]:
    """Every recorded output at state k of ``s`` (``random_states``), by name."""
    from uvms.plant import (CurrentProfile, Plant, T_matrix, bias_forces, cg_position, coriolis_forces,
                            coriolis_matrix, damping_forces, damping_matrix, forward_dynamics, frame_jacobian,
                            frame_pose, input_matrix, inverse_dynamics, link_jacobians, link_poses, mass_matrix,
                            momentum, restoring_forces, rigid_body_momentum)
    from uvms.plant.dynamics import rk4_interval
    from uvms.plant.kinematics import momenta, pose_signals

    n, m = model.n, model.m
    xi, zeta, u, zd = s["xi"][k], s["zeta"][k], s["u"][k], s["zeta_dot"][k]
    Vc, ac = s["current"][k], s["current_acceleration"][k]
    theta = xi[7:]
    x = np.concatenate([xi, zeta])
    out: dict[str, np.ndarray] = {}
    out["mass_matrix"] = mass_matrix(model, theta)
    out["bias_forces"] = bias_forces(model, xi, zeta)
    out["bias_forces.current"] = bias_forces(model, xi, zeta, Vc, ac)
    out["coriolis_matrix"] = coriolis_matrix(model, theta, zeta)
    out["coriolis_forces"] = coriolis_forces(model, theta, zeta)
    out["damping_matrix"] = damping_matrix(model, theta, zeta)
    out["damping_forces"] = damping_forces(model, xi, zeta)
    out["damping_forces.current"] = damping_forces(model, xi, zeta, Vc)
    out["restoring_forces"] = restoring_forces(model, xi)
    out["restoring_forces.accelerating"] = restoring_forces(model, xi, ac)
    out["input_matrix"] = input_matrix(model, theta)
    out["T_matrix"] = T_matrix(model, xi)
    out["forward_dynamics"] = forward_dynamics(model, xi, zeta, u)
    out["forward_dynamics.current"] = forward_dynamics(model, xi, zeta, u, Vc, ac)
    out["inverse_dynamics"] = inverse_dynamics(model, xi, zeta, zd)
    out["inverse_dynamics.current"] = inverse_dynamics(model, xi, zeta, zd, Vc, ac)
    out["link_poses.R"], out["link_poses.o"] = link_poses(model, xi)
    out["pose_signals.o"], out["pose_signals.quat"], out["pose_signals.cg"] = pose_signals(model, xi)
    out["link_jacobians"] = link_jacobians(model, theta)
    frames = sorted(model.vehicle.frames) or [model.vehicle.links[-1].name]
    for f in frames:
        out[f"frame_pose.{f}.R"], out[f"frame_pose.{f}.p"] = frame_pose(model, xi, f)
        out[f"frame_jacobian.{f}"] = frame_jacobian(model, xi, f)
    out["cg_position"] = cg_position(model, xi)
    out["momentum"] = momentum(model, xi, zeta)
    out["momentum.current"] = momentum(model, xi, zeta, Vc)
    out["momenta.rigid"], out["momenta.fluid"] = momenta(model, xi, zeta, Vc)
    out["rigid_body_momentum"] = rigid_body_momentum(model, xi, zeta)
    out["rk4_interval"] = rk4_interval(model, x, u[:m], u[m:])
    out["rk4_interval.current"] = rk4_interval(model, x, u[:m], u[m:], Vc, 0.01, 3, ac)
    plant = Plant(model, current=Vc)
    plant.restore(x, 0.0)
    out["Plant.advance.current"] = plant.advance(0.01, u[:m], u[m:])
    plant.current = CurrentProfile(PROFILE_TIMES, s["profile"][k])
    plant.restore(x, 0.0)
    out["Plant.advance.profile"] = plant.advance(0.01, u[:m], u[m:])
    out.update(controller_kernels(model, s, k))
    return out


def controller_kernels(model: Model, s: dict[str, np.ndarray], k: int) -> dict[str, np.ndarray]:
    """The plant kernels the controller calls (uvms.plant.dynamics) and the algorithms themselves (the
    ``rbda.*`` names of the numba kernels they were recorded from)."""
    from uvms.plant.dynamics import configuration_kernel, kinematics_kernel, link_jacobians, velocity_kernel

    a, n, m = model.arrays, model.n, model.m
    xi, zeta, u, zd, f_ext = s["xi"][k], s["zeta"][k], s["u"][k], s["zeta_dot"][k], s["f_ext"][k]
    theta = np.ascontiguousarray(xi[7:])
    out: dict[str, np.ndarray] = {}
    for name, value in zip(("R", "o", "J", "M", "p_cg", "g", "B"), configuration_kernel(a, xi)):
        out[f"configuration_kernel.{name}"] = value
    for name, value in zip(("R", "o", "J", "M", "p_cg"), kinematics_kernel(a, xi)):
        out[f"kinematics_kernel.{name}"] = value
    out["velocity_kernel.C"], out["velocity_kernel.D"] = velocity_kernel(a, theta, zeta)
    E = model.core.joint_rotations(theta)
    out["rbda.joint_rotations"] = E
    out["rbda.joint_transforms"] = joint_transforms(E, a.r_tree)
    out["rbda.link_jacobians.J"], out["rbda.link_jacobians.Jd"] = link_jacobians(model, theta, zeta[6:])
    out["rbda.rnea"] = model.core.rnea(theta, zeta, zd, f_ext)
    out["rbda.crba"] = model.core.mass_matrix(theta)
    out["rbda.aba"] = model.core.aba(theta, zeta, u[m:], f_ext)
    return out


def joint_transforms(E: np.ndarray, r: np.ndarray) -> np.ndarray:
    """i_X_parent(i) = [[E, -E r^], [0, E]] of each joint's rotation block E and offset r."""
    X = np.zeros((E.shape[0], 6, 6))
    for i in range(E.shape[0]):
        r_hat = np.array([[0.0, -r[i, 2], r[i, 1]], [r[i, 2], 0.0, -r[i, 0]], [-r[i, 1], r[i, 0], 0.0]])
        X[i, 0:3, 0:3] = X[i, 3:6, 3:6] = E[i]
        X[i, 0:3, 3:6] = -E[i] @ r_hat
    return X


# ----------------------------------------------------------------------------------------------
# Sketches: what the golden data keeps of an output at the states whose full output is not stored


SKETCH_ROWS = 4


def sketch_weights(key: str, size: int) -> np.ndarray:
    """SKETCH_ROWS fixed random directions (seeded by the output's name) in an output's space."""
    import zlib

    return np.random.default_rng(zlib.crc32(key.encode())).normal(size=(SKETCH_ROWS, size))


def sketch(key: str, values: np.ndarray) -> np.ndarray:
    """[w_1 . y, ..., w_4 . y, |y|] of each state's output y (values: states x shape): two outputs that
    differ by e have sketches that differ by w . e, so equal sketches (to |w| |e|) bound e in 4
    random directions, and the norm gives the scale of the relative tolerance."""
    flat = values.reshape(values.shape[0], -1)
    return np.hstack([flat @ sketch_weights(key, flat.shape[1]).T, np.linalg.norm(flat, axis=1, keepdims=True)])
