"""The paper's structural claims (Section 3-4) at random states, fixed seeds."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import random_state, richardson
from uvms.controller.allocation import allocate, block_pinv
from uvms.controller.control_law import TaskGains, TaskReference
from uvms.controller.controller import TaskPriorityController
from uvms.controller.hierarchy import hierarchy_terms, prioritize, stack_jacobians
from uvms.controller.tasks import (CGMomentumTask, FramePoseTask, FramePositionTask, JointAnglesTask,
                                   LinkPointingTask, jacobian_dot_zeta, jacobian_rate)
from uvms.controller.terms import configuration_terms, retract
from uvms.plant import build_model, frame_jacobian, load_vehicle, mass_matrix


def paper_tasks(model):
    return [CGMomentumTask("cg"), FramePoseTask("ee", frame="end_effector", model=model),
            LinkPointingTask("tail", frame=model.vehicle.links[0].name, model=model)]


def space_tasks(model):
    return [CGMomentumTask("cg"), FramePoseTask("ee", frame="end_effector", model=model)]


@pytest.fixture(scope="module")
def rigid():
    return build_model(load_vehicle("aiauv-rigid"))


@pytest.fixture(scope="module")
def space():
    return build_model(load_vehicle("space-robot"))


def _state(model, rng):
    xi, zeta = random_state(model, rng, speed=0.3)
    return xi, zeta


@pytest.mark.parametrize("which", ["rigid", "space"])
def test_N2_has_the_form_of_eq_19_and_J_bar_is_block_triangular_eq_22(which, rigid, space, rng):
    model = {"rigid": rigid, "space": space}[which]
    tasks = paper_tasks(model) if which == "rigid" else space_tasks(model)
    for _ in range(4):
        xi, _ = _state(model, rng)
        s = configuration_terms(model, xi)
        p = prioritize(s.M, stack_jacobians(tasks, s), tuple(t.dim for t in tasks))
        M = s.M
        Mb, Mbm = M[0:6, 0:6], M[0:6, 6:]
        N2 = np.zeros_like(M)
        N2[6:, 0:6] = -Mbm.T @ np.linalg.inv(Mb)
        N2[6:, 6:] = np.eye(model.n)
        assert np.allclose(p.N[1], N2, atol=1e-9 * np.abs(N2).max())  # eq. (19)
        scale = np.abs(p.J_bar).max()
        assert np.abs(p.J_bar[6:, 0:6]).max() < 1e-9 * scale  # eq. (22): lower-left block zero
        assert np.allclose(p.J_bar @ p.J_bar_inv, np.eye(model.dof), atol=1e-9)  # eq. (12) inverts (11)


def test_M_bar_is_block_diagonal_and_G_lower_block_triangular(rigid, rng):
    tasks = paper_tasks(rigid)
    for _ in range(4):
        xi, zeta = _state(rigid, rng)
        h = hierarchy_terms(rigid, tasks, xi, zeta)
        p = h.p
        M_bar = p.J_bar_inv.T @ h.terms.M @ p.J_bar_inv  # eq. (13)
        off = M_bar.copy()
        for sl in p.slices:
            off[sl, sl] = 0
        assert np.abs(off).max() < 1e-9 * np.abs(M_bar).max()
        assert np.allclose(M_bar, p.M_bar, rtol=1e-9, atol=1e-9 * np.abs(M_bar).max())
        for i, si in enumerate(p.slices):  # eq. (14)-(15)
            assert np.allclose(p.G[si, si], np.eye(si.stop - si.start), atol=1e-9)
            for sj in p.slices[i + 1:]:
                assert np.abs(p.G[si, sj]).max() < 1e-9
        assert np.allclose(p.G @ h.x_dot, h.v, atol=1e-9)  # v = G x_dot^aug


@pytest.mark.parametrize("which", ["rigid", "space"])
def test_second_task_prioritized_jacobian_is_the_generalized_jacobian_matrix(which, rigid, space, rng):
    model = {"rigid": rigid, "space": space}[which]
    tasks = paper_tasks(model) if which == "rigid" else space_tasks(model)
    for _ in range(4):
        xi, _ = _state(model, rng)
        s = configuration_terms(model, xi)
        p = prioritize(s.M, stack_jacobians(tasks, s), tuple(t.dim for t in tasks))
        # independent computation with the plant's public API (eq. 20-21, Umetani and Yoshida 1989)
        J2 = frame_jacobian(model, xi, "end_effector")
        M = mass_matrix(model, xi[7:])
        gjm = J2[:, 6:] - J2[:, 0:6] @ np.linalg.solve(M[0:6, 0:6], M[0:6, 6:])
        assert np.abs(p.J_bar[6:12, 0:6]).max() < 1e-9 * np.abs(gjm).max()
        assert np.allclose(p.J_bar[6:12, 6:], gjm, rtol=1e-9, atol=1e-10 * np.abs(gjm).max())


def test_first_six_rows_of_mu_v_vanish_for_constant_X(rigid, space, rng):
    """Section 4.1: momentum is conserved without external forces, so (mu v)_1 = 0."""
    for model, tasks in ((rigid, paper_tasks(rigid)), (space, space_tasks(space))):
        for _ in range(4):
            xi, zeta = _state(model, rng)
            h = hierarchy_terms(model, tasks, xi, zeta)
            mu_v = h.mu @ h.v
            assert np.abs(mu_v[0:6]).max() < 1e-7 * np.abs(mu_v).max()
            assert np.abs(mu_v[6:]).max() > 1e-3  # the other rows do not vanish in general


def test_J_bar_dot_directional_derivative_error_is_below_1e_8_relative(rigid, rng):
    """hierarchy_terms' J_bar_dot (exact, issue #13) against a Richardson-extrapolated central difference."""
    tasks = paper_tasks(rigid)
    dims = tuple(t.dim for t in tasks)
    xi, zeta = _state(rigid, rng)

    def J_bar_at(x):
        s = configuration_terms(rigid, x)
        return prioritize(s.M, stack_jacobians(tasks, s), dims).J_bar

    def central(hh):
        return (J_bar_at(retract(rigid, xi, zeta, hh)) - J_bar_at(retract(rigid, xi, zeta, -hh))) / (2 * hh)

    hh = 1e-3 / np.abs(zeta).max()
    reference = (4 * central(hh / 2) - central(hh)) / 3  # O(h^4)
    got = hierarchy_terms(rigid, tasks, xi, zeta).J_bar_dot
    assert np.abs(got - reference).max() < 1e-8 * np.abs(reference).max()


