"""The controller's golden cases: models, task stacks, random states and every stage evaluated.

Shared by the generator (tests/data/controller/generate.py, which recorded the numba controller's
results) and tests/test_core_equality_controller.py (which compares the current controller with
them). A case is a controller model and a task stack: the shipped scenarios, the hierarchy tests'
stacks with every kind of task, synthetic snakes of 4 to 64 links and a branched vehicle with tilted
joint axes. ``evaluate`` runs every public stage of ``uvms.controller`` at one state.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from uvms.controller.allocation import allocate, block_pinv
from uvms.controller.control_law import TaskGains, TaskReference
from uvms.controller.controller import TaskPriorityController
from uvms.controller.hierarchy import hierarchy_terms, prioritize
from uvms.controller.motion_terms import motion_terms
from uvms.controller.rotations import orientation_error, quat_exp, quat_from_rpy, quat_log, quat_mul
from uvms.controller.scenario import build_controller, load_scenario
from uvms.controller.tasks import (CGMomentumTask, FramePoseTask, FramePositionTask, JointAnglesTask,
                                   LinkPointingTask, jacobian_rate)
from uvms.controller.terms import configuration_terms, retract
from uvms.plant import build_model, load_vehicle

DATA = Path(__file__).resolve().parent / "data" / "controller"
STATES = 200
SKETCH_ABOVE = 16  # arrays of more entries per state are stored as sketches (see ``sketch``) ...
FULL_STATES = 2  # ... and in full at the first states of the cases with N <= FULL_UP_TO
FULL_UP_TO = 20
THRUSTERS = [([0, 0.15, 0], [1, 0, 0]), ([0, -0.15, 0], [1, 0, 0]), ([0.1, 0, 0], [0, 1, 0]), ([0.4, 0, 0], [0, 1, 0]),
             ([0.1, 0.15, 0], [0, 0, 1]), ([0.4, 0, 0], [0, 0, 1]), ([0.4, -0.15, 0], [0, 0, 1])]


def _link(name: str, length: float = 0.5) -> str:
    return (f'[[links]]\nname = "{name}"\nmass = {1025 * np.pi * 0.01 * length!r}\ncg = [{length / 2!r}, 0.0, 0.01]\n'
            'inertia = "from-geometry"\nvolume = "from-geometry"\n'
            f'geometry = {{ shape = "cylinder", radius = 0.1, length = {length!r} }}\n'
            'damping = { method = "strip-theory" }\n')


def _thrusters(link: str) -> str:
    return "\n".join(f'[[thrusters]]\nname = "t{k}"\nlink = "{link}"\nposition = {[float(x) for x in pos]}\n'
                     f'direction = {[float(x) for x in d]}\n' for k, (pos, d) in enumerate(THRUSTERS))


def snake(n: int) -> str:
    """A vehicle file: n + 1 cylinders joined by pitch and yaw joints in turn, 7 thrusters on the base."""
    parts = [f'format = "uvms-vehicle"\nversion = 1\nname = "snake{n}"\n'] + [_link(f"l{i}") for i in range(n + 1)]
    for i in range(1, n + 1):
        axis = "[0.0, 1.0, 0.0]" if i % 2 else "[0.0, 0.0, 1.0]"
        parts.append(f'[[joints]]\nname = "j{i}"\nparent = "l{i - 1}"\nchild = "l{i}"\naxis = {axis}\n'
                     'origin = [0.5, 0.0, 0.0]\n')
    return "\n".join(parts + [_thrusters("l0")])


def branched() -> str:
    """A base with two arms of three links each, their joint axes tilted and their joint frames rotated,
    and a frame at each arm's tip."""
    parts = ['format = "uvms-vehicle"\nversion = 1\nname = "branched"\n', _link("base", 1.0)]
    for arm, y in (("a", 0.1), ("b", -0.1)):
        for k in range(3):
            parts.append(_link(f"{arm}{k}", 0.3))
        parts.append(f'[[links.frames]]\nname = "{arm}_tip"\nposition = [0.3, 0.02, -0.01]\nrpy = [0.1, 0.2, 0.3]\n')
        for k in range(3):
            axis = np.array([0.3, 1.0, 0.2 * (k - 1)]) if (k + (arm == "b")) % 2 else np.array([0.1, -0.25, 1.0])
            axis /= np.linalg.norm(axis)
            parent = "base" if k == 0 else f"{arm}{k - 1}"
            origin = [0.8, y, 0.05] if k == 0 else [0.3, 0.0, 0.0]
            rpy = [0.2 * (k + 1), -0.15, 0.1 if arm == "a" else -0.3]
            parts.append(f'[[joints]]\nname = "j{arm}{k}"\nparent = "{parent}"\nchild = "{arm}{k}"\n'
                         f'axis = {[float(x) for x in axis]}\norigin = {origin}\nrpy = {rpy}\n')
    return "\n".join(parts + [_thrusters("base")])


def _gains(tasks):
    gains = []
    for k, t in enumerate(tasks):
        d = 3 if t.kind == "cg-momentum" else t.dim
        gains.append(TaskGains((1 + 0.1 * k) * np.eye(d), (10 + k) * np.eye(d), 20 * np.eye(d),
                               0.5 * np.eye(3) if t.kind == "cg-momentum" else None))
    return gains


