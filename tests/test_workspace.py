"""The workspace with the CG held (uvms.plant.workspace) against the fixed-base one (Section 5):
closed forms on a three-joint arm, the virtual manipulator against the plant's kinematics, the
paper's claim on the aiauv, and the CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from uvms.plant import build_model, load_vehicle
from uvms.plant.workspace import chain_of, compute_workspace, cross_check, frame_positions

THRUSTERS = "".join(f"""
[[thrusters]]
name = "t{k}"
link = "base"
position = {pos}
direction = {d}
""" for k, (pos, d) in enumerate([([0, -0.5, 0], [1, 0, 0]), ([0, 0.5, 0], [1, 0, 0]), ([0, 0, -0.5], [0, 1, 0]),
                                   ([0, 0, 0.5], [0, 1, 0]), ([0.5, 0, 0], [0, 0, 1]), ([-0.5, 0, 0], [0, 0, 1])]))


def arm_vehicle(path, base_mass: float, tip_mass: float, L1=1.0, L2=0.6, elbow=2.0, extra: str = ""):
    """A base with a yaw-pitch-elbow arm whose mass is at its tip (the other arm links nearly
    massless): the fixed-base workspace is the shell |L1 - L2| < r_min <= r <= L1 + L2 about the
    shoulder, with r_min^2 = L1^2 + L2^2 + 2 L1 L2 cos(elbow), and the virtual manipulator is the same
    arm scaled by the base's mass share mu0: the PIW is that shell scaled by mu0."""
    side = max(0.3, (base_mass / 2000.0) ** (1 / 3))  # a base of at most 2000 kg/m^3 (plant/plausibility.py)
    path.write_text(f"""format = "uvms-vehicle"
version = 1
name = "arm3"
description = "three-joint arm with a tip mass (closed-form workspaces)"
base = "base"
[environment]
gravity = 0.0
fluid_density = 0.0
[[links]]
name = "base"
mass = {base_mass}
cg = [0.0, 0.0, 0.0]
inertia = {{ ixx = 1.0, iyy = 1.0, izz = 1.0 }}
geometry = {{ shape = "box", size = [{side}, {side}, {side}], origin = [0.0, 0.0, 0.0] }}
[[links]]
name = "shoulder"
mass = 1e-6
cg = [0.0, 0.0, 0.0]
inertia = {{ ixx = 1e-6, iyy = 1e-6, izz = 1e-6 }}
[[links]]
name = "upper"
mass = 1e-6  # nearly massless: no geometry, so no density to check (plant/plausibility.py)
cg = [{L1 / 2}, 0.0, 0.0]
inertia = {{ ixx = 1e-6, iyy = 1e-6, izz = 1e-6 }}
[[links]]
name = "fore"
mass = {tip_mass}
cg = [{L2}, 0.0, 0.0]
inertia = {{ ixx = 0.01, iyy = 0.01, izz = 0.01 }}
geometry = {{ shape = "cylinder", radius = 0.03, length = {L2}, origin = [0.0, 0.0, 0.0] }}
frames = [ {{ name = "end_effector", position = [{L2}, 0.0, 0.0] }} ]
[[joints]]
name = "yaw"
parent = "base"
child = "shoulder"
axis = [0.0, 0.0, 1.0]
origin = [0.0, 0.0, 0.0]
limits = [-3.14159265, 3.14159265]
[[joints]]
name = "pitch"
parent = "shoulder"
child = "upper"
axis = [0.0, 1.0, 0.0]
origin = [0.0, 0.0, 0.0]
limits = [-3.14159265, 3.14159265]
[[joints]]
name = "elbow"
parent = "upper"
child = "fore"
axis = [0.0, 1.0, 0.0]
origin = [{L1}, 0.0, 0.0]
limits = [{-elbow}, {elbow}]
{extra}{THRUSTERS}""")
    return path


def _shell(r_in, r_out):
    return 4 / 3 * math.pi * (r_out**3 - r_in**3)


