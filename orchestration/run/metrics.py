"""The summary metrics of a scenario run (docs/summary.md), reduced from the rows of results.csv as
they are made: one reducer for ``simulate`` (fed each row it writes) and for ``run`` (its results.csv
replayed through the reducer by ``metrics_of_results``), so both report the same numbers for the same
rows. Memory is bounded however long the run: rows are kept in blocks and reduced block by block.

Which rows count: the errors and the CG position are those of the rows at t >= the convergence time
(the task errors as the controller publishes them with its command, the CG error from the plant's
p_cg and the first task's reference at the same t); the energies and saturation counts those of the
commands held over [t_k, t_k+1), every row but the last (eq. (36)'s inputs are held, so the sums
times the step are exact integrals)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uvms.common.errors import UvmsError

from .columns import block_indices, csv_batches, csv_header

POSE_TYPES = ("frame-pose", "base-pose")  # tasks whose error is [position (m); orientation (rad)]
ERROR_UNITS = {"cg-momentum": "m", "frame-position": "m", "joint-angles": "rad", "link-pointing": "rad"}


@dataclass(frozen=True)
class TaskSpec:
    """A task as the metrics need it: its name and type (docs/scenario-format.md)."""

    name: str
    type: str


def task_specs(scenario) -> list[TaskSpec]:
    """The tasks of a loaded scenario (``Scenario.tasks``: their documents), first first."""
    return [TaskSpec(t["name"], t["type"]) for t in scenario.tasks]


class Metrics:
    """Streaming reducer of the summary metrics over the rows of a scenario run's results (columns
    named as in docs/interface.md). ``add(t, row)`` for each row, then ``result()``."""

    BLOCK = 1024  # rows per reduction

    def __init__(self, columns: list[str], tasks: list[TaskSpec], convergence_time: float, step: float,
                 actuators: list[str] | None = None):
        self.tasks, self.t_conv, self.h, self.actuators = tasks, float(convergence_time), float(step), actuators
        self.cg_first = bool(tasks) and tasks[0].type == "cg-momentum"
        def block(prefix: str) -> np.ndarray:
            return np.array(block_indices(columns, prefix), dtype=np.int64)

        self.errors = {t.name: block(f"controller.{t.name}.error[") for t in tasks}
        missing = [t.name for t in tasks if self.errors[t.name].size == 0]
        if missing:
            raise UvmsError(f"the results have no controller.{missing[0]}.error columns: no metrics")
        self.p_cg = block("plant.p_cg[")
        self.p_cg_d = block(f"reference.{tasks[0].name}.x_d[") if self.cg_first else np.zeros(0, np.int64)
        self.tau = (block("controller.tau_thr["), block("controller.tau_joint["))
        self.sat = np.concatenate([block("controller.sat_thr["), block("controller.sat_joint[")])
        self.used = np.concatenate([self.p_cg, self.p_cg_d, *self.errors.values(), *self.tau, self.sat])
        self.local = {}  # the positions of the blocks within ``used``
        at = 0
        for key, idx in (("p_cg", self.p_cg), ("p_cg_d", self.p_cg_d), *self.errors.items(),
                         ("tau_thr", self.tau[0]), ("tau_joint", self.tau[1]), ("sat", self.sat)):
            self.local[key] = slice(at, at + idx.size)
            at += idx.size
        self.rows = np.zeros((self.BLOCK, self.used.size))
        self.times = np.zeros(self.BLOCK)
        self.filled = 0
        self.worst: dict[str, float] = {}  # running maxima of the error norms after the convergence time
        self.any_after = False
        self.energy = np.zeros(2)
        self.counts = np.zeros(self.sat.size, dtype=np.int64)
        self.pending: np.ndarray | None = None  # the latest row's command: counted once a row follows it

    def add(self, t: float, row) -> None:
        """One row of results (its values in the order of ``columns``, without the time)."""
        self.times[self.filled] = t
        self.rows[self.filled] = np.asarray(row, dtype=float)[self.used]
        self.filled += 1
        if self.filled == self.BLOCK:
            self._reduce()

    def add_block(self, t: np.ndarray, used: np.ndarray) -> None:
        """Rows already restricted to the columns the metrics use (``self.used``: the CSV reader's batches)."""
        i = 0
        while i < len(t):
            n = min(self.BLOCK - self.filled, len(t) - i)
            self.times[self.filled:self.filled + n] = t[i:i + n]
            self.rows[self.filled:self.filled + n] = used[i:i + n]
            self.filled, i = self.filled + n, i + n
            if self.filled == self.BLOCK:
                self._reduce()

    def _reduce(self) -> None:
        rows, t = self.rows[:self.filled], self.times[:self.filled]
        self.filled = 0
        if not len(t):
            return
        after = t >= self.t_conv - 1e-12
        if after.any():
            self.any_after = True
            blocks = {}
            if self.cg_first:
                blocks["cg_error_after"] = rows[:, self.local["p_cg"]] - rows[:, self.local["p_cg_d"]]
            for task in self.tasks:
                e = rows[:, self.local[task.name]]
                blocks[task.name] = e
                if task.type in POSE_TYPES:
                    blocks[f"{task.name}.position"], blocks[f"{task.name}.orientation"] = e[:, 0:3], e[:, 3:6]
            for key, e in blocks.items():
                self.worst[key] = max(self.worst.get(key, 0.0), float(np.linalg.norm(e[after], axis=1).max()))
        commands = rows if self.pending is None else np.vstack([self.pending, rows])
        held, self.pending = commands[:-1], commands[-1:].copy()  # the last row's command is held over nothing yet
        self.energy += [(held[:, self.local["tau_thr"]] ** 2).sum(), (held[:, self.local["tau_joint"]] ** 2).sum()]
        self.counts += (held[:, self.local["sat"]] != 0).sum(axis=0)

    def recent_saturation(self) -> float:
        """The share of the latest rows (those not reduced yet, else the last one) whose command is
        saturated: what a divergence's hint reports (uvms.plant.plausibility.divergence_hint)."""
        sat = self.rows[:self.filled, self.local["sat"]] if self.filled else \
            (self.pending[:, self.local["sat"]] if self.pending is not None else np.zeros((0, 0)))
        return float((sat != 0).any(axis=1).mean()) if len(sat) else 0.0

    def result(self) -> dict:
        """The metrics (docs/summary.md); those after the convergence time are None when no row is."""
        self._reduce()
        worst = lambda key: self.worst[key] if self.any_after else None  # noqa: E731
        out = {"cg_error_after": worst("cg_error_after") if self.cg_first else None,
               "task_error_max": {t.name: worst(t.name) for t in self.tasks},
               "task_error_max_parts": {f"{t.name}.{part}": worst(f"{t.name}.{part}") for t in self.tasks
                                        if t.type in POSE_TYPES for part in ("position", "orientation")},
               "thruster_energy": float(self.energy[0] * self.h),
               "joint_energy": float(self.energy[1] * self.h),
               "saturation_count": int(self.counts.sum())}
        if self.actuators is not None and len(self.actuators) == self.counts.size:
            out["saturation_per_actuator"] = dict(zip(self.actuators, self.counts.tolist()))
        return out


def metrics_of_results(path: Path, tasks: list[TaskSpec], convergence_time: float, step: float,
                       actuators: list[str] | None = None) -> dict:
    """The metrics of a results.csv, its rows replayed through ``Metrics`` in batches (only the
    columns the metrics need are read)."""
    columns = csv_header(path)
    metrics = Metrics(columns[1:], tasks, convergence_time, step, actuators)
    for values in csv_batches(path, ["time"] + [columns[1 + i] for i in metrics.used]):
        metrics.add_block(values[:, 0], values[:, 1:])
    return metrics.result()


def recent_saturation_of_results(path: Path, last: int = 100) -> float:
    """The share of the last ``last`` rows of a results.csv whose command is saturated (any
    controller.sat_* flag set): what a diverged run's hint reports, as ``Metrics.recent_saturation``
    does for a run in process. 0 when the file has no saturation columns or no row."""
    names = [c for c in csv_header(path) if c.startswith(("controller.sat_thr[", "controller.sat_joint["))]
    if not names:
        return 0.0
    tail = np.zeros((0, len(names)))
    for values in csv_batches(path, names):
        tail = np.vstack([tail, values])[-last:]
    return float((np.nan_to_num(tail) != 0).any(axis=1).mean()) if len(tail) else 0.0

