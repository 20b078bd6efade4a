"""The spatial-algebra operators obey their defining identities ([v; w] order), and the block-wise
transforms the recursions use equal the dense 6x6 products."""

import numpy as np

from uvms.plant import build_model, load_vehicle
from uvms.plant.rbda import joint_rotations, joint_transforms
from uvms.plant.spatial import (crf, crf6, crm, crm6, fbar, quat_rate_matrix, quat_to_rot, rot_axis, spd_solve6,
                                xforce_t, xinertia_t_add, xmotion)


def test_cross_products_and_fbar(rng):
    m, u, f = rng.normal(size=6), rng.normal(size=6), rng.normal(size=6)
    assert np.allclose(crf(m), -crm(m).T)
    assert np.allclose(crm6(tuple(m), tuple(u)), crm(m) @ u)
    assert np.allclose(crf6(tuple(m), tuple(f)), crf(m) @ f)
    assert np.allclose(fbar(f) @ m, crf(m) @ f) and np.allclose(fbar(f), -fbar(f).T)
    # power is invariant: (m x u) . f + u . (m x* f) = 0
    assert abs((crm(m) @ u) @ f + u @ (crf(m) @ f)) < 1e-12


def test_joint_transforms_preserve_power_and_blockwise_products_equal_dense_ones(rng):
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    R = rot_axis(axis, 0.7)
    assert np.allclose(R @ R.T, np.eye(3)) and np.isclose(np.linalg.det(R), 1) and np.allclose(R @ axis, axis)
    model = build_model(load_vehicle("aiauv"))
    theta = rng.uniform(-1, 1, model.n)
    X, E, r = joint_transforms(model.arrays, theta), joint_rotations(model.arrays, theta), model.arrays.r_tree
    assert np.array_equal(X[:, 0:3, 0:3], E) and np.array_equal(X[:, 3:6, 3:6], E)
    I = rng.normal(size=(6, 6))
    I = I @ I.T
    for i in range(1, model.n + 1):
        m, f = rng.normal(size=6), rng.normal(size=6)
        assert np.isclose((X[i] @ m) @ (np.linalg.inv(X[i]).T @ f), m @ f)  # forces transform by X^{-T}
        assert np.allclose(xmotion(E, r, i, tuple(m)), X[i] @ m, rtol=0, atol=1e-14)
        assert np.allclose(xforce_t(E, r, i, tuple(f)), X[i].T @ f, rtol=0, atol=1e-14)
        out = np.zeros((2, 6, 6))
        xinertia_t_add(out, 1, E, r, i, I, np.empty((6, 3, 3)))
        assert np.allclose(out[1], X[i].T @ I @ X[i], rtol=0, atol=1e-12) and np.array_equal(out[0], np.zeros((6, 6)))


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