@pytest.mark.parametrize("base_mass", [10.0, 1000.0])
def test_volumes_match_the_closed_form_shells(tmp_path, base_mass):
    model = build_model(load_vehicle(arm_vehicle(tmp_path / "arm3.toml", base_mass, 10.0)))
    mu0 = base_mass / model.vehicle.total_mass
    r_min, r_max = math.sqrt(1 + 0.36 + 2 * 0.6 * math.cos(2.0)), 1.6
    ws = compute_workspace(model, resolution=0.04)
    assert ws.volume_fixed == pytest.approx(_shell(r_min, r_max), rel=0.04)
    assert ws.volume_piw == pytest.approx(mu0**3 * _shell(r_min, r_max), rel=0.06)
    (a, b), = ws.piw_intervals  # one shell, about the CG
    assert abs(a - mu0 * r_min) < 1.5 * ws.resolution and abs(b - mu0 * r_max) < 1.5 * ws.resolution
    assert ws.ratio == pytest.approx(mu0**3, rel=0.08)  # smaller, the more so the lighter the base


def test_the_virtual_manipulator_is_the_plants_kinematics(rng):
    """r_c = sum_k R_k V_k (Vafa and Dubowsky) against link_poses and cg_position, every shipped vehicle."""
    for name in ("aiauv", "space-robot", "uvms-heavy"):
        model = build_model(load_vehicle(name))
        chain = chain_of(model)
        lo, hi = np.array([j.limits for j in chain.joints]).T
        thetas = rng.uniform(lo, hi, size=(20, model.n))
        r_b, r_c = frame_positions(model, thetas)
        for theta, b, c in zip(thetas, r_b, r_c):
            pb, pc = chain.positions(theta)
            assert np.abs(pb - b).max() < 1e-12 and np.abs(pc - c).max() < 1e-12, name


def test_the_aiauv_reaches_less_with_the_cg_held_and_the_sweep_misses_no_sampled_configuration():
    model = build_model(load_vehicle("aiauv"))
    ws = compute_workspace(model, resolution=0.25)  # coarse, for time; the README's figures use the default
    assert 0 < ws.volume_piw < ws.cg_relative.volume < ws.volume_fixed  # Section 5: smaller with the CG held
    assert ws.ratio < 0.35
    assert ws.piw_intervals[0][0] == 0.0  # the CG itself is reachable, whatever the attitude
    check = cross_check(model, ws, samples=1500)
    assert check["inside_fixed"] == check["inside_cg"] == 1500
    again = compute_workspace(model, resolution=0.25)  # deterministic: the same numbers twice
    assert (again.volume_fixed, again.volume_piw) == (ws.volume_fixed, ws.volume_piw)


def test_a_branched_vehicle_or_a_missing_frame_is_one_line(tmp_path):
    extra = """[[links]]
name = "fin"
mass = 1.0
cg = [0.0, 0.0, 0.0]
inertia = { ixx = 0.01, iyy = 0.01, izz = 0.01 }
[[joints]]
name = "fin_joint"
parent = "base"
child = "fin"
axis = [1.0, 0.0, 0.0]
origin = [-0.2, 0.0, 0.0]
"""
    model = build_model(load_vehicle(arm_vehicle(tmp_path / "tree.toml", 10.0, 10.0, extra=extra)))
    with pytest.raises(Exception, match="off that path") as err:
        compute_workspace(model, resolution=0.1)
    assert "fin" in str(err.value)
    with pytest.raises(Exception, match="no frame 'gripper'"):
        compute_workspace(build_model(load_vehicle("aiauv")), frame="gripper")


def test_workspace_command_writes_sections_and_checks_the_scenario(tmp_path, capsys):
    from uvms.orchestration.cli import main

    assert main(["workspace", "aiauv", "--resolution", "0.25", "--samples", "200", "--scenario", "paper",
                 "--out", str(tmp_path / "ws")]) == 0
    out = capsys.readouterr().out
    assert "ratio PIW / fixed" in out and "inside the PIW at all times" in out
    doc = json.loads((tmp_path / "ws" / "workspace.json").read_text())
    assert doc["volume_cg_held_piw_m3"] < doc["volume_fixed_base_m3"]
    assert doc["scenario_check"]["inside_piw"] is True  # the paper scenario's travel stays reachable
    assert doc["cross_check"] == {"samples": 200, "seed": 0, "inside_fixed": 200, "inside_cg": 200}
    png = (tmp_path / "ws" / "workspace.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 30_000
    for args, reason in ((["uvms-heavy", "--scenario", "paper"], "not uvms-heavy"),
                         (["aiauv", "--resolution", "-1"], "--resolution")):
        assert main(["workspace", *args, "--out", str(tmp_path / "bad")]) == 2
        err = capsys.readouterr().err
        assert reason in err and err.count("\n") == 1 and "Traceback" not in err
