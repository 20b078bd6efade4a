"""Scenario files: tasks, gains, references, timing, the plant and the controller's model vehicle.

A scenario is a TOML file (docs/scenario-format.md) validated against
``schema/scenario-1.schema.json``; errors are one line ``<file>: <field>: <reason>``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np

from uvms.plant import Model, Vehicle, build_model, load_vehicle, shipped_vehicles
from uvms.plant.documents import check_document, names_a_file, read_toml, shown_name
from uvms.plant.vehicle import not_shipped, resolve_file, shipped_files, vehicle_path
from uvms.plant.errors import UvmsError

from .control_law import TaskGains
from .controller import TaskPriorityController, check_stack
from .errors import ControllerError, ScenarioError
from .references import Hold, MinJerk, OrientationMinJerk, Periodic, Quintic, Sum, TaskTrajectory
from .rotations import quat_from_rpy, quat_mul
from .tasks import (CGMomentumTask, FramePoseTask, FramePositionTask, JointAnglesTask, LinkPointingTask, Task)
from .terms import configuration_terms


MAX_STEPS = 10**8  # steps of a run: 11.6 days at 1 kHz; a typo in a step or a duration should not fill the disk
MAX_CURRENT = 15.0  # m/s: faster than any water current (the fastest tidal race, Saltstraumen, about 10 m/s)
MAX_POSITION = 1e7  # m from the world origin (NED is a local frame)


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    source: str
    plant_vehicle: Vehicle
    controller_vehicle: Vehicle
    duration: float
    step: float
    convergence_time: float
    clip: bool
    current: np.ndarray
    p0: np.ndarray
    q0: np.ndarray
    theta0: np.ndarray
    min_singular_value: float
    check_joint_limits: bool
    tasks: tuple[dict, ...]
    path: Path | None = None  # the scenario file
    plant_path: Path | None = None  # the files the two vehicles were loaded from
    controller_path: Path | None = None
    stop_on_saturation: bool = False  # a saturating actuator ends the run with an error

    @property
    def xi0(self) -> np.ndarray:
        return np.concatenate([self.p0, self.q0, self.theta0])


def shipped_scenarios() -> list[str]:
    return shipped_files("uvms.controller", "scenarios")


def scenario_path(name_or_path: str | Path) -> Path:
    found = resolve_file(name_or_path, "uvms.controller", "scenarios")
    if found is None:
        raise ScenarioError(f"{shown_name(name_or_path)}: name: "
                            f"{not_shipped(name_or_path, 'scenario', shipped_scenarios())}")
    return found


@lru_cache(maxsize=1)
def _schema() -> dict:
    return json.loads((resources.files("uvms.controller") / "schema" / "scenario-1.schema.json").read_text())


def _err(src: str, fld: str, reason: str) -> ScenarioError:
    return ScenarioError(f"{src}: {fld}: {reason}")


def load_scenario(name_or_path: str | Path, plant: str | None = None) -> Scenario:
    """Load and check a scenario; ``plant`` overrides its plant vehicle (``--plant``)."""
    path = scenario_path(name_or_path)
    src = path.name
    doc = read_toml(path, _err)
    check_document(doc, _schema(), src, _err)
    here = path.parent
    plant_vehicle, plant_path = _vehicle(plant if plant else _near(doc["vehicle"], here), src,
                                         "--plant" if plant else "vehicle")
    ctrl_name = doc.get("controller_model")
    if ctrl_name is None:  # Assumption 4: the rigid variant of a shipped vehicle, if there is one
        rigid = f"{plant_vehicle.name}-rigid"
        ctrl_name = rigid if rigid in shipped_vehicles() else plant or doc["vehicle"]
    controller_vehicle, controller_path = _vehicle(_near(ctrl_name, here), src, "controller_model")
    if (controller_vehicle.n, controller_vehicle.m) != (plant_vehicle.n, plant_vehicle.m):
        raise _err(src, "controller_model", f"{controller_vehicle.name} (n={controller_vehicle.n}, "
                   f"m={controller_vehicle.m}) does not match the plant {plant_vehicle.name} "
                   f"(n={plant_vehicle.n}, m={plant_vehicle.m})")
    duration, step = float(doc["duration"]), float(doc["step"])
    if step > duration:
        raise _err(src, "step", f"{step:g} s is longer than the duration {duration:g} s")
    if duration / step > MAX_STEPS:  # the step is to blame when it is below any control step (a microsecond)
        raise _err(src, "step" if step < 1e-6 else "duration", f"{duration:g} s at a step of {step:g} s is "
                   f"{duration / step:.3g} steps, more than the {MAX_STEPS:.0e} a run may have")
    if abs(round(duration / step) * step - duration) > 1e-9 * max(1.0, duration):  # t_K = K h ends the run
        raise _err(src, "duration", f"{duration:g} s is not a whole number of {step:g} s steps")
    conv = float(doc.get("convergence_time", 0.0))
    if conv >= duration:
        raise _err(src, "convergence_time", f"{conv:g} s is not before the end of the run ({duration:g} s)")
    init = doc.get("initial", {})
    n = plant_vehicle.n
    theta0 = np.asarray(init.get("theta", np.zeros(n)), float)
    if theta0.size != n:
        raise _err(src, "initial.theta", f"expected {n} joint angles, got {theta0.size}")
    for j, (angle, joint) in enumerate(zip(theta0, plant_vehicle.joints)):
        if not joint.limits[0] <= angle <= joint.limits[1]:
            raise _err(src, f"initial.theta[{j + 1}]", f"{angle:g} rad is outside the limits of {joint.name} "
                       f"[{joint.limits[0]:g}, {joint.limits[1]:g}]")
    p0 = np.asarray(init.get("p", [0, 0, 0]), float)
    rpy0 = np.asarray(init.get("rpy", [0, 0, 0]), float)
    if p0.size != 3 or rpy0.size != 3:
        raise _err(src, "initial", "p and rpy take 3 values each")
    feas = doc.get("feasibility", {})
    current = np.asarray(doc.get("current", [0, 0, 0]), float)
    scen = Scenario(doc["name"], doc.get("description", ""), src, plant_vehicle, controller_vehicle, duration, step,
                    conv, bool(doc.get("clip", False)), current, p0, quat_from_rpy(rpy0), theta0,
                    float(feas.get("min_singular_value", 0.01)), bool(feas.get("check_joint_limits", True)),
                    tuple(doc["tasks"]), path, plant_path, controller_path, bool(doc.get("stop_on_saturation", False)))
    _check_plausible(scen, doc, rpy0)
    build_controller(scen)  # every task, gain and reference is checked now, before any run
    return scen


def _check_plausible(scen: Scenario, doc: dict, rpy0: np.ndarray) -> None:
    """Values that are valid numbers but meaningless for a run (docs/scenario-format.md, "Plausible values")."""
    src, vehicle, step, current, p0 = scen.source, scen.plant_vehicle, scen.step, scen.current, scen.p0
    speed = float(np.linalg.norm(current))
    if speed > MAX_CURRENT:
        raise _err(src, "current", f"{speed:.3g} m/s is faster than any water current (at most {MAX_CURRENT:g} m/s: "
                   "ocean currents up to 2.5, the fastest tidal race about 10)")
    if speed > 0 and vehicle.fluid_density == 0:
        raise _err(src, "current", f"{vehicle.name} has no fluid (fluid_density = 0): a current has no effect on it")
    if np.abs(p0).max(initial=0.0) > MAX_POSITION:
        raise _err(src, "initial.p", f"more than {MAX_POSITION:.0e} m from the origin: the world frame is a local "
                   "one (NED), positions that far lose their precision")
    if np.abs(rpy0).max(initial=0.0) > 2 * np.pi:
        raise _err(src, "initial.rpy", "beyond +-2 pi: angles are in radians (degrees given?)")
    sigma = float(doc.get("feasibility", {}).get("min_singular_value", 0.01))
    if sigma >= 1:
        raise _err(src, "feasibility.min_singular_value", f"{sigma:g}: must be below 1 (a row-normalised Jacobian's "
                   "smallest singular value is at most 1, so every reference would be refused)")
    for spec in doc["tasks"]:
        ref = spec.get("reference")
        for k, part in enumerate(ref if isinstance(ref, list) else [ref] if ref else []):
            f = np.abs(np.asarray(part.get("frequency", 0.0), float)).max(initial=0.0) if part.get("type") == \
                "periodic" else 0.0
            if f > 0.5 / step:
                where = f"[{k}]" if isinstance(ref, list) else ""
                raise _err(src, f"tasks[{spec['name']}].reference{where}.frequency", f"{f:g} Hz is above the Nyquist "
                           f"frequency of the control step ({0.5 / step:g} Hz at {step:g} s): the controller cannot "
                           "follow it")


def _near(name: str, folder: Path) -> str:
    """A vehicle named by a relative path (``names_a_file``) is looked for next to the scenario file."""
    p = Path(name)
    if names_a_file(name) and not p.is_absolute() and (folder / p).exists():
        return str(folder / p)
    return name


def _vehicle(name: str, src: str, fld: str) -> tuple[Vehicle, Path]:
    try:
        return load_vehicle(name), vehicle_path(name)
    except UvmsError as exc:
        raise _err(src, fld, str(exc)) from None


def _gain(value, dim: int, src: str, fld: str) -> np.ndarray:
    try:
        a = np.asarray(value, float)
    except (TypeError, ValueError):
        raise _err(src, fld, f"must be a number, {dim} numbers or a {dim}x{dim} matrix (rows of one length)") from None
    if not np.all(np.isfinite(a)) or np.abs(a).max(initial=0.0) > 1e150:
        raise _err(src, fld, "must be finite and of a sensible size (at most 1e150)")
    if a.ndim == 0:
        G = float(a) * np.eye(dim)
    elif a.ndim == 1 and a.size == dim:
        G = np.diag(a)
    elif a.shape == (dim, dim):
        G = a
    else:
        raise _err(src, fld, f"must be a number, {dim} numbers or a {dim}x{dim} matrix (got shape {a.shape})")
    if not np.allclose(G, G.T) or np.linalg.eigvalsh(0.5 * (G + G.T))[0] <= 0:
        raise _err(src, fld, "must be symmetric positive definite (Section 4.1)")
    return G


def _task(spec: dict, model: Model, src: str) -> Task:
    kind, name = spec["type"], spec["name"]
    fld = f"tasks[{name}]"
    try:
        if kind == "cg-momentum":
            return CGMomentumTask(name)
        if kind == "base-pose":
            return FramePoseTask(name, frame=model.vehicle.links[0].name, model=model)
        frame = spec.get("frame")
        if kind in ("frame-pose", "frame-position", "link-pointing") and frame is None:
            raise _err(src, f"{fld}.frame", f"a {kind} task needs a frame")
        if kind == "frame-pose":
            return FramePoseTask(name, frame=frame, model=model)
        if kind == "frame-position":
            return FramePositionTask(name, frame=frame, model=model)
        if kind == "link-pointing":
            return LinkPointingTask(name, frame=frame, model=model)
        names = [j.name for j in model.vehicle.joints]
        joints = spec.get("joints", [])
        unknown = [j for j in joints if j not in names]
        if unknown or not joints:
            raise _err(src, f"{fld}.joints", f"unknown joint(s) {', '.join(unknown)}" if unknown else "none given")
        return JointAnglesTask(name, joints=tuple(names.index(j) for j in joints), model=model)
    except KeyError as exc:
        raise _err(src, f"{fld}.frame", str(exc.args[0])) from None


def _times(tr: dict, src: str, fld: str, count: int | None = None) -> np.ndarray:
    t = np.asarray(tr.get("times", []), float)
    if t.size == 0:
        raise _err(src, f"{fld}.times", "missing")
    if (np.diff(t) <= 0).any() or t[0] < 0:
        raise _err(src, f"{fld}.times", "must be non-negative and strictly increasing")
    if count is not None and count != t.size:
        raise _err(src, f"{fld}.points", f"{count} points for {t.size} times")
    return t


def _trajectory(tr: dict | list | None, x0: np.ndarray, src: str, fld: str):
    """A vector trajectory of x0's size; ``relative`` (default true) makes points offsets from x0.
    A list of trajectories is their sum; only the first is relative to x0, the others are offsets."""
    if isinstance(tr, list):
        parts = [_trajectory(p, x0 if k == 0 else np.zeros_like(x0), src, f"{fld}[{k}]") for k, p in enumerate(tr)]
        return Sum(tuple(parts))
    d = x0.size
    if tr is None or tr["type"] == "hold":
        value = np.asarray(tr.get("value", np.zeros(d)) if tr else np.zeros(d), float)
        if value.size != d:
            raise _err(src, f"{fld}.value", f"expected {d} values, got {value.size}")
        return Hold(value + (x0 if (tr or {}).get("relative", True) else 0.0))
    rel = x0 if tr.get("relative", True) else np.zeros(d)
    if tr["type"] == "periodic":
        parts = {}
        for key, default in (("center", np.zeros(d)), ("amplitude", None), ("frequency", None), ("phase", np.zeros(d))):
            if key not in tr and default is None:
                raise _err(src, f"{fld}.{key}", "missing for a periodic reference")
            arr = np.asarray(tr.get(key, default), float)
            if arr.size == 1:
                arr = np.full(d, float(arr.reshape(-1)[0]))
            if arr.size != d:
                raise _err(src, f"{fld}.{key}", f"expected {d} values, got {arr.size}")
            parts[key] = arr
        start, stop, ramp = float(tr.get("start", 0.0)), float(tr.get("stop", np.inf)), float(tr.get("ramp", 0.0))
        if stop <= start + 2 * ramp:
            raise _err(src, f"{fld}.stop", f"must come after start + 2 ramp ({start + 2 * ramp:g} s)")
        return Periodic(parts["center"] + rel, parts["amplitude"], parts["frequency"], parts["phase"],
                        start, stop, ramp)
    pts = tr.get("points", [])
    t = _times(tr, src, fld, len(pts))
    P = np.asarray(pts, float)
    if P.ndim != 2 or P.shape[1] != d:
        raise _err(src, f"{fld}.points", f"each point takes {d} values")
    cls = MinJerk if tr["type"] == "min-jerk" else Quintic
    return cls(t, P + rel)


def _orientation(tr: dict | None, q0: np.ndarray, src: str, fld: str):
    if tr is None or tr["type"] == "hold":
        return OrientationMinJerk(np.array([0.0]), q0[None, :])
    rpys = tr.get("rpy", [])
    t = _times(tr, src, fld, len(rpys))
    rel = tr.get("relative", True)
    qs = []
    for k, rpy in enumerate(rpys):
        if len(rpy) != 3:
            raise _err(src, f"{fld}.rpy", f"keyframe {k + 1} needs 3 angles")
        q = quat_from_rpy(rpy)
        qs.append(quat_mul(q, q0) if rel else q)  # relative: a world-frame rotation of the initial pose
    return OrientationMinJerk(t, np.array(qs))


def build_controller(scen: Scenario, model: Model | None = None) -> tuple[TaskPriorityController, list[TaskTrajectory]]:
    """The controller (on the controller's model) and the task trajectories of a scenario."""
    src = scen.source
    model = model or build_model(scen.controller_vehicle)
    tasks = [_task(spec, model, src) for spec in scen.tasks]
    try:
        check_stack(tasks, model)
    except ControllerError as exc:
        raise _err(src, "tasks", str(exc).removeprefix("tasks: ")) from None
    s0 = configuration_terms(model, scen.xi0)
    gains, trajectories = [], []
    for task, spec in zip(tasks, scen.tasks):
        fld = f"tasks[{task.name}]"
        gs = spec["gains"]
        gdim = 3 if isinstance(task, CGMomentumTask) else task.dim
        G = {k: _gain(gs[k], gdim, src, f"{fld}.gains.{k}") for k in ("Lambda", "K", "D")}
        if isinstance(task, CGMomentumTask):
            if "D_h" not in gs:
                raise _err(src, f"{fld}.gains.D_h", "the CG/momentum task needs D_h (eq. 34)")
            G["D_h"] = _gain(gs["D_h"], 3, src, f"{fld}.gains.D_h")
        gains.append(TaskGains(**G))
        x0 = task.value(s0)
        if isinstance(task, FramePoseTask):
            traj = TaskTrajectory(_trajectory(spec.get("reference"), x0[0:3], src, f"{fld}.reference"),
                                  _orientation(spec.get("orientation"), x0[3:7], src, f"{fld}.orientation"))
        else:
            if "orientation" in spec:
                raise _err(src, f"{fld}.orientation", "only pose tasks take an orientation reference")
            traj = TaskTrajectory(_trajectory(spec.get("reference"), x0, src, f"{fld}.reference"),
                                  cg_momentum=isinstance(task, CGMomentumTask))
        trajectories.append(traj)
    return TaskPriorityController(model, tasks, gains, clip=scen.clip,
                                  stop_on_saturation=scen.stop_on_saturation), trajectories
