"""``uvms-cosim compare``: the comparison the paper's conclusions call for (Sections 5-6).

The proposed hierarchy (CG position and rotational momentum first) against the usual choice of the
vehicle base's pose first, with the same end-effector task, the same references and the same
plant (aiauv, with added mass the controller's model lacks), over a small sweep of the added-mass
model error. Both stacks run as one sweep (orchestration.studies.sweep) with every time series kept; the
report compares thruster effort, joint effort, end-effector tracking error and CG drift, and their
spread over the added-mass scales, in OUT/report.md with its plots.

The base-first stack is derived from the scenario: its first task, ``base-pose``, follows the CG
task's reference (the same transfer, applied to the base position; the base orientation held) with
the CG task's closed-loop poles: Lambda as the CG task's, K = (K_cg / m_tot) M_bar_b and
D = (D_cg / m_tot) M_bar_b, M_bar_b the base task's inertia (eq. 13) on the controller's model at the
initial state (the CG task's inertia is m_tot I_3). Scalar gains would not do: M_bar_b ranges from
about 2 (roll) to 110 (surge), and the CG task's D = 300 on a 2 kg.m^2 roll gives a pole at 160 /s, unstable with
the sampled loop's one step of delay. Tasks on the base link are dropped, being part of the base
pose, and the freed dimensions go to a ``joint-angles`` hold on the joints whose references stay
farthest from a singularity (Assumption 3), unless ``hold_joints`` names them.
"""

from __future__ import annotations

import itertools
import logging
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tomli_w

from uvms.common.errors import UvmsError
from uvms.common.phases import phase
from uvms.orchestration.run.columns import read_parquet

from .sweep import run_sweep, sweep_from_dict

log = logging.getLogger(__name__)

LABELS = {"cg-first": "CG and momentum first (proposed)", "base-first": "base pose first"}
POSE_TYPES = ("frame-pose", "frame-position", "link-pointing")
SCAN_STEP = 0.1  # s, the coarse pre-simulation that ranks the joints to hold
MAX_CANDIDATES = 64


@dataclass(frozen=True)
class Comparison:
    report: Path
    lines: list[str]  # the headline figures, for the command line


def _stacks(scenario: str | Path, folder: Path, hold_joints: tuple[str, ...] | None) -> dict[str, Path]:
    """Write the two scenarios (cg-first, base-first) into ``folder``; returns their paths."""
    from uvms.controller.scenario import build_controller, load_scenario

    scen = load_scenario(scenario)
    src = scen.source
    kinds = [t["type"] for t in scen.tasks]
    if kinds[0] != "cg-momentum" or "frame-pose" not in kinds:
        raise UvmsError(f"{src}: tasks: compare needs the proposed stack: a cg-momentum first task and an "
                        f"end-effector frame-pose task (got {', '.join(kinds)})")
    doc = tomllib.loads(scen.path.read_text())
    doc["vehicle"], doc["controller_model"] = str(scen.plant_path.resolve()), str(scen.controller_path.resolve())
    folder.mkdir(parents=True, exist_ok=True)
    proposed = folder / "cg-first.toml"
    proposed.write_text(tomli_w.dumps({**doc, "name": "cg-first"}))

    controller, _ = build_controller(scen)
    base_link = scen.controller_vehicle.links[0].name
    cg, rest = doc["tasks"][0], doc["tasks"][1:]
    on_base = [t["type"] in POSE_TYPES and t.get("frame") == base_link for t in rest]
    kept = [(t, task) for t, task, drop in zip(rest, controller.tasks[1:], on_base) if not drop]
    hold_gains = next((t["gains"] for t, drop in zip(rest, on_base) if drop), {"Lambda": 1.0, "K": 10.0, "D": 10.0})
    free = 6 + scen.controller_vehicle.n - 6 - sum(task.dim for _, task in kept)
    if free < 0:
        raise UvmsError(f"{src}: tasks: the stack without its first task has {-free} dimension(s) too many for "
                        "a base pose first")
    base = {"name": "base", "type": "base-pose", "gains": _base_gains(scen, cg["gains"]),
            "reference": cg["reference"], "orientation": {"type": "hold"}}
    tasks = [base] + [t for t, _ in kept]
    names = [j.name for j in scen.controller_vehicle.joints]
    if hold_joints is not None:
        unknown = [j for j in hold_joints if j not in names]
        if unknown or len(hold_joints) != free:
            raise UvmsError(f"--hold-joints: {len(hold_joints)} joint(s) given, the base-first stack needs {free} "
                            f"of {', '.join(names)}" + (f" (unknown: {', '.join(unknown)})" if unknown else ""))
    base_first = folder / "base-first.toml"
    candidates = [hold_joints] if hold_joints is not None else list(itertools.combinations(names, free))
    if len(candidates) > MAX_CANDIDATES:  # an even subset, so that the scan stays a few seconds long
        candidates = [candidates[k] for k in np.linspace(0, len(candidates) - 1, MAX_CANDIDATES).astype(int)]
    best, best_sigma, last = None, -1.0, None
    for joints in candidates:
        extra = [{"name": "joints", "type": "joint-angles", "joints": list(joints),
                  "gains": hold_gains, "reference": {"type": "hold"}}] if joints else []
        base_first.write_text(tomli_w.dumps({**doc, "name": "base-first", "tasks": tasks + extra}))
        try:
            sigma = _feasibility(base_first, SCAN_STEP if len(candidates) > 1 else None)
        except UvmsError as exc:
            last = exc
            continue
        if sigma > best_sigma:
            best, best_sigma = extra, sigma
    if best is None:
        raise UvmsError(f"base-first stack: no choice of {free} joint(s) to hold gives feasible references "
                        f"({last}); name them with --hold-joints")
    base_first.write_text(tomli_w.dumps({**doc, "name": "base-first", "tasks": tasks + best}))
    _feasibility(proposed)
    _feasibility(base_first)
    log.info("base-first stack: joints held %s (min sigma %.3g)", best[0]["joints"] if best else "none", best_sigma)
    return {"cg-first": proposed, "base-first": base_first}


