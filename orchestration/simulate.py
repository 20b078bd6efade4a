"""In-process closed-loop simulation: the controller and the plant stepped in one process.

The semantics are exactly those of a fixed-step Jacobi co-simulation of the three FMUs (issue #4):
every component steps from t_k to t_k+1 with the inputs it was given at t_k, and outputs are
exchanged at the communication points. So the controller, stepping from t_k with the plant's state
and the references at t_k, publishes its command at t_k+1, and the plant holds each command over one
interval: u on [t_k+1, t_k+2) = f(x_k, r_k), one control step of computational delay, as a
sampled-data controller has. Before the first step the values are propagated through the
connections (initialisation), so u on [t_0, t_1) = f(x_0, r_0) as well. This run is the reference
that the co-simulation of issue #5 is checked against.
"""

from __future__ import annotations

import logging
import signal
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uvms.controller.errors import SaturationError
from uvms.controller.feasibility import check_feasibility
from uvms.controller.scenario import MAX_STEPS, Scenario, build_controller  # MAX_STEPS: cosimulate's limit too
from uvms.controller.tasks import CGMomentumTask, FramePoseTask
from uvms.plant import Plant, build_model, cg_position
from uvms.plant.errors import UvmsError

from .cosim.master import Interrupted, deferred_signals
from .cosim.results import ResultsWriter, vector_columns

log = logging.getLogger(__name__)


@dataclass
class SimulationResult:
    summary: dict
    out_dir: Path | None


def result_columns(scen: Scenario, tasks) -> list[str]:
    n, m = scen.plant_vehicle.n, scen.plant_vehicle.m
    cols = []
    for name, size in (("p", 3), ("q", 4), ("theta", n), ("nu", 6), ("theta_dot", n), ("p_cg", 3)):
        cols += vector_columns(f"plant.{name}", size)
    for t in tasks:
        cols += vector_columns(f"reference.{t.name}.x_d", t.value_size)
        cols += vector_columns(f"reference.{t.name}.xd_d", t.dim)
        cols += vector_columns(f"reference.{t.name}.xdd_d", t.dim)
    for t in tasks:
        cols += vector_columns(f"controller.{t.name}.x", t.value_size)
        cols += vector_columns(f"controller.{t.name}.error", 3 if isinstance(t, CGMomentumTask) else t.dim)
        cols += vector_columns(f"controller.{t.name}.s", t.dim)
    for name, size in (("tau_thr", m), ("tau_joint", n), ("sat_thr", m), ("sat_joint", n)):
        cols += vector_columns(f"controller.{name}", size)
    return cols