def test_cg_task_jacobian_dot_obeys_momentum_conservation(rigid, space, rng):
    """J_1_dot zeta = J_1 M^-1 C zeta: without external forces h is constant (Section 4.1)."""
    from uvms.plant import coriolis_forces
    for model, tasks in ((rigid, paper_tasks(rigid)), (space, space_tasks(space))):
        xi, zeta = _state(model, rng)
        J1 = tasks[0].jacobian(configuration_terms(model, xi))
        expected = J1 @ np.linalg.solve(mass_matrix(model, xi[7:]), coriolis_forces(model, xi[7:], zeta))
        assert np.allclose(jacobian_dot_zeta(tasks[0], model, xi, zeta), expected, atol=1e-7 * np.abs(expected).max())


@pytest.mark.parametrize("task_factory", [
    lambda m: CGMomentumTask("cg"),
    lambda m: FramePoseTask("ee", frame="end_effector", model=m),
    lambda m: FramePositionTask("p", frame="end_effector", model=m),
    lambda m: LinkPointingTask("tail", frame="link0", model=m),
    lambda m: JointAnglesTask("j", joints=(1, 4), model=m),
], ids=["cg", "pose", "position", "pointing", "joints"])
def test_task_jacobians_and_their_rates_are_the_derivatives_of_the_values_and_jacobians(rigid, rng, task_factory):
    task = task_factory(rigid)
    xi, zeta = _state(rigid, rng)
    h = 1e-6
    x_p = task.value(configuration_terms(rigid, retract(rigid, xi, zeta, h)))
    x_m = task.value(configuration_terms(rigid, retract(rigid, xi, zeta, -h)))
    rate = task.error(x_p, x_m) / (2 * h)  # for orientation: 2 vec(q+ q-^-1) / 2h -> omega
    J = task.jacobian(configuration_terms(rigid, xi))
    expected = J @ zeta
    if task.kind == "cg-momentum":
        expected = expected[0:3]  # only p_cg has a value; the momentum rows are checked below
    assert np.allclose(rate, expected, atol=1e-6)
    assert jacobian_dot_zeta(task, rigid, xi, zeta).shape == (task.dim,)
    # J_i_dot (exact, issue #13) against a Richardson-extrapolated central difference of J_i
    reference = richardson(lambda x: task.jacobian(configuration_terms(rigid, x)), rigid, xi, zeta)
    J_dot = jacobian_rate(task, rigid, xi, zeta)
    assert J_dot.shape == (task.dim, rigid.dof)
    assert np.abs(J_dot - reference).max() <= 1e-8 * max(np.abs(reference).max(), 1.0)