def _base_gains(scen, cg_gains: dict) -> dict:
    """Gains of the base-pose task with the closed-loop poles of the CG task (see the module's text)."""
    from uvms.controller.tasks import FramePoseTask
    from uvms.controller.terms import configuration_terms
    from uvms.plant import build_model

    model = build_model(scen.controller_vehicle)
    s = configuration_terms(model, scen.xi0)
    J = FramePoseTask("base", frame=model.vehicle.links[0].name, model=model).jacobian(s)
    M_bar = np.linalg.inv(J @ np.linalg.solve(s.M, J.T))
    M_bar = 0.5 * (M_bar + M_bar.T)
    gains = {"Lambda": cg_gains["Lambda"]}
    for key in ("K", "D"):
        g = np.asarray(cg_gains[key], float)
        if g.ndim != 0 and not np.allclose(g, g.flat[0] * (np.eye(3) if g.ndim == 2 else 1.0)):
            raise UvmsError(f"{scen.source}: tasks[{scen.tasks[0]['name']}].gains.{key}: compare needs a scalar "
                            f"(isotropic) CG gain to carry over to the base (got {g.tolist()})")
        gains[key] = (float(g.flat[0]) / model.total_mass * M_bar).tolist()
    if np.ndim(gains["Lambda"]) != 0:
        gains["Lambda"] = float(np.asarray(gains["Lambda"]).flat[0])
    return gains


def _feasibility(path: Path, step: float | None = None) -> float:
    """The smallest row-normalised sigma_min along the references (Assumption 3); UvmsError if infeasible."""
    from uvms.controller.scenario import load_scenario
    from uvms.orchestration.run.options import check_assumption_3

    scen = load_scenario(path)
    return check_assumption_3(scen, scen.duration, step or max(scen.step, 0.02)).min_singular_value


def compare(scenario: str | Path = "paper", out_dir: str | Path = "results/compare",
            added_mass_scales: tuple[float, ...] = (0.0, 0.5, 1.0, 1.5), stop: float | None = None,
            workers: int | None = None, scheduler: str | None = None, hold_joints: tuple[str, ...] | None = None,
            progress=None) -> Comparison:
    """Run both stacks over the added-mass scales and write OUT/report.md with its plots."""
    out = Path(out_dir)
    if not added_mass_scales or min(added_mass_scales) < 0:
        raise UvmsError(f"--added-mass: needs non-negative scales (got {list(added_mass_scales)})")
    with phase("writing the two stacks' scenarios and checking their feasibility (Assumption 3)"):
        stacks = _stacks(scenario, out / "scenarios", hold_joints)
    doc = {"format": "uvms-sweep", "version": 1, "name": "compare", "keep_timeseries": True,
           "description": "proposed hierarchy against base pose first, over the plant's added-mass scale",
           "parameters": [{"name": "stack", "target": "scenario", "values": [str(p.resolve()) for p in stacks.values()]},
                          {"name": "added_mass_scale", "target": "plant.added_mass_scale",
                           "values": [float(s) for s in added_mass_scales]}]}
    if stop is not None:
        doc["stop"] = float(stop)
        from uvms.controller.scenario import load_scenario
        conv = load_scenario(scenario).convergence_time
        if conv >= stop:  # a short study: its metrics are taken over its second half
            doc["convergence_time"] = float(stop) / 2
            log.warning("compare: --stop %g s ends before the scenario's convergence time %g s: the metrics are "
                        "taken after %g s", stop, conv, stop / 2)
    outcome = run_sweep(sweep_from_dict(doc, "compare", out), out / "sweep", workers=workers, scheduler=scheduler,
                        progress=progress)
    runs = _metrics(out / "sweep", stacks, set(outcome.ids))
    if not runs:
        first = outcome.failed[0][2] if outcome.failed else "no point finished"
        raise UvmsError(f"compare: no point ran to the end ({len(outcome.failed)} failed; the first: {first})")
    return _report(out, scenario, stacks, runs, outcome, added_mass_scales)


