"""The uvms-cosim command line for vehicles and the open-loop main job."""

from __future__ import annotations

import json

import pytest

from uvms.orchestration.cli import main


def test_vehicle_list_and_info(capsys):
    assert main(["vehicle", "list"]) == 0
    out = capsys.readouterr().out
    for name in ("aiauv", "aiauv-rigid", "space-robot", "uvms-heavy"):
        assert name in out
    assert main(["vehicle", "info", "aiauv"]) == 0
    out = capsys.readouterr().out
    assert "8 joints, 9 thrusters, 14 DOF" in out and "end_effector" in out


def test_vehicle_urdf_writes_a_file(tmp_path, capsys):
    out = tmp_path / "aiauv.urdf"
    assert main(["vehicle", "urdf", "aiauv", "-o", str(out)]) == 0
    text = out.read_text()
    assert text.count("<joint ") == 9 and 'type="revolute"' in text  # 8 joints + the end-effector frame


def test_urdf_to_an_unwritable_place_is_one_line(tmp_path, capsys):
    assert main(["vehicle", "urdf", "aiauv", "-o", str(tmp_path / "no" / "such" / "dir.urdf")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "cannot be written" in err and "\n" not in err


def test_open_loop_summary_moves_forward_under_tail_thrust(capsys):
    assert main(["open-loop", "aiauv", "--stop", "2", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["duration_s"] == pytest.approx(2.0)
    assert summary["base_position_m"][0] > 0.1  # tail thrusters push along +x
    assert abs(summary["cg_displacement_m"][1]) < 1e-9  # symmetric thrust: no sideways motion


@pytest.mark.parametrize("args,message", [
    (["open-loop", "aiauv", "--stop", "-1"], "--stop: must be positive"),
    (["open-loop", "aiauv", "--thrust", "nothere=3"], "has no thruster 'nothere'"),
    (["open-loop", "aiauv", "--thrust", "tail_port=lots"], "must be a number"),
    (["vehicle", "info", "nonesuch"], "no shipped vehicle of that name"),
])
def test_user_errors_exit_2_with_one_line(capsys, args, message):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
