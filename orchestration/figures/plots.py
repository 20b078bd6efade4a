"""``uvms-cosim plot DIR``: the paper's Figs. 3-5 from a results.csv (of ``simulate`` or ``run``).

Fig. 3: each task's value against its reference, one unit an axis (the CG task with its rotational
momentum h_rot, a pose task with its orientation as roll, pitch, yaw); Fig. 4: joint angles and the
applied joint torques and thruster forces, the commands held to the actuators' limits and any command
beyond them marked; Fig. 5: the norms of the tracking errors and of the sliding variables, the pose
task split into translation and rotation, as in the paper. Plus a picture sequence of the body when
the link poses are known, and figures.md, the index. A system run (no task columns: any FMUs) gets
each recorded output against time instead, and an incomplete run (failed or interrupted) gets the
figures of the rows it wrote.
"""

from __future__ import annotations

import re
import textwrap
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from matplotlib.figure import Figure  # noqa: E402

from .files import save  # noqa: E402
from .index import write_index  # noqa: E402
from .quantities import task_errors, task_kinds, task_values  # noqa: E402
from .runs import Run, read_run, run_scenario  # noqa: E402

OUTPUTS_PER_PAGE = 12
BUCKETS = 2000  # a curve of more points is drawn as its envelope over this many time buckets