@dataclass
class _Run:
    stack: str
    scale: float
    summary: dict
    t: np.ndarray
    ee_err: np.ndarray  # |translation error| (m)
    ee_rot: np.ndarray  # |rotation error| (rad)
    cg_drift: np.ndarray  # |p_cg - p_cg(0) - transfer| (m)
    base_drift: np.ndarray  # |p - p(0) - transfer| (m)
    thrust: np.ndarray  # |tau_thr| (N)

    def after(self, x: np.ndarray) -> float | None:
        conv = self.summary.get("convergence_time_s", 0.0)
        sel = self.t >= conv
        return float(x[sel].max()) if sel.any() else None


def _metrics(sweep_dir: Path, stacks: dict[str, Path], ids: set[str]) -> list[_Run]:
    """The runs of this comparison's points (the sweep folder may hold others from earlier runs)."""
    import pyarrow.parquet as pq

    by_path = {str(p.resolve()): k for k, p in stacks.items()}
    roles = {k: _roles(p) for k, p in stacks.items()}
    runs = []
    for row in pq.read_table(sweep_dir / "points.parquet").to_pylist():
        folder = sweep_dir / "points" / row["id"]
        if row["id"] not in ids or row["status"] != "ok" or not (folder / "results.parquet").exists():
            continue
        data = read_parquet(folder / "results.parquet")
        block = data.block
        stack = by_path[row["stack"]]
        first, ee_name = roles[stack]
        transfer = block(f"reference.{first}.x_d")[:, :3]
        transfer = transfer - transfer[0]
        p, p_cg, ee = block("plant.p"), block("plant.p_cg"), block(f"controller.{ee_name}.error")
        runs.append(_Run(stack, row["added_mass_scale"], row, data.time,
                         np.linalg.norm(ee[:, :3], axis=1), np.linalg.norm(ee[:, 3:], axis=1),
                         np.linalg.norm(p_cg - p_cg[0] - transfer, axis=1),
                         np.linalg.norm(p - p[0] - transfer, axis=1),
                         np.linalg.norm(block("controller.tau_thr"), axis=1)))
    return sorted(runs, key=lambda r: (r.stack != "cg-first", r.scale))


def _roles(path: Path) -> tuple[str, str]:
    """Names of a stack's first task and of its end-effector (first frame-pose) task."""
    tasks = tomllib.loads(path.read_text())["tasks"]
    return tasks[0]["name"], next(t["name"] for t in tasks if t["type"] == "frame-pose")


METRICS = [  # (key, heading, unit factor, unit)
    ("thruster_energy", "thruster effort ∫‖τ_thr‖² dt", 1.0, "N²·s"),
    ("joint_energy", "joint effort ∫‖τ_θ‖² dt", 1.0, "N²·m²·s"),
    ("ee_err", "end-effector position error, max after t_c", 1e3, "mm"),
    ("ee_rot", "end-effector orientation error, max after t_c", 1e3, "mrad"),
    ("cg_drift", "CG drift from the transfer, max after t_c", 1e3, "mm"),
    ("base_drift", "base drift from the transfer, max after t_c", 1e3, "mm"),
    ("thrust_peak", "peak ‖τ_thr‖", 1.0, "N"),
]


def _value(run: _Run, key: str) -> float | None:
    if key in ("thruster_energy", "joint_energy"):
        return run.summary.get(key)
    if key == "thrust_peak":
        return float(run.thrust.max())
    return run.after(getattr(run, key))


