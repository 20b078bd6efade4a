"""FOLDER/figures.md: the index ``plot`` writes beside the PNGs, each file with the paper figure it
reproduces and one sentence on what to look for (with the run's own numbers from summary.json)."""

from __future__ import annotations

import re
from pathlib import Path

from uvms.common.errors import UvmsError

from .runs import Run

OTHER_COMMANDS = ("Figs. 1 and 2 and the workspace come from their own commands: `uvms-cosim figure1` (Fig. 1), "
                  "`uvms-cosim vehicle draw aiauv` (Fig. 2) and `uvms-cosim workspace aiauv --scenario paper`.")


def _describe(name: str, run: Run) -> tuple[str, str]:
    """(the paper figure, what to look for) for one file ``plot`` wrote."""
    s = run.summary
    if name == "fig3_tasks.png":
        cg = ""
        if s.get("cg_error_after") is not None:
            cg = (f"; the CG stays within {1000 * s['cg_error_after']:.1f} mm of its reference after "
                  f"{s.get('convergence_time_s', 0):g} s (the paper: less than 1 cm)")
        return ("Fig. 3", "each task's value (solid, a colour per component) follows its reference (black, dashed)"
                + cg + ", and the rotational momentum h_rot stays near its zero reference.")
    if name == "fig4_actuators.png":
        sat = "" if s.get("saturation_count") is None else f" ({s['saturation_count']} actuator-samples beyond a limit)"
        return ("Fig. 4", "the joint angles, and the applied joint torques and thruster forces inside their dotted "
                f"limits, any command beyond a limit marked x{sat}; as in the paper, the thrusters work all the time "
                "(they cancel the damping).")
    if name == "fig5_errors.png":
        worst = s.get("task_error_max") or {}
        most = max(worst, key=lambda k: worst[k] or 0) if worst else None
        return ("Fig. 5", "the norms of the tracking errors (left) and sliding variables (right), one unit an axis: "
                "all stay bounded" + (f", the largest error is task {most}'s" if most else "")
                + " (the paper: the lowest-priority task has the largest error).")
    if name == "body_sequence.png":
        return ("not a paper figure", "the link origins at six instants, seen from above and from starboard.")
    if re.fullmatch(r"outputs_\d+\.png", name):
        return ("not a paper figure", "each recorded output of a system run against time, a panel per variable.")
    return ("not a paper figure", "")


def write_index(run: Run, paths: list[Path], command: str) -> Path:
    """Write RUN/figures.md for the figure files ``paths`` made by ``command``."""
    what = ", ".join(f"{k} {run.summary[k]}" for k in ("scenario", "system", "plant") if run.summary.get(k))
    lines = [f"# Figures of {run.folder}", "",
             f"Made by `{command}` from results.csv" + (f" ({what})" if what else "") + ".", ""]
    if run.incomplete_note:
        lines += [f"**{run.incomplete_note}**: the figures show the rows it wrote.", ""]
    lines += ["| file | reproduces | what to look for |", "| --- | --- | --- |"]
    for p in paths:
        figure, look = _describe(p.name, run)
        lines.append(f"| [{p.name}]({p.name}) | {figure} | {look} |")
    lines += ["", OTHER_COMMANDS, ""]
    path = run.folder / "figures.md"
    try:
        path.write_text("\n".join(lines))
    except OSError as exc:
        raise UvmsError(f"{path}: cannot be written ({exc.strerror})") from None
    return path
