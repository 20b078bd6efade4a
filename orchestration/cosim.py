"""``uvms-cosim run``: the scenario's three FMUs co-simulated by the fmpy master (orchestration.master).

The FMUs are built for the scenario into ``OUT/fmus``, wired by name (docs/interface.md), started
from the scenario's initial state, and every plant, reference and controller signal that
``simulate`` writes is recorded at every communication point into ``OUT/results.csv``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from fmpy import read_model_description

from uvms.controller.scenario import load_scenario
from uvms.fmus.build import build_fmus
from uvms.fmus.connections import interface_connections
from uvms.plant.errors import UvmsError

from .master import Settings, run
from .ssp import SystemDescription, read_ssd
from .results import ResultsWriter, metrics_from_results


def default_system(scen, fmus: dict[str, Path]) -> tuple[SystemDescription, dict]:
    """The scenario's system: the three FMUs wired by name, the plant started at the scenario's state."""
    mds = {k: read_model_description(str(p)) for k, p in fmus.items()}
    links = interface_connections(mds["plant"], mds["controller"], mds["reference"])
    start = {"plant": {**{f"p_start[{k + 1}]": float(x) for k, x in enumerate(scen.p0)},
                       **{f"q_start[{k + 1}]": float(x) for k, x in enumerate(scen.q0)},
                       **{f"theta_start[{k + 1}]": float(x) for k, x in enumerate(scen.theta0)},
                       **{f"current[{k + 1}]": float(x) for k, x in enumerate(scen.current)}}}
    connectors = {k: [(v.name, v.causality) for v in md.modelVariables if v.causality in ("input", "output")]
                  for k, md in mds.items()}
    name = f"{scen.name}-{scen.plant_vehicle.name}"
    return SystemDescription(name, dict(fmus), links, start, scen.step, scen.duration), connectors


def run_system(ssd: Path, out_dir: Path, algorithm: str = "jacobi", step: float | None = None,
               stop: float | None = None, progress=None) -> dict:
    """Co-simulate the components of a SystemStructure.ssd, recording every output."""
    system = read_ssd(ssd)
    mds = {k: read_model_description(str(p)) for k, p in system.components.items()}
    if step is None:  # the smallest default step of the components
        steps = [float(md.defaultExperiment.stepSize) for md in mds.values()
                 if md.defaultExperiment is not None and md.defaultExperiment.stepSize]
        step = min(steps) if steps else None
    stop = stop if stop is not None else system.stop
    if step is None or stop is None:
        raise UvmsError(f"{ssd}: give --step and --stop (no default experiment says them)")
    record = [(k, v.name) for k, md in mds.items() for v in md.modelVariables if v.causality == "output"]
    return _run(system, record, out_dir, algorithm, float(step), float(stop), {"system": system.name}, progress)


def _run(system: SystemDescription, record, out_dir: Path, algorithm: str, h: float, t_end: float,
         info: dict, progress=None) -> dict:
    if not (h > 0 and t_end >= h and abs(round(t_end / h) * h - t_end) <= 1e-9 * max(1.0, t_end)):
        raise UvmsError(f"--step/--stop: need 0 < step <= stop and a whole number of steps (got {h:g}, {t_end:g})")
    writer = ResultsWriter(out_dir, [f"{c}.{v}" for c, v in record])

    def on_row(t, row):
        writer.write(t, row)
        if progress is not None:
            progress(t, t_end)

    wall0 = time.perf_counter()
    try:
        run(system.components, system.connections, Settings(h, t_end, algorithm), record, system.start_values,
            on_row=on_row)
    except (UvmsError, KeyboardInterrupt) as exc:
        reason = "interrupted" if isinstance(exc, KeyboardInterrupt) else str(exc)
        writer.finish({"complete": False, "reason": reason, **info})
        raise
    wall = time.perf_counter() - wall0
    summary = {"complete": True, **info, "algorithm": algorithm, "step_s": h, "stop_s": t_end,
               "wall_time_s": wall, "real_time_factor": t_end / wall}
    writer.finish(summary)
    return summary


def cosimulate(scenario: str | Path, out_dir: Path, algorithm: str = "jacobi", step: float | None = None,
               stop: float | None = None, progress=None, plant: str | None = None) -> dict:
    """Build the scenario's FMUs (``plant``: another plant vehicle, as --plant) and co-simulate them."""
    scen = load_scenario(scenario, plant=plant)
    h = scen.step if step is None else float(step)
    t_end = scen.duration if stop is None else float(stop)
    if not (h > 0 and t_end >= h and abs(round(t_end / h) * h - t_end) <= 1e-9 * max(1.0, t_end)):
        raise UvmsError(f"--step/--stop: need 0 < step <= stop and a whole number of steps (got {h:g}, {t_end:g})")
    fmus = build_fmus(scenario, vehicle=plant, out_dir=out_dir / "fmus")
    system, _ = default_system(scen, fmus)
    mds = {k: read_model_description(str(p)) for k, p in fmus.items()}
    record = [(comp, v.name) for comp in ("plant", "reference", "controller") for v in mds[comp].modelVariables
              if v.causality == "output" and not v.name.startswith("h[")]
    _run(system, record, out_dir, algorithm, h, t_end, {"scenario": scen.name}, progress)
    summary = json.loads((out_dir / "summary.json").read_text())
    names = [spec["name"] for spec in scen.tasks]
    metrics = metrics_from_results(out_dir / "results.csv", names, scen.tasks[0]["type"] == "cg-momentum",
                                   scen.convergence_time, h)
    summary.update({"plant": scen.plant_vehicle.name, "controller_model": scen.controller_vehicle.name,
                    "convergence_time_s": scen.convergence_time, **metrics})
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary
