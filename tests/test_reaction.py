"""Fig. 1's physics (uvms.plant.reaction): with thrusters off and no external force the CG stays while
the joint motion moves the base, and the base moves the more the lighter it is (Section 1)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from uvms.plant import build_model, load_vehicle
from uvms.plant.reaction import perform_joint_motion, same_joint_motion


def _run(model, fixed_base=False, angle=0.6):
    motion = same_joint_motion(model, angle=angle, duration=2.0)
    return motion, perform_joint_motion(model, motion, hold=0.5, fixed_base=fixed_base)


def test_in_space_the_cg_and_the_momentum_stay_to_rounding_while_the_base_moves():
    model = build_model(load_vehicle("space-robot"))  # no gravity, no fluid: no external force at all
    _, free = _run(model)
    assert free.cg_displacement < 1e-9  # momentum conservation: m_tot p_cg_dot = const = 0
    assert np.abs(free.h).max() < 1e-8  # h about the CG, linear and angular, stays zero
    assert free.base_displacement > 0.005 and free.base_rotation > 0.1
    assert free.tracking_error < 1e-3  # the joints did perform the motion
    _, held = _run(model, fixed_base=True)
    assert held.base_displacement == 0.0 and held.cg_displacement > 0.05  # a fixed base lets the CG go


def test_under_water_without_the_fluid_the_cg_stays_up_to_the_net_weight():
    """aiauv's links are each neutrally buoyant: with added mass and damping taken away, no net
    external force acts, and the CG stays although the light base moves by a metre."""
    model = build_model(load_vehicle("aiauv"), added_mass=False, damping=False)
    _, free = _run(model)
    assert free.cg_displacement < 1e-6
    assert free.base_displacement > 0.3
    wet = _run(build_model(load_vehicle("aiauv")))[1]  # the fluid's forces are external to the body
    assert free.cg_displacement < wet.cg_displacement < wet.base_displacement


def _with_base_mass(vehicle, scale: float):
    base = vehicle.links[0]
    light = replace(base, mass=base.mass * scale, inertia_cg=base.inertia_cg * scale)
    return replace(vehicle, links=(light,) + vehicle.links[1:])


def test_the_same_arm_moves_its_base_the_more_the_lighter_the_base():
    v = load_vehicle("space-robot")
    moved = []
    for scale in (1.0, 0.4, 0.1):  # base 500, 200, 50 kg under the same 64 kg arm
        _, r = _run(build_model(_with_base_mass(v, scale)))
        assert r.cg_displacement < 1e-9
        moved.append(r.base_displacement)
    assert moved[0] < moved[1] < moved[2]
    assert moved[2] > 3 * moved[0]


def test_one_joint_motion_for_any_joint_count_respects_the_limits():
    for name, n in (("uvms-heavy", 5), ("space-robot", 6), ("aiauv", 8)):
        model = build_model(load_vehicle(name))
        motion = same_joint_motion(model, angle=0.6)
        assert motion.delta.shape == (n,) and np.all(motion.delta == 0.6)
        theta, theta_dot, _ = motion.at(motion.duration)
        assert np.allclose(theta - motion.theta0, 0.6) and np.allclose(theta_dot, 0.0)
        assert np.allclose(motion.at(0.0)[1], 0.0)  # starts at rest
    model = build_model(load_vehicle("aiauv"))  # limits +-pi/2: from 1.4 rad only 0.9 of the 0.17 rad left
    motion = same_joint_motion(model, angle=0.6, theta0=np.full(8, 1.4))
    assert np.allclose(motion.delta, 0.9 * (np.pi / 2 - 1.4), atol=1e-4)
    with pytest.raises(Exception, match="angle"):
        same_joint_motion(model, angle=-1.0)
