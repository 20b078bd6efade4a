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
from .results import ResultsWriter, metrics_from_results


def cosimulate(scenario: str | Path, out_dir: Path, algorithm: str = "jacobi", step: float | None = None,
               stop: float | None = None) -> dict:
    scen = load_scenario(scenario)
    h = scen.step if step is None else float(step)
    t_end = scen.duration if stop is None else float(stop)
    if not (h > 0 and t_end >= h and abs(round(t_end / h) * h - t_end) <= 1e-9 * max(1.0, t_end)):
        raise UvmsError(f"--step/--stop: need 0 < step <= stop and a whole number of steps (got {h:g}, {t_end:g})")
    fmus = build_fmus(scenario, out_dir=out_dir / "fmus")
    mds = {k: read_model_description(str(p)) for k, p in fmus.items()}
    links = interface_connections(mds["plant"], mds["controller"], mds["reference"])
    record = []
    for comp in ("plant", "reference", "controller"):
        for v in mds[comp].modelVariables:
            if v.causality == "output" and not v.name.startswith("h["):
                record.append((comp, v.name))
    start = {"plant": {**{f"p_start[{k + 1}]": float(x) for k, x in enumerate(scen.p0)},
                       **{f"q_start[{k + 1}]": float(x) for k, x in enumerate(scen.q0)},
                       **{f"theta_start[{k + 1}]": float(x) for k, x in enumerate(scen.theta0)},
                       **{f"current[{k + 1}]": float(x) for k, x in enumerate(scen.current)}}}
    writer = ResultsWriter(out_dir, [f"{c}.{v}" for c, v in record])
    wall0 = time.perf_counter()
    try:
        run(fmus, links, Settings(h, t_end, algorithm), record, start, on_row=writer.write)
    except (UvmsError, KeyboardInterrupt) as exc:
        reason = "interrupted" if isinstance(exc, KeyboardInterrupt) else str(exc)
        writer.finish({"complete": False, "reason": reason, "scenario": scen.name})
        raise
    wall = time.perf_counter() - wall0
    writer.finish({"complete": False, "reason": "summarising", "scenario": scen.name})  # rows flushed
    names = [spec["name"] for spec in scen.tasks]
    metrics = metrics_from_results(out_dir / "results.csv", names, scen.tasks[0]["type"] == "cg-momentum",
                                   scen.convergence_time, h)
    summary = {"complete": True, "scenario": scen.name, "plant": scen.plant_vehicle.name,
               "controller_model": scen.controller_vehicle.name, "algorithm": algorithm, "step_s": h,
               "stop_s": t_end, "convergence_time_s": scen.convergence_time, **metrics,
               "wall_time_s": wall, "real_time_factor": t_end / wall}
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary
