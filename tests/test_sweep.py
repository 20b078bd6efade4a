"""Sweeps (issue #6): the sweep file, sampling, the scaled plant, and a 4-point sweep on a 2-worker
Dask LocalCluster that is killed midway, resumed without running a finished point again, and
records a failing point while the others finish."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import tomli_w

from uvms.orchestration.studies.sweep import (SweepError, _Bases, derive_point, load_sweep, point_id, sample_points,
                                      scaled_vehicle)
from uvms.plant import build_model, load_vehicle, mass_matrix
from uvms.plant.vehicle import _read_toml, vehicle_path

HEAD = 'format = "uvms-sweep"\nversion = 1\n'


def _spec(tmp_path: Path, text: str, name: str = "s.toml"):
    path = tmp_path / name
    path.write_text(HEAD + text)
    return load_sweep(path)


@pytest.mark.parametrize("text, message", [
    ('scenario = "paper"\n[[parameters]]\ntarget = "tasks.ee.gain.K"\nvalues = [1.0]\n',
     "s.toml: parameters[0].target: 'tasks.ee.gain.K' does not match"),
    ('scenario = "paper"\n[[parameters]]\nname = "k"\ntarget = "tasks.ee.gains.K"\nrange = [2.0, 1.0]\ncount = 2\n',
     "s.toml: parameters[k].range: needs low < high (got [2, 1])"),
    ('scenario = "paper"\n[[parameters]]\nname = "k"\ntarget = "tasks.ee.gains.K"\nrange = [1.0, 2.0]\n',
     "s.toml: parameters[k].count: a range on a grid needs a count of points"),
    ('scenario = "paper"\n[[parameters]]\nname = "k"\ntarget = "tasks.ee.gains.K"\nrange = [100.0, 900.0]\ncount = 1\n',
     "s.toml: parameters[k].count: 1 point(s) of the range [100, 900] would be [100] alone: give at least 2"),
    ('[[parameters]]\ntarget = "step"\nvalues = [0.01]\n',
     "s.toml: scenario: missing (give a base scenario, or vary 'scenario')"),
    ('scenario = "paper"\n[sampling]\nmethod = "latin-hypercube"\n[[parameters]]\ntarget = "step"\nrange = [0.01, 0.02]\n',
     "s.toml: sampling.samples: latin-hypercube sampling needs a number of samples"),
    ('scenario = "paper"\n[[parameters]]\ntarget = "plant.vehicle"\nvalues = [1.0]\n',
     "s.toml: parameters[0].values: plant.vehicle takes names or paths (got 1.0)"),
    ('scenario = "paper"\nstop = inf\n[[parameters]]\ntarget = "step"\nvalues = [0.01]\n',
     "s.toml: stop: must be finite (got inf)"),
])
def test_sweep_file_errors_name_the_file_and_the_field(tmp_path, text, message):
    with pytest.raises(SweepError) as err:
        _spec(tmp_path, text)
    assert str(err.value).startswith(message)
    assert "\n" not in str(err.value)


def test_a_gain_the_task_does_not_take_is_refused(tmp_path):
    spec = _spec(tmp_path, 'scenario = "paper"\n[[parameters]]\ntarget = "tasks.ee.gains.D_h"\nvalues = [1.0]\n')
    with pytest.raises(SweepError, match=r"task 'ee' \(frame-pose\) takes no D_h gain"):
        derive_point(sample_points(spec)[0], _Bases(spec))


def test_a_second_sweep_in_the_same_folder_is_refused(tmp_path):
    import fcntl
    from uvms.orchestration.studies.sweep import run_sweep
    spec = _spec(tmp_path, 'scenario = "paper"\nstop = 0.1\n[[parameters]]\ntarget = "step"\nvalues = [0.01]\n')
    (tmp_path / "out").mkdir()
    with open(tmp_path / "out" / ".lock", "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        with pytest.raises(SweepError, match="another sweep is running in this folder"):
            run_sweep(spec, tmp_path / "out", workers=1)


def test_a_task_target_must_name_a_task_of_the_scenario(tmp_path):
    spec = _spec(tmp_path, 'scenario = "paper"\n[[parameters]]\ntarget = "tasks.arm.gains.K"\nvalues = [1.0]\n')
    with pytest.raises(SweepError, match=r"^s.toml: parameters\[tasks.arm.gains.K\].target: paper.toml: no task 'arm' "
                       r"\(tasks: cg, ee, tail\)$"):
        derive_point(sample_points(spec)[0], _Bases(spec))


def test_a_point_sets_gains_reference_amplitudes_and_the_step_in_its_scenario(tmp_path):
    spec = _spec(tmp_path, 'scenario = "paper"\nconvergence_time = 0.5\n'
                 '[[parameters]]\ntarget = "tasks.ee.gains.K"\nvalues = [[1, 2, 3, 4, 5, 6]]\n'
                 '[[parameters]]\ntarget = "tasks.ee.reference.amplitude_scale"\nvalues = [2]\n'
                 '[[parameters]]\ntarget = "step"\nvalues = [0.02]\n')
    doc = tomllib.loads(derive_point(sample_points(spec)[0], _Bases(spec))["files"]["scenario.toml"])
    ee = next(t for t in doc["tasks"] if t["name"] == "ee")
    assert ee["gains"]["K"] == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0] and ee["gains"]["D"] == 60.0
    assert ee["reference"][1]["amplitude"] == pytest.approx([0.0, 0.14, 0.14])  # the periodic part, doubled
    assert ee["reference"][0]["points"] == [[0.0, 0.0, 0.0], [1.0, 0.5, 0.3]]  # the transfer as it was
    assert doc["step"] == 0.02 and doc["convergence_time"] == 0.5


def test_sampling_is_reproducible_and_point_ids_hash_the_parameters(tmp_path):
    body = ('scenario = "paper"\n[sampling]\nmethod = "{m}"\n{extra}\n'
            '[[parameters]]\nname = "k"\ntarget = "tasks.ee.gains.K"\nrange = [100.0, 1000.0]\nscale = "log"\n{count}\n'
            '[[parameters]]\nname = "am"\ntarget = "plant.added_mass_scale"\n{am}\n')
    grid = _spec(tmp_path, body.format(m="grid", extra="", count="count = 3", am="values = [0.5, 1, 1.5, 2]"))
    points = sample_points(grid)
    assert len(points) == 12 and len({p.id for p in points}) == 12
    assert sorted({p.params["tasks.ee.gains.K"] for p in points}) == pytest.approx([100.0, 316.227766, 1000.0])
    # 1 and 1.0 are the same point; the id does not depend on the order of the parameters or their names
    assert point_id({"plant.added_mass_scale": 1.0, "tasks.ee.gains.K": 100.0}) == \
        next(p.id for p in points if p.params == {"tasks.ee.gains.K": 100.0, "plant.added_mass_scale": 1.0})
    for method in ("random", "latin-hypercube"):
        text = body.format(m=method, extra="samples = 8\nseed = 3", count="", am="range = [0.5, 1.5]")
        a, b = sample_points(_spec(tmp_path, text)), sample_points(_spec(tmp_path, text, "t.toml"))
        assert [p.id for p in a] == [p.id for p in b] and len(a) == 8
        other = sample_points(_spec(tmp_path, text.replace("seed = 3", "seed = 4"), "u.toml"))
        assert {p.id for p in other}.isdisjoint({p.id for p in a})
        am = np.array([p.params["plant.added_mass_scale"] for p in a])
        k = np.array([p.params["tasks.ee.gains.K"] for p in a])
        assert ((0.5 <= am) & (am <= 1.5)).all() and ((100 <= k) & (k <= 1000)).all()
        if method == "latin-hypercube":  # one sample in each of the 8 strata of each axis
            assert sorted(np.floor((am - 0.5) / 1.0 * 8).astype(int)) == list(range(8))
            assert sorted(np.floor(np.log(k / 100) / np.log(10) * 8).astype(int)) == list(range(8))


def test_the_scaled_plant_scales_added_mass_and_damping_and_leaves_the_controller_model(tmp_path):
    v = load_vehicle("aiauv")
    doc = _read_toml(vehicle_path("aiauv"))
    theta = np.linspace(-0.5, 0.5, v.n)
    same = {1.0: mass_matrix(build_model(v), theta), 0.0: mass_matrix(build_model(load_vehicle("aiauv-rigid")), theta)}
    for am, damp in ((1.0, 1.0), (0.5, 2.0), (0.0, 1.0)):
        path = tmp_path / f"aiauv-{am}-{damp}.toml"
        path.write_text(tomli_w.dumps(scaled_vehicle(doc, v, am, damp)))
        w = load_vehicle(path)
        for a, b in zip(v.links, w.links):
            np.testing.assert_allclose(b.added_mass, am * a.added_mass, rtol=0, atol=1e-12)
            np.testing.assert_allclose(b.damping_linear, damp * a.damping_linear, rtol=0, atol=1e-12)
            np.testing.assert_allclose(b.damping_quadratic, damp * a.damping_quadratic, rtol=0, atol=1e-12)
            assert b.mass == a.mass and np.array_equal(b.damping_point, a.damping_point)
        if am in same:  # unscaled: the strip-theory vehicle; no added mass: the rigid one
            np.testing.assert_allclose(mass_matrix(build_model(w), theta), same[am], rtol=1e-13, atol=1e-12)
    spec = _spec(tmp_path, 'scenario = "paper"\n[[parameters]]\ntarget = "plant.added_mass_scale"\nvalues = [0.5]\n')
    task = derive_point(sample_points(spec)[0], _Bases(spec))
    controller = tomllib.loads(task["files"]["controller_model.toml"])
    rigid = _read_toml(vehicle_path("aiauv-rigid"))
    assert controller == rigid  # the controller's model is not scaled
    scenario = tomllib.loads(task["files"]["scenario.toml"])
    assert (scenario["vehicle"], scenario["controller_model"]) == ("plant.toml", "controller_model.toml")


def test_compare_derives_a_feasible_base_first_stack_with_the_same_end_effector_task(tmp_path):
    from uvms.controller.scenario import load_scenario
    from uvms.orchestration.studies.compare import _stacks

    stacks = _stacks("paper", tmp_path, None)
    cg, base = (tomllib.loads(p.read_text()) for p in stacks.values())
    assert [t["type"] for t in cg["tasks"]] == ["cg-momentum", "frame-pose", "link-pointing"]
    assert [t["type"] for t in base["tasks"]] == ["base-pose", "frame-pose", "joint-angles"]
    assert base["tasks"][1] == cg["tasks"][1]  # the same end-effector task: gains and references
    assert base["tasks"][0]["reference"] == cg["tasks"][0]["reference"]  # the same transfer, for the base
    scen = load_scenario(stacks["base-first"])  # valid: 6 + 6 + 2 = 6 + n, gains positive definite
    D = np.asarray(base["tasks"][0]["gains"]["D"])
    assert D.shape == (6, 6) and np.linalg.eigvalsh(D).min() > 0 and scen.controller_vehicle.name == "aiauv-rigid"


SWEEP = """scenario = "paper"
stop = 1.0
convergence_time = 0.5

