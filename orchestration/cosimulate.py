"""``uvms-cosim run``: a system co-simulated by the fmpy master (orchestration.cosim.master), its results
streamed to ``OUT/results.csv`` and ``OUT/results.parquet``, and ``OUT/summary.json`` written last.

Two ways in: a scenario, whose three FMUs are built into ``OUT/fmus``, wired by name
(docs/interface.md) and started from the scenario's initial state; or a system file (SSP .ssd or
.ssp, OSP OspSystemStructure.xml) naming any FMUs. In both, ``plant_fmu`` / ``controller_fmu``
replace the component named ``plant`` / ``controller`` by another FMU.
"""

from __future__ import annotations

import fnmatch
import logging
import math
import time
from dataclasses import replace
from pathlib import Path

from uvms.controller.feasibility import check_feasibility
from uvms.controller.scenario import build_controller, load_scenario
from uvms.fmus.build import build_fmus
from uvms.fmus.connections import interface_connections
from uvms.plant.compiled import compile_seconds
from uvms.plant.errors import UvmsError

from .cosim.archives import read_model_description
from .contract import check_fmu
from .cosim.fmi import REAL_TYPES, variables
from .cosim.master import Settings, run
from .cosim.osp import read_osp
from .cosim.results import ResultsWriter, metrics_from_results
from .simulate import MAX_STEPS
from .cosim.ssp import read_ssd, read_ssp
from .cosim.system import SystemDescription

log = logging.getLogger(__name__)


def read_system(path: Path, out_dir: Path) -> SystemDescription:
    """A system file by its kind: .ssd, .ssp (extracted into OUT/system) or OSP .xml."""
    path = Path(path)
    if path.suffix == ".ssd":
        return read_ssd(path)
    if path.suffix == ".ssp":
        return read_ssp(path, into=out_dir / "system")
    if path.suffix == ".xml":
        return read_osp(path)
    raise UvmsError(f"{path}: not a system file (.ssd, .ssp or OspSystemStructure.xml) nor a scenario")


def is_system_file(name: str) -> bool:
    return Path(name).suffix in (".ssd", ".ssp", ".xml")


def swap_components(system: SystemDescription, plant_fmu: Path | None, controller_fmu: Path | None) -> SystemDescription:
    """The system with its ``plant`` / ``controller`` component replaced (the plant must meet the
    interface contract of docs/interface.md); start values the new FMU lacks are dropped."""
    components, starts = dict(system.components), {k: dict(v) for k, v in system.start_values.items()}
    for role, fmu in (("plant", plant_fmu), ("controller", controller_fmu)):
        if fmu is None:
            continue
        fmu = Path(fmu)
        if role not in components:
            raise UvmsError(f"--{role}: the system has no component named {role!r} "
                            f"(components: {', '.join(components)})")
        if not fmu.is_file():
            raise UvmsError(f"--{role} {fmu}: no such FMU")
        if role == "plant":
            problems = [p for p in check_fmu(fmu, as_plant=True) if ":" in p and p.split(":")[0].split("[")[0] in
                        ("tau_thr", "tau_joint", "p", "q", "theta", "nu", "theta_dot")]
            if problems:
                raise UvmsError(f"--plant {fmu}: does not meet the plant interface (docs/interface.md): {problems[0]}")
        names = set(variables(read_model_description(fmu)))
        dropped = [n for n in starts.get(role, {}) if n not in names]
        if dropped:
            log.warning("--%s %s: no start value for %d variable(s) it lacks (%s, ...)", role, fmu, len(dropped),
                        dropped[0])
        starts[role] = {n: v for n, v in starts.get(role, {}).items() if n in names}
        components[role] = fmu.resolve()
    return replace(system, components=components, start_values=starts)


def selected(record: list[tuple[str, str]], patterns: list[str] | None) -> list[tuple[str, str]]:
    """The recorded signals matching any of the glob ``patterns`` on ``component.variable``
    (``plant.*``, ``*.tau_thr*``, ``plant.theta[2]``: only ``*`` and ``?`` are wildcards, brackets
    are literal); all of them when no pattern is given."""
    if not patterns:
        return record
    literal = [p.replace("[", "[[]") for p in patterns]
    chosen = [(c, v) for c, v in record if any(fnmatch.fnmatchcase(f"{c}.{v}", p) for p in literal)]
    if not chosen:
        raise UvmsError(f"--record {' '.join(patterns)}: matches no output")
    return chosen


