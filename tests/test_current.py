"""A plant in a water current (issue #14 §1): Galilean invariance, energy relative to the water, an
accelerating current as apparent gravity, and the two momenta (rigid bodies; with the fluid's impulse)."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import random_state
from uvms.plant import (CurrentProfile, Plant, StateError, bias_forces, build_model, forward_dynamics, input_matrix,
                        inverse_dynamics, link_poses, load_vehicle, mass_matrix, momentum, rigid_body_momentum)
from uvms.plant.hydrodynamics import rigid_inertia
from uvms.plant.spatial import quat_to_rot

CURRENT = np.array([0.5, -0.2, 0.1])


def _relative(x, n, V_c, t):
    """The state seen from the water moving at V_c since t = 0: [p - V_c t; q; theta; nu - R^T V_c; theta_dot]."""
    x = x.copy()
    x[0:3] -= V_c * t
    x[7 + n:10 + n] -= quat_to_rot(np.ascontiguousarray(x[3:7])).T @ V_c
    return x


def _twin_plants(model, rng, current):
    """A plant in still water and one in ``current`` with the same state relative to the water."""
    xi, zeta = random_state(model, rng, speed=0.4)
    still, drifting = Plant(model), Plant(model, current=current)
    still.set_state(p=xi[0:3], q=xi[3:7], theta=xi[7:], nu=zeta[0:6], theta_dot=zeta[6:])
    V0 = current.velocity(0.0) if isinstance(current, CurrentProfile) else np.asarray(current)
    drifting.set_x(still.x)
    drifting.set_state(nu=zeta[0:6] + np.r_[quat_to_rot(xi[3:7]).T @ V0, 0, 0, 0])
    return still, drifting


@pytest.mark.parametrize("name", ["aiauv", "uvms-heavy", "aiauv-rigid"])
def test_drifting_with_a_current_is_moving_in_still_water(models, rng, name):
    """Galilean invariance over a trajectory with inputs: relative to the water, the vehicle in a uniform
    current moves exactly as in still water (added mass, its Coriolis terms, damping all on nu_r)."""
    model = models[name]
    still, drifting = _twin_plants(model, rng, CURRENT)
    n = model.n
    for k in range(150):
        tau_thr, tau_joint = 20 * np.sin(0.1 * k + np.arange(model.m)), 5 * np.cos(0.07 * k + np.arange(n))
        still.advance(0.01, tau_thr, tau_joint)
        drifting.advance(0.01, tau_thr, tau_joint)
        x = still.x
        assert (np.abs(_relative(drifting.x, n, CURRENT, drifting.time) - x) <= 1e-12 * np.maximum(1, np.abs(x))).all()
    assert np.abs(still.zeta).max() > 0.05  # it moved


@pytest.mark.parametrize("name", ["aiauv", "aiauv-rigid"])
def test_at_rest_relative_to_a_current_there_is_no_spurious_moment(models, rng, name):
    """Issue #14: aiauv at rest relative to a 0.5 m/s current had joint accelerations of 0.4 rad/s^2."""
    model = models[name]
    for _ in range(5):
        xi, _ = random_state(model, rng)
        V_c = 0.5 * rng.normal(size=3)
        zeta = np.r_[quat_to_rot(xi[3:7]).T @ V_c, np.zeros(3 + model.n)]  # drifting with the water
        u = np.zeros(model.m + model.n)
        in_current = forward_dynamics(model, xi, zeta, u, current=V_c)
        at_rest = forward_dynamics(model, xi, np.zeros(6 + model.n), u)
        assert np.abs(in_current - at_rest).max() < 1e-12


def _energy_relative_to_water(plant, V_c) -> float:
    """1/2 zeta_r^T M zeta_r (bodies and fluid) + the potential of weight and buoyancy (NED: z down)."""
    model, n = plant.model, plant.model.n
    x_r = _relative(plant.x, n, V_c, plant.time)
    zeta_r = x_r[7 + n:]
    kinetic = 0.5 * zeta_r @ mass_matrix(model, x_r[7:7 + n]) @ zeta_r
    R, o = link_poses(model, x_r[0:7 + n])
    a, g = model.arrays, model.arrays.env[0]
    z_cg = o[:, 2] + np.einsum("ik,ik->i", R[:, 2, :], a.cg)
    z_cb = o[:, 2] + np.einsum("ik,ik->i", R[:, 2, :], a.cb)
    return kinetic - g * np.sum(a.mass * z_cg - a.env[1] * a.volume * z_cb)


def test_energy_relative_to_the_water_never_grows_without_inputs(rng):
    model = build_model(load_vehicle("aiauv"))
    _, plant = _twin_plants(model, rng, CURRENT)
    plant.set_state(theta_dot=0.8 * rng.normal(size=model.n))
    zero_thr, zero_joint = np.zeros(model.m), np.zeros(model.n)
    E = [_energy_relative_to_water(plant, CURRENT)]
    for _ in range(300):
        plant.advance(0.01, zero_thr, zero_joint)
        E.append(_energy_relative_to_water(plant, CURRENT))
    E = np.array(E)
    assert np.diff(E).max() < 1e-9 * E[0]  # never grows (to the integration error)
    assert E[-1] < 0.5 * E[0]  # and damping takes a good part of it


def test_without_damping_the_energy_relative_to_the_water_is_conserved(rng):
    """Kirchhoff's equations in the water's frame: body plus fluid kinetic energy, relative to the water."""
    model = build_model(load_vehicle("aiauv"), damping=False, restoring=False)
    _, plant = _twin_plants(model, rng, CURRENT)
    E0 = _energy_relative_to_water(plant, CURRENT)
    for _ in range(200):
        plant.advance(0.01, np.zeros(model.m), np.zeros(model.n))
    assert abs(_energy_relative_to_water(plant, CURRENT) - E0) < 1e-8 * E0


def test_a_vertically_accelerating_current_is_still_water_under_a_weaker_gravity(rng):
    """In the water's frame, its acceleration a_c adds to gravity on weight and buoyancy alike (the frame's
    inertial force and the Froude-Krylov force), as in a lift: water sinking ever faster at a m/s^2 is
    still water under the gravity g - a."""
    a, T = 1.5, 1.0
    model = build_model(load_vehicle("aiauv"))
    weaker = type(model)(model.vehicle, model.arrays._replace(env=np.array([model.arrays.env[0] - a,
                                                                            model.arrays.env[1]])), True, True, True)
    profile = CurrentProfile([0.0, T], [[0.0, 0.0, 0.0], [0.0, 0.0, a * T]])  # NED: +z is down
    xi, zeta = random_state(model, rng, speed=0.3)
    still, sinking = Plant(weaker), Plant(model, current=profile)
    for p in (still, sinking):
        p.set_state(p=xi[0:3], q=xi[3:7], theta=xi[7:], nu=zeta[0:6], theta_dot=zeta[6:])
    n = model.n
    for k in range(100):
        tau_joint = 3 * np.sin(0.1 * k + np.arange(n))
        still.advance(0.01, np.zeros(model.m), tau_joint)
        sinking.advance(0.01, np.zeros(model.m), tau_joint)
        t = sinking.time
        x_r = sinking.x
        x_r[0:3] -= np.array([0.0, 0.0, 0.5 * a * t * t])  # the water's displacement
        x_r[7 + n:10 + n] -= quat_to_rot(np.ascontiguousarray(x_r[3:7])).T @ profile.velocity(t)
        assert np.abs(x_r - still.x).max() < 1e-11


def test_a_neutrally_buoyant_body_follows_an_accelerating_current(rng):
    """With mass rho V and the CG at the centre of buoyancy in every link, a body at rest in the water
    drifts with it however it accelerates, as a fluid particle does; without the Froude-Krylov force its
    added mass alone would drag it along only partly."""
    base = build_model(load_vehicle("aiauv"))
    a = base.arrays
    mass = a.env[1] * a.volume
    I_rb = np.array([rigid_inertia(m, c, lk.inertia_cg) for m, c, lk in zip(mass, a.cb, base.vehicle.links)])
    model = type(base)(base.vehicle, a._replace(cg=a.cb.copy(), mass=mass, I_rb=I_rb, I=I_rb + (a.I - a.I_rb)),
                       True, True, True)
    profile = CurrentProfile([0.0, 0.5, 1.0], [[0, 0, 0], [0.4, 0.1, 0], [0.2, 0.3, 0.05]])
    plant = Plant(model, current=profile)
    xi, _ = random_state(model, rng)
    plant.set_state(p=xi[0:3], q=xi[3:7], theta=xi[7:])
    for _ in range(120):
        plant.advance(0.01, np.zeros(model.m), np.zeros(model.n))
        R = quat_to_rot(np.ascontiguousarray(plant.xi[3:7]))
        nu_r = plant.zeta[0:3] - R.T @ profile.velocity(plant.time)
        assert np.abs(nu_r).max() < 1e-12 and np.abs(plant.zeta[3:]).max() < 1e-12
    assert np.linalg.norm(plant.zeta[0:3]) > 0.3  # it moves with the water


