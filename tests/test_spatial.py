"""The spatial-algebra operators obey their defining identities ([v; w] order)."""

import numpy as np

from uvms.plant.spatial import (congruence_add, crf, crf_apply_to, crm, crm_apply_to, fbar, joint_xform_to, quat_to_rot,
                                quat_rate_matrix, rot_axis, spd_solve6)


def test_cross_products_and_fbar(rng):
    m, u, f = rng.normal(size=6), rng.normal(size=6), rng.normal(size=6)
    assert np.allclose(crf(m), -crm(m).T)
    out = np.empty(6)
    crm_apply_to(out, m, u)
    assert np.allclose(out, crm(m) @ u)
    crf_apply_to(out, m, f)
    assert np.allclose(out, crf(m) @ f)
    assert np.allclose(fbar(f) @ m, crf(m) @ f) and np.allclose(fbar(f), -fbar(f).T)
    # power is invariant: (m x u) . f + u . (m x* f) = 0
    assert abs((crm(m) @ u) @ f + u @ (crf(m) @ f)) < 1e-12


def test_joint_transform_preserves_power_and_rotations_are_orthonormal(rng):
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    R = rot_axis(axis, 0.7)
    assert np.allclose(R @ R.T, np.eye(3)) and np.isclose(np.linalg.det(R), 1) and np.allclose(R @ axis, axis)
    X = np.empty((6, 6))
    joint_xform_to(X, axis, 0.7, np.eye(3), rng.normal(size=3))
    m, f = rng.normal(size=6), rng.normal(size=6)
    assert np.isclose((X @ m) @ (np.linalg.inv(X).T @ f), m @ f)  # forces transform by X^{-T}
    I = np.diag(rng.uniform(1, 2, 6))
    out = np.zeros((6, 6))
    congruence_add(out, X, I, np.empty((6, 6)))
    assert np.allclose(out, X.T @ I @ X)


def test_quaternion_helpers_and_small_solver(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    R = quat_to_rot(q)
    assert np.allclose(R @ R.T, np.eye(3)) and np.isclose(np.linalg.det(R), 1)
    w = rng.normal(size=3)
    h = 1e-7  # q_dot = T_q w rotates R as R_dot = R w^
    R1 = quat_to_rot((q + h * quat_rate_matrix(q) @ w) / np.linalg.norm(q + h * quat_rate_matrix(q) @ w))
    W = R.T @ (R1 - R) / h
    assert np.allclose([W[2, 1], W[0, 2], W[1, 0]], w, atol=1e-5)
    A = rng.normal(size=(6, 6))
    A = A @ A.T + 6 * np.eye(6)
    b = rng.normal(size=6)
    assert np.allclose(spd_solve6(A, b), np.linalg.solve(A, b))
