"""Results on disk: DIR/results.csv streamed as the run goes, and DIR/summary.json.

The CSV has a ``time`` column, then ``<component>.<variable>`` columns (``plant.p[1]``,
``controller.tau_thr[3]``, ...; docs/interface.md). It is flushed as rows arrive, so a run that
fails or is interrupted leaves everything up to that time readable; summary.json then says
``"complete": false`` with the reason. A summary is written last, so a results folder with a
complete summary is a complete run.
"""

from __future__ import annotations

import csv
import json
import logging
import math
from pathlib import Path

import numpy as np

from uvms.plant.errors import UvmsError

log = logging.getLogger(__name__)


class ResultsWriter:
    """Streams rows of floats to results.csv and, in row groups, to results.parquet (the columnar
    copy for long runs); ``finish`` closes both and writes summary.json."""

    def __init__(self, out_dir: str | Path, columns: list[str], flush_every: int = 50, group_rows: int = 1000):
        self.dir = Path(out_dir)
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
            for stale in ("summary.json",):
                (self.dir / stale).unlink(missing_ok=True)
            self._file = open(self.dir / "results.csv", "w", newline="")
        except OSError as exc:
            raise UvmsError(f"{self.dir}: the output folder cannot be written ({exc.strerror})") from None
        self._csv = csv.writer(self._file)
        self._csv.writerow(["time"] + columns)
        self.columns = columns
        self.rows = 0
        self.last_time: float | None = None
        self._flush_every = flush_every
        import pyarrow as pa
        import pyarrow.parquet as pq

        self._pa, self._schema = pa, pa.schema([(name, pa.float64()) for name in ["time"] + columns])
        self._parquet = pq.ParquetWriter(self.dir / "results.parquet", self._schema)
        self._group: list[list[float]] = []
        self._group_rows = group_rows

    def write(self, t: float, values) -> None:
        row = [float(t)] + (values.tolist() if isinstance(values, np.ndarray) else [float(v) for v in values])
        self._file.write(",".join(map(repr, row)) + "\n")  # repr: the shortest text that reads back exactly
        self._group.append(row)
        self.rows += 1
        self.last_time = float(t)
        if self.rows % self._flush_every == 0:
            self._file.flush()
        if len(self._group) >= self._group_rows:
            self._write_group()

    def _write_group(self) -> None:
        if self._group:
            block = np.array(self._group, dtype=float)
            self._parquet.write_table(self._pa.Table.from_arrays(
                [self._pa.array(block[:, j]) for j in range(block.shape[1])], schema=self._schema))
            self._group = []

    def finish(self, summary: dict) -> None:
        if not self._file.closed:
            self._file.flush()
            self._file.close()
            self._write_group()
            self._parquet.close()
        text = json.dumps(_jsonable(summary), indent=2)
        (self.dir / "summary.json").write_text(text + "\n")


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    return obj


def vector_columns(prefix: str, size: int) -> list[str]:
    """``prefix[1]`` ... ``prefix[size]`` (FMI-style 1-based array element names)."""
    return [f"{prefix}[{k + 1}]" for k in range(size)]


def metrics_from_results(path: Path, task_names: list[str], cg_first: bool, convergence_time: float,
                         step: float) -> dict:
    """The summary metrics of docs/interface.md computed from a results.csv written by the master.

    Errors are the controller's published ones (computed one step earlier, the co-simulation's
    semantics); energies and saturation counts use the commands held over each step."""
    data = np.genfromtxt(path, delimiter=",", names=True, deletechars="")
    t = data["time"]
    after = t >= convergence_time - 1e-12
    held = slice(0, len(t) - 1)

    def block(prefix):
        cols = [c for c in data.dtype.names if c.startswith(prefix)]
        return np.column_stack([data[c] for c in cols]) if cols else np.zeros((len(t), 0))

    out = {}
    if cg_first and after.any():
        out["cg_error_after"] = float(np.linalg.norm(block("plant.p_cg[") - block(f"reference.{task_names[0]}.x_d["),
                                                      axis=1)[after].max())
    else:
        out["cg_error_after"] = None
    out["task_error_max"] = {name: (float(np.linalg.norm(block(f"controller.{name}.error["), axis=1)[after].max())
                                    if after.any() else None) for name in task_names}
    tau_thr, tau_joint = block("controller.tau_thr["), block("controller.tau_joint[")
    out["thruster_energy"] = float((tau_thr[held] ** 2).sum() * step)
    out["joint_energy"] = float((tau_joint[held] ** 2).sum() * step)
    out["saturation_count"] = int(block("controller.sat_thr[")[held].sum() + block("controller.sat_joint[")[held].sum())
    return out
