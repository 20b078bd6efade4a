"""Closed loop: exponential convergence with an exact model, errors shrinking with the control step,
and the claims of Section 5 with added mass in the plant only."""

from __future__ import annotations

import json

import numpy as np

from uvms.controller.scenario import load_scenario, scenario_path
from uvms.plant.vehicle import vehicle_path
from uvms.orchestration.run.simulate import simulate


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
    coarse = simulate(scen, step=0.02, stop=24.0, feasibility=False).summary["task_error_max"]
    fine = simulate(scen, step=0.01, stop=24.0, feasibility=False).summary["task_error_max"]
    for task in coarse:
        assert fine[task] < 0.7 * coarse[task], (task, coarse, fine)


def test_added_mass_plant_cg_within_1_cm_errors_bounded_lowest_priority_largest(tmp_path):
    scen = load_scenario("paper")  # plant aiauv (added mass), controller aiauv-rigid (Assumption 4)
    assert scen.plant_vehicle.name == "aiauv" and scen.controller_vehicle.name == "aiauv-rigid"
    s = simulate(scen, tmp_path).summary
    assert s["complete"] and s["cg_error_after"] < 0.01
    errors = s["task_error_max"]
    assert all(np.isfinite(v) and v < 0.05 for v in errors.values()), errors
    parts = s["task_error_max_parts"]
    # Section 5: the lowest-priority task has the largest error (compared in the same units)
    assert errors["tail"] > parts["ee.orientation"]  # rad
    assert parts["ee.position"] > errors["cg"]  # m
    summary = json.loads((tmp_path / "summary.json").read_text())
    for key in ("cg_error_after", "task_error_max", "thruster_energy", "joint_energy", "saturation_count",
                "wall_time_s", "real_time_factor"):
        assert key in summary
    assert summary["thruster_energy"] > 0 and summary["joint_energy"] > 0
    header = (tmp_path / "results.csv").read_text().split("\n", 1)[0].split(",")
    assert header[0] == "time" and "plant.p[1]" in header and "controller.tau_thr[9]" in header
    assert "reference.ee.x_d[7]" in header and "controller.sat_joint[8]" in header


def test_saturation_is_reported_per_actuator_and_clipping_is_an_option(tmp_path):
    text = scenario_path("paper").read_text().replace("convergence_time = 8.0", "convergence_time = 0.5")
    path = tmp_path / "tight.toml"
    path.write_text(text)
    tight = tmp_path / "aiauv-tight.toml"  # thrusters limited to 5 N: the CG transfer saturates them
    tight.write_text(vehicle_path("aiauv").read_text().replace("thrust_max = 35.0", "thrust_max = 5.0"))
    path.write_text(text.replace('vehicle = "aiauv"', f'vehicle = "{tight}"').replace(
        'controller_model = "aiauv-rigid"', f'controller_model = "{tight}"'))
    scen = load_scenario(path)
    s = simulate(scen, stop=2.0, feasibility=False).summary
    per = s["saturation_per_actuator"]
    assert s["saturation_count"] == sum(per.values()) > 0
    assert set(per) == {t.name for t in scen.plant_vehicle.thrusters} | {j.name for j in scen.plant_vehicle.joints}
    clipped = load_scenario(path)
    import dataclasses
    clipped = dataclasses.replace(clipped, clip=True)
    out_dir = tmp_path / "clip"
    simulate(clipped, out_dir, stop=1.0, feasibility=False)
    data = np.genfromtxt(out_dir / "results.csv", delimiter=",", names=True, deletechars="")
    limits = {t.name: t.thrust_max for t in clipped.plant_vehicle.thrusters}
    for k, name in enumerate(limits, start=1):
        assert data[f"controller.tau_thr[{k}]"].max() <= limits[name] + 1e-12


def test_a_base_pose_first_hierarchy_runs_and_has_no_cg_metric(tmp_path):
    text = scenario_path("paper").read_text()
    start = text.index("[[tasks]]\nname = \"cg\"")
    end = text.index("[[tasks]]\nname = \"ee\"")
    base = """[[tasks]]
name = "base"
type = "base-pose"
gains = { Lambda = 1.0, K = 50.0, D = 100.0 }
reference = { type = "hold" }

"""
    joints = """[[tasks]]
name = "tail"
type = "joint-angles"
joints = ["joint1", "joint2"]
gains = { Lambda = 1.0, K = 10.0, D = 10.0 }
reference = { type = "hold" }
"""
    path = tmp_path / "base_first.toml"
    rest = text[end:]
    rest = rest[:rest.index("[[tasks]]\nname = \"tail\"")] + joints
    path.write_text(text[:start] + base + rest)
    s = simulate(load_scenario(path), stop=9.0, feasibility=False).summary
    assert s["cg_error_after"] is None and s["task_error_max"]["base"] < 0.05


def test_same_run_twice_gives_the_same_numbers():
    scen = load_scenario("paper")
    a = simulate(scen, stop=1.0, feasibility=False).summary
    b = simulate(scen, stop=1.0, feasibility=False).summary
    for key in ("thruster_energy", "joint_energy"):
        assert a[key] == b[key]
