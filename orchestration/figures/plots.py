"""``uvms-cosim plot DIR``: the paper's Figs. 3-5 from a results.csv (of ``simulate`` or ``run``).

Fig. 3: references and task trajectories; Fig. 4: joint angles, joint torques and thruster forces;
Fig. 5: error norms (the pose task split into translation and rotation, as in the paper);
plus a picture sequence of the vehicle's body (top and side views) when the link poses are known.
A system run (no task columns: any FMUs) gets each recorded output against time instead, and an
incomplete run (failed or interrupted) gets the figures of the rows it wrote.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .files import save  # noqa: E402
from .runs import Run, read_run  # noqa: E402

OUTPUTS_PER_PAGE = 12
BUCKETS = 2000  # a curve of more points is drawn as its envelope over this many time buckets


def _envelope(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A long curve as the least and largest value of each of ``BUCKETS`` spans of time (every extreme
    kept: a figure's width has fewer pixels than a long run has rows), so that drawing an hour-long
    run takes memory for a few thousand points per curve, not for every row."""
    if len(t) <= 2 * BUCKETS:
        return t, y
    edges = np.linspace(0, len(t), BUCKETS + 1).astype(int)
    low, high = np.minimum.reduceat(y, edges[:-1]), np.maximum.reduceat(y, edges[:-1])
    return np.repeat(t[edges[:-1]], 2), np.column_stack([low, high]).ravel()


@dataclass(frozen=True)
class Plotted:
    paths: list[Path]
    note: str | None  # why the run is incomplete, if it is


def plot_results(folder: str | Path) -> Plotted:
    """Write the figures of a results folder into it; returns their paths and, for an incomplete run,
    what it is."""
    run = read_run(folder)
    paths = _paper_figures(run) if run.is_scenario else _outputs(run)
    body = _body_sequence(run)
    return Plotted(paths + ([body] if body is not None else []), run.incomplete_note)


def _end(fig, run: Run, title: str) -> None:
    note = run.incomplete_note
    fig.suptitle(title + (f"\n{note}" if note else ""), fontsize=11 if not note else 10)


def _paper_figures(run: Run) -> list[Path]:
    t, tasks, folder = run.time, run.tasks, run.folder
    written = []
    fig, axes = plt.subplots(len(tasks), 1, figsize=(9, 2.6 * max(len(tasks), 1)), sharex=True, squeeze=False)
    for ax, name in zip(axes[:, 0], tasks):
        x, xd = run.block(f"controller.{name}.x["), run.block(f"reference.{name}.x_d[")
        k = min(x.shape[1], 3 if x.shape[1] >= 7 else x.shape[1])  # positions of a pose task
        for i in range(k):
            line, = ax.plot(*_envelope(t, x[:, i]), label=f"{name}[{i + 1}]")
            if xd.shape[1] > i:
                ax.plot(*_envelope(t, xd[:, i]), "--", color=line.get_color(), linewidth=1)
        ax.set_ylabel(name)
        ax.legend(loc="upper right", fontsize=7, ncol=3)
    axes[-1, 0].set_xlabel("time [s]")
    _end(fig, run, "Fig. 3: task trajectories (solid) and references (dashed)")
    written.append(save(fig, folder / "fig3_tasks.png"))

    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for ax, prefix, label in ((axes[0], "plant.theta[", "joint angle [rad]"),
                              (axes[1], "controller.tau_joint[", "joint torque [N m]"),
                              (axes[2], "controller.tau_thr[", "thrust [N]")):
        values = run.block(prefix)
        for i in range(values.shape[1]):
            ax.plot(*_envelope(t, values[:, i]), linewidth=1, label=str(i + 1))
        ax.set_ylabel(label)
        if values.shape[1]:
            ax.legend(loc="upper right", fontsize=6, ncol=5)
    axes[-1].set_xlabel("time [s]")
    _end(fig, run, "Fig. 4: joint angles, joint torques and thruster forces")
    written.append(save(fig, folder / "fig4_actuators.png"))

    fig, ax = plt.subplots(figsize=(9, 4))
    for name in tasks:
        e = run.block(f"controller.{name}.error[")
        if e.shape[1] == 6:  # a pose task: translation and rotation apart, as in the paper
            ax.semilogy(*_envelope(t, np.linalg.norm(e[:, 0:3], axis=1) + 1e-16), label=f"{name} (translation)")
            ax.semilogy(*_envelope(t, np.linalg.norm(e[:, 3:6], axis=1) + 1e-16), label=f"{name} (rotation)")
        else:
            ax.semilogy(*_envelope(t, np.linalg.norm(e, axis=1) + 1e-16), label=name)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("error norm")
    ax.legend(fontsize=8)
    _end(fig, run, "Fig. 5: error norms")
    written.append(save(fig, folder / "fig5_errors.png"))
    return written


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
    """Top (x-y) and side (x-z) views of the link origins at a few instants."""
    names = [c.split(".")[2] for c in run.names if c.startswith("plant.links.") and c.endswith(".p[1]")]  # link order
    if not names:
        return None
    fig, (top, side) = plt.subplots(1, 2, figsize=(11, 4.5))
    for k in np.linspace(0, len(run.rows) - 1, 6).astype(int):
        pts = np.array([[run.column(f"plant.links.{n}.p[{i}]")[k] for i in (1, 2, 3)] for n in names])
        top.plot(pts[:, 0], pts[:, 1], "o-", markersize=3, label=f"t = {run.time[k]:.1f} s")
        side.plot(pts[:, 0], pts[:, 2], "o-", markersize=3)
    top.set_title("top view (x north, y east)")
    side.set_title("side view (z down)")
    for ax in (top, side):
        ax.invert_yaxis()  # y east and z down point down the page: seen from above and from starboard
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
    top.legend(fontsize=7)
    _end(fig, run, "the body's link origins")
    return save(fig, run.folder / "body_sequence.png")
