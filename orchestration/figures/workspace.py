"""``uvms-cosim workspace``: sections of the workspace with the CG held against the fixed-base one,
and whether a scenario's end-effector reference stays inside (the computation: uvms.plant.workspace).

Everything is drawn in the base's axes with the base at the origin in its start configuration: the
fixed-base workspace as it is, the CG-relative sets about the CG of that configuration.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402
from matplotlib.patches import Patch, Wedge  # noqa: E402

from uvms.plant import Model, UvmsError  # noqa: E402
from uvms.plant.spatial import quat_to_rot  # noqa: E402
from uvms.plant.workspace import Workspace  # noqa: E402

from .drawing import VIEWS, draw_body, setup_view  # noqa: E402
from .files import save  # noqa: E402
from .scene import body_scene, configuration  # noqa: E402

FIXED, KEPT, PIW = "tab:blue", "tab:green", "tab:orange"


@dataclass(frozen=True)
class ReferenceCheck:
    """A scenario's frame reference relative to its CG reference, against the workspaces."""

    scenario: str
    t: np.ndarray
    r_cg: np.ndarray  # p_frame_d - p_cg_d in the base's start axes, per sample
    r_fixed: np.ndarray  # p_frame_d relative to the base's start pose, base axes
    in_piw: np.ndarray
    in_kept: np.ndarray  # in W_cg with the base attitude kept at its start
    in_fixed: np.ndarray

    def summary(self) -> dict:
        def first_out(inside):
            return None if inside.all() else float(self.t[np.argmin(inside)])
        rho = np.linalg.norm(self.r_cg, axis=1)
        return {"scenario": self.scenario, "samples": len(self.t), "distance_from_cg_m": [float(rho.min()), float(rho.max())],
                "inside_piw": bool(self.in_piw.all()), "first_time_outside_piw_s": first_out(self.in_piw),
                "fraction_inside_piw": float(self.in_piw.mean()),
                "inside_cg_held_base_attitude_kept": bool(self.in_kept.all()),
                "inside_fixed_base_at_start_pose": bool(self.in_fixed.all()),
                "first_time_outside_fixed_base_s": first_out(self.in_fixed)}


def check_scenario(ws: Workspace, scenario, dt: float = 0.05) -> ReferenceCheck:
    """Sample the scenario's CG and frame references every ``dt`` seconds and test them."""
    from uvms.controller.scenario import build_controller

    controller, trajectories = build_controller(scenario)
    tasks = controller.tasks
    cg = [k for k, t in enumerate(tasks) if t.kind == "cg-momentum"]
    frame = [k for k, t in enumerate(tasks) if t.kind in ("frame-pose", "frame-position")
             and getattr(t, "frame", None) == ws.frame]
    if not cg or not frame:
        raise UvmsError(f"{scenario.source}: --scenario needs a cg-momentum task and a frame-pose or frame-position "
                        f"task of the frame {ws.frame!r}")
    t = np.arange(0.0, scenario.duration + 1e-9, dt)
    p_cg = np.array([trajectories[cg[0]].at(s).x[0:3] for s in t])
    p_frame = np.array([trajectories[frame[0]].at(s).x[0:3] for s in t])
    R0 = quat_to_rot(np.ascontiguousarray(scenario.q0))
    r_cg = (p_frame - p_cg) @ R0  # rows R0^T (p_frame - p_cg)
    r_fixed = (p_frame - scenario.p0) @ R0
    return ReferenceCheck(scenario.name, t, r_cg, r_fixed, ws.in_piw(r_cg), ws.cg_relative.contains(r_cg),
                          ws.fixed.contains(r_fixed))


