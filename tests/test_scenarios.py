"""Scenario files: each bad case gives a one-line error naming the file and field (or time and task)."""

from __future__ import annotations

import pytest

from uvms.controller.errors import InfeasibleError, ScenarioError
from uvms.controller.scenario import load_scenario, scenario_path
from uvms.orchestration.cli import main
from uvms.orchestration.run.simulate import simulate

PAPER = scenario_path("paper").read_text()
TAIL = '''[[tasks]]
name = "tail"
type = "link-pointing"
frame = "link0"
gains = { Lambda = 1.0, K = 10.0, D = 10.0 }
reference = { type = "hold" }
'''

CASES = [
    ("assumption-2", [(TAIL, "")], "tasks: Assumption 2 violated", "sum to 12, but aiauv-rigid has 6 + n = 14 DOF"),
    ("unknown-type", [('type = "link-pointing"', 'type = "wiggle"')], "tasks[tail].type", "'wiggle' is not one of"),
    ("non-finite-gain", [("gains = { Lambda = 1.0, K = 10.0, D = 10.0 }", "gains = { Lambda = 1.0, K = inf, D = 10.0 }")],
     "tasks[tail].gains.K", "must be finite (got inf)"),
    ("nan-point", [("[1.0, 0.5, 0.3]] }\n\n[[tasks]]\nname = \"ee\"", "[1.0, nan, 0.3]] }\n\n[[tasks]]\nname = \"ee\"")],
     "tasks[cg].reference.points[1][1]", "must be finite"),
    ("negative-ramp", [("start = 4.0, stop = 36.0, ramp = 4.0", "start = 4.0, stop = 36.0, ramp = -4.0")],
     "tasks[ee].reference[1].ramp", "less than the minimum of 0"),
    ("initial-beyond-limits", [("theta = [-0.3, -0.8, -1.0", "theta = [-0.3, -0.8, -2.0")], "initial.theta[3]",
     "outside the limits of joint3"),
    ("unknown-frame", [('frame = "link0"', 'frame = "nose"')], "tasks[tail].frame", "no frame 'nose'"),
    ("negative-gain", [("gains = { Lambda = 1.0, K = 10.0, D = 10.0 }", "gains = { Lambda = 1.0, K = -10.0, D = 10.0 }")],
     "tasks[tail].gains.K", "positive definite"),
    ("gain-shape", [("gains = { Lambda = 1.0, K = 10.0, D = 10.0 }", "gains = { Lambda = [1.0, 2.0, 3.0], K = 10.0, D = 10.0 }")],
     "tasks[tail].gains.Lambda", "must be a number, 2 numbers or a 2x2 matrix"),
    ("convergence-past-end", [("convergence_time = 8.0", "convergence_time = 50.0")], "convergence_time",
     "is not before the end"),
    ("cg-not-first", [('type = "frame-pose"', 'type = "cg-momentum"')], "tasks",
     "'ee' (the CG/momentum task) can only be the first task, not task 2"),
    ("bad-times", [("times = [0.0, 20.0], points = [[0.0, 0.0, 0.0], [1.0, 0.5, 0.3]] }\n\n[[tasks]]\nname = \"ee\"",
                    "times = [20.0, 0.0], points = [[0.0, 0.0, 0.0], [1.0, 0.5, 0.3]] }\n\n[[tasks]]\nname = \"ee\"")],
     "tasks[cg].reference.times", "strictly increasing"),
    ("wrong-point-size", [("points = [[0.0, 0.0, 0.0], [1.0, 0.5, 0.3]] }\n\n[[tasks]]\nname = \"ee\"",
                           "points = [[0.0, 0.0], [1.0, 0.5]] }\n\n[[tasks]]\nname = \"ee\"")],
     "tasks[cg].reference.points", "each point takes 3 values"),
    ("unknown-vehicle", [('vehicle = "aiauv"', 'vehicle = "submarine"')], "vehicle", "no shipped vehicle"),
    ("syntax", [('name = "paper"', 'name = "paper')], "syntax", ""),
]


@pytest.mark.parametrize("case,edits,field,reason", CASES, ids=[c[0] for c in CASES])
def test_bad_scenario_gives_one_line_error(tmp_path, case, edits, field, reason):
    text = PAPER
    for old, new in edits:
        assert old in text, f"edit of {case} no longer applies"
        text = text.replace(old, new, 1)
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert msg.startswith(f"bad.toml: {field}") and reason in msg and "\n" not in msg, msg


def test_references_through_a_singularity_are_refused_with_time_and_task(tmp_path):
    text = PAPER.replace("min_singular_value = 0.003", "min_singular_value = 0.003\ncheck_joint_limits = false")
    text = text.replace('reference = { type = "hold" }',
                        'reference = { type = "min-jerk", times = [0.0, 10.0], points = [[0.0, 0.0], [1.5, 0.0]] }')
    path = tmp_path / "singular.toml"
    path.write_text(text)
    scen = load_scenario(path)
    with pytest.raises(InfeasibleError, match=r"singular.toml: t = \d+\.\d\d s: .* task 'tail' \(priority 3\) becomes singular"):
        simulate(scen, tmp_path / "out")
    assert not (tmp_path / "out" / "summary.json").exists()  # refused before any run


def test_references_beyond_the_joint_limits_are_refused(tmp_path):
    text = PAPER.replace('reference = { type = "hold" }',
                         'reference = { type = "min-jerk", times = [0.0, 10.0], points = [[0.0, 0.0], [0.0, 1.2]] }')
    path = tmp_path / "limits.toml"
    path.write_text(text)
    with pytest.raises(InfeasibleError, match=r"limits.toml: t = .* drive joint 'joint\d' to .* outside its limits"):
        simulate(load_scenario(path))


def test_cli_simulate_user_errors_are_one_line(tmp_path, capsys):
    assert main(["simulate", "paper", "--step", "0", "--out", str(tmp_path / "a")]) == 2
    assert "--step: must be a positive number" in capsys.readouterr().err
    assert main(["simulate", "nonesuch"]) == 2
    err = capsys.readouterr().err
    assert "no shipped scenario of that name" in err and err.count("\n") == 1
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["simulate", "paper", "--stop", "0.05", "--out", str(blocker / "sub")]) == 2
    assert "cannot be written" in capsys.readouterr().err
