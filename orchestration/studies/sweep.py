"""``uvms-cosim sweep``: many co-simulations (#5) of one scenario with parameters varied, on Dask.

A sweep file (docs/sweep-format.md; schema ``schema/sweep-1.schema.json``) names a base scenario
and the parameters to vary: gains, reference amplitudes, the plant's added-mass and damping scales,
the communication step, the plant vehicle or the scenario itself. ``sample_points`` draws the points
(grid, random or Latin hypercube, with a seed); ``derive_point`` writes each point as standalone
scenario, plant and controller-model files (the plant scaled, the controller's model untouched);
``run_point`` co-simulates one point in a Dask worker process (pythonfmu FMUs share one interpreter
per process, so one point runs at a time in a process); ``run_sweep`` drives them and rewrites
``OUT/points.parquet`` (one row of metrics per point) as points finish.

A point's id is a hash of its parameters, so an interrupted sweep started again with the same
``--out`` skips the points already in the table (``ok`` and ``failed``; ``lost`` ones, whose worker
died, run again). A point that raises is recorded with its error and the sweep goes on.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import itertools
import json
import logging
import math
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
import traceback
import uuid
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Callable

import numpy as np
import tomli_w
from distributed.diagnostics.plugin import WorkerPlugin

from uvms.common.phases import phase
from uvms.orchestration.run.folder import exclusive_folder
from uvms.plant.documents import check_document, names_a_file, read_toml
from uvms.plant.errors import UvmsError

log = logging.getLogger(__name__)

TABLE = "points.parquet"
RECORD = "record.json"  # each finished point's row, beside its files: the table can be rebuilt from them
FINISHED = ("ok", "failed")  # statuses a resumed sweep does not run again
SCALE_TARGETS = ("plant.added_mass_scale", "plant.damping_scale")
TEXT_TARGETS = ("scenario", "plant.vehicle")
RESERVED = ("id", "status", "error", "point_wall_time_s", "worker", "started", "finished", "inputs")
MAX_POINTS = 10_000  # points of one sweep: the table is rewritten as each point finishes (docs/sweep-format.md)
SCHEDULER_TIMEOUT = 15.0  # s for a --scheduler address to answer as a Dask scheduler


class SweepError(UvmsError, ValueError):
    """A sweep file or output folder is invalid: ``"<file>: <field>: <reason>"``."""


def _err(src: str, fld: str, reason: str) -> SweepError:
    return SweepError(f"{src}: {fld}: {reason}")


@dataclass(frozen=True)
class Parameter:
    name: str  # the column of the table
    target: str  # what it sets (docs/sweep-format.md)
    values: tuple | None = None  # discrete values, or
    low: float | None = None  # a range [low, high] (grid: ``count`` points)
    high: float | None = None
    count: int | None = None
    log: bool = False


@dataclass(frozen=True)
class SweepSpec:
    name: str
    source: str  # the sweep file's name (in error messages)
    folder: Path  # relative paths are taken from here
    scenario: str | None
    parameters: tuple[Parameter, ...]
    method: str = "grid"
    samples: int | None = None
    seed: int = 0
    stop: float | None = None
    convergence_time: float | None = None
    algorithm: str = "jacobi"
    keep_timeseries: bool = False
    isolate: bool = False
    timeout: float | None = None
    description: str = ""


@dataclass(frozen=True)
class Point:
    id: str
    params: dict  # target -> value


# ----------------------------------------------------------------------------------------------
# The sweep file

@lru_cache(maxsize=1)
def _schema() -> dict:
    return json.loads((resources.files("uvms.orchestration.studies") / "schema" / "sweep-1.schema.json").read_text())


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and check a sweep file; errors are one line naming the file and the field."""
    path = Path(path)
    return sweep_from_dict(read_toml(path, _err), path.name, path.parent)


