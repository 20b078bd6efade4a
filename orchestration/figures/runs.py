"""A results folder (of ``simulate`` or ``run``) read for drawing: summary, rows, and the vehicle.

The reader takes what is there: a run that failed, was interrupted or crashed leaves summary.json
saying ``"complete": false`` and a results.csv whose last line may be cut short; the rows before it
are read, and the folder says why it is incomplete.
"""

from __future__ import annotations

import json
import logging
import tempfile
import zipfile
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from uvms.orchestration.run.columns import Columns, read_csv_rows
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
        return self.columns.has(name)

    def column(self, name: str) -> np.ndarray:
        return self.columns.column(name)

    def block(self, prefix: str) -> np.ndarray:
        """The columns of the block ``prefix`` (``plant.theta[``), in file order."""
        return self.columns.block(prefix)

    @cached_property
    def columns(self) -> Columns:
        return Columns(self.names, self.rows)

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
    names, rows, skipped = read_csv_rows(path)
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
