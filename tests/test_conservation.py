"""Physical laws over time: energy and momentum conservation, no drift at neutral buoyancy,
integration accuracy independent of the step."""

from __future__ import annotations

import numpy as np
import pytest

from uvms.plant import Plant, build_model, cg_position, load_vehicle, mass_matrix, momentum


def _free_plant(name: str, rng, **kw):
    """A plant with damping and restoring forces off, random joint rates and base spin,
    and the base linear velocity chosen so that the total linear momentum is zero."""
    model = build_model(load_vehicle(name), damping=False, restoring=False, **kw)
    plant = Plant(model, max_step=0.0025)
    n = model.n
    theta = rng.uniform(-0.8, 0.8, n)
    theta_dot, omega = 0.4 * rng.normal(size=n), 0.2 * rng.normal(size=3)
    M = mass_matrix(model, theta)
    v = -np.linalg.solve(M[0:3, 0:3], M[0:3, 3:6] @ omega + M[0:3, 6:] @ theta_dot)
    q = rng.normal(size=4)
    plant.set_state(p=[1, 2, 3], q=q / np.linalg.norm(q), theta=theta, nu=np.r_[v, omega], theta_dot=theta_dot)
    return plant


def _energy(plant) -> float:
    zeta = plant.zeta
    return 0.5 * zeta @ mass_matrix(plant.model, plant.xi[7:]) @ zeta


@pytest.mark.parametrize("name", ["space-robot", "aiauv-rigid"])
def test_energy_momentum_conserved_and_cg_fixed_over_10_s(name, rng):
    plant = _free_plant(name, rng)
    model = plant.model
    E0, h0, cg0 = _energy(plant), momentum(model, plant.xi, plant.zeta), cg_position(model, plant.xi)
    assert np.abs(h0[0:3]).max() < 1e-9 and np.abs(h0[3:6]).max() > 1e-3  # spinning, no drift
    for _ in range(100):
        plant.advance(0.1, np.zeros(model.m), np.zeros(model.n))
    assert abs(_energy(plant) - E0) < 1e-7 * E0
    assert np.allclose(momentum(model, plant.xi, plant.zeta), h0, atol=1e-7 * np.abs(h0).max())
    assert np.linalg.norm(cg_position(model, plant.xi) - cg0) < 1e-7


def test_kirchhoff_energy_conserved_with_added_mass(rng):
    """With added mass (Kirchhoff's equations), kinetic energy of body plus fluid is conserved."""
    plant = _free_plant("aiauv", rng)
    E0 = _energy(plant)
    for _ in range(50):
        plant.advance(0.1, np.zeros(plant.model.m), np.zeros(plant.model.n))
    assert abs(_energy(plant) - E0) < 1e-7 * E0


def test_neutral_buoyancy_at_rest_gives_no_drift():
    model = build_model(load_vehicle("aiauv"))
    plant = Plant(model)
    for _ in range(100):
        plant.advance(0.1, np.zeros(model.m), np.zeros(model.n))
    # the file's masses are rho V to 1e-9 kg: a 1 mg imbalance would drift by about 3e-6 m in 10 s
    assert np.abs(plant.xi[0:3]).max() < 1e-6 and np.abs(plant.zeta).max() < 1e-7
    assert np.allclose(plant.xi[3:7], [1, 0, 0, 0], atol=1e-9)


def test_halving_the_integration_step_changes_a_10_s_trajectory_by_less_than_1e_6(rng):
    model = build_model(load_vehicle("aiauv"))
    tau_thr = rng.uniform(-10, 10, model.m)
    results = []
    for max_step in (Plant.DEFAULT_MAX_STEP, Plant.DEFAULT_MAX_STEP / 2):
        plant = Plant(model, max_step=max_step, current=(0.2, 0.0, 0.05))
        plant.set_state(theta=0.3 * np.sin(np.arange(model.n)), nu=[0.2, 0, 0, 0, 0, 0.05])
        for k in range(1000):
            t = 0.01 * k
            plant.advance(0.01, tau_thr, 5 * np.sin(t + np.arange(model.n)))
        results.append(plant.x)
    assert np.abs(results[0] - results[1]).max() < 1e-6
    assert abs(np.linalg.norm(results[0][3:7]) - 1) < 1e-12
