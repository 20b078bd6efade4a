"""A results folder (of ``simulate`` or ``run``) read for drawing: summary, rows, and the vehicle.

The reader takes what is there: a run that failed, was interrupted or crashed leaves summary.json
saying ``"complete": false`` and a results.csv whose last line may be cut short; the rows before it
are read, and the folder says why it is incomplete.
"""

from __future__ import annotations

import csv
import json
import logging
import tempfile
import zipfile
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from uvms.plant import Model, UvmsError, Vehicle, build_model, load_vehicle

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Run:
    folder: Path
    summary: dict
    names: list[str]  # column names, "time" first
    rows: np.ndarray  # rows x columns

    @property
    def complete(self) -> bool:
        return bool(self.summary.get("complete"))

    @property
    def incomplete_note(self) -> str | None:
        """Why the run is incomplete and how far it got, or None for a complete run."""
        if self.complete:
            return None
        reason = self.summary.get("reason", "no summary.json") if self.summary else "no summary.json"
        last = f"t = {self.time[-1]:g} s" if len(self.rows) else "no row"
        return f"incomplete run ({reason}): {len(self.rows)} rows, up to {last}"

    @property
    def time(self) -> np.ndarray:
        return self.rows[:, 0]

    def has(self, name: str) -> bool:
        return name in self._index

    def column(self, name: str) -> np.ndarray:
        return self.rows[:, self._index[name]]

    def block(self, prefix: str) -> np.ndarray:
        """The columns whose names start with ``prefix`` (``plant.theta[``), in file order."""
        cols = [k for k, c in enumerate(self.names) if c.startswith(prefix)]
        return self.rows[:, cols] if cols else np.zeros((len(self.rows), 0))

    @cached_property
    def _index(self) -> dict[str, int]:
        return {c: k for k, c in enumerate(self.names)}

    @property
    def tasks(self) -> list[str]:
        """The controller's task names (columns controller.<task>.error[k]) in order."""
        out = []
        for c in self.names:
            if c.startswith("controller.") and ".error[" in c and c.split(".")[1] not in out:
                out.append(c.split(".")[1])
        return out

    @property
    def is_scenario(self) -> bool:
        """A closed loop of this project's controller (its task columns are there)."""
        return bool(self.tasks)


def read_run(folder: str | Path, min_rows: int = 2) -> Run:
    """Read FOLDER/summary.json (if any) and the complete rows of FOLDER/results.csv."""
    folder = Path(folder)
    path = folder / "results.csv"
    if not path.is_file():
        raise UvmsError(f"{path}: no results file (run `uvms-cosim simulate` or `run` first)")
    summary = {}
    if (folder / "summary.json").is_file():
        try:
            summary = json.loads((folder / "summary.json").read_text())
        except (OSError, ValueError):
            log.warning("%s: unreadable summary.json, taken as an incomplete run", folder)
            summary = {"complete": False, "reason": "unreadable summary.json"}
    names, rows, skipped = _read_rows(path)
    run = Run(folder, summary, names, rows)
    if len(rows) < min_rows:
        why = "" if run.complete else f" (incomplete run: {summary.get('reason', 'no summary.json')})"
        raise UvmsError(f"{path}: {len(rows)} complete row(s){why}: nothing to draw")
    written = summary.get("rows")
    if run.complete and isinstance(written, int) and written != len(rows):  # cut short after the run
        raise UvmsError(f"{path}: {len(rows)} complete row(s), but summary.json says the run wrote {written}: the file "
                        f"was cut short or changed after the run (run it again)")
    if skipped:
        log.warning("%s: %d damaged row(s) at the end skipped", path, skipped)
    return run


class _Bounded:
    """A binary file read from where it is up to ``size`` more bytes (the rows before a damaged end)."""

    def __init__(self, f, size: int):
        self.f, self.left, self.closed = f, size, False

    def read(self, n: int = -1) -> bytes:
        n = self.left if n is None or n < 0 else min(n, self.left)
        data = self.f.read(n)
        self.left -= len(data)
        return data

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return False


CHUNK = 1 << 20  # bytes read at a time from the end of a results file, looking for its last whole row


