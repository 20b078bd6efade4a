"""Issue #22, defects 1-3: the master runs other tools' FMUs as libcosim (and, for what libcosim
refuses, fmpy) runs them -- FMUs written in C in the tests (tests/foreign_fmus.py), compared with
libcosimpy to the bit where libcosim can run the same file."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import foreign_fmus as ff
import libcosim_rules as lr
from uvms.orchestration.cosim.grid import TimeGrid
from uvms.orchestration.cosim.master import Settings, run
from uvms.orchestration.cosim.osp import read_osp
from uvms.orchestration.cosim.system import Connection, SystemDescription
from uvms.orchestration.cosim.wiring import transfer_periods
from uvms.common.errors import UvmsError

HERE = Path(__file__).parent
needs_libcosim = pytest.mark.skipif(importlib.util.find_spec("libcosimpy") is None, reason="libcosimpy is not installed")


@pytest.fixture(scope="module")
def systems(tmp_path_factory):
    folder = tmp_path_factory.mktemp("libcosim-rules")
    ff.build_foreign_fmus(folder)
    return lr.write_systems(folder)


def master_run(system: SystemDescription, step: float, stop: float, record: list[tuple[str, str]]) -> dict:
    """The master's rows as columns (``time`` and ``component.variable``)."""
    rows = []
    outcome = run(system, Settings(step, stop), record, on_row=lambda t, values: rows.append([t, *values]))
    table = np.array(rows, dtype=float)
    out = {"time": table[:, 0]}
    for i, (c, v) in enumerate(record):
        out[f"{c}.{v}"] = table[:, i + 1]
    out["outcome"] = outcome
    return out


def libcosim_run(system: Path, stop: float, tmp_path: Path) -> dict[str, np.ndarray]:
    """libcosim's rows after each base step (in a process of its own: libcosim's teardown at exit)."""
    out = tmp_path / f"{system.stem}-libcosim.json"
    done = subprocess.run([sys.executable, str(HERE / "libcosim_rules.py"), "libcosim", str(system), repr(stop), str(out)],
                          capture_output=True, text=True, timeout=120, cwd=HERE)
    assert done.returncode == 0 and "CASE OK" in done.stdout, (done.stdout[-2000:], done.stderr[-2000:])
    return {k: np.array(v) for k, v in json.loads(out.read_text()).items()}


# -- defect 3: the time grid ------------------------------------------------------------------------

def test_the_grid_counts_integer_nanoseconds_as_libcosim_does():
    grid = TimeGrid.of(0.04, 2.0)
    assert grid.step_ticks == 40_000_000 and grid.steps == 50
    assert grid.t(35) == 1.4 != 35 * 0.04  # 1.4000000000000001 by multiplication
    assert grid.t(6) - grid.t(5) == 0.03999999999999998  # libcosim's dt from 0.2 to 0.24
    assert all(grid.t(k) == k * 40_000_000 / 1e9 for k in range(51))
    assert TimeGrid.of(0.1, 3.0).t(3) == 0.3 != 0.1 + 0.1 + 0.1
    with pytest.raises(UvmsError, match=r"--step 1e-10 s: not a positive whole number of nanoseconds"):
        TimeGrid.of(1e-10, 1.0)
    with pytest.raises(UvmsError, match=r"--step 0.333333 s: not a positive whole number of nanoseconds"):
        TimeGrid.of(1 / 3, 1.0)


@needs_libcosim
def test_the_master_equals_libcosim_to_the_bit_on_its_time_grid(systems, tmp_path):
    """x' = -x as integrator1 and gain2 in a loop at h = 0.04 s: every doStep gets libcosim's
    arguments, so every value and every time is libcosim's exactly; the loop with doStep(k h, h)
    would differ."""
    record = [("mass", "x"), ("damper", "y")]
    ours = master_run(read_osp(systems["grid"]), 0.04, 2.0, record)
    theirs = libcosim_run(systems["grid"], 2.0, tmp_path)
    assert np.array_equal(ours["time"][1:], theirs["time"])  # libcosim's observer starts after a step
    for column in ("mass.x", "damper.y"):
        assert np.array_equal(ours[column][1:], theirs[column]), column
    # guard: the same recurrence on doStep(k h, h) (x_{n+1} = x_n + h y_n, y_{n+1} = -x_n) is not libcosim's
    x, y, h = [1.0], [-1.0], 0.04
    for n in range(50):
        x.append(x[n] + h * y[n])
        y.append(-x[n])
    assert not np.array_equal(np.array(x[1:]), theirs["mass.x"])


# -- defect 2: libcosim's multi-rate rule -----------------------------------------------------------

def test_transfer_periods_are_the_lcm_of_both_ends_and_of_a_functions_targets():
    rates = {"a": 1, "b": 3, "c": 2, "d": 6, "e": 2, "f": 3}
    links = [Connection("a", "y", "b", "u"), Connection("b", "y", "c", "u"), Connection("c", "y", "d", "u"),
             Connection("a", "y", "e", "u", 2.0, via="scale"), Connection("a", "y", "f", "u", 2.0, via="scale"),
             Connection("d", "y", "a", "u")]
    periods = transfer_periods(links, rates)
    # a -> b: lcm 3 = b's rate, c -> d: 6 = d's, d -> a: 6 = d's: as "when the source finishes"
    assert periods == {links[1]: 6, links[3]: 6, links[4]: 6}


