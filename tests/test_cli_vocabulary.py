"""One command-line vocabulary (issue #21): --plant, --stop and the scenario positional everywhere, the
old spellings still working for this release with one notice, --version, scenario list / info, and
printed summaries that carry units."""

from __future__ import annotations

import json
from importlib.metadata import version

import click
import pytest

from uvms.controller.scenario import shipped_scenarios
from uvms.orchestration.cli import cli, main
from uvms.orchestration.cli.summaries import metrics_lines

NOTICE = "is deprecated, use"


def _commands(group: click.Group, prefix: str = ""):
    for name, command in group.commands.items():
        yield f"{prefix}{name}", command
        if isinstance(command, click.Group):
            yield from _commands(command, f"{prefix}{name} ")


def test_no_command_offers_the_old_words():
    """--vehicle and --duration are gone from every command's visible options; the plant is --plant,
    the end time --stop, and a command run on a scenario takes it as its argument (draw and workspace
    take --scenario as a secondary input: the shape, the reference to check)."""
    seen = set()
    for name, command in _commands(cli):
        visible = {o for p in command.params if isinstance(p, click.Option) and not p.hidden for o in p.opts}
        assert not visible & {"--vehicle", "--duration"}, (name, visible)
        seen |= visible
        arguments = {p.name for p in command.params if isinstance(p, click.Argument)}
        if name in ("simulate", "build", "compare"):
            assert "scenario" in arguments, name
    assert {"--plant", "--stop"} <= seen


def test_version_and_scenario_commands(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"uvms-cosim {version('uvms-cosim')}"
    assert main(["scenario", "list"]) == 0
    listed = [line.split()[0] for line in capsys.readouterr().out.splitlines()]
    assert listed == shipped_scenarios() and "paper" in listed
    assert main(["scenario", "info", "paper"]) == 0
    out = capsys.readouterr().out
    assert "plant aiauv, controller model aiauv-rigid" in out and "convergence time 8 s" in out
    assert "1. cg" in out and "cg-momentum (m)" in out and "frame-pose of end_effector (m, rad)" in out
    assert main(["scenario", "info", "paperr"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "paperr: name: no shipped scenario" in err


def test_an_old_spelling_works_with_one_notice(capsys):
    assert main(["open-loop", "aiauv", "--stop", "0.05", "--json"]) == 0
    new = json.loads(capsys.readouterr().out)
    assert main(["open-loop", "aiauv", "--duration", "0.05", "--json"]) == 0
    captured = capsys.readouterr()
    old = json.loads(captured.out)
    assert old["duration_s"] == new["duration_s"] == pytest.approx(0.05)
    assert captured.err == "warning: --duration is deprecated, use --stop (the old spelling goes after this release)\n"
    # an error under the old spelling names the option as the user spelt it
    assert main(["open-loop", "aiauv", "--duration", "-1"]) == 2
    assert capsys.readouterr().err.splitlines()[1] == "error: --duration: must be positive (got -1)"
    assert main(["open-loop", "aiauv", "--duration", "1", "--stop", "1"]) == 2
    assert "give --stop only" in capsys.readouterr().err


@pytest.mark.parametrize("args,old,new,reason", [
    (["build", "--scenario", "paperr"], "--scenario", "SCENARIO (positional)", "paperr: name: no shipped scenario"),
    (["build", "--vehicle", "aiauvv"], "--vehicle", "--plant", "aiauvv: name: no shipped vehicle"),
    (["figure1", "--duration", "-1"], "--duration", "--stop", "--duration: must be a positive number"),
    (["animate", "{tmp}/none", "--vehicle", "aiauv"], "--vehicle", "--plant", "none"),
])
def test_each_old_spelling_is_taken_with_its_notice(capsys, tmp_path, args, old, new, reason):
    code = main([a.replace("{tmp}", str(tmp_path)) for a in args])
    lines = capsys.readouterr().err.splitlines()
    assert lines[0] == f"warning: {old} is deprecated, use {new} (the old spelling goes after this release)"
    assert code == 2 and len(lines) == 2 and lines[1].startswith("error: ") and reason in lines[1], lines


def test_printed_metrics_carry_units_and_split_pose_errors():
    s = {"convergence_time_s": 8.0, "cg_error_after": 0.0023, "tasks": {"cg": "cg-momentum", "ee": "frame-pose",
                                                                          "q": "joint-angles"},
         "task_error_max": {"cg": 0.0023, "ee": 0.0044, "q": 0.01},
         "task_error_max_parts": {"ee.position": 0.003, "ee.orientation": 0.002},
         "thruster_energy": 10.0, "joint_energy": 2.0, "saturation_count": 0}
    lines = metrics_lines(s)
    assert lines[0] == "  cg_error_after 0.0023 m (after 8 s)"
    assert lines[1] == "  task_error_max cg 0.0023 m, ee position 0.003 m, ee orientation 0.002 rad, q 0.01 rad"
    assert "0.0044" not in lines[1]  # a pose error's mixed norm is never printed
    assert "N^2 s" in lines[2] and "N^2 m^2 s" in lines[2]
