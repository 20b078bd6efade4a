"""Issue #7, faults: a component failing mid-run, Ctrl-C and SIGTERM each leave every instance
terminated and freed, the results up to that time readable and marked incomplete, and a message
naming the component and the time; repeated runs are bit-identical."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from foreign_fmus import build_foreign_fmus, build_logging_gain  # noqa: E402

CLI = [sys.executable, "-m", "uvms.orchestration.cli"]


@pytest.fixture()
def system(tmp_path):
    """The foreign loop, its gain2.fmu logging every terminate and free to life-cycle.log."""
    paths = build_foreign_fmus(tmp_path / "system")
    build_logging_gain(paths["fmi2_gain"], tmp_path / "life-cycle.log")
    return paths["ssd"]


def _life_cycle(tmp_path) -> list[str]:
    log = tmp_path / "life-cycle.log"
    return log.read_text().splitlines() if log.exists() else []


def test_a_component_failing_mid_run_frees_every_instance_and_keeps_the_rows(system, tmp_path):
    # a gain of 1e200 on gain -> template: the transformed value overflows after a few steps
    system.write_text(system.read_text().replace('factor="2.0"', 'factor="1e200"', 1))
    done = subprocess.run(CLI + ["run", str(system), "--stop", "2", "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert done.stderr.startswith("error: connection fmi2_gain.y -> fmi3_template.u0: its linear transformation "
                                  "gives a non-finite value at t = 0.2 s") and done.stderr.count("\n") == 1, done.stderr
    assert _life_cycle(tmp_path) == ["terminate fmi2_gain", "free fmi2_gain"]
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["complete"] is False and "fmi3_template.u0" in summary["reason"]
    data = np.genfromtxt(tmp_path / "out" / "results.csv", delimiter=",", names=True, deletechars="")
    assert len(data) == summary["rows"] > 1 and data["time"][-1] == summary["last_time_s"]
    assert np.isfinite(data["fmi3_template.y0"]).all()  # the rows written are those before the failure


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_an_interrupted_run_frees_every_instance_and_is_marked_incomplete(system, tmp_path, sig):
    out = tmp_path / "out"
    proc = subprocess.Popen(CLI + ["run", str(system), "--stop", "100", "--real-time", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    while time.time() < deadline and not ((out / "results.csv").exists() and
                                          len((out / "results.csv").read_text().splitlines()) > 5):
        time.sleep(0.1)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig and "Traceback" not in err, err
    assert err.startswith(f"error: interrupted (signal {sig.name} at t = ") and err.count("\n") == 1, err
    assert _life_cycle(tmp_path) == ["terminate fmi2_gain", "free fmi2_gain"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is False and summary["reason"].startswith(f"interrupted (signal {sig.name} at t = ")
    assert len((out / "results.csv").read_text().splitlines()) - 1 == summary["rows"]


def test_repeated_runs_are_bit_identical(tmp_path):
    import pyarrow.parquet as pq
    for name in ("a", "b"):
        done = subprocess.run(CLI + ["run", "paper", "--stop", "1", "--out", str(tmp_path / name)],
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr[-2000:]
    a, b = (tmp_path / "a" / "results.csv").read_bytes(), (tmp_path / "b" / "results.csv").read_bytes()
    assert a == b and len(a) > 100_000
    assert pq.read_table(tmp_path / "a" / "results.parquet").equals(pq.read_table(tmp_path / "b" / "results.parquet"))
    sa, sb = (json.loads((tmp_path / n / "summary.json").read_text()) for n in "ab")
    timing = {"wall_time_s", "real_time_factor", "setup_time_s", "loop_time_s", "compile_time_s"}
    assert {k: v for k, v in sa.items() if k not in timing} == {k: v for k, v in sb.items() if k not in timing}


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_while_a_run_is_set_up_is_one_line_too(tmp_path, sig):
    proc = subprocess.Popen(CLI + ["run", "paper", "--out", str(tmp_path / "out")], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(1.5)  # the CLI is up, the FMUs are being built or the references checked
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    if proc.returncode == 0:
        pytest.skip("the run finished before the signal")
    assert proc.returncode == 128 + sig and err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith(f"error: interrupted (signal {sig.name} ")


def _rows_when_written(out: Path, rows: int, proc) -> None:
    deadline = time.time() + 60
    while time.time() < deadline and proc.poll() is None and not (
            (out / "results.csv").exists() and len((out / "results.csv").read_text().splitlines()) > rows):
        time.sleep(0.1)


def test_a_second_command_on_the_folder_of_a_running_one_is_refused_and_the_first_is_unharmed(system, tmp_path):
    """Issue #14 §2: two runs into one folder both exited 0 with their rows interleaved (and NUL bytes)."""
    out = tmp_path / "out"
    first = subprocess.Popen(CLI + ["run", str(system), "--stop", "100", "--real-time", "--out", str(out)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _rows_when_written(out, 5, first)
        for args in (["run", str(system), "--stop", "1"], ["simulate", "paper", "--stop", "0.05"]):
            second = subprocess.run(CLI + args + ["--out", str(out)], capture_output=True, text=True, timeout=120)
            assert second.returncode == 2 and second.stderr.count("\n") == 1 and "Traceback" not in second.stderr
            assert second.stderr == (f"error: {out}: another run is running in this folder (pid {first.pid}): wait "
                                     "for it to end or use another --out\n"), second.stderr
        first.send_signal(signal.SIGINT)
        _, err = first.communicate(timeout=60)
    finally:
        if first.poll() is None:
            first.kill()
    assert first.returncode == 128 + signal.SIGINT, err
    data = (out / "results.csv").read_bytes()
    assert b"\x00" not in data
    summary = json.loads((out / "summary.json").read_text())
    lines = data.decode().splitlines()
    assert len(lines) - 1 == summary["rows"] and len({len(line.split(",")) for line in lines}) == 1
    times = [float(line.split(",")[0]) for line in lines[1:]]
    assert times == sorted(times) and len(set(times)) == len(times)  # one run's rows, in order


def test_a_folder_whose_holder_was_killed_is_free_again(tmp_path):
    """The lock is the kernel's (flock): a process killed with SIGKILL leaves no stale lock behind."""
    from uvms.orchestration.outputs import exclusive_folder
    out = tmp_path / "out"
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time\nfrom uvms.orchestration.outputs import "
                               "exclusive_folder\nwith exclusive_folder(sys.argv[1], 'run'):\n    print('held', "
                               "flush=True)\n    time.sleep(600)\n", str(out)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline() == "held\n"
        with pytest.raises(Exception, match=f"another run is running in this folder \\(pid {holder.pid}\\)"):
            with exclusive_folder(out, "simulate"):
                pass
    finally:
        holder.kill()
        holder.wait(timeout=30)
    with exclusive_folder(out, "simulate"):
        assert (out / ".lock").read_text() == f"simulate {os.getpid()}\n"
    assert not (out / ".lock").exists()  # removed by its holder: nothing of the lock is left behind


def test_a_held_folder_keeps_only_what_the_command_wrote(tmp_path):
    """The lock file of an existing folder goes too when the command ends (its holder deletes it while
    holding it), and a second holder after the first takes a fresh lock."""
    from uvms.orchestration.outputs import exclusive_folder
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.csv").write_text("time\n0\n")
    for command in ("run", "build"):
        with exclusive_folder(out, command):
            assert (out / ".lock").read_text() == f"{command} {os.getpid()}\n"
        assert sorted(p.name for p in out.iterdir()) == ["results.csv"]