def test_a_current_profile_is_checked():
    with pytest.raises(StateError, match=r"current.times\[2\]: must be after times\[1\]"):
        CurrentProfile([0.0, 1.0, 1.0], np.zeros((3, 3)))
    with pytest.raises(StateError, match=r"current: expected k times and k x 3 velocities"):
        CurrentProfile([0.0, 1.0], np.zeros((3, 3)))
    with pytest.raises(StateError, match=r"current.velocities\[1\]: must be finite"):
        CurrentProfile([0.0, 1.0], [[0, 0, 0], [np.nan, 0, 0]])
    with pytest.raises(StateError, match=r"current\[1\]: must be finite"):
        Plant(build_model(load_vehicle("space-robot")), current=[0.0, np.inf, 0.0])


def test_kirchhoff_impulse_is_conserved_but_not_the_bodies_momentum(rng):
    """Added mass, still water, no damping or restoring, zero linear impulse: the total momentum with the
    fluid's impulse (h_with_fluid) is conserved; the rigid bodies' own (h_rigid, what the first task
    drives) is not, since the fluid takes part of it. For a rigid model the two are the same."""
    model = build_model(load_vehicle("aiauv"), damping=False, restoring=False)
    plant = Plant(model, max_step=0.0025)
    theta, theta_dot = rng.uniform(-0.8, 0.8, model.n), 0.5 * rng.normal(size=model.n)
    omega = 0.2 * rng.normal(size=3)
    M = mass_matrix(model, theta)
    v = -np.linalg.solve(M[0:3, 0:3], M[0:3, 3:6] @ omega + M[0:3, 6:] @ theta_dot)
    plant.set_state(theta=theta, nu=np.r_[v, omega], theta_dot=theta_dot)
    h0, b0 = momentum(model, plant.xi, plant.zeta), rigid_body_momentum(model, plant.xi, plant.zeta)
    b_max = 0.0
    for _ in range(40):
        plant.advance(0.05, np.zeros(model.m), np.zeros(model.n))
        b_max = max(b_max, np.abs(rigid_body_momentum(model, plant.xi, plant.zeta) - b0).max())
    assert np.allclose(momentum(model, plant.xi, plant.zeta), h0, atol=1e-8 * np.abs(h0).max())
    assert b_max > 0.05 * np.abs(b0).max()
    rigid = build_model(load_vehicle("aiauv-rigid"))
    xi, zeta = random_state(rigid, rng)
    assert np.allclose(momentum(rigid, xi, zeta), rigid_body_momentum(rigid, xi, zeta), rtol=1e-12, atol=1e-12)


def test_the_fluid_impulse_is_carried_by_the_motion_relative_to_the_water(models, rng):
    model = models["aiauv"]
    xi, zeta = random_state(model, rng)
    V_c = rng.normal(size=3)
    drifting = np.r_[quat_to_rot(xi[3:7]).T @ V_c, np.zeros(3 + model.n)]
    # drifting with the water: no fluid impulse, so both momenta are the bodies' m_tot V_c
    h, b = momentum(model, xi, drifting, current=V_c), rigid_body_momentum(model, xi, drifting)
    assert np.allclose(h, b, atol=1e-12) and np.allclose(b[0:3], model.total_mass * V_c)
    # in general: the fluid's part is the still-water fluid impulse of the relative motion
    fluid_still = momentum(model, xi, zeta) - rigid_body_momentum(model, xi, zeta)
    moved = zeta + drifting
    fluid_current = momentum(model, xi, moved, current=V_c) - rigid_body_momentum(model, xi, moved)
    assert np.allclose(fluid_current, fluid_still, atol=1e-10)


@pytest.mark.parametrize("name", ["aiauv", "uvms-heavy"])
def test_the_terms_of_eq_1b_stay_consistent_in_an_accelerating_current(models, rng, name):
    """M zeta_dot + bias = B u, and inverse dynamics inverts forward dynamics, in a current with an
    acceleration (the bias then carries the water's frame terms)."""
    model = models[name]
    for _ in range(3):
        xi, zeta = random_state(model, rng)
        u = 10 * rng.normal(size=model.m + model.n)
        V, a = rng.normal(size=3), rng.normal(size=3)
        zeta_dot = forward_dynamics(model, xi, zeta, u, current=V, current_acceleration=a)
        M, B = mass_matrix(model, xi[7:]), input_matrix(model, xi[7:])
        bias = bias_forces(model, xi, zeta, current=V, current_acceleration=a)
        assert np.allclose(M @ zeta_dot + bias, B @ u, rtol=1e-9, atol=1e-8)
        assert np.allclose(inverse_dynamics(model, xi, zeta, zeta_dot, current=V, current_acceleration=a), B @ u,
                           rtol=1e-9, atol=1e-8)
        still = forward_dynamics(model, xi, zeta, u)
        assert np.abs(zeta_dot - still).max() > 1e-3  # the current matters
