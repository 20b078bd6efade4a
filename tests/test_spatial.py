"""The spatial-algebra operators obey their defining identities ([v; w] order), and the block-wise
transforms of the C core's recursions (plant/core/spatial.h: joint rotations, X m, X^T f, X^T I X)
equal the dense 6x6 products: through the body Jacobians (J_i = X_i J_p + S_i e_i) and M, which CRBA
builds from the composite inertias, against sum_i J_i^T I_i J_i."""

import numpy as np

from uvms.plant import build_model, link_jacobians, link_poses, load_vehicle, mass_matrix
from uvms.plant.kinematics import pose_signals
from uvms.plant.spatial import crf, crm, fbar, quat_rate_matrix, quat_to_rot, rot_axis, rot_to_quat, skew


def test_cross_products_and_fbar(rng):
    m, u, f = rng.normal(size=6), rng.normal(size=6), rng.normal(size=6)
    assert np.allclose(crf(m), -crm(m).T)
    assert np.allclose(crm(m) @ u, np.r_[np.cross(m[3:], u[:3]) + np.cross(m[:3], u[3:]), np.cross(m[3:], u[3:])])
    assert np.allclose(fbar(f) @ m, crf(m) @ f) and np.allclose(fbar(f), -fbar(f).T)
    # power is invariant: (m x u) . f + u . (m x* f) = 0
    assert abs((crm(m) @ u) @ f + u @ (crf(m) @ f)) < 1e-12


def _dense(E: np.ndarray, r: np.ndarray) -> np.ndarray:
    X = np.zeros((6, 6))
    X[0:3, 0:3] = X[3:6, 3:6] = E
    X[0:3, 3:6] = -E @ skew(r)
    return X


def test_the_cores_block_transforms_equal_the_dense_products(rng):
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    R = rot_axis(axis, 0.7)
    assert np.allclose(R @ R.T, np.eye(3)) and np.isclose(np.linalg.det(R), 1) and np.allclose(R @ axis, axis)
    model = build_model(load_vehicle("aiauv"))
    a = model.arrays
    theta = rng.uniform(-1, 1, model.n)
    E = model.core.joint_rotations(theta)
    for i in range(1, model.n + 1):  # E_i = Rot(axis_i, theta_i)^T E_tree_i
        assert np.allclose(E[i], rot_axis(a.axis[i], theta[i - 1]).T @ a.E_tree[i], rtol=0, atol=1e-14)
    X = [_dense(E[i], a.r_tree[i]) for i in range(model.n + 1)]
    m, f = rng.normal(size=6), rng.normal(size=6)
    assert np.isclose((X[1] @ m) @ (np.linalg.inv(X[1]).T @ f), m @ f)  # forces transform by X^{-T}
    J = link_jacobians(model, theta)
    for i in range(1, model.n + 1):  # X m, through the Jacobian recursion
        S = np.zeros((6, 6 + model.n))
        S[3:6, 5 + i] = a.axis[i]
        assert np.allclose(J[i], X[i] @ J[a.parent[i]] + S, rtol=0, atol=1e-12)
    dense = sum(J[i].T @ a.I[i] @ J[i] for i in range(model.n + 1))  # X^T I X and X^T f, through CRBA
    assert np.allclose(mass_matrix(model, theta), dense, rtol=0, atol=1e-10 * np.abs(dense).max())


def test_quaternion_helpers(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    R = quat_to_rot(q)
    assert np.allclose(R @ R.T, np.eye(3)) and np.isclose(np.linalg.det(R), 1)
    assert np.allclose(rot_to_quat(R), q if q[0] >= 0 else -q)
    w = rng.normal(size=3)
    h = 1e-7  # q_dot = T_q w rotates R as R_dot = R w^
    R1 = quat_to_rot((q + h * quat_rate_matrix(q) @ w) / np.linalg.norm(q + h * quat_rate_matrix(q) @ w))
    W = R.T @ (R1 - R) / h
    assert np.allclose([W[2, 1], W[0, 2], W[1, 0]], w, atol=1e-5)
    model = build_model(load_vehicle("space-robot"))  # the core's quaternions (Shepperd, w >= 0) are these
    xi = np.r_[np.zeros(3), q, rng.uniform(-1, 1, model.n)]
    Rs, _ = link_poses(model, xi)
    _, quats, _ = pose_signals(model, xi)
    assert np.allclose(quats, [rot_to_quat(Ri) for Ri in Rs], rtol=0, atol=1e-15)
