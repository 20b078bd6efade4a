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
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uvms.controller.errors import SaturationError
from uvms.controller.feasibility import check_feasibility
from uvms.controller.references import reference_set
from uvms.controller.scenario import MAX_STEPS, Scenario, build_controller  # MAX_STEPS: cosimulate's limit too
from uvms.controller.tasks import CGMomentumTask, FramePoseTask
from uvms.plant import Plant, build_model, cg_position
from uvms.plant.compiled import compile_seconds
from uvms.plant.errors import UvmsError

from uvms.common.signals import Interrupted, deferred_signals

from ..cosim.results import ResultsWriter, vector_columns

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


def result_row(x: np.ndarray, p_cg: np.ndarray, refs, out) -> np.ndarray:
    """The values of one row of ``result_columns``: the plant's state x = [xi; zeta] and p_cg, the
    references, and the controller's outputs ``out`` (a ControlOutput)."""
    return np.concatenate([x, p_cg, *(a for r in refs for a in (r.x, r.xd, r.xdd)),
                           *(a for parts in zip(out.law.x, out.law.x_tilde, out.law.s) for a in parts),
                           out.tau_thr, out.tau_joint, out.saturation.thr.astype(float),
                           out.saturation.joint.astype(float)])


class _Record:
    """What the summary metrics need, kept per step in blocks of rows and reduced block by block (bounded
    memory however long the run; the same formulas as ``metrics_from_results`` applies to a
    co-simulation's results.csv)."""

    BLOCK = 1000  # rows

    def __init__(self, tasks, m: int, n: int, h: float, convergence_time: float, cg_first: bool):
        self.tasks, self.m, self.h, self.t_conv, self.cg_first = tasks, m, h, convergence_time, cg_first
        sizes = [3 if isinstance(t, CGMomentumTask) else t.dim for t in tasks]
        self.bounds = np.cumsum([0] + sizes)
        self.cg = np.zeros((self.BLOCK, 2, 3))  # [p_cg; p_cg_d] at t_k
        self.errors = np.zeros((self.BLOCK, self.bounds[-1]))  # the task errors at t_k
        self.u = np.zeros((self.BLOCK, m + n))  # the command held over [t_k, t_k+1)
        self.saturated = np.zeros((self.BLOCK, m + n), dtype=bool)
        self.k_state = np.zeros(self.BLOCK, dtype=np.int64)
        self.rows_state = self.rows_u = 0
        self.worst: dict[str, float] = {}  # running maxima of the error norms after the convergence time
        self.energy = np.zeros(2)
        self.counts = np.zeros(m + n, dtype=np.int64)
        self.any_after = False

    def state(self, k: int, p_cg, refs, x_tilde) -> None:
        i = self.rows_state
        if self.cg_first:
            self.cg[i, 0], self.cg[i, 1] = p_cg, refs[0].x
        self.errors[i] = np.concatenate(x_tilde)
        self.k_state[i] = k
        self.rows_state += 1
        if self.rows_state == self.BLOCK:
            self._reduce_states()

    def command(self, out) -> None:
        i = self.rows_u
        self.u[i] = np.concatenate([out.tau_thr, out.tau_joint])
        self.saturated[i] = np.concatenate([out.saturation.thr, out.saturation.joint])
        self.rows_u += 1
        if self.rows_u == self.BLOCK:
            self._reduce_commands()

    def _reduce_states(self) -> None:
        rows = slice(0, self.rows_state)
        after = self.k_state[rows] * self.h >= self.t_conv - 1e-12
        self.rows_state = 0
        if not after.any():
            return
        self.any_after = True
        blocks = {}
        if self.cg_first:
            blocks["cg_error_after"] = self.cg[rows, 0] - self.cg[rows, 1]
        for i, t in enumerate(self.tasks):
            e = self.errors[rows, self.bounds[i]:self.bounds[i + 1]]
            blocks[t.name] = e
            if isinstance(t, FramePoseTask):
                blocks[f"{t.name}.position"], blocks[f"{t.name}.orientation"] = e[:, 0:3], e[:, 3:6]
        for key, e in blocks.items():
            self.worst[key] = max(self.worst.get(key, 0.0), float(np.linalg.norm(e[after], axis=1).max()))

    def _reduce_commands(self) -> None:
        rows = slice(0, self.rows_u)
        self.energy += [(self.u[rows, :self.m] ** 2).sum(), (self.u[rows, self.m:] ** 2).sum()]
        self.counts += self.saturated[rows].sum(axis=0)
        self.rows_u = 0

    def metrics(self, names: list[str]) -> dict:
        self._reduce_states()
        self._reduce_commands()
        worst = lambda key: self.worst[key] if self.any_after else None  # noqa: E731
        return {"cg_error_after": worst("cg_error_after") if self.cg_first else None,
                "task_error_max": {t.name: worst(t.name) for t in self.tasks},
                "thruster_energy": float(self.energy[0] * self.h),  # inputs held: exact integrals
                "joint_energy": float(self.energy[1] * self.h),
                "saturation_count": int(self.counts.sum()),
                "saturation_per_actuator": dict(zip(names, self.counts.tolist())),
                "task_error_max_parts": {f"{t.name}.{part}": worst(f"{t.name}.{part}") for t in self.tasks
                                         if isinstance(t, FramePoseTask) for part in ("position", "orientation")}}