@needs_libcosim
def test_multi_rate_transfers_equal_libcosims(systems, tmp_path):
    """Dahlquist (0.1 s) -> fast (0.3 s) -> slow (0.2 s): every output at every base step equals
    libcosim's to the bit; a function into 0.2 s and 0.3 s components follows libcosim's source."""
    record = [(c, v) for c, v in lr.OUTPUTS.items()]
    ours = master_run(read_osp(systems["rates"]), 0.1, 3.0, record)
    theirs = libcosim_run(systems["rates"], 3.0, tmp_path)
    assert np.array_equal(ours["time"][1:], theirs["time"])
    for c, v in record[:4]:  # the simulators' own connections
        assert np.array_equal(ours[f"{c}.{v}"][1:], theirs[f"{c}.{v}"]), f"{c}.{v}"
    # what the rule means here: slow.u takes fast.y only every 6 base steps (then slow steps 0.2 s,
    # so slow.y changes at n = 8, 14, 20, 26), never at n = 4 (fast.y of n = 3 under "when it finishes")
    slow = ours["slow.y"]
    assert [n for n in range(1, len(slow)) if slow[n] != slow[n - 1]] == [8, 14, 20, 26]
    # the function (libcosim's source: evaluated every lcm(2, 3) = 6 base steps, its targets' rates):
    # a target stepping from k gets 2 x of the last multiple of 6 up to k, and shows it when its step ends
    x = ours["mass.x"]
    for name, rate in (("two", 2), ("three", 3)):
        for k in range(0, 30, rate):
            assert ours[f"{name}.y"][k + rate] == 2.0 * x[6 * (k // 6)], (name, k)
    # not compared with libcosimpy 0.0.6: the libcosim it bundles feeds only the first target of a
    # function's output (three.u stays 0) and evaluates the function at every base step
    assert theirs["three.y"].max() == 0.0 and theirs["two.y"][3] == 2.0 * x[2] != ours["two.y"][4]  # n = 4


# -- defect 1: FMI 2.0 discard with fmi2Terminated --------------------------------------------------

@pytest.mark.parametrize("event_at,last", [(9.0, 9.0), (8.9, 8.8)])
def test_a_discard_with_terminated_at_the_steps_end_records_that_point_as_fmpy_does(tmp_path, event_at, last):
    """The Stair case (FMI 2.0, step 0.2, stop 10): the step that reaches the event at 9.0 returns
    fmi2Discard, then fmi2Terminated with fmi2LastSuccessfulTime 9.0: the last row is t = 9.0 with the
    values there, as fmpy's simulate_fmu records it. An event within a step (8.9: the FMU stopped
    before the step's end) ends the run at the step's start."""
    from fmpy import simulate_fmu

    fmu = ff.build_stair_gain(tmp_path / "stair.fmu", event_at)
    system = SystemDescription("stair", {"stair": fmu}, [], start_values={"stair": {"u": 0.5}})
    ours = master_run(system, 0.2, 10.0, [("stair", "y")])
    assert ours["outcome"].terminated_by == "stair" and ours["outcome"].end_time == last
    assert ours["time"][-1] == last and ours["stair.y"][-1] == 0.5 + np.floor(last + 1e-9)
    fmpy = simulate_fmu(str(fmu), stop_time=10.0, output_interval=0.2, start_values={"u": 0.5}, output=["y"])
    if event_at == 9.0:  # fmpy records the point the FMU reached (and every one before it)
        assert fmpy["time"][-1] == 9.0 and fmpy["y"][-1] == ours["stair.y"][-1]
        assert np.array_equal(ours["stair.y"], fmpy["y"][: len(ours["stair.y"])])
        assert np.allclose(ours["time"], fmpy["time"], rtol=0, atol=1e-12)


def test_a_discard_at_the_steps_end_in_a_system_ends_after_every_component_stepped(systems, tmp_path):
    """The Stair FMU beside the loop (compiled Jacobi path, every component FMI 1.0/2.0 and of rate 1):
    the row at the event has every component's values after its step, and no step follows."""
    fmu = ff.build_stair_gain(tmp_path / "stair.fmu", 1.0)
    loop = read_osp(systems["grid"])
    components = dict(loop.components, stair=fmu)
    system = SystemDescription("with-stair", components, loop.connections + [Connection("mass", "x", "stair", "u")],
                               start_values=loop.start_values)
    record = [("mass", "x"), ("damper", "y"), ("stair", "y")]
    ours = master_run(system, 0.04, 2.0, record)
    alone = master_run(read_osp(systems["grid"]), 0.04, 2.0, record[:2])
    assert ours["outcome"].terminated_by == "stair" and ours["time"][-1] == 1.0 and len(ours["time"]) == 26
    assert np.array_equal(ours["mass.x"], alone["mass.x"][:26]) and np.array_equal(ours["damper.y"], alone["damper.y"][:26])
    assert ours["stair.y"][-1] == alone["mass.x"][24] + 1.0  # u = x of t = 0.96, plus the stair at 1.0