def run_system(path: Path, out_dir: Path, algorithm: str = "jacobi", step: float | None = None,
               stop: float | None = None, progress=None, plant_fmu: Path | None = None,
               controller_fmu: Path | None = None, real_time: bool = False,
               record_patterns: list[str] | None = None) -> dict:
    """Co-simulate the components of a system file, recording every output."""
    system = swap_components(read_system(path, out_dir), plant_fmu, controller_fmu)
    mds = {k: read_model_description(p) for k, p in system.components.items()}
    experiments = [md.defaultExperiment for md in mds.values() if md.defaultExperiment is not None]
    if step is None:
        steps = [float(e.stepSize) for e in experiments if e.stepSize]
        step = system.step if system.step is not None else (min(steps) if steps else None)
    if stop is None:
        stops = [float(e.stopTime) for e in experiments if e.stopTime]
        stop = system.stop if system.stop is not None else (min(stops) if stops else None)
    if step is None or stop is None:
        raise UvmsError(f"{path}: give --step and --stop (neither the system nor its FMUs say them)")
    record = [(k, name) for k, md in mds.items() for name, v in variables(md).items()
              if v.causality == "output" and v.type in REAL_TYPES]  # every real output (the results are reals)
    record = selected(record, record_patterns)
    return _run(system, record, out_dir, Settings(float(step), float(stop), algorithm, real_time=real_time),
                {"system": system.name, "system_file": str(path)}, progress)


def _check_times(h: float, t_end: float) -> None:
    if not (math.isfinite(h) and math.isfinite(t_end)) or not (h > 0 and t_end / h <= MAX_STEPS):
        raise UvmsError(f"--step/--stop: need a finite step > 0 and a finite stop time, at most {MAX_STEPS:.0e} "
                        f"steps (got {h:g}, {t_end:g})")
    if not (t_end >= h and abs(round(t_end / h) * h - t_end) <= 1e-9 * max(1.0, t_end)):
        raise UvmsError(f"--step/--stop: need 0 < step <= stop and a whole number of steps (got {h:g}, {t_end:g})")


def _run(system: SystemDescription, record, out_dir: Path, settings: Settings, info: dict, progress=None,
         metrics=None) -> dict:
    """Co-simulate into ``out_dir``; ``metrics(csv_path)``: more summary keys, computed from the closed
    results before summary.json is written (once, last)."""
    _check_times(settings.step, settings.stop)
    writer = ResultsWriter(out_dir, [f"{c}.{v}" for c, v in record])

    def on_row(t, row):
        writer.write(t, row)
        if progress is not None:
            progress(t, settings.stop)

    wall0, compiled0 = time.perf_counter(), compile_seconds()
    try:
        outcome = run(system, settings, record, on_row=on_row)
    except BaseException as exc:  # a failure, Ctrl-C or SIGTERM: the rows so far stay, marked incomplete
        reason = str(exc) if isinstance(exc, UvmsError) else \
            "interrupted" if isinstance(exc, KeyboardInterrupt) else f"{type(exc).__name__}: {exc}"
        try:
            writer.finish({"complete": False, "reason": reason, **info, "rows": writer.rows,
                           "last_time_s": writer.last_time})
        except UvmsError:  # the disk is what failed: summary.json still says "running" (incomplete)
            log.info("the incomplete run's summary could not be written (it still says running)")
        raise
    wall = time.perf_counter() - wall0
    summary = {"complete": True, **info, "algorithm": settings.algorithm, "step_s": settings.step,
               "stop_s": outcome.end_time, "rows": outcome.rows, "wall_time_s": wall,
               "real_time_factor": outcome.end_time / outcome.loop_s if outcome.loop_s > 0 else None,  # the loop
               "setup_time_s": outcome.setup_s, "loop_time_s": outcome.loop_s,
               "compile_time_s": compile_seconds() - compiled0}
    if system.step_sizes:
        summary["step_multiples"] = outcome.rates
    if outcome.terminated_by is not None:
        summary["terminated_by"] = outcome.terminated_by
    if metrics is not None:
        writer.close()
        summary.update(metrics(out_dir / "results.csv"))
    writer.finish(summary)
    return summary