def simulate(scen: Scenario, out_dir: str | Path | None = None, step: float | None = None,
             stop: float | None = None, progress=None, feasibility: bool = True) -> SimulationResult:
    """Run a scenario closed loop; write DIR/results.csv and DIR/summary.json when out_dir is given.

    summary.json's real-time factor counts the stepping loop; setting up (loading, the feasibility
    check, compiling the kernels the first time) is reported beside it, and the loop's time is split
    between the controller, the plant, the references, the results and the rest (``step_time_us``)."""
    started, compiled0 = time.perf_counter(), compile_seconds()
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
    references = reference_set(trajectories)
    plant_model = build_model(scen.plant_vehicle)
    plant = Plant(plant_model, current=scen.current)  # loads (or compiles) its kernels now
    plant.set_state(p=scen.p0, q=scen.q0, theta=scen.theta0)
    writer = ResultsWriter(out_dir, result_columns(scen, tasks)) if out_dir is not None else None
    K = int(round(t_end / h))
    v = scen.plant_vehicle
    cg_first = tasks[0].kind == "cg-momentum"
    record = _Record(tasks, v.m, v.n, h, scen.convergence_time, cg_first)
    timings = {"hierarchy": 0.0, "law": 0.0, "allocation": 0.0}
    spent = dict.fromkeys(("references", "controller", "plant", "results"), 0.0)
    clock = time.perf_counter
    k = 0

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
            held = update(0.0, plant.xi, plant.zeta, references.at(0.0))  # initialisation
            setup = clock() - started
            loop0, compiled_before_loop = clock(), compile_seconds()
            for k in range(K + 1):
                t = k * h  # the time grid by multiplication, never accumulated
                if pending:
                    raise Interrupted.at(pending[0], f"at t = {t:g} s")
                x = plant.x
                xi, zeta = x[0:7 + v.n], x[7 + v.n:]
                c0 = clock()
                refs = references.at(t)  # every task's in one core call (views, overwritten next step)
                c1 = clock()
                out = held  # the controller's outputs at t_k, computed from its inputs at t_k-1
                now = update(t, xi, zeta, refs)  # its step from t_k: errors at t_k, command for t_k+1
                c2 = clock()
                for key in timings:
                    timings[key] += now.timings[key]
                p_cg = cg_position(plant_model, xi)
                record.state(k, p_cg, refs, now.law.x_tilde)
                if writer is not None:
                    writer.write(t, result_row(x, p_cg, refs, out))
                c3 = clock()
                spent["references"] += c1 - c0
                spent["controller"] += c2 - c1
                spent["results"] += c3 - c2
                if k == K:
                    break
                record.command(out)
                c4 = clock()
                plant.advance(h, out.tau_thr, out.tau_joint)
                spent["plant"] += clock() - c4
                held = now
                if progress is not None:
                    progress(t + h, t_end)
            # a kernel compiled inside the loop (the first run after an edit) counts as compiling, not stepping
            loop = clock() - loop0 - (compile_seconds() - compiled_before_loop)
            if pending:  # a signal after the loop's last look: the run is done, but was asked to stop
                raise Interrupted.at(pending[0], f"at t = {K * h:g} s, after the last step")
        except (UvmsError, KeyboardInterrupt) as exc:
            if writer is not None:
                reason = "interrupted" if isinstance(exc, KeyboardInterrupt) else str(exc)
                writer.finish({"complete": False, "reason": reason, "last_time_s": k * h, "scenario": scen.name})
            raise
    if K * h < scen.convergence_time - 1e-12:  # no sample after the convergence time: those metrics are undefined
        log.warning("%s: stop %.3g s is before the convergence time %.3g s: no error metrics", scen.source, K * h,
                    scen.convergence_time)
    stats = record.metrics([a.name for a in v.thrusters] + [j.name for j in v.joints])
    steps = max(K, 1)
    per_step = {key: s / steps * 1e6 for key, s in spent.items()}
    per_step["other"] = loop / steps * 1e6 - sum(per_step.values())
    summary = {"complete": True, "scenario": scen.name, "plant": scen.plant_vehicle.name,
               "controller_model": scen.controller_vehicle.name, "step_s": h, "stop_s": K * h,
               "convergence_time_s": scen.convergence_time, **stats,
               "wall_time_s": clock() - started, "real_time_factor": K * h / loop if loop > 0 else float("inf"),
               "setup_time_s": setup, "loop_time_s": loop, "compile_time_s": compile_seconds() - compiled0,
               "step_time_us": per_step,
               "controller_update_us": {key: v / steps * 1e6 for key, v in timings.items()}}
    if writer is not None:
        writer.finish(summary)
    return SimulationResult(summary, Path(out_dir) if out_dir is not None else None)


