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


def test_the_published_derived_signals_equal_the_kinematics_they_stand_for():
    """PlantSignals computes the link poses, the CG and both momenta in one compiled call each: the same
    numbers (the quaternions to rounding) as link_poses with rot_to_quat per link, cg_position and the two
    momenta computed alone (here in a current, where the fluid's impulse is taken on the relative velocities)."""
    from uvms.plant import build_model, cg_position, link_poses, load_vehicle, momentum, rigid_body_momentum
    from uvms.plant.signals import PlantSignals
    from uvms.plant.spatial import rot_to_quat

    class Drifting:  # the plant's interface PlantSignals reads: the current
        def current_velocity(self):
            return np.array([0.3, -0.2, 0.1])

    model = build_model(load_vehicle("aiauv"))
    rng = np.random.default_rng(7)
    signals = PlantSignals(model, Drifting())
    for _ in range(3):
        q = rng.normal(size=4)
        xi = np.concatenate([rng.normal(size=3), q / np.linalg.norm(q), rng.uniform(-1, 1, model.n)])
        zeta = rng.normal(size=6 + model.n)
        signals.publish(np.concatenate([xi, zeta]))
        signals.refresh_poses()
        signals.refresh_momentum()
        R, o = link_poses(model, xi)
        for i, (p_link, q_link) in enumerate(signals.links.values()):
            assert np.array_equal(p_link, o[i])
            assert np.allclose(q_link, rot_to_quat(np.ascontiguousarray(R[i])), rtol=0, atol=1e-15)
        assert np.allclose(signals.out["p_cg"], cg_position(model, xi), rtol=0, atol=1e-14)
        assert np.allclose(signals.out["h_rigid"], rigid_body_momentum(model, xi, zeta), rtol=0, atol=1e-12)
        assert np.allclose(signals.out["h_with_fluid"], momentum(model, xi, zeta, [0.3, -0.2, 0.1]), rtol=0, atol=1e-12)
        assert not np.allclose(signals.out["h_with_fluid"], momentum(model, xi, zeta), atol=1e-6)  # the current counts
