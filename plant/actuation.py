"""Assumption 1 of the paper: the thrusters span every base wrench, rank B_thr(theta) = 6, checked
on a vehicle before it is used (``load_vehicle`` calls ``check_actuation``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .errors import VehicleError
from .kinematics import link_poses
from .model import build_model

if TYPE_CHECKING:
    from .vehicle import Vehicle


def check_actuation(vehicle: Vehicle, samples: int = 64, seed: int = 0, tol: float = 1e-6) -> None:
    """Assumption 1: rank B_thr(theta) = 6 at zero and at sampled configurations within the limits."""
    if vehicle.m == 0:
        raise VehicleError(vehicle.source, "thrusters", "none given: Assumption 1 (rank B_thr = 6) cannot hold")
    model = build_model(vehicle, added_mass=False, damping=False, restoring=False)  # kinematics only
    rng = np.random.default_rng(seed)
    lo = np.array([j.limits[0] for j in vehicle.joints])
    hi = np.array([j.limits[1] for j in vehicle.joints])
    configs = [np.zeros(vehicle.n)] + [rng.uniform(lo, hi) for _ in range(samples)]
    for theta in configs:
        s = np.linalg.svd(thrust_matrix(model, theta), compute_uv=False)
        if s.size < 6 or s[-1] <= tol * max(s[0], 1.0):
            shown = np.array2string(theta[:8], precision=3, separator=", ")
            if theta.size > 8:
                shown = shown[:-1] + f", ... ({theta.size} joints)]"
            raise VehicleError(vehicle.source, "thrusters",
                               f"Assumption 1 violated: rank B_thr(theta) < 6 at theta = {shown}")


def thrust_matrix(model, theta: np.ndarray) -> np.ndarray:
    """B_thr(theta), the 6 x m base block of B(theta) in eq. (3): column k is thruster k's unit wrench
    [d; r x d] moved to the base frame. From the link poses relative to the base (O(number of links)),
    not from every link's Jacobian as ``dynamics.input_matrix`` computes the whole B (O(links^2))."""
    xi = np.concatenate([np.zeros(3), [1.0, 0.0, 0.0, 0.0], np.asarray(theta, float)])  # base at the origin
    R, o = link_poses(model, xi)
    a = model.arrays
    d = np.einsum("kij,kj->ki", R[a.thr_link], a.thr_dir)  # directions and points in base coordinates
    r = o[a.thr_link] + np.einsum("kij,kj->ki", R[a.thr_link], a.thr_pos)
    return np.vstack([d.T, np.cross(r, d).T])
