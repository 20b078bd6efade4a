"""Closed loop: exponential convergence with an exact model, errors shrinking with the control step,
and the claims of Section 5 with added mass in the plant only."""

from __future__ import annotations

import json

import numpy as np
import pytest

from uvms.controller.scenario import load_scenario
from uvms.orchestration.simulate import simulate


def _errors(out_dir, task: str):
    data = np.genfromtxt(out_dir / "results.csv", delimiter=",", names=True, deletechars="")
    cols = [c for c in data.dtype.names if c.startswith(f"controller.{task}.error[")]
    return data["time"], np.linalg.norm(np.column_stack([data[c] for c in cols]), axis=1)


def test_exact_model_errors_decay_exponentially_to_1e_6_after_the_references_hold(tmp_path):
    scen = load_scenario("paper", plant="aiauv-rigid")  # model = plant, no saturation
    result = simulate(scen, tmp_path, stop=60.0)  # references hold from 36 s on
    assert result.summary["saturation_count"] == 0
    for task in ("cg", "ee", "tail"):
        t, e = _errors(tmp_path, task)
        at = {s: e[np.searchsorted(t, s)] for s in (40.0, 46.0, 52.0, 60.0)}
        assert at[60.0] <= 1e-6, (task, at)
        assert at[46.0] < 0.2 * at[40.0] and at[52.0] < 0.2 * at[46.0], (task, at)  # exponential decay


def test_tracking_errors_while_moving_shrink_when_the_control_step_is_halved():
    scen = load_scenario("paper", plant="aiauv-rigid")
    coarse = simulate(scen, step=0.01, stop=24.0, feasibility=False).summary["task_error_max"]
    fine = simulate(scen, step=0.005, stop=24.0, feasibility=False).summary["task_error_max"]
    for task in coarse:
        assert fine[task] < 0.7 * coarse[task], (task, coarse, fine)


def test_added_mass_plant_cg_within_1_cm_errors_bounded_lowest_priority_largest(tmp_path):
    scen = load_scenario("paper")  # plant aiauv (added mass), controller aiauv-rigid (Assumption 4)
    assert scen.plant_vehicle.name == "aiauv" and scen.controller_vehicle.name == "aiauv-rigid"
    s = simulate(scen, tmp_path).summary
    assert s["complete"] and s["cg_error_after"] < 0.01
    errors = s["task_error_max"]
    assert all(np.isfinite(v) and v < 0.05 for v in errors.values()), errors
    assert errors["tail"] > errors["ee"] and errors["tail"] > errors["cg"]  # Section 5
    summary = json.loads((tmp_path / "summary.json").read_text())
    for key in ("cg_error_after", "task_error_max", "thruster_energy", "joint_energy", "saturation_count",
                "wall_time_s", "real_time_factor"):
        assert key in summary
    assert summary["thruster_energy"] > 0 and summary["joint_energy"] > 0
    header = (tmp_path / "results.csv").read_text().split("\n", 1)[0].split(",")
    assert header[0] == "time" and "plant.p[1]" in header and "controller.tau_thr[9]" in header
    assert "reference.ee.x_d[7]" in header and "controller.sat_joint[8]" in header


def test_same_run_twice_gives_the_same_numbers():
    scen = load_scenario("paper")
    a = simulate(scen, stop=1.0, feasibility=False).summary
    b = simulate(scen, stop=1.0, feasibility=False).summary
    for key in ("thruster_energy", "joint_energy"):
        assert a[key] == b[key]
