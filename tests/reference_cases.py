"""The trajectories and times of the references' golden data (tests/data/make_references_golden.py)."""

from __future__ import annotations

import numpy as np

from uvms.controller import references as R
from uvms.controller.rotations import quat_from_rpy

SCENARIOS = ("paper", "space-robot", "uvms-heavy")
KNOTS = (0.0, 4.0, 8.0, 14.0, 20.0, 24.0, 32.0, 36.0)  # the shipped scenarios' segment times


def times(scen=None, knots=KNOTS) -> list[float]:
    """At least 200 times: the run's grid (every 5th step) or a dense span, every knot exactly, one ulp
    and 1e-9 either side, and times before, after and at +-inf."""
    if scen is not None:
        ts = [k * scen.step for k in range(0, int(round(scen.duration / scen.step)) + 1, 5)]
    else:
        ts = list(np.linspace(min(knots) - 2.0, max(knots) + 2.0, 241))
    for k in knots:
        ts += [k, np.nextafter(k, -np.inf), np.nextafter(k, np.inf), k - 1e-9, k + 1e-9]
    return [float(t) for t in ts] + [-1e3, 1e9, -np.inf, np.inf]


P3 = np.array([[0.0, 0.0, 0.0], [1.0, -0.5, 0.3], [1.2, 2.0, -0.7], [0.3, 0.3, 0.3]])
T4 = np.array([0.0, 2.0, 5.0, 6.5])


def cases() -> dict:
    """name: (trajectory, knots), every kind of trajectory and its branches."""
    q = [quat_from_rpy(r) for r in ([0.1, -0.2, 0.3], [0.5, 0.2, -0.4], [0.5, 0.2, -0.4], [-2.5, 1.0, 3.0],
                                    [0.1, -0.2, 0.3])]
    q[3] = -q[3]  # a keyframe in the other hemisphere
    t5 = np.array([0.0, 3.0, 4.0, 7.5, 9.0])
    periodic = R.Periodic(np.array([1.0, 0.0, -2.0]), np.array([0.2, 0.1, 0.0]), np.array([0.5, 0.25, 0.05]),
                          np.array([0.0, 1.0, 1.5707963267948966]), start=1.0, stop=5.0, ramp=1.0)
    return {
        "min-jerk": (R.MinJerk(T4, P3), tuple(T4)),
        "min-jerk, one segment, late start": (R.MinJerk(np.array([1.3, 20.0]), P3[:2] + 0.1), (1.3, 20.0)),
        "hold": (R.Hold(np.array([0.25, -1.0])), (0.0,)),
        "quintic": (R.Quintic(T4, P3), tuple(T4)),
        "quintic, two points": (R.Quintic(np.array([0.5, 3.0]), P3[1:3]), (0.5, 3.0)),
        "periodic with ramps": (periodic, (1.0, 2.0, 4.0, 5.0)),
        "periodic, no ramp, no stop": (R.Periodic(np.zeros(2), np.array([0.3, 0.1]), np.array([1.5, 0.2]),
                                                  np.array([0.1, 0.0]), start=0.5), (0.5,)),
        "periodic, ramp, no stop": (R.Periodic(np.ones(1), np.array([0.3]), np.array([0.7]), np.array([0.2]),
                                               start=0.5, ramp=2.0), (0.5, 2.5)),
        "sum of three": (R.Sum((R.MinJerk(T4, P3), R.Periodic(np.zeros(3), np.full(3, 0.07), np.full(3, 0.05),
                                                              np.array([0.0, 0.0, 1.57]), 4.0, 36.0, 4.0),
                                R.Hold(np.array([0.5, 0.0, -0.5])))), (0.0, 2.0, 4.0, 5.0, 6.5, 8.0, 32.0, 36.0)),
        "sum of a sum": (R.Sum((R.Sum((R.Quintic(T4, P3), periodic)), R.Hold(np.array([0.1, 0.2, 0.3])))),
                         (0.0, 1.0, 2.0, 5.0, 6.5)),
        "orientation": (R.OrientationMinJerk(t5, np.array(q)), tuple(t5)),
        "orientation, held": (R.OrientationMinJerk(np.array([0.0]), q[1][None, :]), (0.0, 3.0)),
        "orientation, two keyframes, late": (R.OrientationMinJerk(np.array([2.0, 2.5]), np.array(q[:2])), (2.0, 2.5)),
        "orientation, no rotation": (R.OrientationMinJerk(np.array([0.0, 1.0]), np.array([q[1], q[1]])), (0.0, 1.0)),
    }