def warm_up() -> float:
    """Load or compile every kernel a run uses (``make setup`` calls this once after installing), by a
    short in-process run of the shipped paper scenario; returns the seconds spent compiling."""
    from uvms.controller.scenario import load_scenario
    from uvms.plant import (bias_forces, coriolis_matrix, damping_forces, forward_dynamics, inverse_dynamics,
                            link_jacobians, load_vehicle, mass_matrix, momentum, restoring_forces, rigid_body_momentum)
    from uvms.plant.kinematics import link_poses
    from uvms.plant.signals import PlantSignals
    from uvms.plant.spatial import rots_to_quats

    before = compile_seconds()
    level = log.level
    log.setLevel(logging.ERROR)  # a 0.05 s run has no error metrics: no need to say so here
    try:
        with tempfile.TemporaryDirectory(prefix="uvms-warm-up-") as tmp:  # the results path too
            simulate(load_scenario("paper"), out_dir=tmp, stop=0.05, feasibility=True)
    finally:
        log.setLevel(level)
    model = build_model(load_vehicle("aiauv"))  # what the plant FMU computes beside the state
    xi, zeta = np.r_[np.zeros(3), 1.0, np.zeros(3 + model.n)], np.zeros(6 + model.n)
    momentum(model, xi, zeta, np.zeros(3)), rigid_body_momentum(model, xi, zeta)
    rots_to_quats(np.ascontiguousarray(link_poses(model, xi)[0]))
    PlantSignals(model)  # its derived outputs' kernels (pose_signals, momenta)
    u = np.zeros(model.m + model.n)  # and the rest of the plant's public API
    forward_dynamics(model, xi, zeta, u), inverse_dynamics(model, xi, zeta, zeta), bias_forces(model, xi, zeta)
    mass_matrix(model, xi[7:]), coriolis_matrix(model, xi[7:], zeta), link_jacobians(model, xi[7:])
    damping_forces(model, xi, zeta), restoring_forces(model, xi)
    return compile_seconds() - before