def sweep_from_dict(doc: dict, src: str, folder: Path) -> SweepSpec:
    """A sweep from a parsed document (a sweep file, or one built in code such as ``compare``'s)."""
    check_document(doc, _schema(), src, _err)
    if len(doc.get("name", "")) > 64:  # it names the default output folder
        raise _err(src, "name", f"{len(doc['name'])} characters, more than the 64 a name may have")
    params, names = [], set()
    sampling = doc.get("sampling", {})
    method = sampling.get("method", "grid")
    for k, p in enumerate(doc["parameters"]):
        name = p.get("name", p["target"])
        fld = f"parameters[{p.get('name', k)}]"
        if name in names:
            raise _err(src, f"{fld}.name", f"{name!r} is used twice")
        if name in RESERVED:
            raise _err(src, f"{fld}.name", f"{name!r} is a column of the table already: choose another name")
        names.add(name)
        params.append(_parameter(p, name, method, src, fld))
    targets = [p.target for p in params]
    dup = sorted({t for t in targets if targets.count(t) > 1})
    if dup:
        raise _err(src, "parameters", f"target {dup[0]!r} is varied twice")
    if "scenario" not in doc and "scenario" not in targets:
        raise _err(src, "scenario", "missing (give a base scenario, or vary 'scenario')")
    if method != "grid" and "samples" not in sampling:
        raise _err(src, "sampling.samples", f"{method} sampling needs a number of samples")
    if method == "grid" and "samples" in sampling:
        raise _err(src, "sampling.samples", "grid sampling takes every combination: give values or range and count")
    if "timeout" in doc and not doc.get("isolate", False):
        raise _err(src, "timeout", "needs isolate = true (a point in a worker process cannot be stopped)")
    if "stop" in doc and doc.get("convergence_time", 0.0) >= doc["stop"]:
        raise _err(src, "convergence_time", f"{doc['convergence_time']:g} s is not before stop ({doc['stop']:g} s): "
                   "no point would have error metrics")
    count = math.prod(len(p.values) if p.values is not None else p.count for p in params) if method == "grid" \
        else sampling["samples"]
    if count > MAX_POINTS:  # before anything is sampled (a grid of 1e12 points would not fit in memory)
        raise _err(src, "parameters" if method == "grid" else "sampling.samples",
                   f"{count:.4g} points, more than the {MAX_POINTS} a sweep may have: split it into several sweeps")
    return SweepSpec(doc.get("name", Path(src).stem), src, folder, doc.get("scenario"), tuple(params), method,
                     sampling.get("samples"), int(sampling.get("seed", 0)), doc.get("stop"),
                     doc.get("convergence_time"), doc.get("algorithm", "jacobi"),
                     bool(doc.get("keep_timeseries", False)), bool(doc.get("isolate", False)), doc.get("timeout"),
                     doc.get("description", ""))


def _parameter(p: dict, name: str, method: str, src: str, fld: str) -> Parameter:
    target = p["target"]
    text = target in TEXT_TARGETS
    if "values" in p:
        values = tuple(p["values"])
        for v in values:
            if text != isinstance(v, str):
                raise _err(src, f"{fld}.values", f"{target} takes {'names or paths' if text else 'numbers'} (got {v!r})")
            if isinstance(v, list) and ".gains." not in target:
                raise _err(src, f"{fld}.values", f"{target} takes numbers, not lists (got {v!r})")
            if target == "step" and not v > 0 or target in SCALE_TARGETS and not v >= 0:
                raise _err(src, f"{fld}.values", f"{target} must be {'positive' if target == 'step' else 'non-negative'}"
                           f" (got {v!r})")
        if "count" in p or "scale" in p:
            raise _err(src, f"{fld}.{'count' if 'count' in p else 'scale'}", "is for a range, not for values")
        return Parameter(name, target, tuple(_canonical(v) for v in values))
    if text:
        raise _err(src, f"{fld}.range", f"{target} takes values (names or paths), not a range")
    low, high = (float(x) for x in p["range"])
    log_scale = p.get("scale", "linear") == "log"
    if not low < high:
        raise _err(src, f"{fld}.range", f"needs low < high (got [{low:g}, {high:g}])")
    if log_scale and low <= 0:
        raise _err(src, f"{fld}.range", f"a log scale needs a positive range (got [{low:g}, {high:g}])")
    if method == "grid" and "count" not in p:
        raise _err(src, f"{fld}.count", "a range on a grid needs a count of points")
    if method != "grid" and "count" in p:
        raise _err(src, f"{fld}.count", f"is for grid sampling ({method} draws {name} from the range)")
    if method == "grid" and p["count"] < 2:  # one point of a range would be its low end, the rest unswept
        raise _err(src, f"{fld}.count", f"{p['count']} point(s) of the range [{low:g}, {high:g}] would be [{low:g}] "
                                        f"alone: give at least 2, or values = [...] for fixed points")
    return Parameter(name, target, None, low, high, p.get("count"), log_scale)


def _canonical(value):
    """Numbers as floats, so that 400 and 400.0 give the same point id."""
    if isinstance(value, bool) or isinstance(value, str):
        return value
    if isinstance(value, list):
        return [float(x) for x in value]
    return float(value)


