"""Number labels on a 2-D view that never overlap: labels at one point merged ("1, 4"), then each
placed at the first of a ring of offsets around its point whose text extent is clear of the others.

Used by Fig. 2, where mirrored thrusters and joints on one axis project onto the same point of a
view. Placement needs the final axes geometry: call it after the layout is fixed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.transforms import Bbox

RINGS = (6.0, 13.0, 21.0, 30.0, 40.0)  # offsets tried, points from the anchor
DIRECTIONS = 12
MARK_PX = 5.0  # half the side of the square kept clear around each labelled point, pixels


@dataclass(frozen=True)
class Label:
    point: np.ndarray  # the anchor, data coordinates of the view
    number: int
    prefix: str  # "J" for joints, "" for thrusters
    colour: str


def number_list(numbers: list[int]) -> str:
    """1, 2, 3, 5 -> "1-3, 5"."""
    out, run = [], [numbers[0]]
    for n in numbers[1:]:
        if n == run[-1] + 1:
            run.append(n)
            continue
        out.append(run)
        run = [n]
    out.append(run)
    return ", ".join(f"{r[0]}-{r[-1]}" if len(r) > 2 else ", ".join(map(str, r)) for r in out)


def merged(labels: list[Label], ax, tolerance_px: float = 6.0) -> list[tuple[np.ndarray, str, str]]:
    """Labels of one kind whose points lie within ``tolerance_px`` on screen, as one text each."""
    groups: list[list[Label]] = []
    to_px = ax.transData.transform
    for lab in labels:
        for g in groups:
            if g[0].prefix == lab.prefix and np.hypot(*(to_px(g[0].point) - to_px(lab.point))) < tolerance_px:
                g.append(lab)
                break
        else:
            groups.append([lab])
    return [(g[0].point, g[0].prefix + number_list(sorted(x.number for x in g)), g[0].colour) for g in groups]


def place_labels(ax, labels: list[Label], fontsize: float = 8) -> list:
    """Annotate ``labels`` on ``ax`` without overlaps between them; returns the text artists."""
    fig = ax.get_figure()
    renderer = fig.canvas.get_renderer()
    ax.apply_aspect()
    artists = []
    frame = ax.get_window_extent(renderer)
    groups = merged(labels, ax)
    marks = [Bbox.from_extents(*(ax.transData.transform(p) - MARK_PX), *(ax.transData.transform(p) + MARK_PX))
             for p, _, _ in groups]  # the markers the labels name stay visible
    placed = list(marks)
    for point, text, colour in groups:
        start = np.pi / 4 if text.startswith("J") else 5 * np.pi / 4  # joints up-right, thrusters down-left first
        candidates = [(r * np.cos(start + 2 * np.pi * k / DIRECTIONS), r * np.sin(start + 2 * np.pi * k / DIRECTIONS))
                      for r in RINGS for k in range(DIRECTIONS)]
        ann = ax.annotate(text, point, xytext=candidates[0], textcoords="offset points", color=colour,
                          fontsize=fontsize, fontweight="bold", ha="center", va="center", zorder=7,
                          annotation_clip=False, bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.75))
        best = None
        for offset in candidates:
            ann.set_position(offset)
            box = ann.get_window_extent(renderer).expanded(1.08, 1.15)
            inside = frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0 and box.y1 <= frame.y1
            if inside and not any(box.overlaps(b) for b in placed):
                best = offset
                break
        if best is None:  # crowded: the nearest place clear of the other labels, over a marker or the frame
            for offset in candidates:
                ann.set_position(offset)
                box = ann.get_window_extent(renderer).expanded(1.08, 1.15)
                if not any(box.overlaps(b) for b in placed[len(marks):]):
                    best = offset
                    break
        ann.set_position(best if best is not None else candidates[-1])
        placed.append(ann.get_window_extent(renderer))
        artists.append(ann)
    return artists