def test_cg_task_rows_are_cg_velocity_and_rotational_momentum(rigid, rng):
    from uvms.plant import momentum
    xi, zeta = _state(rigid, rng)
    v1 = CGMomentumTask("cg").jacobian(configuration_terms(rigid, xi)) @ zeta
    h = momentum(rigid, xi, zeta)  # eq. (16)
    assert np.allclose(v1, np.r_[h[0:3] / rigid.total_mass, h[3:6]])  # eq. (17), (23)


def test_block_123_inverse_meets_penrose_1_to_3_and_eq_38(rigid, rng):
    tasks = paper_tasks(rigid)
    m = rigid.m
    for _ in range(4):
        xi, zeta = _state(rigid, rng)
        h = hierarchy_terms(rigid, tasks, xi, zeta)
        B = h.terms.B
        A = np.linalg.inv(h.p.J_bar).T @ B  # J_bar^-T B, lower block-triangular
        assert np.abs(A[0:6, m:]).max() < 1e-9 * np.abs(A).max()
        Ad = block_pinv(A, 6, m)  # eq. (36)
        assert np.allclose(A @ Ad @ A, A, atol=1e-8 * np.abs(A).max())  # Penrose 1
        assert np.allclose(Ad @ A @ Ad, Ad, atol=1e-8 * np.abs(Ad).max())  # Penrose 2
        assert np.allclose((A @ Ad).T, A @ Ad, atol=1e-8)  # Penrose 3
        F = rng.normal(size=rigid.dof)
        u = allocate(B, h.p.J_bar.T @ F, m)  # eq. (38)
        assert np.allclose(u, Ad @ F, atol=1e-8 * np.abs(u).max())
        assert np.allclose(block_pinv(B, 6, m) @ (h.p.J_bar.T @ F), u, atol=1e-8 * np.abs(u).max())


def _controller(model, tasks, ee_gain=50.0, tail_gain=10.0):
    gains = [TaskGains(np.eye(3), 100 * np.eye(3), 200 * np.eye(3), 0.5 * np.eye(3)),
             TaskGains(2 * np.eye(6), ee_gain * np.eye(6), 60 * np.eye(6)),
             TaskGains(np.eye(2), tail_gain * np.eye(2), 10 * np.eye(2))]
    return TaskPriorityController(model, tasks, gains)


def _refs(tasks, model, xi, rng, shift=0.0):
    s = configuration_terms(model, xi)
    out = []
    for t in tasks:
        x = t.value(s)
        if t.kind == "frame-pose":
            x = x.copy()
            x[0:3] += shift
        elif t.kind == "link-pointing":
            x = x + shift
        out.append(TaskReference(x, 0.1 * rng.normal(size=t.dim), 0.1 * rng.normal(size=t.dim)))
    if tasks[0].kind == "cg-momentum":
        out[0] = TaskReference(out[0].x + 0.05, np.r_[0.1, 0, 0, 0, 0, 0], np.zeros(6))
    return out


def test_lower_priority_gains_and_references_do_not_change_the_thrusters(rigid, rng):
    tasks = paper_tasks(rigid)
    xi, zeta = _state(rigid, rng)
    refs = _refs(tasks, rigid, xi, np.random.default_rng(1))
    base = _controller(rigid, tasks).update(xi, zeta, refs)
    other_gains = _controller(rigid, tasks, ee_gain=500.0, tail_gain=1.0).update(xi, zeta, refs)
    other_refs = _refs(tasks, rigid, xi, np.random.default_rng(2), shift=0.3)
    other_refs[0] = refs[0]
    moved = _controller(rigid, tasks).update(xi, zeta, other_refs)
    scale = np.abs(base.tau_thr).max()
    assert np.allclose(other_gains.tau_thr, base.tau_thr, atol=1e-9 * scale)
    assert np.allclose(moved.tau_thr, base.tau_thr, atol=1e-9 * scale)
    assert np.abs(moved.tau_joint - base.tau_joint).max() > 1.0  # the joints do respond


def test_controller_does_not_alter_its_inputs(rigid, rng):
    tasks = paper_tasks(rigid)
    xi, zeta = _state(rigid, rng)
    xi0, zeta0 = xi.copy(), zeta.copy()
    ctrl = _controller(rigid, tasks)
    refs = _refs(tasks, rigid, xi, rng)
    a = ctrl.update(xi, zeta, refs)
    b = ctrl.update(xi, zeta, refs)
    assert np.array_equal(xi, xi0) and np.array_equal(zeta, zeta0)
    assert np.array_equal(a.tau_thr, b.tau_thr) and np.array_equal(a.tau_joint, b.tau_joint)
