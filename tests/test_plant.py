"""The plant's interface contract: bad input raises a clear error and leaves the state untouched."""

from __future__ import annotations

import numpy as np
import pytest

from uvms.plant import Plant, StateError


@pytest.fixture
def plant(models):
    p = Plant(models["aiauv"])
    p.set_state(theta=0.1 * np.ones(8), nu=[0.1, 0, 0, 0, 0, 0.02])
    return p


@pytest.mark.parametrize("dt,tau_thr,tau_joint,message", [
    (0.0, np.zeros(9), np.zeros(8), "dt: the interval must be a positive"),
    (-0.01, np.zeros(9), np.zeros(8), "dt: the interval must be a positive"),
    (float("nan"), np.zeros(9), np.zeros(8), "dt: the interval must be a positive"),
    (0.01, np.zeros(8), np.zeros(8), "tau_thr: expected 9 values, got 8"),
    (0.01, np.zeros(9), np.zeros(9), "tau_joint: expected 8 values, got 9"),
    (0.01, np.r_[np.zeros(8), np.nan], np.zeros(8), r"tau_thr\[8\]: must be finite"),
    (0.01, np.zeros(9), np.r_[np.inf, np.zeros(7)], r"tau_joint\[0\]: must be finite"),
    (0.01, "abc", np.zeros(8), "tau_thr: not a vector of numbers"),
])
def test_bad_input_raises_and_leaves_the_state_untouched(plant, dt, tau_thr, tau_joint, message):
    before, t0 = plant.x, plant.time
    with pytest.raises(StateError, match=message):
        plant.advance(dt, tau_thr, tau_joint)
    assert np.array_equal(plant.x, before) and plant.time == t0


def test_bad_state_is_refused(plant):
    before = plant.x
    with pytest.raises(StateError, match=r"theta\[2\]: must be finite"):
        plant.set_state(theta=[0, 0, np.nan, 0, 0, 0, 0, 0])
    with pytest.raises(StateError, match="q: the attitude quaternion must be non-zero"):
        plant.set_state(q=[0, 0, 0, 0])
    with pytest.raises(StateError, match="nu: expected 6 values, got 3"):
        plant.set_state(nu=[1, 2, 3])
    assert np.array_equal(plant.x, before)


def test_divergence_is_reported_with_the_time_and_the_state_kept(plant):
    plant.advance(0.01, np.zeros(9), np.zeros(8))
    before = plant.x
    with pytest.raises(StateError, match=r"t = 0.01 s: the integration diverged"):
        plant.advance(0.01, np.zeros(9), 1e200 * np.ones(8))
    assert np.array_equal(plant.x, before)


def test_accuracy_does_not_depend_on_the_interval_asked_for(models):
    """One 0.1 s call equals ten 0.01 s calls to integration accuracy (substeps <= max_step)."""
    a, b = Plant(models["aiauv"]), Plant(models["aiauv"])
    for p in (a, b):
        p.set_state(theta=0.2 * np.ones(8), nu=[0.3, 0, 0.1, 0, 0.05, 0])
    tau = np.linspace(-5, 5, 9)
    a.advance(0.1, tau, np.ones(8))
    for _ in range(10):
        b.advance(0.01, tau, np.ones(8))
    assert np.abs(a.x - b.x).max() < 1e-8
    assert np.isclose(a.time, b.time)