[[parameters]]
name = "ee_K"
target = "tasks.ee.gains.K"
values = [300.0, 400.0, 500.0, -1.0]   # the last is not positive definite: that point fails
"""


def _sweep_cmd(spec: Path, out: Path, *extra: str) -> list[str]:
    from uvms.orchestration import cli
    if "sweep" in cli.cli.commands:
        return [sys.executable, "-m", "uvms.orchestration.cli", "sweep", str(spec), "--out", str(out), *extra]
    code = "from uvms.orchestration.cli.studies import sweep; sweep(prog_name='uvms-cosim sweep')"
    return [sys.executable, "-c", code, str(spec), "--out", str(out), *extra]


def _table(out: Path) -> dict:
    path = out / "points.parquet"
    if not path.exists():
        return {}
    import pyarrow as pa  # one read of the bytes: a snapshot, whatever replaces the file meanwhile
    return {r["id"]: r for r in pq.read_table(pa.BufferReader(path.read_bytes())).to_pylist()}


@pytest.mark.slow
def test_a_sweep_killed_midway_resumes_and_runs_no_finished_point_twice(tmp_path):
    spec, out = tmp_path / "k.toml", tmp_path / "out"
    spec.write_text(HEAD + SWEEP)
    ids = [p.id for p in sample_points(load_sweep(spec))]
    failing = ids[-1]
    log = open(tmp_path / "first.log", "w")
    first = subprocess.Popen(_sweep_cmd(spec, out, "--workers", "2"), stdout=log, stderr=subprocess.STDOUT,
                             start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not any(r["status"] == "ok" for r in _table(out).values()):
            assert first.poll() is None, (tmp_path / "first.log").read_text()
            assert time.monotonic() < deadline, "no point finished within 120 s"
            time.sleep(0.05)
    finally:
        os.killpg(first.pid, signal.SIGKILL)  # the CLI, its scheduler and its two worker processes
        first.wait()
    before = _table(out)
    finished = {i for i, r in before.items() if r["status"] in ("ok", "failed")}
    assert 1 <= len(finished) < 4, "the sweep should have been stopped midway"

    done = subprocess.run(_sweep_cmd(spec, out, "--workers", "2", "--keep-timeseries"), capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    assert f"4 points, 3 ok, 1 failed ({len(finished)} finished before)" in done.stdout
    after = _table(out)
    assert set(after) == set(ids)  # the table is complete
    assert after[failing]["status"] == "failed" and "tasks[ee].gains.K" in after[failing]["error"]
    for i in ids:
        runs = (out / "points" / i / "runs.log").read_text().splitlines()
        if i in finished:  # not run again: one start only, the row as it was
            assert len(runs) == 1 and after[i] == before[i]
            assert not (out / "points" / i / "results.parquet").exists()
        else:
            assert 1 <= len(runs) <= 2  # possibly started before the kill, then run to the end once
            if i != failing:
                assert (out / "points" / i / "results.parquet").exists()  # --keep-timeseries
    for i in set(ids) - {failing}:
        row = after[i]
        assert row["status"] == "ok" and row["complete"] and row["stop_s"] == 1.0
        assert row["cg_error_after"] < 0.01 and row["task_error_max.ee"] < 0.01 and row["thruster_energy"] > 0
        assert row["ee_K"] in (300.0, 400.0, 500.0)
    # a third run has nothing to do
    again = subprocess.run(_sweep_cmd(spec, out, "--workers", "1"), capture_output=True, text=True, timeout=120)
    assert "(4 finished before)" in again.stdout and _table(out) == after


def test_a_damaged_table_is_rebuilt_from_the_points_records(tmp_path):
    from uvms.orchestration.studies.sweep import PointTable
    table = PointTable(tmp_path / "points.parquet")
    for i, status in enumerate(("ok", "failed")):
        table.put({"id": f"p{i}", "status": status, "error": None if status == "ok" else "boom", "x": float(i)})
    table.write(["p0", "p1"])
    (tmp_path / "points.parquet").write_bytes(b"PAR1 cut short")
    rebuilt = PointTable(tmp_path / "points.parquet")
    assert rebuilt.status("p0") == "ok" and rebuilt.status("p1") == "failed" and rebuilt.rows["p1"]["error"] == "boom"
