"""The hierarchy's rates are exact and its factorisation is the paper's recursion (issue #13).

The compiled hierarchy computes eqs. (8)-(14) as a block LDL^T factorisation and J_bar_dot, G_dot,
J_q^aug_dot and M_dot analytically. Checked here against the literal recursion of projectors (8)-(12),
Richardson-extrapolated central differences along the motion, and Pinocchio (M_dot = C + C^T from
computeCoriolisMatrix, the frame Jacobian rate of computeJointJacobiansTimeVariation). Each task's
J_i_dot is checked in test_hierarchy.py beside its J_i. Fixed seeds.
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import random_state, richardson
from uvms.controller.control_law import TaskGains, TaskReference
from uvms.controller.controller import TaskPriorityController
from uvms.controller.errors import ControllerError
from uvms.controller.hierarchy import hierarchy_terms, prioritize, stack_jacobians
from uvms.controller.motion_terms import motion_terms
from uvms.controller.tasks import (CGMomentumTask, FramePoseTask, FramePositionTask, JointAnglesTask,
                                   LinkPointingTask, jacobian_rate)
from uvms.controller.terms import configuration_terms
from uvms.plant import build_model, coriolis_matrix, damping_matrix, load_vehicle, mass_matrix, to_urdf


def _stacks():
    """(model, tasks): the paper's stack, the space robot's, and one with every kind of task."""
    rigid = build_model(load_vehicle("aiauv-rigid"))
    aiauv = build_model(load_vehicle("aiauv"))  # with added mass: M is not the rigid one
    space = build_model(load_vehicle("space-robot"))
    tail = rigid.vehicle.links[0].name
    return {
        "paper": (rigid, [CGMomentumTask("cg"), FramePoseTask("ee", frame="end_effector", model=rigid),
                          LinkPointingTask("tail", frame=tail, model=rigid)]),
        "space": (space, [CGMomentumTask("cg"), FramePoseTask("ee", frame="end_effector", model=space)]),
        "every-kind": (aiauv, [CGMomentumTask("cg"), FramePositionTask("p", frame="end_effector", model=aiauv),
                               LinkPointingTask("tail", frame=tail, model=aiauv),
                               JointAnglesTask("j", joints=(1, 3, 5), model=aiauv)]),
        "pose-first": (rigid, [FramePoseTask("base", frame=tail, model=rigid),
                               FramePoseTask("ee", frame="end_effector", model=rigid),
                               JointAnglesTask("j", joints=(0, 2), model=rigid)]),
    }


STACKS = _stacks()


def _literal_recursion(M, J_aug, dims):
    """Eqs. (8), (9), (12), (13), (14) as written: projectors N_i, J_bar_i = J_i N_i^T, J_bar_i^{M+}."""
    N_i = np.eye(M.shape[0])
    M_inv = np.linalg.inv(M)
    J_bar, J_bar_inv, M_bar, projectors = np.zeros_like(J_aug), np.zeros_like(J_aug), np.zeros_like(M), []
    r = 0
    for m_i in dims:
        sl = slice(r, r + m_i)
        projectors.append(N_i)
        Jb = J_aug[sl] @ N_i.T  # (8)
        Lam = np.linalg.inv(Jb @ M_inv @ Jb.T)  # (13)
        pinv = M_inv @ Jb.T @ Lam  # J_bar_i^{M+} (12)
        N_i = N_i - Jb.T @ pinv.T  # (9)
        J_bar[sl], J_bar_inv[:, sl], M_bar[sl, sl] = Jb, pinv, Lam
        r += m_i
    return J_bar, J_bar_inv, M_bar, projectors, J_bar @ np.linalg.inv(J_aug)


@pytest.mark.parametrize("stack", sorted(STACKS))
def test_factorisation_equals_the_projector_recursion_of_eqs_8_to_14(stack, rng):
    model, tasks = STACKS[stack]
    dims = tuple(t.dim for t in tasks)
    for _ in range(3):
        xi, zeta = random_state(model, rng, speed=0.3)
        s = configuration_terms(model, xi)
        J_aug = stack_jacobians(tasks, s)
        p = prioritize(s.M, J_aug, dims)
        J_bar, J_bar_inv, M_bar, N, G = _literal_recursion(s.M, J_aug, dims)
        for ours, literal in ((p.J_bar, J_bar), (p.J_bar_inv, J_bar_inv), (p.M_bar, M_bar), (p.G, G)):
            assert np.allclose(ours, literal, rtol=1e-9, atol=1e-9 * np.abs(literal).max())
        for ours, literal in zip(p.N, N):
            assert np.allclose(ours, literal, atol=1e-9 * np.abs(literal).max())
        h = hierarchy_terms(model, tasks, xi, zeta)  # the compiled update's path gives the same
        assert np.allclose(h.p.J_bar, J_bar, rtol=1e-9, atol=1e-9 * np.abs(J_bar).max())
        assert np.allclose(h.p.G, G, rtol=1e-9, atol=1e-9 * np.abs(G).max())


@pytest.mark.parametrize("stack", sorted(STACKS))
def test_J_bar_dot_G_dot_J_aug_dot_and_M_dot_are_the_derivatives_along_the_motion(stack, rng):
    model, tasks = STACKS[stack]
    dims = tuple(t.dim for t in tasks)
    xi, zeta = random_state(model, rng, speed=0.3)
    h = hierarchy_terms(model, tasks, xi, zeta)

    def at(k):
        def f(x):
            s = configuration_terms(model, x)
            J_aug = stack_jacobians(tasks, s)
            p = prioritize(s.M, J_aug, dims)
            return (p.J_bar, p.G, J_aug, s.M)[k]
        return f

    for k, got in enumerate((h.J_bar_dot, h.G_dot, h.J_aug_dot, h.M_dot)):
        reference = richardson(at(k), model, xi, zeta)
        assert np.abs(got - reference).max() < 1e-8 * np.abs(reference).max(), k


def test_joint_space_terms_equal_the_plants_with_added_mass_and_damping(rng):
    model = STACKS["every-kind"][0]
    for _ in range(3):
        xi, zeta = random_state(model, rng)
        s = motion_terms(model, xi, zeta)
        theta = xi[7:]
        for ours, plant in ((s.M, mass_matrix(model, theta)), (s.C, coriolis_matrix(model, theta, zeta)),
                            (s.D, damping_matrix(model, theta, zeta))):
            assert np.allclose(ours, plant, rtol=1e-12, atol=1e-12 * np.abs(plant).max())


def test_M_dot_and_the_frame_jacobian_rate_equal_pinocchios(tmp_path, rng):
    pin = pytest.importorskip("pinocchio")
    vehicle = load_vehicle("aiauv-rigid")
    path = tmp_path / "aiauv-rigid.urdf"
    path.write_text(to_urdf(vehicle))
    pmodel = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    data = pmodel.createData()
    model = build_model(vehicle, added_mass=False, damping=False)
    task = FramePoseTask("ee", frame="end_effector", model=model)
    frame = pmodel.getFrameId("end_effector")
    for _ in range(3):
        xi, zeta = random_state(model, rng)
        q = np.concatenate([xi[0:3], xi[4:7], xi[3:4], xi[7:]])  # Pinocchio: [p; qx qy qz qw; theta]
        C_pin = pin.computeCoriolisMatrix(pmodel, data, q, zeta)  # another C, the same C + C^T = M_dot
        M_dot = motion_terms(model, xi, zeta).M_dot
        assert np.allclose(M_dot, C_pin + C_pin.T, atol=1e-12 * np.abs(M_dot).max())
        pin.computeJointJacobiansTimeVariation(pmodel, data, q, zeta)
        pin.updateFramePlacements(pmodel, data)
        dJ = pin.getFrameJacobianTimeVariation(pmodel, data, frame, pin.LOCAL_WORLD_ALIGNED)
        assert np.allclose(jacobian_rate(task, model, xi, zeta), dJ, atol=1e-12 * np.abs(dJ).max())


def _controller(model, tasks):
    gains = []
    for t in tasks:
        d = 3 if t.kind == "cg-momentum" else t.dim
        gains.append(TaskGains(np.eye(d), 10 * np.eye(d), 20 * np.eye(d), np.eye(3) if t.kind == "cg-momentum" else None))
    return TaskPriorityController(model, tasks, gains)


def _references(model, tasks, xi, rng):
    s = configuration_terms(model, xi)
    refs = [TaskReference(t.value(s), 0.1 * rng.normal(size=t.dim), 0.1 * rng.normal(size=t.dim)) for t in tasks]
    if tasks[0].kind == "cg-momentum":
        refs[0] = TaskReference(refs[0].x + 0.05, np.r_[0.1, 0, 0, 0, 0, 0], np.zeros(6))
    return refs


@pytest.mark.parametrize("stack", sorted(STACKS))
def test_an_update_is_the_law_of_eq_25_on_the_hierarchy_of_its_state(stack, rng):
    """The compiled update against eqs. (25)-(35) and (37)-(38) written out with numpy on the
    hierarchy terms of the same state (``ControlOutput.terms``)."""
    model, tasks = STACKS[stack]
    ctrl = _controller(model, tasks)
    xi, zeta = random_state(model, rng, speed=0.3)
    refs = _references(model, tasks, xi, rng)
    out = ctrl.update(xi, zeta, refs)
    h = out.terms
    p = h.p
    g = ctrl.stacked_gains
    x_tilde = np.concatenate([np.r_[t.error(t.value(h.terms), r.x), np.zeros(3)] if t.kind == "cg-momentum"
                              else t.error(t.value(h.terms), r.x) for t, r in zip(tasks, refs)])
    xd, xdd = np.concatenate([r.xd for r in refs]), np.concatenate([r.xdd for r in refs])
    mu = h.mu.copy()
    if tasks[0].kind == "cg-momentum":
        mu[0:6] = 0.0  # Section 4.1: the first rows of mu v vanish
    F = np.zeros(model.dof)
    for i, si in enumerate(p.slices):
        md_i = mu[si, si] + h.delta[si, si]
        for j, sj in enumerate(p.slices):
            if j != i:
                F[si] += (mu[si, sj] + h.delta[si, sj]) @ h.v[sj]  # (26)-(27)
        xr_dot = xd[si] - g.Lambda[si, si] @ x_tilde[si]  # (32)
        xr_ddot = xdd[si] - g.Lambda[si, si] @ (h.x_dot[si] - xd[si])
        s_i = h.x_dot[si] - xr_dot  # (33)
        F[si] += p.M_bar[si, si] @ xr_ddot + md_i @ xr_dot - g.D[si, si] @ s_i - g.K[si, si] @ x_tilde[si]  # (31)
        for sj in p.slices[:i]:  # gamma_i [x_d_dot; x_d_ddot] (30)
            F[si] += (md_i @ p.G[si, sj] + p.M_bar[si, si] @ h.G_dot[si, sj]) @ xd[sj] + p.M_bar[si, si] @ p.G[si, sj] @ xdd[sj]
        assert np.allclose(out.law.s[i], s_i, atol=1e-9)
    assert np.allclose(out.law.F, F, rtol=1e-9, atol=1e-9 * np.abs(F).max())
    tau = h.terms.g + p.J_bar.T @ F  # (38)
    B, m = h.terms.B, model.m
    tau_thr = B[0:6, 0:m].T @ np.linalg.solve(B[0:6, 0:m] @ B[0:6, 0:m].T, tau[0:6])
    assert np.allclose(out.tau_thr, tau_thr, rtol=1e-9, atol=1e-9 * np.abs(tau_thr).max())
    assert np.allclose(out.tau_joint, tau[6:] - B[6:, 0:m] @ tau_thr, rtol=1e-9, atol=1e-9 * np.abs(tau).max())
    assert set(out.timings) == {"hierarchy", "law", "allocation", "overhead"}


def test_an_update_refuses_a_state_or_references_of_the_wrong_size(rng):
    model, tasks = STACKS["paper"]
    ctrl = _controller(model, tasks)
    xi, zeta = random_state(model, rng)
    refs = _references(model, tasks, xi, rng)
    with pytest.raises(ControllerError, match=r"state: xi and zeta must have 15 and 14 values, got shapes \(14,\)"):
        ctrl.update(xi[:-1], zeta, refs)
    bad = list(refs)
    bad[1] = TaskReference(refs[1].x[:6], refs[1].xd, refs[1].xdd)
    with pytest.raises(ControllerError, match=r"references: task 'ee' takes x_d of 7 values .* got 6, 6, 6"):
        ctrl.update(xi, zeta, bad)
    with pytest.raises(ControllerError, match=r"references: 2 given for 3 tasks"):
        ctrl.update(xi, zeta, refs[:2])