def _stack_snake(model):
    n = model.n
    tasks = [CGMomentumTask("cg"), FramePositionTask("tip", frame=f"l{n}", model=model)]
    if n > 3:
        mid = n // 2
        tasks.append(LinkPointingTask("mid", frame=f"l{mid}", model=model))
        tasks.append(JointAnglesTask("joints", joints=tuple(j for j in range(n) if j not in (mid - 2, mid - 1, n - 3, n - 2, n - 1)),
                                     model=model))
    return tasks


def build_case(name: str, tmp: Path) -> TaskPriorityController:
    """The controller of a case (``CASES``); ``tmp`` holds generated vehicle files."""
    if name.startswith("scenario-"):
        return build_controller(load_scenario(name.removeprefix("scenario-")))[0]
    if name.startswith("snake"):
        n = int(name.removeprefix("snake"))
        path = tmp / f"{name}.toml"
        path.write_text(snake(n))
        model = build_model(load_vehicle(path), added_mass=False)
        tasks = _stack_snake(model)
    elif name.startswith("branched"):
        path = tmp / "branched.toml"
        path.write_text(branched())
        model = build_model(load_vehicle(path), added_mass=False)
        if name == "branched":
            tasks = [CGMomentumTask("cg"), FramePositionTask("a", frame="a2", model=model),
                     LinkPointingTask("b", frame="b2", model=model), JointAnglesTask("j", joints=(4,), model=model)]
        else:  # branched-pose-first: the base's pose, then each arm's tip
            tasks = [FramePoseTask("base", frame="base", model=model), FramePositionTask("a", frame="a_tip", model=model),
                     FramePositionTask("b", frame="b_tip", model=model)]
    elif name == "every-kind":
        model = build_model(load_vehicle("aiauv"))  # with added mass
        tail = model.vehicle.links[0].name
        tasks = [CGMomentumTask("cg"), FramePositionTask("p", frame="end_effector", model=model),
                 LinkPointingTask("tail", frame=tail, model=model), JointAnglesTask("j", joints=(1, 3, 5), model=model)]
    elif name == "pose-first":
        model = build_model(load_vehicle("aiauv-rigid"))
        tail = model.vehicle.links[0].name
        tasks = [FramePoseTask("base", frame=tail, model=model), FramePoseTask("ee", frame="end_effector", model=model),
                 JointAnglesTask("j", joints=(0, 2), model=model)]
    else:
        raise KeyError(name)
    return TaskPriorityController(model, tasks, _gains(tasks))


CASES = ["scenario-paper", "scenario-space-robot", "scenario-uvms-heavy", "every-kind", "pose-first",
         "snake3", "snake12", "snake63", "branched", "branched-pose-first"]


def _state(ctrl, rng):
    """A random state whose task stack is well conditioned (cond J_q^aug < 1e4; past 14 DOF 1e7, past 40 1e10:
    the CG rows' scale of the mass against the joint rows of 1),
    and references near it."""
    model, tasks = ctrl.model, ctrl.tasks
    v = model.vehicle
    lo = np.array([j.limits[0] for j in v.joints])
    hi = np.array([j.limits[1] for j in v.joints])
    width = 1.2 if model.n <= 10 else 0.6 if model.n <= 20 else 8.0 / model.n
    for _ in range(1000):
        q = rng.normal(size=4)
        theta = rng.uniform(np.maximum(lo, -width), np.minimum(hi, width))
        xi = np.concatenate([rng.normal(size=3), q / np.linalg.norm(q), theta])
        s = configuration_terms(model, xi)
        J = np.vstack([t.jacobian(s) for t in tasks])
        if np.linalg.cond(J) < (1e4 if model.dof <= 14 else 1e7 if model.dof <= 40 else 1e10):
            break
    else:
        raise RuntimeError("no well-conditioned state found")
    zeta = 0.3 * rng.normal(size=model.dof)
    refs = []
    for t in tasks:
        x = t.value(s)
        if t.kind == "frame-pose":
            x = np.r_[x[0:3] + 0.05 * rng.normal(size=3), quat_mul(quat_exp(0.1 * rng.normal(size=3)), x[3:7])]
        else:
            x = x + 0.05 * rng.normal(size=x.size)
        xd = 0.1 * rng.normal(size=t.dim)
        if t.kind == "cg-momentum":
            xd[3:] = 0.0
        refs.append(TaskReference(x, xd, 0.1 * rng.normal(size=t.dim) * (t.kind != "cg-momentum")))
    return xi, zeta, refs


def states(ctrl, seed: int, count: int = STATES):
    """``count`` random states and references of a case (fixed seed), and whether each update clips."""
    rng = np.random.default_rng(seed)
    return [(*_state(ctrl, rng), bool(k % 2)) for k in range(count)]


def stack_refs(refs) -> np.ndarray:
    return np.concatenate([r.x for r in refs] + [r.xd for r in refs] + [r.xdd for r in refs])


