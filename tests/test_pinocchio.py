"""M and the rigid-body bias forces equal Pinocchio's crba/rnea on the exported URDF."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import random_state
from uvms.plant import bias_forces, build_model, load_vehicle, mass_matrix, to_urdf

pin = pytest.importorskip("pinocchio")


def _pinocchio_model(vehicle, tmp_path):
    path = tmp_path / f"{vehicle.name}.urdf"
    path.write_text(to_urdf(vehicle))
    model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    model.gravity.linear = np.array([0.0, 0.0, vehicle.gravity])  # NED: gravity along +z
    return model


def _pin_q(xi):
    p, q, theta = xi[0:3], xi[3:7], xi[7:]
    return np.concatenate([p, q[1:4], q[0:1], theta])  # Pinocchio: [x y z qx qy qz qw theta]


@pytest.mark.parametrize("name", ["aiauv-rigid", "space-robot", "uvms-heavy"])
def test_mass_matrix_and_bias_equal_pinocchio(name, tmp_path, rng):
    vehicle = load_vehicle(name)
    pmodel = _pinocchio_model(vehicle, tmp_path)
    data = pmodel.createData()
    assert pmodel.nv == 6 + vehicle.n
    assert [pmodel.names[i] for i in range(2, pmodel.njoints)] == [j.name for j in vehicle.joints]
    # rigid bodies only: no added mass or damping, and no buoyancy (Pinocchio has gravity only)
    ours = build_model(vehicle, added_mass=False, damping=False)
    ours = type(ours)(ours.vehicle, ours.arrays._replace(volume=np.zeros_like(ours.arrays.volume)),
                      False, False, True)
    for _ in range(5):
        xi, zeta = random_state(ours, rng)
        q = _pin_q(xi)
        M_pin = pin.crba(pmodel, data, q)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        assert np.allclose(mass_matrix(ours, xi[7:]), M_pin, rtol=1e-10, atol=1e-10)
        b_pin = pin.rnea(pmodel, data, q, zeta, np.zeros(pmodel.nv))  # C zeta + g
        assert np.allclose(bias_forces(ours, xi, zeta), b_pin, rtol=1e-10, atol=1e-9)


def test_urdf_names_frames_and_limits(tmp_path):
    vehicle = load_vehicle("aiauv")
    pmodel = _pinocchio_model(vehicle, tmp_path)
    assert pmodel.existFrame("end_effector")
    assert np.allclose(pmodel.effortLimit[6:], [j.torque_limit for j in vehicle.joints])
    assert np.isclose(sum(i.mass for i in pmodel.inertias), vehicle.total_mass)
