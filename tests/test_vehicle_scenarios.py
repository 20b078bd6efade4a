"""The shipped vehicles beyond the aiauv run closed loop with a scenario that fits them (issue #5):
controller/scenarios/space-robot.toml (no fluid: the controller's model is the plant) and
controller/scenarios/uvms-heavy.toml (the controller's model is uvms-heavy-rigid: no added mass).

Each run is the whole scenario (30 s of simulated time, about 2 s of wall time): the references move
over 0-24 s and hold from 24 s on, so both the tracking and the final convergence are checked."""

from __future__ import annotations

import numpy as np

from uvms.controller.scenario import load_scenario
from uvms.orchestration.run.simulate import simulate
from uvms.plant.spatial import quat_to_rot

HOLD = 24.0  # s: every reference of both scenarios is constant from here on


def _read(out_dir):
    return np.genfromtxt(out_dir / "results.csv", delimiter=",", names=True, deletechars="")


def _norm(data, prefix: str, rows=None) -> np.ndarray:
    cols = [c for c in data.dtype.names if c.startswith(prefix + "[")]
    cols = cols if rows is None else [cols[k] for k in rows]
    return np.linalg.norm(np.column_stack([data[c] for c in cols]), axis=1)


def _at(data, values: np.ndarray, t: float) -> float:
    return float(values[np.searchsorted(data["time"], t)])


def _check_errors_decay_once_the_references_hold(data, tasks):
    # Every closed-loop pole of either scenario has a real part of at least 1.4 /s along the run
    # (their headers), so over 3 s an error shrinks by more than 60 (e^-4.2): a factor 10 per 3 s
    # leaves room for the model error of uvms-heavy, and fails for an unstable or a drifting mode.
    for task in tasks:
        e = _norm(data, f"controller.{task}.error")
        at = {t: _at(data, e, t) for t in (HOLD, HOLD + 3.0, HOLD + 6.0)}
        assert at[HOLD + 3.0] < 0.1 * at[HOLD] and at[HOLD + 6.0] < 0.1 * at[HOLD + 3.0], (task, at)
        assert at[HOLD + 6.0] < 1e-4 * e.max(), (task, at, e.max())


def _check_joints_move_inside_their_limits(data, scen):
    # Feasibility (Assumption 3) is checked on the controller's model before the run; this checks the
    # plant: the arm does move (the end-effector motion is real arm motion, not a base motion) and
    # stays 0.1 rad inside every joint limit.
    theta = np.column_stack([data[f"plant.theta[{k + 1}]"] for k in range(scen.plant_vehicle.n)])
    lo = np.array([j.limits[0] for j in scen.plant_vehicle.joints])
    hi = np.array([j.limits[1] for j in scen.plant_vehicle.joints])
    assert (theta.min(axis=0) > lo + 0.1).all() and (theta.max(axis=0) < hi - 0.1).all()
    assert np.abs(theta - scen.theta0).max() > 0.3


def _base_rotation_deg(data) -> np.ndarray:
    q = np.column_stack([data[f"plant.q[{k}]"] for k in (1, 2, 3, 4)])
    R0 = quat_to_rot(np.ascontiguousarray(q[0]))
    c = [(np.trace(R0.T @ quat_to_rot(np.ascontiguousarray(qq))) - 1.0) / 2.0 for qq in q]
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def test_space_robot_tracks_with_only_the_sampling_error_and_the_base_only_reacts(tmp_path):
    scen = load_scenario("space-robot")
    assert scen.plant_vehicle.name == scen.controller_vehicle.name == "space-robot"  # no fluid: exact model
    s = simulate(scen, tmp_path, stop=30.0).summary
    assert s["complete"] and s["saturation_count"] == 0
    # The model is the plant, so the only error is that of the sampled loop: one control step of
    # delay with inputs held, O(step) relative to the motion (3e-5 m measured at 0.01 s, twice that
    # at 0.02 s). Any modelling or feedforward error in the hierarchy would show as millimetres.
    assert s["cg_error_after"] < 2e-4
    assert s["task_error_max"]["ee"] < 2e-4  # position (m) and orientation (rad) together
    data = _read(tmp_path)
    # Task 1 holds the total rotational momentum at zero: the arm and the base exchange momentum
    # (the base, 83.3 kg m^2 about each axis, turns at up to about 0.045 rad/s), but the thrusters
    # add none. What remains is required to be a thousandth of the exchanged momentum.
    h_rot = _norm(data, "controller.cg.s", rows=(3, 4, 5))
    omega_base = _norm(data, "plant.nu", rows=(3, 4, 5))
    assert h_rot.max() < 1e-3 * 83.3 * omega_base.max(), (h_rot.max(), omega_base.max())
    # With zero momentum the base's rotation is the arm's reaction alone, and the end effector
    # retraces its path (out over 4-14 s, back over 14-24 s): the base turns by degrees and comes
    # back (14 degrees and 5e-4 degrees measured). Thrusters torquing the base would leave an offset.
    rot = _base_rotation_deg(data)
    assert rot.max() > 5.0 and rot[-1] < 0.05, (rot.max(), rot[-1])
    _check_errors_decay_once_the_references_hold(data, ("cg", "ee"))
    _check_joints_move_inside_their_limits(data, scen)


def test_uvms_heavy_with_a_rigid_controller_model_holds_the_cg_within_millimetres(tmp_path):
    scen = load_scenario("uvms-heavy")
    assert scen.plant_vehicle.name == "uvms-heavy" and scen.controller_vehicle.name == "uvms-heavy-rigid"
    assert all((lk.added_mass == 0).all() for lk in scen.controller_vehicle.links)  # Assumption 4
    assert scen.plant_vehicle.links[0].added_mass[2, 2] > 300.0  # the plant's base: a large model error
    s = simulate(scen, tmp_path, stop=30.0).summary
    assert s["complete"] and s["saturation_count"] == 0
    # The plant's added mass is an unmodelled force of order M_A a on the CG task: at most about
    # 143.5 kg x 0.029 m/s^2 = 4 N (surge, at the peak acceleration of the 2 m min-jerk transfer over
    # 20 s), which K = 2000 N/m turns into about 2 mm (1.85 mm measured). 5 mm leaves margin; with
    # uvms-heavy itself as the controller's model the CG task is inconsistent and misses by 80 mm.
    assert s["cg_error_after"] < 5e-3
    errors = s["task_error_max"]
    assert errors["ee"] < 0.02  # m, against a 0.47 m motion relative to the CG (7 mm measured)
    assert errors["pointing"] < 0.05  # rad (0.022 measured)
    data = _read(tmp_path)
    # The momentum the controller holds (on its rigid model) stays small against the locked
    # rotational inertia of 41-106 kg m^2: 0.13 kg m^2/s measured, 0.2 deg/s for the whole vehicle.
    h_rot = _norm(data, "controller.cg.s", rows=(3, 4, 5))
    assert h_rot.max() < 0.3
    _check_errors_decay_once_the_references_hold(data, ("cg", "ee", "pointing"))
    _check_joints_move_inside_their_limits(data, scen)