def unstack_refs(tasks, stacked) -> list[TaskReference]:
    vs = np.cumsum([0] + [t.value_size for t in tasks])
    ds = np.cumsum([0] + [t.dim for t in tasks])
    x, xd, xdd = stacked[:vs[-1]], stacked[vs[-1]:vs[-1] + ds[-1]], stacked[vs[-1] + ds[-1]:]
    return [TaskReference(x[vs[i]:vs[i + 1]], xd[ds[i]:ds[i + 1]], xdd[ds[i]:ds[i + 1]]) for i in range(len(tasks))]


def evaluate(ctrl, xi, zeta, refs, clip: bool, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Every stage of the controller at one state: motion terms, task values, Jacobians and rates,
    the hierarchy (7)-(15), the law (25)-(35), the allocation (36)-(38), the update, and the helpers
    (rotations, linalg, retract) at inputs drawn from ``rng``."""
    from uvms.controller import linalg
    model, tasks = ctrl.model, ctrl.tasks
    out: dict[str, np.ndarray] = {}
    mt = motion_terms(model, xi, zeta)
    for key in ("R", "o", "J", "Jd", "M", "M_dot", "C", "D", "p_cg", "p_cg_dot", "g", "B"):
        out[f"motion.{key}"] = np.asarray(getattr(mt, key))
    s = configuration_terms(model, xi)
    for key in ("R", "o", "J", "M", "p_cg", "g", "B"):
        out[f"terms.{key}"] = np.asarray(getattr(s, key))
    out["task.value"] = np.concatenate([t.value(s) for t in tasks])
    out["task.jacobian"] = np.vstack([t.jacobian(s) for t in tasks])
    out["task.jacobian_rate"] = np.vstack([jacobian_rate(t, model, xi, zeta) for t in tasks])
    out["task.error"] = np.concatenate([t.error(t.value(s), r.x) for t, r in zip(tasks, refs)])
    h = hierarchy_terms(model, tasks, xi, zeta)
    p = h.p
    for key in ("J_aug", "J_bar", "J_bar_inv", "M_bar", "G"):
        out[f"hierarchy.{key}"] = getattr(p, key)
    out["hierarchy.N"] = np.array(p.N)
    for key in ("J_bar_dot", "G_dot", "mu", "delta", "v", "x_dot", "M_dot", "J_aug_dot"):
        out[f"hierarchy.{key}"] = getattr(h, key)
    pr = prioritize(s.M, out["task.jacobian"], tuple(t.dim for t in tasks))
    for key in ("J_bar", "J_bar_inv", "M_bar", "G"):
        out[f"prioritize.{key}"] = getattr(pr, key)
    ctrl.clip = clip
    u = ctrl.update(xi, zeta, refs)
    out["update.F"], out["update.tau_thr"], out["update.tau_joint"] = u.law.F, u.tau_thr, u.tau_joint
    out["update.x_tilde"] = np.concatenate(u.law.x_tilde)
    out["update.s"] = np.concatenate(u.law.s)
    out["update.x"] = np.concatenate(u.law.x)
    out["update.saturation"] = np.concatenate([u.saturation.thr, u.saturation.joint])
    tau = rng.normal(size=model.dof)
    out["allocation.allocate"] = allocate(s.B, tau, model.m)
    out["allocation.block_pinv"] = block_pinv(s.B, 6, model.m)
    out["linalg.spd_inverse"] = linalg.spd_inverse(np.ascontiguousarray(s.M))
    out["linalg.unit_lower_inverse"] = linalg.unit_lower_inverse(np.ascontiguousarray(p.G))
    a, b = rng.normal(size=4), rng.normal(size=4)
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    w = rng.normal(size=3)
    out["rotations.quat_mul"] = quat_mul(a, b)
    out["rotations.quat_exp"] = np.r_[quat_exp(w), quat_exp(1e-13 * w)]
    out["rotations.quat_log"] = np.r_[quat_log(a), quat_log(-a)]
    out["rotations.orientation_error"] = orientation_error(a, b)
    out["rotations.quat_from_rpy"] = quat_from_rpy(w)
    out["retract"] = retract(model, xi, zeta, 0.01)
    return out


def probes(name: str, shape) -> tuple[np.ndarray, np.ndarray]:
    """Fixed probe vectors w, v in [0.5, 1.5] for an array ``name`` of ``shape`` taken as a matrix
    (rows, last dimension)."""
    rng = np.random.default_rng(sum(map(ord, name)))
    return rng.uniform(0.5, 1.5, shape[-1]), rng.uniform(0.5, 1.5, int(np.prod(shape[:-1])))


def sketch(name: str, A: np.ndarray) -> np.ndarray:
    """[v^T A w, v^T |A| w] of A as a matrix: what is stored for large arrays at every state. An entry
    that changes by d changes the first by d v_i w_j (the probes are positive), and the second is the
    scale against which a relative tolerance is taken."""
    A2 = np.asarray(A, dtype=float).reshape(-1, A.shape[-1])
    w, v = probes(name, A.shape)
    return np.array([v @ A2 @ w, v @ np.abs(A2) @ w])
