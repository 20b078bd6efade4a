"""Reference trajectories: derivatives consistent with values, boundary conditions, holds."""

from __future__ import annotations

import numpy as np
import pytest

from uvms.controller.references import Hold, MinJerk, OrientationMinJerk, Periodic, Quintic, Sum
from uvms.controller.rotations import orientation_error, quat_from_rpy

TRAJECTORIES = {
    "min-jerk": MinJerk(np.array([0.0, 2.0, 5.0]), np.array([[0.0, 0.0], [1.0, -1.0], [0.5, 2.0]])),
    "quintic": Quintic(np.array([0.0, 2.0, 5.0, 6.0]), np.array([[0.0], [1.0], [0.5], [2.0]])),
    "periodic": Periodic(np.array([1.0, 0.0]), np.array([0.2, 0.1]), np.array([0.5, 0.25]), np.array([0.0, 1.0]),
                         start=1.0, stop=5.0, ramp=1.0),
    "sum": Sum((MinJerk(np.array([0.0, 6.0]), np.array([[0.0, 0.0], [1.0, 1.0]])),
                Periodic(np.zeros(2), np.array([0.1, 0.1]), np.array([0.5, 0.5]), np.array([0.0, 1.57]), 1.0, 5.0, 1.0))),
}


@pytest.mark.parametrize("name", list(TRAJECTORIES))
def test_derivatives_match_finite_differences_and_ends_are_at_rest(name):
    tr = TRAJECTORIES[name]
    h = 1e-6
    for t in np.linspace(0.05, 5.95, 37):
        x_p, xd_p, _ = tr.sample(t + h)
        x_m, xd_m, _ = tr.sample(t - h)
        _, xd, xdd = tr.sample(t)
        assert np.allclose((x_p - x_m) / (2 * h), xd, atol=1e-6)
        assert np.allclose((xd_p - xd_m) / (2 * h), xdd, atol=1e-5)
    for t in (-1.0, 0.0, 7.0, 100.0):
        _, xd, xdd = tr.sample(t)
        assert np.allclose(xd, 0) and np.allclose(xdd, 0)


def test_waypoints_are_reached_at_their_times():
    tr = TRAJECTORIES["min-jerk"]
    for t, p in zip(tr.times, tr.points):
        assert np.allclose(tr.sample(t)[0], p)
    q = TRAJECTORIES["quintic"]
    for t, p in zip(q.times, q.points):
        assert np.allclose(q.sample(t)[0], p)
    assert np.allclose(Hold(np.array([1.0, 2.0])).sample(3.0)[0], [1, 2])


def test_orientation_rates_are_world_angular_velocity_and_acceleration():
    q0 = quat_from_rpy([0.1, -0.2, 0.3])
    tr = OrientationMinJerk(np.array([0.0, 3.0, 4.0]), np.array([q0, quat_from_rpy([0.5, 0.2, -0.4]), q0]))
    h = 1e-6
    for t in np.linspace(0.1, 3.9, 20):
        q_p, w_p, _ = tr.sample(t + h)
        q_m, w_m, _ = tr.sample(t - h)
        _, w, wd = tr.sample(t)
        assert np.allclose(orientation_error(q_p, q_m) / (2 * h), w, atol=1e-6)
        assert np.allclose((w_p - w_m) / (2 * h), wd, atol=1e-5)
    assert np.allclose(tr.sample(3.0)[0], quat_from_rpy([0.5, 0.2, -0.4])) or \
        np.allclose(tr.sample(3.0)[0], -quat_from_rpy([0.5, 0.2, -0.4]))
