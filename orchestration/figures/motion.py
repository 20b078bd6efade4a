"""A run's motion at the frame times of a picture: configurations, thrusts, CG and end-effector with
their references. Shared by the animation (motion.gif/.mp4) and the viewer (viewer.html)."""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from uvms.plant import Model, UvmsError, frame_pose

from .files import within_memory
from .runs import Run, configurations
from .scene import Scene, body_scene

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Motion:
    model: Model
    title: str
    t: np.ndarray  # simulated time of each frame
    xi: np.ndarray  # frames x (7 + n)
    thrust: np.ndarray | None  # frames x m, N (the commanded thrust applied from that time)
    cg_ref: np.ndarray | None  # frames x 3
    ee_frame: str | None
    ee_ref: np.ndarray | None  # frames x 3

    def scene(self, k: int) -> Scene:
        return body_scene(self.model, self.xi[k])

    def ee(self, k: int) -> np.ndarray | None:
        return None if self.ee_frame is None else frame_pose(self.model, self.xi[k], self.ee_frame)[1]

    @property
    def thrust_scale(self) -> float:
        """The largest thrust magnitude of the run, N (at least 1e-9)."""
        return max(float(np.abs(self.thrust).max()), 1e-9) if self.thrust is not None and self.thrust.size else 1e-9


FRAME_BYTES = 4096  # what a frame of a motion holds in memory at most (its times, configuration, thrusts, references)


def frame_rows(t: np.ndarray, fps: float, speed: float) -> np.ndarray:
    """The row index nearest each frame time: frames ``speed / fps`` simulated seconds apart, the
    last row always shown."""
    if not (np.isfinite(fps) and fps > 0 and np.isfinite(speed) and speed > 0):
        raise UvmsError(f"--fps and --speed: must be positive (got {fps:g}, {speed:g})")
    within_memory((t[-1] - t[0]) * fps / speed + 1, FRAME_BYTES, "frames", f"--fps {fps:g} and --speed {speed:g}")
    times = np.arange(t[0], t[-1], speed / fps)
    rows = np.unique(np.clip(np.searchsorted(t, times), 0, len(t) - 1))
    return np.unique(np.append(rows, len(t) - 1))


def _task_names(run: Run) -> tuple[str | None, tuple[str, str] | None]:
    """(CG task, (end-effector task, its frame)) from the run's scenario, else from the names."""
    scenario = run.summary.get("scenario")
    if scenario:
        try:
            from uvms.controller.scenario import load_scenario
            tasks = load_scenario(scenario).tasks
            cg = next((t["name"] for t in tasks if t["type"] == "cg-momentum"), None)
            ee = next(((t["name"], t["frame"]) for t in tasks if t["type"] in ("frame-pose", "frame-position")), None)
            return cg, ee
        except UvmsError as exc:
            log.info("scenario %s not loadable (%s): references guessed from the column names", scenario, exc)
    tasks = run.tasks
    cg = next((t for t in tasks if t == "cg" and run.block(f"reference.{t}.x_d[").shape[1] == 3), None)
    ee = next((t for t in tasks if run.block(f"reference.{t}.x_d[").shape[1] == 7), None)
    return cg, ((ee, "end_effector") if ee else None)


def motion_of(run: Run, model: Model, fps: float = 10.0, speed: float = 1.0) -> Motion:
    """The run's motion at frames ``speed / fps`` simulated seconds apart."""
    rows = frame_rows(run.time, fps, speed)
    xi = configurations(run)[rows]
    xi[:, 3:7] /= np.linalg.norm(xi[:, 3:7], axis=1, keepdims=True)
    thrust = run.block("controller.tau_thr[")[rows] if run.has("controller.tau_thr[1]") else None
    if thrust is not None and thrust.shape[1] != model.m:
        thrust = None
    cg_task, ee_task = _task_names(run)
    cg_ref = run.block(f"reference.{cg_task}.x_d[")[rows, 0:3] if cg_task else None
    ee_frame, ee_ref = None, None
    known = set(model.vehicle.frames) | {lk.name for lk in model.vehicle.links}
    if ee_task and ee_task[1] in known:
        ee_frame = ee_task[1]
        ee_ref = run.block(f"reference.{ee_task[0]}.x_d[")[rows, 0:3]
        if ee_ref.shape[1] != 3:
            ee_ref = None
    elif "end_effector" in model.vehicle.frames:
        ee_frame = "end_effector"
    name = run.summary.get("scenario") or run.summary.get("system") or run.folder.name
    return Motion(model, f"{name} ({model.vehicle.name})", run.time[rows], xi, thrust, cg_ref, ee_frame, ee_ref)


def bounds(motion: Motion, samples: int = 40) -> np.ndarray:
    """Corner points (2 x 3) of a box holding the body over the whole motion (a few frames sampled)."""
    picks = np.unique(np.linspace(0, len(motion.t) - 1, min(samples, len(motion.t))).astype(int))
    pts = np.vstack([motion.scene(k).points() for k in picks])
    extra = [a for a in (motion.cg_ref, motion.ee_ref) if a is not None]
    if extra:
        pts = np.vstack([pts] + extra)
    return np.array([pts.min(axis=0), pts.max(axis=0)])
