"""DIR/viewer.html: one self-contained page that plays a run in 3-D (rotate, zoom, play/pause, a time
slider), with plotly.js from the plotly Python package inlined: no network, no server.

The page (viewer.html beside this module) takes the motion as JSON: per frame, the body (capsule
axes and box edges as line segments), the thrust arrows, the CG and the end-effector; static, the
references' paths. Its Content-Security-Policy forbids every network request.
"""

from __future__ import annotations

import html
import json
from importlib import resources
from pathlib import Path

import numpy as np

from uvms.plant import UvmsError

from .motion import Motion, bounds
from .scene import arrow_segments

BODY, THRUST, CG, EE, BASE = "#8c8c8c", "#ff7f0e", "#d62728", "#1f77b4", "#303030"


def _xyz(points: np.ndarray) -> list[list]:
    """Three coordinate lists of points (rows), NaN as null (a break in a line), 1 mm rounding."""
    return [[None if not np.isfinite(v) else round(float(v), 3) for v in points[:, i]] for i in range(3)]


def _segments(pairs) -> np.ndarray:
    out = [p for a, b in pairs for p in (a, b, np.full(3, np.nan))]
    return np.array(out).reshape(-1, 3) if out else np.full((1, 3), np.nan)


def motion_json(motion: Motion) -> dict:
    """The page's data: frame times, traces (moving ones with a point list per frame), axis ranges."""
    box = bounds(motion)
    centre, span = box.mean(axis=0), float(np.ptp(box, axis=0).max())
    half = np.maximum(np.ptp(box, axis=0) / 2, 0.35 * span / 2) * 1.05
    arrow = 0.15 * span / motion.thrust_scale
    head = 0.03 * span  # arrowhead length, m
    body, thrust, cg, ee, base = [], [], [], [], []
    for k in range(len(motion.t)):
        s = motion.scene(k)
        body.append(_xyz(_segments([(c.a, c.b) for c in s.capsules] + [e for b in s.boxes for e in b.edges()])))
        if motion.thrust is not None:
            thrust.append(_xyz(_segments([seg for (p, d), f in zip(s.thrusters, motion.thrust[k])
                                          for seg in arrow_segments(p, arrow * f * d, head)])))
        cg.append(_xyz(s.cg[None, :]))
        base.append(_xyz(motion.xi[k][None, 0:3]))
        point = motion.ee(k)
        if point is not None:
            ee.append(_xyz(point[None, :]))
    traces = [{"name": "body", "mode": "lines", "color": BODY, "width": 9, "frames": body}]
    if thrust:
        traces.append({"name": f"thrust ({motion.thrust_scale:.3g} N = {0.15 * span:.2g} m)", "mode": "lines",
                       "color": THRUST, "width": 5, "frames": thrust})
    traces.append({"name": "base link origin", "mode": "markers+text", "color": BASE, "size": 6, "symbol": "square",
                   "text": "base", "frames": base})
    traces.append({"name": "CG", "mode": "markers", "color": CG, "size": 6, "frames": cg})
    if motion.cg_ref is not None:
        traces.append({"name": "CG reference", "mode": "lines", "color": CG, "width": 2, "xyz": _xyz(motion.cg_ref)})
    if ee:
        traces.append({"name": "end-effector", "mode": "markers+text", "color": EE, "size": 6, "symbol": "diamond",
                       "text": "end-effector", "frames": ee})
    if motion.ee_ref is not None:
        traces.append({"name": "end-effector reference", "mode": "lines", "color": EE, "width": 2,
                       "xyz": _xyz(motion.ee_ref)})
    lo, hi = centre - half, centre + half
    return {"title": f"{motion.title}: {motion.t[0]:g}-{motion.t[-1]:g} s", "t": [round(float(x), 6) for x in motion.t],
            "traces": traces, "aspect": (half / half.max()).round(4).tolist(),
            "range": [[round(float(lo[0]), 4), round(float(hi[0]), 4)], [round(float(hi[1]), 4), round(float(lo[1]), 4)],
                      [round(float(hi[2]), 4), round(float(lo[2]), 4)]]}  # y and z reversed: NED, down is down


def write_viewer(motion: Motion, out_dir: str | Path) -> Path:
    """Write OUT/viewer.html."""
    import plotly
    from plotly.offline import get_plotlyjs

    template = (resources.files("uvms.orchestration.figures") / "viewer.html").read_text()
    data = json.dumps(motion_json(motion), separators=(",", ":")).replace("</", "<\\/")
    page = (template.replace("@@TITLE@@", html.escape(motion.title)).replace("@@PLOTLY_VERSION@@", plotly.__version__)
            .replace("@@MOTION@@", data))
    page = page.replace("@@PLOTLY_JS@@", get_plotlyjs().replace("</script", "<\\/script"))  # last: its text is not scanned
    path = Path(out_dir) / "viewer.html"
    try:
        path.write_text(page)
    except OSError as exc:
        raise UvmsError(f"{path}: cannot be written ({exc.strerror})") from None
    return path
