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
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uvms.controller.errors import SaturationError
from uvms.controller.references import reference_set
from uvms.controller.scenario import Scenario, build_controller
from uvms.controller.tasks import CGMomentumTask
from uvms.plant import Plant, build_model, cg_position
from uvms.plant.errors import StateError, UvmsError
from uvms.plant.plausibility import divergence_hint, model_mismatch

from uvms.common.phases import phase
from uvms.common.signals import Interrupted, deferred_signals

from ..cosim.results import ResultsWriter, vector_columns
from .folder import replace_earlier_run
from .metrics import Metrics, task_specs
from .options import FEASIBILITY, check_assumption_3, check_times, time_options
from .summary import incomplete, scenario_info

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


def simulate(scen: Scenario, out_dir: str | Path | None = None, step: float | None = None,
             stop: float | None = None, progress=None, feasibility: bool = True) -> SimulationResult:
    """Run a scenario closed loop; write DIR/results.csv and DIR/summary.json when out_dir is given.

    summary.json's real-time factor counts the stepping loop; building and setting up (loading, the
    feasibility check) are reported beside it, and the loop's time is split
    between the controller, the plant, the references, the results and the rest (``step_time_us``)."""
    clock = time.perf_counter
    started = clock()
    h = scen.step if step is None else float(step)
    t_end = scen.duration if stop is None else float(stop)
    check_times(h, t_end, *time_options(scen, step, stop))
    mismatch = model_mismatch(scen.plant_vehicle, scen.controller_vehicle)
    if mismatch:
        log.warning("%s", mismatch)
    with phase("making the controller"):
        controller, trajectories = build_controller(scen)
    tasks = controller.tasks
    if feasibility:
        with phase(FEASIBILITY):
            check_assumption_3(scen, t_end, max(h, 0.02), controller, trajectories)
    built = clock() - started  # before the components are set up: the controller made, Assumption 3 checked
    references = reference_set(trajectories)
    with phase("setting up the plant"):
        plant_model = build_model(scen.plant_vehicle)
        plant = Plant(plant_model, current=scen.current)
        plant.set_state(p=scen.p0, q=scen.q0, theta=scen.theta0)
    columns = result_columns(scen, tasks)
    if out_dir is not None:
        replace_earlier_run(out_dir)  # the checks passed: the run starts, and replaces the folder's earlier one
    writer = ResultsWriter(out_dir, columns) if out_dir is not None else None
    K = int(round(t_end / h))
    v = scen.plant_vehicle
    record = Metrics(columns, task_specs(scen), scen.convergence_time, h,
                     [a.name for a in v.thrusters] + [j.name for j in v.joints])
    timings = {"hierarchy": 0.0, "law": 0.0, "allocation": 0.0}
    spent = dict.fromkeys(("references", "controller", "plant", "results"), 0.0)
    info = scenario_info(scen, scen.plant_vehicle.name)
    k = rows = 0

    def update(t, xi, zeta, refs):
        try:
            return controller.update(xi, zeta, refs)
        except (np.linalg.LinAlgError, ZeroDivisionError) as exc:
            raise UvmsError(f"{scen.source}: t = {t:g} s: the task hierarchy is singular at this state "
                            f"(Assumption 3 violated: {exc})") from None
        except SaturationError as exc:
            raise UvmsError(f"{scen.source}: t = {t:g} s: {exc}") from None

    with deferred_signals() as pending, phase("stepping"):  # Ctrl-C and SIGTERM taken between steps
        try:
            held = update(0.0, plant.xi, plant.zeta, references.at(0.0))  # initialisation
            setup = clock() - started - built
            loop0 = clock()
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
                row = result_row(x, p_cg, refs, out)
                record.add(t, row)
                if writer is not None:
                    writer.write(t, row)
                rows += 1
                c3 = clock()
                spent["references"] += c1 - c0
                spent["controller"] += c2 - c1
                spent["results"] += c3 - c2
                if k == K:
                    break
                c4 = clock()
                try:
                    plant.advance(h, out.tau_thr, out.tau_joint)
                except StateError as exc:  # diverged: say what can be seen of why
                    raise UvmsError(f"{exc}; {divergence_hint(scen.plant_vehicle, scen.controller_vehicle, record.recent_saturation())}") from None
                spent["plant"] += clock() - c4
                held = now
                if progress is not None:
                    progress(t + h, t_end)
            loop = clock() - loop0
            if pending:  # a signal after the loop's last look: the run is done, but was asked to stop
                raise Interrupted.at(pending[0], f"at t = {K * h:g} s, after the last step")
        except BaseException as exc:  # a failure, Ctrl-C or SIGTERM: the rows so far stay, marked incomplete
            if writer is not None:
                writer.finish(incomplete(exc, info, rows, k * h if rows else None))
            raise
    if K * h < scen.convergence_time - 1e-12:  # no sample after the convergence time: those metrics are undefined
        log.warning("%s: stop %.3g s is before the convergence time %.3g s: no error metrics", scen.source, K * h,
                    scen.convergence_time)
    steps = max(K, 1)
    per_step = {key: s / steps * 1e6 for key, s in spent.items()}
    per_step["other"] = loop / steps * 1e6 - sum(per_step.values())
    summary = {"complete": True, **info, "algorithm": "jacobi", "step_s": h, "stop_s": K * h, "rows": rows,
               **record.result(),
               "wall_time_s": clock() - started, "real_time_factor": K * h / loop if loop > 0 else None,
               "build_time_s": built, "setup_time_s": setup, "loop_time_s": loop,
               "step_time_us": per_step,
               "controller_update_us": {key: v / steps * 1e6 for key, v in timings.items()}}
    if writer is not None:
        with phase("writing the summary"):
            writer.finish(summary)
    return SimulationResult(summary, Path(out_dir) if out_dir is not None else None)