def cosimulate(scenario: str | Path, out_dir: Path, algorithm: str = "jacobi", step: float | None = None,
               stop: float | None = None, progress=None, plant: str | None = None,
               controller_fmu: Path | None = None, real_time: bool = False, feasibility: bool = True,
               record_patterns: list[str] | None = None) -> dict:
    """Build the scenario's FMUs and co-simulate them. ``plant``: another plant vehicle (shipped
    name or .toml, built for the scenario) or a plant FMU (.fmu) that meets docs/interface.md."""
    plant_fmu = Path(plant) if plant is not None and str(plant).endswith(".fmu") else None
    vehicle = None if plant_fmu is not None else plant
    scen = load_scenario(scenario, plant=vehicle)
    h = scen.step if step is None else float(step)
    t_end = scen.duration if stop is None else float(stop)
    _check_times(h, t_end)
    if feasibility:  # Assumption 3 checked before anything is built, as simulate does
        controller, trajectories = build_controller(scen)
        check_feasibility(controller.model, controller.tasks, trajectories, scen.xi0, t_end, max(h, 0.02),
                          scen.min_singular_value, scen.source, scen.check_joint_limits)
    fmus = build_fmus(scenario, vehicle=vehicle, out_dir=out_dir / "fmus")
    system, _ = default_system(scen, fmus)
    system = swap_components(system, plant_fmu, controller_fmu)
    mds = {k: read_model_description(p) for k, p in system.components.items()}
    record = [(comp, name) for comp in ("plant", "reference", "controller") for name, v in variables(mds[comp]).items()
              if v.causality == "output" and v.type in REAL_TYPES]
    info = {"scenario": scen.name, **({"plant_fmu": str(plant_fmu)} if plant_fmu else {}),
            **({"controller_fmu": str(controller_fmu)} if controller_fmu else {})}
    needed = ("controller.tau_", "controller.sat_", "plant.p_cg[", f"reference.{scen.tasks[0]['name']}.x_d[",
              *(f"controller.{t['name']}.error[" for t in scen.tasks))
    essential = [(c, v) for c, v in record if f"{c}.{v}".startswith(needed)]
    record = list(dict.fromkeys(selected(record, record_patterns) + essential))  # the metrics need these
    v = scen.controller_vehicle

    def metrics(csv: Path) -> dict:
        return {"plant": scen.plant_vehicle.name if plant_fmu is None else Path(plant_fmu).stem,
                "controller_model": v.name, "convergence_time_s": scen.convergence_time,
                **metrics_from_results(csv, [spec["name"] for spec in scen.tasks],
                                       scen.tasks[0]["type"] == "cg-momentum", scen.convergence_time, h,
                                       tuple(s["name"] for s in scen.tasks if s["type"] in ("frame-pose", "base-pose")),
                                       [a.name for a in v.thrusters] + [j.name for j in v.joints])}
    return _run(system, record, out_dir, Settings(h, t_end, algorithm, real_time=real_time), info, progress, metrics)


def default_system(scen, fmus: dict[str, Path]) -> tuple[SystemDescription, dict]:
    """The scenario's system: the three FMUs wired by name, the plant started at the scenario's state."""
    mds = {k: read_model_description(p) for k, p in fmus.items()}
    links = interface_connections(mds["plant"], mds["controller"], mds["reference"])
    start = {"plant": {**{f"p_start[{k + 1}]": float(x) for k, x in enumerate(scen.p0)},
                       **{f"q_start[{k + 1}]": float(x) for k, x in enumerate(scen.q0)},
                       **{f"theta_start[{k + 1}]": float(x) for k, x in enumerate(scen.theta0)},
                       **{f"current[{k + 1}]": float(x) for k, x in enumerate(scen.current)}}}
    connectors = {k: [(v.name, v.causality) for v in md.modelVariables if v.causality in ("input", "output")]
                  for k, md in mds.items()}
    name = f"{scen.name}-{scen.plant_vehicle.name}"
    return SystemDescription(name, dict(fmus), links, start, scen.step, scen.duration), connectors
