"""Matplotlib drawing of a ``Scene``: orthographic views (top, side, rear) and 3-D axes, NED.

Views keep the world's sense: the vertical axis of every view points down the page for y (top view)
and z (side and rear views), so the body appears as seen from above, from starboard and from behind. In
3-D, the y and z axes are both reversed (a rotation, not a mirror) so that down is down.
"""

from __future__ import annotations

import numpy as np
from matplotlib.patches import Polygon

from .labels import Label
from .scene import Scene

JOINT_COLOUR = "tab:blue"
THRUSTER_COLOUR = "tab:orange"
BODY_COLOUR = "0.55"

VIEWS = {"top": (0, 1), "side": (0, 2), "rear": (1, 2)}
VIEW_TITLES = {"top": "top view (x north, y east)", "side": "side view (x north, z down)",
               "rear": "rear view (y east, z down)"}
_AXIS = "xyz"


def _stadium(a: np.ndarray, b: np.ndarray, r: float, count: int = 10) -> np.ndarray:
    """Outline of a 2-D capsule (the projection of a 3-D capsule) from a to b of radius r."""
    d = b - a
    length = float(np.hypot(*d))
    u = d / length if length > 1e-9 else np.array([1.0, 0.0])
    start = np.arctan2(u[1], u[0]) - np.pi / 2
    arc_b = start + np.linspace(0, np.pi, count)
    arc_a = start + np.pi + np.linspace(0, np.pi, count)
    return np.vstack([b + r * np.column_stack([np.cos(arc_b), np.sin(arc_b)]),
                      a + r * np.column_stack([np.cos(arc_a), np.sin(arc_a)])])


def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull of 2-D points (monotone chain), counter-clockwise."""
    pts = sorted(map(tuple, np.round(points, 12)))
    if len(pts) < 3:
        return np.array(pts)

    def turn(o, a, b):  # z of (a - o) x (b - o)
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def half(seq):
        out = []
        for p in seq:
            while len(out) >= 2 and turn(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out
    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def setup_view(ax, view: str) -> None:
    i, j = VIEWS[view]
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel(f"{_AXIS[i]} [m]")
    ax.set_ylabel(f"{_AXIS[j]} [m]")
    if not ax.yaxis_inverted():
        ax.invert_yaxis()
    ax.grid(True, linewidth=0.3, alpha=0.5)


def draw_body(ax, scene: Scene, view: str, colour=BODY_COLOUR, alpha: float = 0.8, edge="0.25", zorder=2) -> None:
    """The links of ``scene`` projected on a view: capsules as stadiums, boxes as their outline."""
    i, j = VIEWS[view]
    for c in scene.capsules:
        ax.add_patch(Polygon(_stadium(c.a[[i, j]], c.b[[i, j]], c.radius), closed=True, facecolor=colour,
                             edgecolor=edge, linewidth=0.6, alpha=alpha, zorder=zorder))
    for b in scene.boxes:
        ax.add_patch(Polygon(_hull(b.corners[:, [i, j]]), closed=True, facecolor=colour, edgecolor=edge,
                             linewidth=0.6, alpha=alpha, zorder=zorder))
    ax.update_datalim(scene.points()[:, [i, j]])
    ax.autoscale_view()


def draw_actuators(ax, scene: Scene, view: str, length: float) -> list[Label]:
    """Joint axes (blue; an axis normal to the view as a circle, dotted if it points out of the
    page) and thrusters (orange arrows along their direction); returns their number labels (1.. in
    theta / file order), for ``labels.place_labels`` once the layout is fixed."""
    i, j = VIEWS[view]
    k = 3 - i - j  # the axis normal to the view; the view looks along -k for the top view (z into page)
    out_of_page = {"top": -1.0, "side": 1.0, "rear": -1.0}[view]  # + k towards the viewer (sign of e_k)
    labels = []
    for n, (p, axis) in enumerate(scene.joints, start=1):
        inplane = axis[[i, j]]
        if np.hypot(*inplane) < 0.3:  # along the view direction
            ax.plot(*p[[i, j]], marker="o", markersize=7, markerfacecolor="white", markeredgecolor=JOINT_COLOUR,
                    zorder=5)
            ax.plot(*p[[i, j]], marker="." if axis[k] * out_of_page > 0 else "x", color=JOINT_COLOUR, markersize=5,
                    zorder=6)
        else:
            a = p[[i, j]] - 0.5 * length * inplane
            ax.annotate("", xy=a + length * inplane, xytext=a, zorder=5,
                        arrowprops=dict(arrowstyle="-|>", color=JOINT_COLOUR, linewidth=1.4, mutation_scale=9))
        labels.append(Label(p[[i, j]], n, "J", JOINT_COLOUR))
    for n, (p, d) in enumerate(scene.thrusters, start=1):
        inplane = d[[i, j]]
        if np.hypot(*inplane) < 0.3:
            ax.plot(*p[[i, j]], marker="o", markersize=6, markerfacecolor="white", markeredgecolor=THRUSTER_COLOUR,
                    zorder=5)
            ax.plot(*p[[i, j]], marker="." if d[k] * out_of_page > 0 else "x", color=THRUSTER_COLOUR, markersize=4,
                    zorder=6)
        else:
            ax.annotate("", xy=p[[i, j]] + length * inplane, xytext=p[[i, j]], zorder=5,
                        arrowprops=dict(arrowstyle="-|>", color=THRUSTER_COLOUR, linewidth=1.4, mutation_scale=9))
        labels.append(Label(p[[i, j]], n, "", THRUSTER_COLOUR))
    return labels


def setup_3d(ax, points: np.ndarray, margin: float = 0.1, flat: float = 0.25, zoom: float = 1.0) -> None:
    """Equal scales on the three axes around ``points`` (each axis at least ``flat`` of the largest
    span); y and z reversed (NED: down is down)."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = (lo + hi) / 2
    span = max(float((hi - lo).max()), 0.1)
    half = np.maximum((hi - lo) / 2, flat * span / 2) * (1 + margin)
    ax.set_xlim(centre[0] - half[0], centre[0] + half[0])
    ax.set_ylim(centre[1] + half[1], centre[1] - half[1])
    ax.set_zlim(centre[2] + half[2], centre[2] - half[2])
    ax.set_box_aspect(tuple(half / half.max()), zoom=zoom)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")


def line_width_points(ax, radius: float, span: float) -> float:
    """A line width in points that draws a capsule of ``radius`` about to scale on 3-D axes of ``span`` metres."""
    width_in = ax.get_figure().get_size_inches()[0] * ax.get_position().width
    return max(1.0, 2 * radius / span * width_in * 72 * 0.45)


def draw_body_3d(ax, scene: Scene, span: float, colour=BODY_COLOUR, alpha: float = 1.0) -> list:
    """Links as thick lines (capsules) and box edges on 3-D axes; returns the artists."""
    artists = []
    for c in scene.capsules:
        artists += ax.plot(*np.column_stack([c.a, c.b]), color=colour, alpha=alpha, solid_capstyle="round",
                           linewidth=line_width_points(ax, c.radius, span))
    for b in scene.boxes:
        for a, e in b.edges():
            artists += ax.plot(*np.column_stack([a, e]), color=colour, alpha=alpha, linewidth=1.2)
    return artists