def simulate(scen: Scenario, out_dir: str | Path | None = None, step: float | None = None,
             stop: float | None = None, progress=None, feasibility: bool = True) -> SimulationResult:
    """Run a scenario closed loop; write DIR/results.csv and DIR/summary.json when out_dir is given."""
    h = scen.step if step is None else float(step)
    t_end = scen.duration if stop is None else float(stop)
    if not (np.isfinite(h) and h > 0):
        raise UvmsError(f"--step: must be a positive number of seconds (got {step})")
    if not (np.isfinite(t_end) and t_end >= h):
        raise UvmsError(f"--stop: must be a finite time of at least one step ({h:g} s) (got {t_end:g})")
    if t_end / h > MAX_STEPS:
        raise UvmsError(f"--step/--stop: {t_end / h:.3g} steps, more than the {MAX_STEPS:.0e} a run may have")
    if abs(round(t_end / h) * h - t_end) > 1e-9 * max(1.0, t_end):
        raise UvmsError(f"--stop: {t_end:g} s is not a whole number of {h:g} s steps")
    controller, trajectories = build_controller(scen)
    tasks = controller.tasks
    if feasibility:
        check_feasibility(controller.model, tasks, trajectories, scen.xi0, t_end, max(h, 0.02),
                          scen.min_singular_value, scen.source, scen.check_joint_limits)
    plant_model = build_model(scen.plant_vehicle)
    plant = Plant(plant_model, current=scen.current)
    plant.set_state(p=scen.p0, q=scen.q0, theta=scen.theta0)
    writer = ResultsWriter(out_dir, result_columns(scen, tasks)) if out_dir is not None else None
    K = int(round(t_end / h))
    t_conv = scen.convergence_time
    stats = {"cg_error_after": 0.0, "task_error_max": {t.name: 0.0 for t in tasks}, "thruster_energy": 0.0,
             "joint_energy": 0.0, "saturation_count": 0}
    parts = {f"{t.name}.{p}": 0.0 for t in tasks if isinstance(t, FramePoseTask) for p in ("position", "orientation")}
    timings = {"hierarchy": 0.0, "law": 0.0, "allocation": 0.0}
    wall0 = time.perf_counter()
    k = 0
    v = scen.plant_vehicle
    sat_counts = np.zeros(v.m + v.n, dtype=int)
    cg_first = tasks[0].kind == "cg-momentum"

    def update(t, xi, zeta, refs):
        try:
            return controller.update(xi, zeta, refs)
        except (np.linalg.LinAlgError, ZeroDivisionError) as exc:
            raise UvmsError(f"{scen.source}: t = {t:g} s: the task hierarchy is singular at this state "
                            f"(Assumption 3 violated: {exc})") from None
        except SaturationError as exc:
            raise UvmsError(f"{scen.source}: t = {t:g} s: {exc}") from None

    with deferred_signals() as pending:  # Ctrl-C and SIGTERM taken between steps, never inside numba code
        try:
            refs = [tr.at(0.0) for tr in trajectories]
            held = update(0.0, plant.xi, plant.zeta, refs)  # initialisation: values propagated
            for k in range(K + 1):
                t = k * h  # the time grid by multiplication, never accumulated
                if pending:
                    raise Interrupted(f"interrupted (signal {signal.Signals(pending[0]).name} at t = {t:g} s)", pending[0])
                xi, zeta = plant.xi, plant.zeta
                refs = [tr.at(t) for tr in trajectories]
                p_cg = cg_position(plant_model, xi)
                out = held  # the controller's outputs at t_k, computed from its inputs at t_k-1
                now = update(t, xi, zeta, refs)  # its step from t_k: errors at t_k, command for t_k+1
                for key in timings:
                    timings[key] += now.timings[key]
                if t >= t_conv - 1e-12:
                    if cg_first:
                        stats["cg_error_after"] = max(stats["cg_error_after"], float(np.linalg.norm(p_cg - refs[0].x)))
                    for task, e in zip(tasks, now.law.x_tilde):
                        stats["task_error_max"][task.name] = max(stats["task_error_max"][task.name], float(np.linalg.norm(e)))
                        if isinstance(task, FramePoseTask):
                            parts[f"{task.name}.position"] = max(parts[f"{task.name}.position"], float(np.linalg.norm(e[0:3])))
                            parts[f"{task.name}.orientation"] = max(parts[f"{task.name}.orientation"], float(np.linalg.norm(e[3:6])))
                if writer is not None:
                    row = [xi[0:3], xi[3:7], xi[7:], zeta[0:6], zeta[6:], p_cg]
                    row += [a for r in refs for a in (r.x, r.xd, r.xdd)]
                    row += [a for x, e, s in zip(out.law.x, out.law.x_tilde, out.law.s) for a in (x, e, s)]
                    row += [out.tau_thr, out.tau_joint, out.saturation.thr.astype(float), out.saturation.joint.astype(float)]
                    writer.write(t, np.concatenate(row))
                if k == K:
                    break
                sat_counts += np.concatenate([out.saturation.thr, out.saturation.joint])
                stats["thruster_energy"] += float(out.tau_thr @ out.tau_thr) * h  # inputs held: exact integral
                stats["joint_energy"] += float(out.tau_joint @ out.tau_joint) * h
                plant.advance(h, out.tau_thr, out.tau_joint)
                held = now
                if progress is not None:
                    progress(t + h, t_end)
            if pending:  # a signal after the loop's last look: the run is done, but was asked to stop
                raise Interrupted(f"interrupted (signal {signal.Signals(pending[0]).name} at t = {K * h:g} s, "
                                  f"after the last step)", pending[0])
            stats["saturation_count"] = int(sat_counts.sum())
            stats["saturation_per_actuator"] = dict(zip([a.name for a in v.thrusters] + [j.name for j in v.joints],
                                                        sat_counts.tolist()))
            if not cg_first:
                stats["cg_error_after"] = None
        except (UvmsError, KeyboardInterrupt) as exc:
            if writer is not None:
                reason = "interrupted" if isinstance(exc, KeyboardInterrupt) else str(exc)
                writer.finish({"complete": False, "reason": reason, "last_time_s": k * h, "scenario": scen.name})
            raise
    wall = time.perf_counter() - wall0
    if K * h < t_conv - 1e-12:  # no sample after the convergence time: those metrics are undefined
        log.warning("%s: stop %.3g s is before the convergence time %.3g s: no error metrics", scen.source, K * h, t_conv)
        stats["cg_error_after"] = None
        stats["task_error_max"] = {name: None for name in stats["task_error_max"]}
        parts = {name: None for name in parts}
    summary = {"complete": True, "scenario": scen.name, "plant": scen.plant_vehicle.name,
               "controller_model": scen.controller_vehicle.name, "step_s": h, "stop_s": K * h,
               "convergence_time_s": t_conv, **stats, "task_error_max_parts": parts,
               "wall_time_s": wall, "real_time_factor": K * h / wall if wall > 0 else float("inf"),
               "controller_update_us": {key: v / max(K, 1) * 1e6 for key, v in timings.items()}}
    if writer is not None:
        writer.finish(summary)
    return SimulationResult(summary, Path(out_dir) if out_dir is not None else None)