def _read_rows(path: Path) -> tuple[list[str], np.ndarray, int]:
    """The header and the rows of a results.csv whose last rows may be cut short or damaged (a crash):
    those are skipped (their count returned). Streamed: Arrow's CSV reader parses the file in blocks,
    memory-mapped, into one preallocated array, so a long run takes its rows' size in memory and no
    text copy of the file."""
    import pyarrow as pa
    import pyarrow.csv as pa_csv

    try:
        with open(path, "rb") as f:
            header = f.readline()
            size = f.seek(0, 2)
            if not header:
                raise UvmsError(f"{path}: empty (the run wrote no header)")
            names = next(csv.reader([header.decode("utf-8")]))
            start, end, skipped = len(header), size, 0
            while end > start:  # the last whole row with every column ends the part read
                low = max(start, end - CHUNK)
                f.seek(low)
                tail = f.read(end - low)
                if not tail.endswith(b"\n"):  # the last row cut short (no newline): dropped
                    cut = tail.rfind(b"\n")
                    if cut < 0 and low > start:
                        raise UvmsError(f"{path}: a row longer than {CHUNK} bytes")
                    end, skipped = low + cut + 1, skipped + 1
                    continue
                before = tail.rfind(b"\n", 0, len(tail) - 1)
                if before < 0 and low > start:
                    raise UvmsError(f"{path}: a row longer than {CHUNK} bytes")
                if tail[before + 1:-1].count(b",") == len(names) - 1:
                    break
                end, skipped = low + before + 1, skipped + 1  # a damaged row: dropped
            rows_count = 0
            f.seek(start)
            while f.tell() < end:
                rows_count += f.read(min(CHUNK, end - f.tell())).count(b"\n")
    except (OSError, UnicodeDecodeError) as exc:
        raise UvmsError(f"{path}: cannot be read ({exc})") from None
    rows = np.zeros((rows_count, len(names)))
    if rows_count:
        try:
            with open(path, "rb") as f:
                f.seek(start)
                reader = pa_csv.open_csv(_Bounded(f, end - start), read_options=pa_csv.ReadOptions(
                    column_names=[f"c{j}" for j in range(len(names))], block_size=4 << 20),
                    convert_options=pa_csv.ConvertOptions(column_types={f"c{j}": pa.float64()
                                                                        for j in range(len(names))}),
                    memory_pool=pa.system_memory_pool())  # given back to the system as it goes
                done = 0
                for batch in reader:
                    for j, column in enumerate(batch.columns):
                        rows[done:done + batch.num_rows, j] = column.to_numpy(zero_copy_only=False)
                    done += batch.num_rows
        except (pa.ArrowInvalid, ValueError) as exc:
            raise UvmsError(f"{path}: unreadable rows ({' '.join(str(exc).split())[:200]})") from None
        except OSError as exc:
            raise UvmsError(f"{path}: cannot be read ({exc})") from None
    return names, rows, skipped


def run_vehicle(run: Run, vehicle: str | None = None) -> Model:
    """The plant's vehicle model of a run: ``vehicle`` if given, else the summary's plant name, else
    the vehicle packed in the run's plant FMU (OUT/fmus), else the scenario's plant vehicle."""
    candidates: list[tuple[str, object]] = []
    if vehicle is not None:
        return _checked(run, load_vehicle(vehicle), f"--vehicle {vehicle}")
    if run.summary.get("plant"):
        candidates.append((f"summary plant {run.summary['plant']!r}", lambda: load_vehicle(run.summary["plant"])))
    for fmu in sorted((run.folder / "fmus").glob("UVMSPlant*.fmu")):
        candidates.append((f"{fmu.name}", lambda fmu=fmu: _vehicle_in_fmu(fmu)))
    if run.summary.get("scenario"):
        def from_scenario():
            from uvms.controller.scenario import load_scenario
            return load_scenario(run.summary["scenario"]).plant_vehicle
        candidates.append((f"scenario {run.summary['scenario']!r}", from_scenario))
    tried = []
    for what, load in candidates:
        try:
            v = load()
        except (UvmsError, OSError, KeyError, zipfile.BadZipFile) as exc:
            tried.append(f"{what}: {exc}")
            continue
        try:
            return _checked(run, v, what)
        except UvmsError as exc:
            tried.append(str(exc))
    raise UvmsError(f"{run.folder}: which vehicle is this run's plant? give --vehicle NAME|FILE"
                    + (f" ({'; '.join(tried)})" if tried else " (the summary names none)"))


def _checked(run: Run, v: Vehicle, what: str) -> Model:
    n = run.block("plant.theta[").shape[1]
    if not run.has("plant.p[1]") or not run.has("plant.q[1]"):
        raise UvmsError(f"{run.folder}/results.csv: no plant.p and plant.q columns (the plant's pose): nothing to draw")
    if n != v.n:
        raise UvmsError(f"{what}: vehicle {v.name} has {v.n} joints, the results {n}")
    return build_model(v)


def _vehicle_in_fmu(fmu: Path) -> Vehicle:
    with zipfile.ZipFile(fmu) as z:
        text = z.read("resources/plant.toml")
    with tempfile.TemporaryDirectory(prefix="uvms-vehicle-") as tmp:
        path = Path(tmp) / "plant.toml"
        path.write_bytes(text)
        return load_vehicle(path)


def run_scenario(run: Run):
    """The scenario the summary names (its task kinds, actuator limits, clip), or None if it cannot be loaded."""
    name = run.summary.get("scenario")
    if not name:
        return None
    try:
        from uvms.controller.scenario import load_scenario
        return load_scenario(name)
    except (UvmsError, OSError) as exc:
        log.warning("%s: scenario %r not loaded (%s): task kinds from the column sizes, no actuator limits",
                    run.folder, name, exc)
        return None


def configurations(run: Run) -> np.ndarray:
    """xi = [p; q; theta] at every row."""
    return np.hstack([run.block("plant.p["), run.block("plant.q["), run.block("plant.theta[")])
