"""Fig. 1 of the paper: the same joint motion on a fixed base, a heavy base and light bases.

Four cases, thrusters off: uvms-heavy's arm on a held base (a fixed-base manipulator), then
uvms-heavy, aiauv and space-robot free-floating. Every joint of every vehicle turns by the same angle
on the same min-jerk profile (uvms.plant.reaction.same_joint_motion: one joint motion whatever the
joint count), under a computed-torque servo. The table says how far the base and the CG moved; for
the underwater vehicles also the CG's motion with the fluid taken away (no added mass, no damping),
which separates the fluid's forces from the momentum argument.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from uvms.plant import build_model, load_vehicle  # noqa: E402
from uvms.plant.reaction import Reaction, perform_joint_motion, same_joint_motion  # noqa: E402

from matplotlib.ticker import MaxNLocator  # noqa: E402

from .drawing import draw_body_3d, setup_3d  # noqa: E402
from .files import save  # noqa: E402
from .scene import body_scene  # noqa: E402

CASES = (("fixed base (uvms-heavy's arm)", "uvms-heavy", True), ("uvms-heavy (heavy base)", "uvms-heavy", False),
         ("aiauv (light base)", "aiauv", False), ("space-robot", "space-robot", False))


@dataclass(frozen=True)
class Case:
    label: str
    vehicle: str
    fixed_base: bool
    base_share: float  # base link mass / total mass
    reaction: Reaction
    cg_displacement_no_fluid: float | None  # the same motion without added mass and damping, m (None: base held)

    def row(self) -> dict:
        r = self.reaction
        return {"case": self.label, "vehicle": self.vehicle, "fixed_base": self.fixed_base,
                "base_mass_share": self.base_share, "base_displacement_m": r.base_displacement,
                "base_rotation_deg": float(np.degrees(r.base_rotation)), "cg_displacement_m": r.cg_displacement,
                "cg_displacement_no_fluid_m": self.cg_displacement_no_fluid,
                "joint_tracking_error_rad": r.tracking_error,
                "momentum_drift": None if self.fixed_base else float(np.abs(r.h - r.h[0]).max())}


def run_cases(angle: float = 0.6, duration: float = 4.0, hold: float = 1.0, progress=None) -> list[Case]:
    """Perform the joint motion in the four cases (about a second each)."""
    cases = []
    for k, (label, name, fixed) in enumerate(CASES):
        v = load_vehicle(name)
        model = build_model(v)
        motion = same_joint_motion(model, angle, duration)
        reaction = perform_joint_motion(model, motion, hold=hold, fixed_base=fixed)
        dry = None  # a held base: an external force, no momentum argument
        if not fixed and v.fluid_density > 0:
            dry = perform_joint_motion(build_model(v, added_mass=False, damping=False), motion, hold=hold).cg_displacement
        elif not fixed:  # no fluid to take away
            dry = reaction.cg_displacement
        cases.append(Case(label, name, fixed, v.links[0].mass / v.total_mass, reaction, dry))
        if progress is not None:
            progress(k + 1, len(CASES))
    return cases


def figure1(out_dir: str | Path, angle: float = 0.6, duration: float = 4.0, hold: float = 1.0,
            progress=None) -> tuple[list[Case], list[Path]]:
    """Write OUT/figure1.png (overlaid snapshots and the table) and OUT/figure1.json."""
    out = Path(out_dir)
    cases = run_cases(angle, duration, hold, progress)
    fig = plt.figure(figsize=(16, 7.2))
    grid = fig.add_gridspec(2, 4, height_ratios=[3.2, 1.1])
    for col, case in enumerate(cases):
        ax = fig.add_subplot(grid[0, col], projection="3d")
        _snapshots(ax, case)
    table = fig.add_subplot(grid[1, :])
    table.axis("off")
    head = ["case", "base mass share", "base moved [m]", "base turned [deg]", "CG moved [m]",
            "CG moved, no fluid [m]", "joint tracking error [rad]"]
    body = [[c.label, f"{c.base_share:.3f}", f"{c.reaction.base_displacement:.4f}",
             f"{np.degrees(c.reaction.base_rotation):.1f}", f"{c.reaction.cg_displacement:.3g}",
             "-" if c.cg_displacement_no_fluid is None else f"{c.cg_displacement_no_fluid:.3g}",
             f"{c.reaction.tracking_error:.1e}"] for c in cases]
    tab = table.table(cellText=body, colLabels=head, loc="center", cellLoc="center")
    tab.auto_set_font_size(False)
    tab.set_fontsize(9)
    tab.scale(1, 1.4)
    fig.suptitle(title(cases, angle, duration, hold), fontsize=11)
    table.set_title("The body at five instants, light grey (start) to dark grey (end); black: the path of the base "
                    "origin; red: the path of the CG (dot: start, cross: end).\n'CG moved, no fluid': the same motion "
                    "with added mass and damping taken away; a held base is an external force, so there the CG moves.",
                    fontsize=9)
    fig.tight_layout()
    paths = [save(fig, out / "figure1.png")]
    doc = {"joint_motion": {"angle_rad": angle, "duration_s": duration, "hold_s": hold,
                            "definition": "every joint turns by the same angle (90 % of the room to its upper limit "
                                          "if that is less) on one min-jerk profile; computed-torque servo, "
                                          "thrusters off; the fixed base is held at its start pose"},
           "cases": [c.row() for c in cases]}
    try:
        (out / "figure1.json").write_text(json.dumps(doc, indent=2) + "\n")
    except OSError as exc:
        from uvms.plant.errors import UvmsError
        raise UvmsError(f"{out / 'figure1.json'}: cannot be written ({exc.strerror})") from None
    return cases, paths + [out / "figure1.json"]


def title(cases: list[Case], angle: float, duration: float, hold: float) -> str:
    """The figure's title: the motion, and only what the table shows: how far the CG moved where no
    fluid acts (the momentum argument) against how far the free-floating bases moved."""
    free = [c for c in cases if not c.fixed_base]
    dry = [c.cg_displacement_no_fluid if c.cg_displacement_no_fluid is not None else c.reaction.cg_displacement
           for c in free]
    base = [c.reaction.base_displacement for c in free]
    head = (f"Fig. 1: the same joint motion (every joint +{angle:g} rad, min-jerk over {duration:g} s, then {hold:g} s "
            "held), thrusters off")
    if not free:
        return head
    return (head + f"\nwithout the fluid's forces the CG moved at most {max(dry):.2g} m; the free-floating bases moved "
            f"{min(base):.2g}-{max(base):.3g} m")


def _snapshots(ax, case: Case, count: int = 5) -> None:
    """The body at ``count`` instants of the motion, from light to dark, with the paths of the base
    origin (black) and of the CG (red)."""
    model = build_model(load_vehicle(case.vehicle))
    r = case.reaction
    picks = np.linspace(0, len(r.t) - 1, count).astype(int)
    scenes = [body_scene(model, r.xi[k]) for k in picks]
    pts = np.vstack([s.points() for s in scenes])
    setup_3d(ax, pts, flat=0.5)
    span = float(np.ptp(pts, axis=0).max())
    for n, (k, scene) in enumerate(zip(picks, scenes)):
        shade = 0.8 - 0.6 * n / (count - 1)
        draw_body_3d(ax, scene, span, colour=str(shade), alpha=0.9)
    ax.plot(*r.xi[:, 0:3].T, color="k", linewidth=1.2, label="base origin")
    ax.plot(*r.p_cg.T, color="tab:red", linewidth=1.5, label="CG")
    ax.scatter(*r.p_cg[0], color="tab:red", s=25, depthshade=False)
    ax.scatter(*r.p_cg[-1], color="tab:red", marker="x", s=40, depthshade=False)
    ax.view_init(elev=25, azim=-125)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(4))
    ax.tick_params(labelsize=7)
    v = load_vehicle(case.vehicle)
    dry = "" if case.fixed_base or v.fluid_density == 0 else f"\n({case.cg_displacement_no_fluid:.2g} m without the fluid)"
    ax.set_title(f"{case.label}\nbase moved {r.base_displacement:.3g} m, CG {r.cg_displacement:.2g} m{dry}", fontsize=9)
    ax.legend(fontsize=8, loc="upper left")
