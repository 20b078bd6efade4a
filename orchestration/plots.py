"""``uvms-cosim plot DIR``: the paper's Figs. 3-5 from a results.csv (of ``simulate`` or ``run``).

Fig. 3: references and task trajectories; Fig. 4: joint angles, joint torques and thruster forces;
Fig. 5: error norms (the pose task split into translation and rotation, as in the paper);
plus a picture sequence of the vehicle's body (top and side views) when the link poses are known.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from uvms.plant.errors import UvmsError  # noqa: E402


def _load(folder: Path):
    path = folder / "results.csv"
    if not path.exists():
        raise UvmsError(f"{path}: no results file (run `uvms-cosim simulate` or `run` first)")
    data = np.genfromtxt(path, delimiter=",", names=True, deletechars="")
    if data.size < 2:
        raise UvmsError(f"{path}: fewer than two rows: nothing to plot")
    return data


def _block(data, prefix: str) -> np.ndarray:
    cols = [c for c in data.dtype.names if c.startswith(prefix)]
    return np.column_stack([data[c] for c in cols]) if cols else np.zeros((data.size, 0))


def _tasks(data) -> list[str]:
    names = []
    for c in data.dtype.names:
        if c.startswith("controller.") and ".error[" in c:
            name = c.split(".")[1]
            if name not in names:
                names.append(name)
    return names


def plot_results(folder: str | Path) -> list[Path]:
    """Write fig3_tasks.png, fig4_actuators.png, fig5_errors.png into the folder; returns the paths."""
    folder = Path(folder)
    data = _load(folder)
    t = data["time"]
    tasks = _tasks(data)
    written = []

    fig, axes = plt.subplots(len(tasks), 1, figsize=(9, 2.6 * max(len(tasks), 1)), sharex=True, squeeze=False)
    for ax, name in zip(axes[:, 0], tasks):
        x, xd = _block(data, f"controller.{name}.x["), _block(data, f"reference.{name}.x_d[")
        k = min(x.shape[1], 3 if x.shape[1] >= 7 else x.shape[1])  # positions of a pose task
        for i in range(k):
            line, = ax.plot(t, x[:, i], label=f"{name}[{i + 1}]")
            if xd.shape[1] > i:
                ax.plot(t, xd[:, i], "--", color=line.get_color(), linewidth=1)
        ax.set_ylabel(name)
        ax.legend(loc="upper right", fontsize=7, ncol=3)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle("Fig. 3: task trajectories (solid) and references (dashed)")
    written.append(_save(fig, folder / "fig3_tasks.png"))

    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for ax, prefix, label in ((axes[0], "plant.theta[", "joint angle [rad]"),
                              (axes[1], "controller.tau_joint[", "joint torque [N m]"),
                              (axes[2], "controller.tau_thr[", "thrust [N]")):
        values = _block(data, prefix)
        for i in range(values.shape[1]):
            ax.plot(t, values[:, i], linewidth=1, label=str(i + 1))
        ax.set_ylabel(label)
        ax.legend(loc="upper right", fontsize=6, ncol=5)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle("Fig. 4: joint angles, joint torques and thruster forces")
    written.append(_save(fig, folder / "fig4_actuators.png"))

    fig, ax = plt.subplots(figsize=(9, 4))
    for name in tasks:
        e = _block(data, f"controller.{name}.error[")
        if e.shape[1] == 6:  # a pose task: translation and rotation apart, as in the paper
            ax.semilogy(t, np.linalg.norm(e[:, 0:3], axis=1) + 1e-16, label=f"{name} (translation)")
            ax.semilogy(t, np.linalg.norm(e[:, 3:6], axis=1) + 1e-16, label=f"{name} (rotation)")
        else:
            ax.semilogy(t, np.linalg.norm(e, axis=1) + 1e-16, label=name)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("error norm")
    ax.legend(fontsize=8)
    fig.suptitle("Fig. 5: error norms")
    written.append(_save(fig, folder / "fig5_errors.png"))
    body = _body_sequence(data, folder)
    if body is not None:
        written.append(body)
    return written


def _body_sequence(data, folder: Path) -> Path | None:
    """Top (x-y) and side (x-z) views of the link origins at a few instants."""
    names = sorted({c.split(".")[2] for c in data.dtype.names if c.startswith("plant.links.")})
    if not names:
        return None
    fig, (top, side) = plt.subplots(1, 2, figsize=(11, 4.5))
    for k in np.linspace(0, data.size - 1, 6).astype(int):
        pts = np.array([[data[f"plant.links.{n}.p[{i}]"][k] for i in (1, 2, 3)] for n in names])
        top.plot(pts[:, 0], pts[:, 1], "o-", markersize=3, label=f"t = {data['time'][k]:.1f} s")
        side.plot(pts[:, 0], pts[:, 2], "o-", markersize=3)
    top.set_title("top view (x north, y east)")
    side.set_title("side view (z down)")
    side.invert_yaxis()
    for ax in (top, side):
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
    top.legend(fontsize=7)
    return _save(fig, folder / "body_sequence.png")


def _save(fig, path: Path) -> Path:
    try:
        fig.savefig(path, dpi=110)
    except OSError as exc:
        raise UvmsError(f"{path}: cannot be written ({exc.strerror})") from None
    finally:
        plt.close(fig)
    return path