def _report(out: Path, scenario, stacks, runs: list[_Run], outcome, scales) -> Comparison:
    figures = _plots(out, runs)
    stop = runs[0].summary["stop_s"] if runs else None
    nominal = min(scales, key=lambda s: abs(s - 1.0))
    conv = runs[0].summary.get("convergence_time_s") if runs else None
    lines = [f"# Task hierarchies compared: CG first against base first ({scenario})", "",
             f"Plant `{runs[0].summary['plant'] if runs else '?'}` with its added mass scaled by "
             f"{', '.join(f'{s:g}' for s in scales)} (0: the controller's model "
             f"`{runs[0].summary['controller_model'] if runs else '?'}` is exact), {stop:g} s at "
             f"{runs[0].summary['step_s'] if runs else 0:g} s steps; metrics after t_c = {conv:g} s. "
             "Same end-effector task, gains and references in both stacks; the first task's reference (the "
             "transfer) moves the CG in one and the base in the other. CG and base drift: distance from "
             "their start displaced by that transfer.", ""]
    lines += ["| stack | tasks, in priority order |", "| --- | --- |"]
    for name, path in stacks.items():
        doc = tomllib.loads(path.read_text())
        tasks = ", ".join(f"{t['name']} ({t['type']}" + (f" {', '.join(t['joints'])}" if "joints" in t else "") + ")"
                          for t in doc["tasks"])
        lines.append(f"| {LABELS[name]} | {tasks} |")
    lines += ["", f"## At added-mass scale {nominal:g}", "", "| metric | " + " | ".join(LABELS[s] for s in stacks)
              + " | ratio |", "| --- | --- | --- | --- |"]
    at = {r.stack: r for r in runs if r.scale == nominal}
    headline = []
    for key, heading, f, unit in METRICS:
        vals = [_value(at[s], key) if s in at else None for s in stacks]
        ratio = f"{vals[0] / vals[1]:.2f}" if None not in vals and vals[1] else "-"
        lines.append(f"| {heading} ({unit}) | " + " | ".join(_fmt(v, f) for v in vals) + f" | {ratio} |")
        if key in ("thruster_energy", "joint_energy", "ee_err", "cg_drift"):
            headline.append(f"{heading}: " + " vs ".join(_fmt(v, f) for v in vals) + f" {unit} (ratio {ratio})")
    lines += ["", "## Spread over the added-mass scales", "", "min – max over the scales (mean)", "",
              "| metric | " + " | ".join(LABELS[s] for s in stacks) + " |", "| --- | --- | --- |"]
    for key, heading, f, unit in METRICS:
        cells = []
        for s in stacks:
            vals = [v for r in runs if r.stack == s and (v := _value(r, key)) is not None]
            cells.append(f"{_fmt(min(vals), f)} – {_fmt(max(vals), f)} ({_fmt(float(np.mean(vals)), f)})" if vals else "-")
        lines.append(f"| {heading} ({unit}) | " + " | ".join(cells) + " |")
    lines += ["", "## Figures", ""] + [f"![{p.stem}]({p.name})" for p in figures]
    if outcome.failed or outcome.lost:
        lines += ["", "## Points that failed", ""]
        lines += [f"- {pid} {params}: {error}" for pid, params, error in outcome.failed]
        lines += [f"- {pid}: lost (its worker died); run the command again to retry" for pid in outcome.lost]
    lines += ["", "Per-point metrics: `sweep/points.parquet`; time series: `sweep/points/<id>/results.parquet`; "
              "the two scenarios: `scenarios/`."]
    if outcome.failed or outcome.lost:
        headline.append(f"{len(outcome.failed)} point(s) failed, {len(outcome.lost)} lost: see the report")
    report = out / "report.md"
    report.write_text("\n".join(lines) + "\n")
    return Comparison(report, headline)


def _fmt(v, f: float = 1.0) -> str:
    return "-" if v is None else f"{v * f:.4g}"


def _plots(out: Path, runs: list[_Run]) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    if not runs:
        return paths
    scales = sorted({r.scale for r in runs})
    nominal = min(scales, key=lambda s: abs(s - 1.0))
    colors = {"cg-first": "tab:blue", "base-first": "tab:orange"}
    fig, axes = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
    for r in runs:
        if r.scale != nominal:
            continue
        for ax, y, f in zip(axes, (r.ee_err, r.cg_drift, r.base_drift, r.thrust), (1e3, 1e3, 1e3, 1.0)):
            ax.plot(r.t, y * f, color=colors[r.stack], label=LABELS[r.stack])
    for ax, lab in zip(axes, ("end-effector position error (mm)", "CG drift (mm)", "base drift (mm)", "‖τ_thr‖ (N)")):
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    axes[0].legend()
    axes[0].set_title(f"added-mass scale {nominal:g}")
    axes[-1].set_xlabel("t (s)")
    fig.tight_layout()
    paths.append(out / "compare_timeseries.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(2, 2, figsize=(9, 7))
    for ax, (key, heading, f, unit) in zip(axes.flat, [METRICS[i] for i in (0, 1, 2, 4)]):
        for stack in colors:
            pts = [(r.scale, _value(r, key)) for r in runs if r.stack == stack]
            pts = [(s, v * f) for s, v in pts if v is not None]
            if pts:
                ax.plot(*zip(*pts), "o-", color=colors[stack], label=LABELS[stack])
        ax.set_title(f"{heading} ({unit})", fontsize=9)
        ax.set_xlabel("added-mass scale")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    paths.append(out / "compare_added_mass.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths
