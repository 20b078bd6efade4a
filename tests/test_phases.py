"""Nothing silent, and interruptions that say where they came (issue #21): every phase of a run is told
to the CLI (a line each on a terminal, or with -v), the run's bar starts with its loop, and an
interruption's line names the phase the run was really in."""

from __future__ import annotations

import os
import signal
import time

import pytest

from uvms.common import phases
from uvms.controller.scenario import load_scenario
from uvms.orchestration.cli import main
from uvms.orchestration.cli.progress import Progress
from uvms.orchestration.run.options import FEASIBILITY
from uvms.orchestration.run.simulate import simulate


def test_simulate_tells_each_of_its_phases_in_order(tmp_path):
    seen = []
    stop = phases.listen(seen.append)
    try:
        simulate(load_scenario("paper"), tmp_path, stop=0.1)
    finally:
        stop()
    assert seen == ["making the controller", FEASIBILITY, "setting up the plant", "stepping",
                    "writing the summary"]


def test_the_cli_shows_a_line_per_phase_with_v(tmp_path, capsys):
    assert main(["-v", "simulate", "paper", "--stop", "0.1", "--out", str(tmp_path), "--no-feasibility-check"]) == 0
    err = capsys.readouterr().err.splitlines()
    shown = [line for line in err if line.endswith(" ...")]
    assert shown == ["loading the scenario ...", "making the controller ...",
                     "setting up the plant ...", "stepping ...", "writing the summary ..."], err


def test_ctrl_c_names_the_phase_it_came_in(tmp_path, capsys, monkeypatch):
    import uvms.orchestration.run.simulate as sim

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(sim, "check_assumption_3", interrupted)
    assert main(["simulate", "paper", "--stop", "1", "--out", str(tmp_path)]) == 130
    assert capsys.readouterr().err == f"error: interrupted (signal SIGINT while {FEASIBILITY})\n"


def test_a_signal_names_the_phase_the_process_was_in_when_it_came(tmp_path, capsys, monkeypatch):
    """SIGTERM raises where it lands (orchestration.entry): its line names the phase of that moment."""
    import uvms.orchestration.run.simulate as sim

    made = sim.build_controller

    def signalled(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(1)  # (the handler raises here)
        return made(*args, **kwargs)

    monkeypatch.setattr(sim, "build_controller", signalled)
    assert main(["simulate", "paper", "--stop", "1", "--out", str(tmp_path)]) == 128 + signal.SIGTERM
    assert capsys.readouterr().err == "error: interrupted (signal SIGTERM while making the controller)\n"


def test_the_run_bar_starts_with_the_loop(monkeypatch, capsys):
    """Its clock starts at the loop's first report, not when the command began (its ETA was the setup's)."""
    monkeypatch.setattr("sys.stderr.isatty", lambda: True, raising=False)
    with Progress(10.0) as bar:
        time.sleep(0.3)  # the setup: loading, building
        assert bar.bar is None
        began = time.perf_counter()
        bar(0.01, 10.0)
        assert bar.bar is not None and bar.t0 >= began
        bar(10.0, 10.0)
        assert bar.bar.n == pytest.approx(10.0)
