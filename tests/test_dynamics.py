"""Identities of the equations of motion (1b) on every shipped vehicle, at random states."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import VEHICLES, random_state
from uvms.plant import (T_matrix, bias_forces, coriolis_forces, coriolis_matrix, damping_forces, damping_matrix,
                        forward_dynamics,
                        frame_jacobian, frame_pose, input_matrix, inverse_dynamics, mass_matrix, restoring_forces)
from uvms.plant.kinematics import link_poses


@pytest.mark.parametrize("name", VEHICLES)
def test_mass_matrix_symmetric_positive_definite(models, rng, name):
    model = models[name]
    for _ in range(5):
        xi, _ = random_state(model, rng)
        M = mass_matrix(model, xi[7:])
        assert np.allclose(M, M.T, rtol=0, atol=1e-12 * np.abs(M).max())
        assert np.linalg.eigvalsh(M)[0] > 0


@pytest.mark.parametrize("name", VEHICLES)
def test_aba_equals_crba_forward_dynamics_and_rnea_inverts_it(models, rng, name):
    model = models[name]
    for _ in range(5):
        xi, zeta = random_state(model, rng)
        u = 10 * rng.normal(size=model.m + model.n)
        zeta_dot = forward_dynamics(model, xi, zeta, u)
        M, B = mass_matrix(model, xi[7:]), input_matrix(model, xi[7:])
        expected = np.linalg.solve(M, B @ u - bias_forces(model, xi, zeta))
        assert np.allclose(zeta_dot, expected, rtol=1e-9, atol=1e-9)
        assert np.allclose(inverse_dynamics(model, xi, zeta, zeta_dot), B @ u, rtol=1e-9, atol=1e-8)


@pytest.mark.parametrize("name", VEHICLES)
def test_coriolis_matrix_is_rnea_and_M_dot_minus_2C_is_skew(models, rng, name):
    model = models[name]
    for _ in range(5):
        xi, zeta = random_state(model, rng)
        theta, theta_dot = xi[7:], zeta[6:]
        C = coriolis_matrix(model, theta, zeta)
        assert np.allclose(C @ zeta, coriolis_forces(model, theta, zeta), rtol=1e-10, atol=1e-10)
        h = 1e-6  # M_dot by central differences along theta_dot
        M_dot = (mass_matrix(model, theta + h * theta_dot) - mass_matrix(model, theta - h * theta_dot)) / (2 * h)
        S = M_dot - 2 * C
        assert np.abs(S + S.T).max() < 1e-6 * max(1.0, np.abs(S).max())


@pytest.mark.parametrize("name", VEHICLES)
def test_input_matrix_has_the_block_structure_of_eq_3(models, rng, name):
    model = models[name]
    m, n = model.m, model.n
    xi, _ = random_state(model, rng)
    B = input_matrix(model, xi[7:])
    assert B.shape == (6 + n, m + n)
    assert np.array_equal(B[0:6, m:], np.zeros((6, n)))  # upper-right block is zero
    assert np.array_equal(B[6:, m:], np.eye(n))  # joint torques enter the joints directly
    assert np.linalg.matrix_rank(B[0:6, 0:m]) == 6  # Assumption 1
    if name in ("uvms-heavy", "space-robot"):  # Remark 2: all thrusters on the base, B_theta = 0
        assert np.abs(B[6:, 0:m]).max() < 1e-12


@pytest.mark.parametrize("name", VEHICLES)
def test_frame_jacobian_matches_finite_differences_along_eq_1a(models, rng, name):
    model = models[name]
    xi, zeta = random_state(model, rng)
    frame = "end_effector"
    h = 1e-6
    xi_dot = T_matrix(model, xi) @ zeta  # eq. (1a)
    R0, p0 = frame_pose(model, xi, frame)
    R1, p1 = frame_pose(model, xi + h * xi_dot, frame)
    W = (R1 @ R0.T - R0 @ R1.T) / (2 * h)  # skew part of R_dot R^T
    expected = np.concatenate([(p1 - p0) / h, [W[2, 1], W[0, 2], W[1, 0]]])
    assert np.allclose(frame_jacobian(model, xi, frame) @ zeta, expected, atol=1e-5)


@pytest.mark.parametrize("name", VEHICLES)
def test_restoring_forces_obey_archimedes(models, rng, name):
    """The net world-frame force of g(eta) is the weight minus the buoyancy, for any attitude."""
    model = models[name]
    xi, _ = random_state(model, rng)
    g = restoring_forces(model, xi)
    R, _ = link_poses(model, xi)
    v = model.vehicle
    net_down = v.gravity * (v.total_mass - v.fluid_density * sum(lk.volume for lk in v.links))
    # generalised base force is minus the external force at the base origin in base coordinates
    assert np.allclose(-(R[0] @ g[0:3]), [0, 0, net_down], atol=1e-9 * max(1, v.total_mass))


@pytest.mark.parametrize("name", ["aiauv", "uvms-heavy"])
def test_damping_is_dissipative_and_a_current_drags_the_vehicle_along(models, rng, name):
    model = models[name]
    for _ in range(5):
        xi, zeta = random_state(model, rng)
        assert zeta @ damping_forces(model, xi, zeta) > 0
        D = damping_matrix(model, xi[7:], zeta)
        assert np.allclose(D @ zeta, damping_forces(model, xi, zeta), rtol=1e-10, atol=1e-10)
        assert np.linalg.eigvalsh(D + D.T)[0] > -1e-9  # positive semi-definite
    xi, _ = random_state(model, rng)
    current = np.array([0.3, -0.2, 0.1])
    f = -damping_forces(model, xi, np.zeros(6 + model.n), current)  # force on a vehicle at rest
    R, _ = link_poses(model, xi)
    assert (R[0] @ f[0:3]) @ current > 0