# ----------------------------------------------------------------------------------------------
# Sampling

def point_id(params: dict) -> str:
    """Stable id of a point: a hash of its parameters (targets and values)."""
    text = json.dumps(params, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def sample_points(spec: SweepSpec) -> list[Point]:
    """The points of a sweep, in a reproducible order (duplicates dropped)."""
    params = spec.parameters
    if spec.method == "grid":
        axes = [p.values if p.values is not None else tuple(_spaced(p)) for p in params]
        rows = list(itertools.product(*axes))
    else:
        if spec.method == "random":
            u = np.random.default_rng(spec.seed).random((spec.samples, len(params)))
        else:
            from scipy.stats import qmc
            u = qmc.LatinHypercube(d=len(params), seed=spec.seed).random(spec.samples)
        rows = [tuple(_from_unit(p, x) for p, x in zip(params, row)) for row in u]
    points, seen = [], set()
    for row in rows:
        values = {p.target: v for p, v in zip(params, row)}
        pid = point_id(values)
        if pid not in seen:
            seen.add(pid)
            points.append(Point(pid, values))
    if len(points) < len(rows):
        log.info("%s: %d duplicate points dropped", spec.source, len(rows) - len(points))
    return points


def _spaced(p: Parameter) -> list[float]:
    if p.count == 1:
        return [p.low]
    xs = np.geomspace(p.low, p.high, p.count) if p.log else np.linspace(p.low, p.high, p.count)
    return [_round(x) for x in xs]


def _from_unit(p: Parameter, u: float):
    """A value of p from a uniform sample u in [0, 1)."""
    if p.values is not None:
        return p.values[min(int(u * len(p.values)), len(p.values) - 1)]
    if p.log:
        return _round(math.exp(math.log(p.low) + u * (math.log(p.high) - math.log(p.low))))
    return _round(p.low + u * (p.high - p.low))


def _round(x: float) -> float:
    """12 significant digits: the last bits of a computed value do not change a point's id."""
    return float(f"{float(x):.12g}")


# ----------------------------------------------------------------------------------------------
# A point's files: the scenario with the point's values, the plant scaled, the controller's model

@dataclass
class _Bases:
    """Resolved base scenarios and vehicles, loaded once per sweep."""

    spec: SweepSpec
    scenarios: dict = field(default_factory=dict)
    vehicles: dict = field(default_factory=dict)

    def path(self, name: str) -> str:
        """A file (``names_a_file``) given relative to the sweep file; shipped names as they are."""
        p = Path(name)
        if names_a_file(name) and not p.is_absolute():
            return str((self.spec.folder / p).resolve())
        return name

    def scenario(self, name: str, plant: str | None):
        key = (name, plant)
        if key not in self.scenarios:
            from uvms.controller.scenario import load_scenario
            self.scenarios[key] = load_scenario(self.path(name), plant=self.path(plant) if plant else None)
        return self.scenarios[key]

    def vehicle(self, path: Path):
        if path not in self.vehicles:
            from uvms.plant import load_vehicle
            self.vehicles[path] = load_vehicle(path)
        return self.vehicles[path]


def derive_point(point: Point, bases: _Bases) -> dict:
    """The files and settings of one point (a task for ``run_point``); UvmsError if they are invalid."""
    from uvms.fmus.build import standalone_documents

    spec, p = bases.spec, point.params
    scen = bases.scenario(p.get("scenario", spec.scenario), p.get("plant.vehicle"))
    files = standalone_documents(scen)
    doc = files["scenario.toml"]
    if spec.convergence_time is not None:
        doc["convergence_time"] = float(spec.convergence_time)
    for target, value in p.items():
        if target == "step":
            doc["step"] = value
        elif target.startswith("tasks."):
            problem = _set_task(doc, target, value)
            if problem:
                name = next(q.name for q in spec.parameters if q.target == target)
                raise _err(spec.source, f"parameters[{name}].target", f"{scen.source}: {problem}")
    _check_horizon(spec, scen, p.get("step", scen.step))
    if any(t in p for t in SCALE_TARGETS):
        vehicle = bases.vehicle(scen.plant_path)
        _check_scaled_effects(spec, vehicle, p)
        files["plant.toml"] = scaled_vehicle(files["plant.toml"], vehicle, p.get("plant.added_mass_scale", 1.0),
                                             p.get("plant.damping_scale", 1.0))
    files = {name: tomli_w.dumps({k: v for k, v in d.items() if k != "extends"}) for name, d in files.items()}
    task = {"id": point.id, "params": p, "files": files, "stop": spec.stop, "algorithm": spec.algorithm}
    task["inputs"] = hashlib.sha256(json.dumps(task, sort_keys=True).encode()).hexdigest()[:16]
    return task


def _check_horizon(spec: SweepSpec, scen, step: float) -> None:
    """A stop no point could reach: the sweep is refused rather than every point failing alike."""
    from uvms.controller.scenario import MAX_STEPS

    stop = spec.stop if spec.stop is not None else scen.duration
    if stop / step > MAX_STEPS:
        raise _err(spec.source, "stop" if spec.stop is not None else "scenario",
                   f"{stop:g} s at a step of {step:g} s is {stop / step:.3g} steps, more than the {MAX_STEPS:.0e} a "
                   "run may have")


def _check_scaled_effects(spec: SweepSpec, vehicle, params: dict) -> None:
    """A scale of an effect the plant does not have would give every point the same run."""
    for target, has in (("plant.added_mass_scale", any(np.any(lk.added_mass) for lk in vehicle.links)),
                        ("plant.damping_scale", any(np.any(lk.damping_linear) or np.any(lk.damping_quadratic)
                                                    for lk in vehicle.links))):
        if target in params and not has:
            name = next(q.name for q in spec.parameters if q.target == target)
            effect = target.removeprefix("plant.").removesuffix("_scale").replace("_", " ")
            raise _err(spec.source, f"parameters[{name}].target", f"{target}: the plant {vehicle.name} "
                       f"({vehicle.source}) has no {effect}: every value would give the same run")


def _set_task(doc: dict, target: str, value) -> str | None:
    """Apply a ``tasks.<task>.…`` target to a scenario document; the reason when it does not apply."""
    _, name, what = target.split(".", 2)
    task = next((t for t in doc["tasks"] if t.get("name") == name), None)
    if task is None:
        return f"no task {name!r} (tasks: {', '.join(t.get('name', '?') for t in doc['tasks'])})"
    if what.startswith("gains."):
        gain = what.removeprefix("gains.")
        if gain == "D_h" and task.get("type") != "cg-momentum":
            return f"task {name!r} ({task.get('type')}) takes no D_h gain (only the cg-momentum task does)"
        task["gains"][gain] = value
        return None
    parts = task.get("reference")
    periodic = [r for r in (parts if isinstance(parts, list) else [parts]) if r and r.get("type") == "periodic"]
    if not periodic:
        return f"task {name!r} has no periodic reference whose amplitude could be scaled"
    for r in periodic:
        a = r.get("amplitude", 0.0)
        r["amplitude"] = [value * x for x in a] if isinstance(a, list) else value * a
    return None


def scaled_vehicle(doc: dict, vehicle, added_mass: float = 1.0, damping: float = 1.0) -> dict:
    """A vehicle document whose every link has ``added_mass`` times its added mass and ``damping``
    times its damping coefficients, written as explicit matrices (docs/vehicle-format.md: the
    matrix at the link origin, the coefficients at the damping point); everything else as in ``doc``."""
    out = dict(doc)
    links = {lk.name: lk for lk in vehicle.links}
    new = []
    for d in doc["links"]:
        lk = links[d["name"]]
        d = dict(d)
        d["added_mass"] = {"method": "matrix", "matrix": (added_mass * lk.added_mass).tolist(), "at": [0.0, 0.0, 0.0]}
        d["damping"] = {"method": "coefficients", "linear": (damping * lk.damping_linear).tolist(),
                        "quadratic": (damping * lk.damping_quadratic).tolist(), "at": lk.damping_point.tolist()}
        new.append(d)
    out["links"] = new
    return out


# ----------------------------------------------------------------------------------------------
# One point, in a worker

_ONE_AT_A_TIME = threading.Lock()  # one co-simulation per process, whatever the worker's thread count


def run_point(task: dict, keep: bool = False, isolate: bool = False, timeout: float | None = None,
              run_log: str | None = None) -> dict:
    """Co-simulate one point in a temporary folder; never raises for a failing point: the record
    says ``status`` ``ok`` or ``failed`` with the error. ``keep``: return the time series files."""
    started, t0 = _now(), time.perf_counter()
    host = f"{socket.gethostname()}:{os.getpid()}"
    if run_log and Path(run_log).parent.is_dir():  # one line per start, where the output folder is visible
        with open(run_log, "a") as f:
            f.write(f"{_now()} {host}\n")
    summary, error, files = {}, None, {}
    with tempfile.TemporaryDirectory(prefix=f"uvms_point_{task['id']}_") as tmp:
        folder = Path(tmp)
        for name, text in task["files"].items():
            (folder / name).write_text(text)
        with _ONE_AT_A_TIME:
            if isolate:
                error, text = _run_isolated(folder, task, timeout)
            else:
                error, text = _run_here(folder, task)
        run = folder / "run"
        if (run / "summary.json").exists():
            summary = json.loads((run / "summary.json").read_text())
        if text:
            files["log.txt"] = text.encode()
        if error is not None and (folder / "traceback.txt").exists():
            files["traceback.txt"] = (folder / "traceback.txt").read_bytes()
        if keep:
            files.update({n: (run / n).read_bytes() for n in ("results.csv", "results.parquet", "summary.json")
                          if (run / n).exists()})
    return {"id": task["id"], "status": "ok" if error is None else "failed", "error": error,
            "summary": summary, "files": files, "worker": host, "started": started, "finished": _now(),
            "point_wall_time_s": time.perf_counter() - t0}


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def _run_here(folder: Path, task: dict) -> tuple[str | None, str]:
    """cosimulate in this process, its printed and logged messages captured."""
    from uvms.orchestration.run.cosimulate import cosimulate

    out, handler = io.StringIO(), logging.StreamHandler()
    handler.stream = out
    handler.setLevel(logging.WARNING)
    root = logging.getLogger()
    root.addHandler(handler)
    try:
        with contextlib.redirect_stdout(out):
            cosimulate(folder / "scenario.toml", folder / "run", algorithm=task["algorithm"], stop=task["stop"])
        error = None
    except Exception as exc:  # a failing point is a result, not the end of the sweep
        error = _one_line(exc)
        (folder / "traceback.txt").write_text(traceback.format_exc())
    finally:
        root.removeHandler(handler)
    return error, out.getvalue()


def _run_isolated(folder: Path, task: dict, timeout: float | None) -> tuple[str | None, str]:
    """cosimulate in a fresh Python process (``python -m uvms.orchestration.studies.sweep FOLDER``)."""
    (folder / "task.json").write_text(json.dumps({"algorithm": task["algorithm"], "stop": task["stop"]}))
    try:
        done = subprocess.run([sys.executable, "-m", "uvms.orchestration.studies.sweep", str(folder)], capture_output=True,
                              text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return f"timeout: the point ran longer than {timeout:g} s and was stopped", ""
    err_file = folder / "error.txt"
    if done.returncode == 0:
        return None, done.stdout + done.stderr
    reason = err_file.read_text().strip() if err_file.exists() else f"the point's process ended with status {done.returncode}"
    return reason, done.stdout + done.stderr


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text if isinstance(exc, UvmsError) else f"{type(exc).__name__}: {text}"


def _isolated_main(folder: str) -> int:
    """The process of an isolated point: cosimulate FOLDER/scenario.toml into FOLDER/run."""
    folder = Path(folder)
    settings = json.loads((folder / "task.json").read_text())
    error, _ = _run_here(folder, settings)
    if error is not None:
        (folder / "error.txt").write_text(error)
        return 1
    return 0


# ----------------------------------------------------------------------------------------------
# The table of points

FIRST_COLUMNS = ["id", "status", "error"]


class PointTable:
    """OUT/points.parquet: one row per point, rewritten (atomically) whenever a point finishes."""

    def __init__(self, path: Path):
        self.path = path
        self.rows: dict[str, dict] = {}
        if path.exists():
            import pyarrow.parquet as pq
            try:
                self.rows = {r["id"]: r for r in pq.read_table(path).to_pylist()}
            except Exception as exc:  # rebuilt from the points' own records (written first, fsynced)
                self.rows = self._from_records()
                log.warning("%s: cannot be read (%s): rebuilt from %d point records", path, _one_line(exc),
                            len(self.rows))

    def _from_records(self) -> dict[str, dict]:
        rows = {}
        for record in sorted((self.path.parent / "points").glob(f"*/{RECORD}")):
            try:
                row = json.loads(record.read_text())
                rows[row["id"]] = row
            except (OSError, ValueError, KeyError):
                continue  # a record cut short by a crash: its point runs again
        return rows

    def status(self, pid: str) -> str | None:
        row = self.rows.get(pid)
        return row["status"] if row else None

    def put(self, row: dict) -> None:
        """Keep the row, and its record next to the point's files first (durable on its own)."""
        self.rows[row["id"]] = row
        folder = self.path.parent / "points" / row["id"]
        try:
            folder.mkdir(parents=True, exist_ok=True)
            tmp = folder / (RECORD + ".tmp")
            with open(tmp, "w") as f:
                json.dump(row, f, default=str)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, folder / RECORD)
        except OSError as exc:
            raise SweepError(f"{folder}: cannot be written ({exc.strerror or exc})") from None

    def write(self, order: list[str]) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        ids = [i for i in order if i in self.rows] + [i for i in self.rows if i not in set(order)]
        rows = [self.rows[i] for i in ids]
        columns = list(FIRST_COLUMNS)
        for r in rows:
            columns += [k for k in r if k not in columns]
        data = {c: _column([r.get(c) for r in rows]) for c in columns}
        tmp = self.path.with_name(self.path.name + ".tmp")
        try:
            pq.write_table(pa.table(data), tmp)
            with open(tmp, "rb") as f:
                os.fsync(f.fileno())  # on disk before it replaces the last good table
            os.replace(tmp, self.path)
        except OSError as exc:
            raise SweepError(f"{self.path}: cannot be written ({exc.strerror or exc})") from None


def _column(values: list) -> list:
    """One Parquet type per column: ints among floats become floats, anything mixed becomes text."""
    kinds = {type(v) for v in values if v is not None}
    if kinds <= {int, float} and float in kinds:
        return [None if v is None else float(v) for v in values]
    if len(kinds) > 1:
        return [None if v is None else (v if isinstance(v, str) else json.dumps(v)) for v in values]
    return values


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = json.dumps(v) if isinstance(v, list) else v
    return out


def _row(spec: SweepSpec, point: Point, record: dict, inputs: str | None) -> dict:
    params = {}
    for p in spec.parameters:
        v = point.params[p.target]
        params[p.name] = json.dumps(v) if isinstance(v, list) else v
    row = {"id": point.id, "status": record["status"], "error": record.get("error"), **params,
           "point_wall_time_s": record.get("point_wall_time_s")}
    summary = _flatten(record.get("summary") or {})
    row.update({k: v for k, v in summary.items() if k not in params})  # a parameter's own value wins
    row.update({"worker": record.get("worker"), "started": record.get("started"),
                "finished": record.get("finished"), "inputs": inputs})
    return row


# ----------------------------------------------------------------------------------------------
# The sweep

@dataclass(frozen=True)
class SweepOutcome:
    out_dir: Path
    table: Path
    total: int
    skipped: int  # finished before (resumed)
    ok: int
    failed: list  # (id, params, error) of the points that failed, this run or before
    lost: list
    ids: list  # the sweep's point ids, in order


def run_sweep(spec: SweepSpec, out_dir: str | Path, workers: int | None = None, scheduler: str | None = None,
              keep_timeseries: bool | None = None, retry_failed: bool = False,
              progress: Callable[[int, int, dict], None] | None = None) -> SweepOutcome:
    """Run every point of ``spec`` not yet finished in ``out_dir`` on a Dask cluster: a LocalCluster
    of ``workers`` processes (default one per core) bound to localhost, or the one at ``scheduler``.
    ``progress(done, total, counts)`` is called as points finish."""
    out = Path(out_dir)
    keep = spec.keep_timeseries if keep_timeseries is None else keep_timeseries
    if scheduler:
        check_scheduler(scheduler)  # before anything is written
    try:
        with exclusive_folder(out, "sweep"):  # one sweep (or run) at a time: both would rewrite the table
            return _run_locked(spec, out, keep, workers, scheduler, retry_failed, progress)
    except SweepError:
        raise
    except UvmsError as exc:  # the folder cannot be made, or is held
        raise SweepError(str(exc)) from None


def check_scheduler(address: str, timeout: float | None = None) -> None:
    """``address`` answers as a Dask scheduler within ``timeout`` s, else a one-line UvmsError. Dask's
    own client waits for the handshake without end (dask/distributed#8071): a web server, a worker or
    any other service at that address would hang the sweep."""
    import asyncio

    from distributed.core import rpc

    timeout = SCHEDULER_TIMEOUT if timeout is None else timeout

    async def identity():
        r = rpc(address, timeout=0.8 * timeout)  # refused connections retried until then: "cannot connect"
        try:
            return await r.identity()
        finally:
            await r.close_rpc()

    async def bounded():
        return await asyncio.wait_for(identity(), timeout)

    try:
        info = asyncio.run(bounded())
    except (asyncio.TimeoutError, TimeoutError):
        raise UvmsError(f"--scheduler {address}: no Dask scheduler answered within {timeout:g} s (is it the "
                        "scheduler's address, not a dashboard's or another service's?)") from None
    except (OSError, ValueError, TypeError) as exc:
        raise UvmsError(f"--scheduler {address}: cannot connect ({_one_line(exc)})") from None
    except Exception as exc:  # the peer speaks, but not Dask's protocol
        raise UvmsError(f"--scheduler {address}: not a Dask scheduler ({_one_line(exc)})") from None
    if not isinstance(info, dict) or info.get("type") != "Scheduler":
        kind = info.get("type") if isinstance(info, dict) else type(info).__name__
        raise UvmsError(f"--scheduler {address}: a Dask {kind}, not a scheduler")


def _run_locked(spec, out, keep, workers, scheduler, retry_failed, progress) -> SweepOutcome:
    points = sample_points(spec)
    order = [p.id for p in points]
    bases = _Bases(spec)
    try:
        bases.scenario(spec.scenario, None) if spec.scenario else None
    except UvmsError as exc:
        raise _err(spec.source, "scenario", str(exc)) from None
    table = PointTable(out / TABLE)
    redo = ("lost", "failed") if retry_failed else ("lost",)
    todo, tasks, skipped = [], {}, 0
    for point in points:
        try:
            task = derive_point(point, bases)
        except SweepError:
            raise
        except UvmsError as exc:  # e.g. a plant vehicle that does not fit the scenario: a failed point
            task = {"id": point.id, "error": str(exc), "inputs": None}
        row = table.rows.get(point.id)
        if row is not None and row["status"] not in redo:
            if row.get("inputs") != task["inputs"]:
                raise SweepError(f"{out / TABLE}: point {point.id}: was run with other inputs (base scenario, "
                                 "vehicles, stop or algorithm changed): use another --out")
            skipped += 1
            continue
        tasks[point.id] = task
        todo.append(point)
    _write_manifest(out, spec, points, tasks)
    counts = {"ok": 0, "failed": 0, "lost": 0, "skipped": skipped}
    done = 0
    for point in [p for p in todo if "files" not in tasks[p.id]]:
        record = {"status": "failed", "error": tasks[point.id]["error"]}
        table.put(_row(spec, point, record, None))
        counts["failed"] += 1
        done += 1
    runnable = [p for p in todo if "files" in tasks[p.id]]
    table.write(order)
    log.info("%s: %d points, %d finished before, %d to run", spec.source, len(points), skipped, len(runnable))
    if progress is not None:
        progress(done, len(todo), counts)
    if runnable:
        _run_on_dask(spec, runnable, tasks, out, table, order, keep, workers, scheduler, counts, done, len(todo),
                     progress)
    failed = [(r["id"], {p.name: r.get(p.name) for p in spec.parameters}, r.get("error"))
              for i in order if (r := table.rows.get(i)) and r["status"] == "failed"]
    lost = [i for i in order if table.status(i) == "lost"]
    ok = sum(1 for i in order if table.status(i) == "ok")
    return SweepOutcome(out, out / TABLE, len(points), skipped, ok, failed, lost, order)


def _run_on_dask(spec, points, tasks, out, table, order, keep, workers, scheduler, counts, done, total, progress):
    with _quiet_dask(), phase(f"running {len(points)} points of the sweep"):
        _submit_and_collect(spec, points, tasks, out, table, order, keep, workers, scheduler, counts, done, total,
                            progress)


@contextlib.contextmanager
def _quiet_dask():
    """Dask's own INFO chatter (scheduler and nanny start and stop) kept out of the user's log; the
    points' outcomes are logged here instead."""
    dask_log = logging.getLogger("distributed")
    level = dask_log.level
    dask_log.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        dask_log.setLevel(level)


def _submit_and_collect(spec, points, tasks, out, table, order, keep, workers, scheduler, counts, done, total,
                        progress):
    from dask.distributed import as_completed

    with phase(f"starting the sweep's workers ({'scheduler ' + scheduler if scheduler else 'a local Dask cluster'})"):
        client, cluster = _client(workers, scheduler)
    log.info("%s: %d points on %s (dashboard %s)", spec.source, len(points), scheduler or "a local cluster",
             client.dashboard_link)
    by_key = {}
    try:
        futures = []
        for point in points:
            folder = out / "points" / point.id
            key = f"uvms-point-{point.id}-{uuid.uuid4().hex[:8]}"
            fut = client.submit(run_point, tasks[point.id], keep=keep, isolate=spec.isolate, timeout=spec.timeout,
                                run_log=str((folder / "runs.log").resolve()), key=key, pure=False, retries=0)
            by_key[key] = point
            futures.append(fut)
        for fut in as_completed(futures):
            point = by_key[fut.key]
            if fut.status == "finished":
                record = fut.result()
            else:
                exc = _exception(fut)
                if type(exc).__name__ == "KilledWorker":  # it took its workers down: a failure, not luck
                    record = {"status": "failed", "error": f"the point crashed its worker process ({_one_line(exc)})"}
                else:  # cancelled, or the cluster went away: run again on resume
                    record = {"status": "lost", "error": _one_line(exc) if exc else "the cluster went away"}
            _save_files(out / "points" / point.id, record.pop("files", {}))
            table.put(_row(spec, point, record, tasks[point.id]["inputs"]))
            table.write(order)
            counts[record["status"]] += 1
            done += 1
            log.info("point %s: %s%s", point.id, record["status"], f" ({record['error']})" if record.get("error") else "")
            if progress is not None:
                progress(done, total, counts)
    finally:
        with contextlib.suppress(Exception):
            client.cancel(list(futures) if "futures" in locals() else [])
        with contextlib.suppress(Exception):
            client.close()
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close()


def _exception(fut):
    try:
        return fut.exception(timeout=5)
    except Exception as exc:  # the scheduler itself is gone
        return exc


def _client(workers: int | None, scheduler: str | None):
    from dask.distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout="20s"), None
        except (OSError, TimeoutError, ValueError) as exc:
            raise UvmsError(f"--scheduler {scheduler}: cannot connect ({_one_line(exc)})") from None
    if workers is not None and workers < 1:
        raise UvmsError(f"--workers: must be at least 1 (got {workers})")
    cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                           host="127.0.0.1", dashboard_address="127.0.0.1:0", silence_logs=logging.CRITICAL)
    try:
        client = Client(cluster)
        client.register_plugin(_IgnoreInterrupt(), name="uvms-ignore-sigint")
    except BaseException:
        cluster.close()
        raise
    return client, cluster


