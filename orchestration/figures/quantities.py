"""A scenario run's task signals as physical quantities: name, unit, component labels, the measured
values and the reference, for Figs. 3 and 5.

A task's columns mix units (a pose is metres and a quaternion; the CG task's velocity is m/s and
kg·m²/s), so each task is split here into quantities of one unit each; the figures put one unit on
an axis. The task kinds come from the run's scenario when it can be loaded, else from the columns'
sizes (docs/interface.md, "Tasks").
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from .runs import Run

log = logging.getLogger(__name__)

XYZ = ("x", "y", "z")
RPY = ("roll", "pitch", "yaw")


@dataclass(frozen=True)
class Quantity:
    task: str
    label: str  # "CG position p_cg"
    unit: str  # "m"
    components: tuple[str, ...]  # ("x", "y", "z")
    values: np.ndarray  # rows x components
    reference: np.ndarray | None  # the same shape, or None


def task_kinds(run: Run, scenario=None) -> dict[str, str]:
    """Task name -> kind (``cg-momentum``, ``frame-pose``, ...): the scenario's, else by column sizes."""
    kinds = {}
    if scenario is not None:
        kinds = {t["name"]: t["type"] for t in scenario.tasks}
    for name in run.tasks:
        if name in kinds:
            continue
        x, s = run.block(f"controller.{name}.x[").shape[1], run.block(f"controller.{name}.s[").shape[1]
        kinds[name] = ("cg-momentum" if (x, s) == (3, 6) else "frame-pose" if x == 7 else
                       "link-pointing" if (x, s) == (2, 2) else "frame-position" if (x, s) == (3, 3)
                       else "joint-angles")
    return kinds


def euler_rpy(q: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (z-y-x, NED) of quaternions q = [w, x, y, z] (rows), unwrapped in time."""
    ok = np.linalg.norm(q, axis=1) > 0.5
    out = np.full((len(q), 3), np.nan)
    if ok.any():
        ypr = Rotation.from_quat(q[ok][:, [1, 2, 3, 0]]).as_euler("ZYX")
        out[ok] = np.unwrap(ypr[:, ::-1], axis=0)
    return out


def _ref(run: Run, name: str, sl: slice) -> np.ndarray | None:
    r = run.block(name)
    return r[:, sl] if r.shape[1] >= sl.stop else None


def task_values(run: Run, name: str, kind: str) -> list[Quantity]:
    """The task's value (and, for the CG task, the rotational momentum) against its reference (Fig. 3)."""
    x, xd = run.block(f"controller.{name}.x["), run.block(f"reference.{name}.x_d[")
    if kind == "cg-momentum":  # x = p_cg; velocity [p_cg_dot; h_rot] (Section 4), h_rot = s_1[3:6]
        s = run.block(f"controller.{name}.s[")
        return [Quantity(name, "CG position p_cg", "m", XYZ, x, xd if xd.shape == x.shape else None),
                Quantity(name, "rotational momentum h_rot", "kg·m²/s", XYZ, s[:, 3:6],
                         _ref(run, f"reference.{name}.xd_d[", slice(3, 6)))]
    if kind in ("frame-pose", "base-pose"):
        ref = xd if xd.shape == x.shape else None
        return [Quantity(name, f"{name} position", "m", XYZ, x[:, 0:3], None if ref is None else ref[:, 0:3]),
                Quantity(name, f"{name} orientation", "rad", RPY, euler_rpy(x[:, 3:7]),
                         None if ref is None else euler_rpy(ref[:, 3:7]))]
    if kind == "frame-position":
        return [Quantity(name, f"{name} position", "m", XYZ, x, xd if xd.shape == x.shape else None)]
    if kind == "link-pointing":
        return [Quantity(name, f"{name} pointing", "rad", ("pitch", "yaw"), x, xd if xd.shape == x.shape else None)]
    labels = tuple(f"joint {k + 1}" for k in range(x.shape[1]))
    return [Quantity(name, f"{name} joint angles", "rad", labels, x, xd if xd.shape == x.shape else None)]


def task_errors(run: Run, name: str, kind: str) -> tuple[list[Quantity], list[Quantity]]:
    """The norms of the tracking error x_tilde and of the sliding variable s (eq. 33), each split by
    unit (Fig. 5: the pose task into translation and rotation, as in the paper)."""
    e, s = run.block(f"controller.{name}.error["), run.block(f"controller.{name}.s[")

    def norm(label, unit, a):
        return Quantity(name, label, unit, ("norm",), np.linalg.norm(a, axis=1)[:, None], None)
    if kind == "cg-momentum":
        return ([norm(f"{name} position", "m", e)],
                [norm(f"{name} velocity part", "m/s", s[:, 0:3]), norm(f"{name} momentum part h_rot", "kg·m²/s", s[:, 3:6])])
    if kind in ("frame-pose", "base-pose"):
        return ([norm(f"{name} translation", "m", e[:, 0:3]), norm(f"{name} rotation", "rad", e[:, 3:6])],
                [norm(f"{name} translation", "m/s", s[:, 0:3]), norm(f"{name} rotation", "rad/s", s[:, 3:6])])
    if kind == "frame-position":
        return [norm(name, "m", e)], [norm(name, "m/s", s)]
    return [norm(name, "rad", e)], [norm(name, "rad/s", s)]