def draw_workspace(model: Model, ws: Workspace, out_dir: str | Path, theta0: np.ndarray | None = None,
                   check: ReferenceCheck | None = None, cross_check: dict | None = None) -> list[Path]:
    """Write OUT/workspace.png (sections through the start configuration's CG) and OUT/workspace.json."""
    out = Path(out_dir)
    scene = body_scene(model, configuration(model, theta0))
    c = scene.cg
    fig, axes = plt.subplots(1, 3, figsize=(16, 6))
    for ax, view in zip(axes, ("side", "top", "rear")):
        i, j = VIEWS[view]
        k = 3 - i - j
        setup_view(ax, view)
        _section(ax, ws.fixed.section(k, c[k]), FIXED, 0.25)
        lo0, hi0, lo1, hi1 = _section(ax, ws.cg_relative.section(k, 0.0), KEPT, 0.35, shift=(c[i], c[j]))
        for r_in, r_out in ws.piw_intervals:
            ax.add_patch(Wedge((c[i], c[j]), r_out, 0, 360, width=r_out - r_in, facecolor=PIW, alpha=0.55,
                               edgecolor="none", zorder=1.5))
        draw_body(ax, scene, view, alpha=0.9, zorder=3)
        ax.plot(c[i], c[j], "o", color="tab:red", markersize=5, zorder=4)
        if check is not None:
            path = check.r_cg + c
            ax.plot(path[:, i], path[:, j], color="k", linewidth=1.0, zorder=5)
            outside = ~check.in_piw
            if outside.any():
                ax.plot(path[outside, i], path[outside, j], ".", color="tab:red", markersize=3, zorder=6)
        fx = ws.fixed.section(k, c[k])[1]
        ax.set_xlim(min(fx[0], lo0), max(fx[1], hi0))
        ax.set_ylim(max(fx[3], hi1), min(fx[2], lo1))
        ax.set_title(f"{view} section through the CG ({'xyz'[k]} = {c[k]:.2f} m)", fontsize=9)
    handles = [Patch(color=FIXED, alpha=0.4, label=f"base fixed: {ws.volume_fixed:.3g} m³"),
               Patch(color=KEPT, alpha=0.5, label=f"CG held, base attitude kept: {ws.cg_relative.volume:.3g} m³"),
               Patch(color=PIW, alpha=0.7, label=f"CG held, any attitude (PIW): {ws.volume_piw:.3g} m³")]
    if check is not None:
        handles.append(plt.Line2D([], [], color="k", label=f"{check.scenario}: end-effector reference about the CG"))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=9)
    fig.suptitle(f"{ws.vehicle}: workspace of {ws.frame!r}, kinematics only; PIW / fixed = {ws.ratio:.3f} "
                 f"(voxels of {ws.resolution:.3g} m)", fontsize=11)
    fig.tight_layout(rect=(0, 0.08, 1, 0.95))
    paths = [save(fig, out / "workspace.png")]
    doc = ws.summary()
    doc["start_theta_rad"] = [float(x) for x in (np.zeros(model.n) if theta0 is None else theta0)]
    if cross_check is not None:
        doc["cross_check"] = cross_check
    if check is not None:
        doc["scenario_check"] = check.summary()
    try:
        (out / "workspace.json").write_text(json.dumps(doc, indent=2) + "\n")
    except OSError as exc:
        raise UvmsError(f"{out / 'workspace.json'}: cannot be written ({exc.strerror})") from None
    return paths + [out / "workspace.json"]


def _section(ax, section, colour: str, alpha: float, shift=(0.0, 0.0)):
    occupancy, (lo0, hi0, lo1, hi1) = section
    extent = (lo0 + shift[0], hi0 + shift[0], lo1 + shift[1], hi1 + shift[1])
    masked = np.ma.masked_where(~occupancy.T, occupancy.T.astype(float))
    ax.imshow(masked, origin="lower", extent=extent, cmap=ListedColormap([colour]), alpha=alpha, aspect="equal",
              interpolation="nearest", zorder=1)
    return extent


def volume_text(ws: Workspace) -> list[str]:
    """The figures the CLI prints."""
    piw = ", ".join(f"{a:.2f}-{b:.2f} m" for a, b in ws.piw_intervals) or "empty"
    return [f"{ws.vehicle}: workspace of {ws.frame!r} (kinematics only, voxels of {ws.resolution:.3g} m)",
            f"  base fixed                       {ws.volume_fixed:10.4g} m^3",
            f"  CG held, any base attitude (PIW) {ws.volume_piw:10.4g} m^3  radii about the CG: {piw}",
            f"  ratio PIW / fixed                {ws.ratio:10.4g}",
            f"  CG held, base attitude kept      {ws.cg_relative.volume:10.4g} m^3 (ratio {ws.cg_relative.volume / ws.volume_fixed:.3g})",
            f"  CG held, attitude free (shell)   {ws.volume_attitude_free:10.4g} m^3 "
            f"(reach {ws.reach[0]:.2f}-{ws.reach[1]:.2f} m from the CG)"]