def _envelope(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A long curve as the least and largest value of each of ``BUCKETS`` spans of time (every extreme
    kept: a figure's width has fewer pixels than a long run has rows), so that drawing an hour-long
    run takes memory for a few thousand points per curve, not for every row (issue #24)."""
    if len(t) <= 2 * BUCKETS:
        return t, y
    edges = np.linspace(0, len(t), BUCKETS + 1).astype(int)
    low, high = np.minimum.reduceat(y, edges[:-1]), np.maximum.reduceat(y, edges[:-1])
    return np.repeat(t[edges[:-1]], 2), np.column_stack([low, high]).ravel()


@dataclass(frozen=True)
class Plotted:
    paths: list[Path]  # the PNGs, then figures.md (their index)
    note: str | None  # why the run is incomplete, if it is


def plot_results(folder: str | Path) -> Plotted:
    """Write the figures of a results folder into it, and figures.md, their index; returns their paths
    and, for an incomplete run, what it is."""
    run = read_run(folder)
    paths = _paper_figures(run) if run.is_scenario else _outputs(run)
    body = _body_sequence(run)
    paths += [body] if body is not None else []
    return Plotted(paths + [write_index(run, paths, f"uvms-cosim plot {folder}")], run.incomplete_note)


LEGEND_PT = 9  # legend text readable at 100 % (the PNGs are written at 110 dpi)
REFERENCE = dict(color="k", linestyle=(0, (4, 2)), linewidth=1.2, zorder=5)  # drawn above the measured lines
OVER = dict(color="tab:red", marker="x", s=22, linewidths=1.2, zorder=6)  # a command beyond its limit
LIMIT = dict(color="0.35", linestyle=":", linewidth=1.2, zorder=4)


def _end(fig, run: Run, title: str, note: str | None = None) -> None:
    notes = [textwrap.fill(n, 120) for n in (note, run.incomplete_note) if n]
    fig.suptitle("\n".join([title] + notes), fontsize=12 if not notes else 11)


def _legend(ax, **kw) -> None:
    """The legend right of the panel, the measured signals first, then references, limits and marks."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        last = ("reference", "limits", "command beyond its limit")
        order = sorted(range(len(labels)), key=lambda k: (labels[k] in last, last.index(labels[k]) if labels[k] in last else k))
        ax.legend([handles[k] for k in order], [labels[k] for k in order], loc="center left",
                  bbox_to_anchor=(1.01, 0.5), fontsize=LEGEND_PT, frameon=False, **kw)


def _paper_figures(run: Run) -> list[Path]:
    scenario = run_scenario(run)
    return [save(fig3_tasks(run, scenario), run.folder / "fig3_tasks.png"),
            save(fig4_actuators(run, scenario), run.folder / "fig4_actuators.png"),
            save(fig5_errors(run, scenario), run.folder / "fig5_errors.png")]


def fig3_tasks(run: Run, scenario=None) -> Figure:
    """Fig. 3: each task's value against its reference, one quantity (one unit) a panel; for the CG
    task also the rotational momentum h_rot, for a pose task its orientation as roll, pitch, yaw."""
    kinds = task_kinds(run, scenario)
    panels = [q for name in run.tasks for q in task_values(run, name, kinds[name])]
    fig, axes = plt.subplots(len(panels), 1, figsize=(10, 1.9 * len(panels) + 1.2), sharex=True, squeeze=False)
    for ax, q in zip(axes[:, 0], panels):
        for i, c in enumerate(q.components):
            ax.plot(*_envelope(run.time, q.values[:, i]), linewidth=1.6, label=c)
        for i in range(len(q.components) if q.reference is not None else 0):
            ax.plot(*_envelope(run.time, q.reference[:, i]), **REFERENCE, label="reference" if i == 0 else None)
        ax.set_ylabel(f"{q.label}\n[{q.unit}]", fontsize=9)
        ax.grid(True, linewidth=0.3, alpha=0.5)
        _legend(ax)
    axes[-1, 0].set_xlabel("time [s]")
    _end(fig, run, "Fig. 3: task trajectories (solid) and their references (black, dashed)")
    fig.tight_layout()
    return fig


def _limits(scenario) -> tuple[np.ndarray, np.ndarray, list[str], list[str]] | None:
    """[thrusters; joints] lower and upper actuator limits of the controller's vehicle, and their names."""
    if scenario is None:
        return None
    v = scenario.controller_vehicle
    lower = np.array([t.thrust_min for t in v.thrusters] + [-j.torque_limit for j in v.joints])
    upper = np.array([t.thrust_max for t in v.thrusters] + [j.torque_limit for j in v.joints])
    return lower, upper, [t.name for t in v.thrusters], [j.name for j in v.joints]


def fig4_actuators(run: Run, scenario=None) -> Figure:
    """Fig. 4: joint angles, and the applied joint torques and thruster forces: the commands held to
    the actuators' limits (dotted), every sample of a command beyond its limit marked."""
    t = run.time
    theta, tau_joint, tau_thr = run.block("plant.theta["), run.block("controller.tau_joint["), run.block("controller.tau_thr[")
    limits = _limits(scenario)
    m = tau_thr.shape[1]
    if limits is not None and limits[0].size != m + tau_joint.shape[1]:
        limits = None
    fig, axes = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    note, worst = None, None
    ax = axes[0]
    for i in range(theta.shape[1]):
        ax.plot(*_envelope(t, theta[:, i]), linewidth=1.2, label=f"J{i + 1}")
    ax.set_ylabel("joint angle θ\n[rad]", fontsize=9)
    panels = ((axes[1], tau_joint, slice(m, None), "applied joint torque\n[N·m]", "J{}"),
              (axes[2], tau_thr, slice(0, m), "applied thruster force\n[N]", "T{}"))
    over_total = 0
    for ax, command, part, ylabel, name in panels:
        lo = hi = None
        if limits is not None:
            lo, hi = limits[0][part], limits[1][part]
        applied = command if lo is None else np.clip(command, lo, hi)
        for i in range(command.shape[1]):
            label = name.format(i + 1)
            if limits is not None:
                label += "  " + (limits[3] if part.start == m else limits[2])[i]
            line, = ax.plot(*_envelope(t, applied[:, i]), linewidth=1.2, label=label)
            if lo is not None:
                over = (command[:, i] < lo[i]) | (command[:, i] > hi[i])
                if over.any():
                    marked = any(c.get_label() == "command beyond its limit" for c in ax.collections)
                    ax.scatter(t[over], applied[over, i], **OVER, label=None if marked else "command beyond its limit")
                    over_total += int(over.sum())
                    k = int(np.argmax(np.abs(command[:, i])))
                    if worst is None or abs(command[k, i]) / max(hi[i], -lo[i]) > worst[0]:
                        worst = (abs(command[k, i]) / max(hi[i], -lo[i]), label.split()[0], command[k, i], t[k])
        if lo is not None:
            bounds = sorted({float(b) for b in np.concatenate([lo, hi]) if np.isfinite(b)})
            for k, b in enumerate(bounds):
                ax.axhline(b, **LIMIT, label="limits" if k == 0 else None)
            finite = np.isfinite(applied).all(axis=0)
            if finite.any() and bounds:
                top = max(np.abs(applied[:, finite]).max(), max(abs(b) for b in bounds))
                ax.set_ylim(-1.08 * top, 1.08 * top)
        ax.set_ylabel(ylabel, fontsize=9)
    for ax in axes:
        ax.grid(True, linewidth=0.3, alpha=0.5)
        _legend(ax, ncol=2 if len(ax.get_legend_handles_labels()[0]) > 10 else 1)
    axes[-1].set_xlabel("time [s]")
    if limits is None:
        note = "actuator limits unknown (no scenario in summary.json): the commands as sent"
    elif over_total:
        clip = scenario.clip
        note = (f"{over_total} command samples beyond their limits (x), the worst {worst[1]} = {worst[2]:.3g} at "
                f"t = {worst[3]:g} s; " + ("the plant got them clipped (clip = true)" if clip else
                                           "the scenario does not clip: the plant got them as commanded"))
    _end(fig, run, "Fig. 4: joint angles and the applied joint torques and thruster forces (limits dotted)", note)
    fig.tight_layout()
    return fig


UNITS_ERROR = ("m", "rad")
UNITS_S = ("m/s", "rad/s", "kg·m²/s")


def fig5_errors(run: Run, scenario=None) -> Figure:
    """Fig. 5: the norms of the tracking errors x_tilde (left) and of the sliding variables s (right),
    the pose task split into translation and rotation; one unit an axis, logarithmic."""
    kinds = task_kinds(run, scenario)
    errors, slides = [], []
    for name in run.tasks:
        e, s = task_errors(run, name, kinds[name])
        errors += e
        slides += s
    columns = [[(u, [q for q in errors if q.unit == u]) for u in UNITS_ERROR],
               [(u, [q for q in slides if q.unit == u]) for u in UNITS_S]]
    columns = [[(u, qs) for u, qs in col if qs] for col in columns]
    rows = max(len(c) for c in columns)
    fig, axes = plt.subplots(rows, 2, figsize=(13, 2.6 * rows + 1.2), sharex=True, squeeze=False)
    colours = {name: f"C{k}" for k, name in enumerate(run.tasks)}
    for col, (panels, what) in enumerate(zip(columns, ("tracking error |x̃|", "sliding variable |s|"))):
        for row in range(rows):
            ax = axes[row, col]
            if row >= len(panels):
                ax.axis("off")
                if row == len(panels):  # the room left: what the two columns are
                    ax.text(0.0, 0.9, "|x̃|: the norm of a task's tracking error x̃ (x against x_d)\n"
                            "|s|: the norm of its sliding variable s = ẋ − ẋ_r (eq. 33)\n"
                            "a pose task split into translation and rotation, as in the paper;\n"
                            "one unit on each axis", transform=ax.transAxes, va="top", fontsize=LEGEND_PT + 1)
                continue
            unit, qs = panels[row]
            top = 0.0
            for k, q in enumerate(qs):
                y = q.values[:, 0]
                style = "-" if k == 0 or q.task != qs[k - 1].task else "--"
                ax.plot(*_envelope(run.time, np.where(y > 0, y, np.nan)), style, color=colours[q.task], linewidth=1.4, label=q.label)
                top = max(top, np.nanmax(y) if np.isfinite(y).any() else 0.0)
            ax.set_yscale("log")
            if top > 0:  # five decades below the largest: zeros at the start do not stretch the axis
                ax.set_ylim(bottom=max(top * 1e-5, ax.get_ylim()[0]), top=top * 3)
            ax.set_ylabel(f"{what}\n[{unit}]", fontsize=9)
            ax.grid(True, which="both", linewidth=0.3, alpha=0.4)
            ax.legend(fontsize=LEGEND_PT, loc="best")
            ax.xaxis.set_tick_params(labelbottom=True)
    for col in range(2):
        axes[min(len(columns[col]), rows) - 1, col].set_xlabel("time [s]")
    _end(fig, run, "Fig. 5: norms of the tracking errors (left) and of the sliding variables (right)")
    fig.tight_layout()
    return fig


def _outputs(run: Run) -> list[Path]:
    """Every recorded output against time, one panel per variable (its elements together), twelve
    panels a page: outputs_1.png, outputs_2.png, ..."""
    groups: dict[str, list[int]] = {}
    for k, name in enumerate(run.names[1:], start=1):
        groups.setdefault(re.sub(r"\[[^\]]*\]$", "", name), []).append(k)
    items = list(groups.items())
    written = []
    pages = max(1, -(-len(items) // OUTPUTS_PER_PAGE))
    for page in range(pages):
        chunk = items[page * OUTPUTS_PER_PAGE:(page + 1) * OUTPUTS_PER_PAGE]
        cols = 2 if len(chunk) > 4 else 1
        rows = max(1, -(-len(chunk) // cols))
        fig, axes = plt.subplots(rows, cols, figsize=(6 * cols + 1, 2.1 * rows + 1), sharex=True, squeeze=False)
        for ax in axes.flat[len(chunk):]:
            ax.axis("off")
        for ax, (name, cols_k) in zip(axes.flat, chunk):
            for k in cols_k[:12]:
                ax.plot(*_envelope(run.time, run.rows[:, k]), linewidth=1, label=run.names[k][len(name):] or None)
            ax.set_title(name + (f" ({len(cols_k)} elements, first 12)" if len(cols_k) > 12 else ""), fontsize=8)
            ax.tick_params(labelsize=7)
            if len(cols_k) > 1:
                ax.legend(fontsize=6, ncol=4, loc="upper right")
        for ax in axes[-1]:
            ax.set_xlabel("time [s]")
        system = run.summary.get("system", run.folder.name)
        _end(fig, run, f"{system}: recorded outputs" + (f" (page {page + 1} of {pages})" if pages > 1 else ""))
        fig.tight_layout()
        written.append(save(fig, run.folder / f"outputs_{page + 1}.png"))
    if not items:
        fig, ax = plt.subplots(figsize=(6, 2))
        ax.axis("off")
        ax.text(0.5, 0.5, "no outputs were recorded (only time)", ha="center")
        written.append(save(fig, run.folder / "outputs_1.png"))
    return written


def _body_sequence(run: Run) -> Path | None:
    fig = body_sequence_figure(run)
    return None if fig is None else save(fig, run.folder / "body_sequence.png")


def body_sequence_figure(run: Run) -> Figure | None:
    """Top (x-y) and side (x-z) views of the link origins at six instants, if the run has the link poses."""
    names = [c.split(".")[2] for c in run.names if c.startswith("plant.links.") and c.endswith(".p[1]")]  # link order
    if not names:
        return None
    fig, (top, side) = plt.subplots(1, 2, figsize=(11, 4.5))
    for k in np.linspace(0, len(run.rows) - 1, 6).astype(int):
        pts = np.array([[run.column(f"plant.links.{n}.p[{i}]")[k] for i in (1, 2, 3)] for n in names])
        line, = top.plot(pts[:, 0], pts[:, 1], "o-", markersize=3, label=f"t = {run.time[k]:.1f} s")
        side.plot(pts[:, 0], pts[:, 2], "o-", markersize=3, color=line.get_color())
        for ax, j in ((top, 1), (side, 2)):  # the base link's origin: the chain's first end
            ax.plot(pts[0, 0], pts[0, j], "s", markersize=7, color=line.get_color())
    top.set_title("top view (seen from above)", fontsize=10)
    side.set_title("side view (seen from starboard)", fontsize=10)
    top.set_ylabel("y east [m]")
    side.set_ylabel("z down [m]")
    for ax in (top, side):
        ax.invert_yaxis()  # y east and z down point down the page: seen from above and from starboard
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x north [m]")
        ax.grid(True, linewidth=0.3, alpha=0.5)
    top.legend(fontsize=LEGEND_PT)
    _end(fig, run, "the body's link origins at six instants (square: the base link's)")
    fig.tight_layout()
    return fig
