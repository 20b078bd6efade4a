"""Fig. 2 of the paper for any vehicle: the body, its joint axes (blue) and thrusters (orange)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from uvms.plant import Model  # noqa: E402

from .drawing import (BODY_COLOUR, JOINT_COLOUR, THRUSTER_COLOUR, VIEW_TITLES, VIEWS, draw_actuators,  # noqa: E402
                      draw_body, draw_body_3d, setup_3d, setup_view)
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from .files import save  # noqa: E402
from .labels import place_labels  # noqa: E402
from .scene import body_scene, configuration, typical_radius  # noqa: E402


def draw_vehicle(model: Model, path: str | Path, theta: np.ndarray | None = None, title: str | None = None,
                 dpi: int = 110) -> Path:
    """Write the vehicle at joint angles ``theta`` (default zero) to a PNG (``vehicle_figure``)."""
    return save(vehicle_figure(model, theta, title), Path(path), dpi=dpi)


def vehicle_figure(model: Model, theta: np.ndarray | None = None, title: str | None = None) -> Figure:
    """The vehicle at joint angles ``theta`` (default zero): top, side and rear views and an isometric
    one, metres on the axes, joints and thrusters numbered (joints in theta order, thrusters in the
    file's order; labels at one point merged, none overlapping) and listed by name."""
    v = model.vehicle
    scene = body_scene(model, configuration(model, theta))
    length = max(3 * typical_radius(model), 0.06 * scene.size())
    pts = scene.points()
    ext = np.ptp(pts, axis=0) + 2 * length
    long = ext[0] > 2.5 * max(ext[1], ext[2])
    if long:  # a long body: top and side views the full width, at the same scale
        fig = plt.figure(figsize=(14, 10.5), layout="constrained")
        grid = fig.add_gridspec(3, 3, height_ratios=[1, 1, 2.1], width_ratios=[0.75, 1.5, 0.75])
        slots = {"top": grid[0, :], "side": grid[1, :], "rear": grid[2, 0]}
        iso_slot, legend_slot = grid[2, 1], grid[2, 2]
    else:
        fig = plt.figure(figsize=(12, 8.5), layout="constrained")
        grid = fig.add_gridspec(2, 3, width_ratios=[1, 1, 0.55])
        slots = {"top": grid[0, 0], "side": grid[0, 1], "rear": grid[1, 0]}
        iso_slot, legend_slot = grid[1, 1], grid[:, 2]
    views = {}
    for view, slot in slots.items():
        ax = fig.add_subplot(slot)
        setup_view(ax, view)
        i, j = VIEWS[view]
        view_length = min(length, 0.2 * max(np.ptp(pts[:, i]), np.ptp(pts[:, j])))
        draw_body(ax, scene, view)
        views[ax] = draw_actuators(ax, scene, view, view_length)
        margin = 1.5 * view_length
        ax.set_xlim(pts[:, i].min() - margin, pts[:, i].max() + margin)
        half = (max(np.ptp(pts[:, 1]), np.ptp(pts[:, 2])) if long and view != "rear" else np.ptp(pts[:, j])) / 2 + margin
        middle = (pts[:, j].max() + pts[:, j].min()) / 2
        ax.set_ylim(middle + half, middle - half)
        ax.set_aspect("equal", adjustable="box")
        ax.set_title(VIEW_TITLES[view], fontsize=9)
    ax3 = fig.add_subplot(iso_slot, projection="3d")
    span = scene.size() * 1.1
    draw_body_3d(ax3, scene, span, colour=BODY_COLOUR)
    for p, a in scene.joints:
        ax3.quiver(*p, *(length * a), color=JOINT_COLOUR, linewidth=1.2)
    for p, d in scene.thrusters:
        ax3.quiver(*p, *(length * d), color=THRUSTER_COLOUR, linewidth=1.2)
    setup_3d(ax3, scene.points(), flat=0.35)
    for axis in (ax3.xaxis, ax3.yaxis, ax3.zaxis):
        axis.set_major_locator(MaxNLocator(4))
    ax3.tick_params(labelsize=7)
    ax3.view_init(elev=25, azim=-125)  # from above, behind and to port
    ax3.set_title("isometric view", fontsize=9)
    legend = fig.add_subplot(legend_slot)
    legend.axis("off")
    lines = [("joints (axis)", JOINT_COLOUR)]
    lines += [(f"J{k}  {j.name}  {_axis_name(j.axis)}", JOINT_COLOUR) for k, j in enumerate(v.joints, start=1)]
    lines += [("", "k"), ("thrusters (direction)", THRUSTER_COLOUR)]
    lines += [(f"{k}  {t.name}  on {v.links[t.link].name}", THRUSTER_COLOUR) for k, t in enumerate(v.thrusters, start=1)]
    step = 0.19 / (legend.get_position().height * fig.get_size_inches()[1])  # 0.19 in a line
    for row, (text, colour) in enumerate(lines):
        legend.text(0.0, 1.0 - row * step, text, color=colour, fontsize=8, transform=legend.transAxes,
                    fontweight="bold" if row == 0 or text.endswith("(direction)") else None, va="top")
    shape = "" if theta is None else " at theta = [" + ", ".join(f"{x:.3g}" for x in theta) + "] rad"
    fig.suptitle(title or f"{v.name}: joint axes (blue) and thruster positions and directions (orange){shape}",
                 fontsize=11)
    fig.canvas.draw()  # the constrained layout, once: the labels are placed on its final geometry
    fig.set_layout_engine("none")
    for ax, labels in views.items():
        place_labels(ax, labels)
    return fig


def _axis_name(axis: np.ndarray) -> str:
    names = {0: "roll (x)", 1: "pitch (y)", 2: "yaw (z)"}
    k = int(np.argmax(np.abs(axis)))
    return names[k] if abs(abs(axis[k]) - 1) < 1e-9 else "axis " + np.array2string(np.asarray(axis), precision=2)