class _IgnoreInterrupt(WorkerPlugin):
    """Worker plugin of the local cluster: Ctrl-C reaches the whole process group, but only the
    client should act on it (it cancels the points and closes the cluster); a worker interrupted on
    its own would only print tracebacks."""

    def setup(self, worker) -> None:
        import signal
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)


def _save_files(folder: Path, files: dict) -> None:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        for name, data in files.items():
            (folder / name).write_bytes(data)
    except OSError as exc:
        raise SweepError(f"{folder}: cannot be written ({exc.strerror or exc})") from None


def _write_manifest(out: Path, spec: SweepSpec, points: list[Point], tasks: dict) -> None:
    """OUT/sweep.json (the sweep and its points) and, per point to run, its input files, so that any
    point can be run again by hand: ``uvms-cosim run OUT/points/<id>/scenario.toml``."""
    try:
        _write_manifest_files(out, spec, points, tasks)
    except OSError as exc:
        raise SweepError(f"{out}: cannot be written ({exc.strerror or exc})") from None


def _write_manifest_files(out: Path, spec: SweepSpec, points: list[Point], tasks: dict) -> None:
    for pid, task in tasks.items():
        folder = out / "points" / pid
        folder.mkdir(parents=True, exist_ok=True)
        for name, text in task.get("files", {}).items():
            (folder / name).write_text(text)
    manifest = {"format": "uvms-sweep-output", "sweep": spec.name, "source": spec.source,
                "description": spec.description, "method": spec.method, "seed": spec.seed,
                "stop": spec.stop, "algorithm": spec.algorithm,
                "parameters": [{"name": p.name, "target": p.target} for p in spec.parameters],
                "points": [{"id": p.id, **{q.name: p.params[q.target] for q in spec.parameters}} for p in points]}
    (out / "sweep.json").write_text(json.dumps(manifest, indent=1) + "\n")


if __name__ == "__main__":  # an isolated point (``isolate = true``)
    sys.exit(_isolated_main(sys.argv[1]))
