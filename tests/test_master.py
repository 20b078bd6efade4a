"""The fmpy co-simulation master (issue #5, first part): Jacobi reproduces `simulate`, Gauss-Seidel
runs, user errors are one line. Each co-simulation runs in a process of its own (see tests/fmu_cases.py)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

from uvms.controller.scenario import load_scenario
from uvms.orchestration.simulate import simulate


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "uvms.orchestration.cli", *args], capture_output=True, text=True,
                          timeout=600)


def _read(path):
    return np.genfromtxt(path, delimiter=",", names=True, deletechars="")


def test_jacobi_cosimulation_equals_simulate_to_1e_9(tmp_path):
    done = _cli("run", "paper", "--stop", "9", "--out", str(tmp_path / "run"))
    assert done.returncode == 0, done.stderr[-2000:]
    sim_summary = simulate(load_scenario("paper"), tmp_path / "sim", stop=9.0, feasibility=False).summary
    run, sim = _read(tmp_path / "run" / "results.csv"), _read(tmp_path / "sim" / "results.csv")
    common = [c for c in sim.dtype.names if c in run.dtype.names]
    assert len(run) == len(sim) == 901 and len(common) > 100
    for c in common:
        assert np.abs(run[c] - sim[c]).max() < 1e-9, c
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["complete"] is True
    for key in ("cg_error_after", "thruster_energy", "joint_energy"):
        assert np.isclose(summary[key], sim_summary[key], rtol=1e-9), key
    assert summary["saturation_count"] == sim_summary["saturation_count"]


def test_gauss_seidel_runs_and_stays_close_to_jacobi(tmp_path):
    for algo in ("jacobi", "gauss-seidel"):
        done = _cli("run", "paper", "--stop", "0.5", "--algorithm", algo, "--out", str(tmp_path / algo))
        assert done.returncode == 0, done.stderr[-2000:]
    a, b = _read(tmp_path / "jacobi" / "results.csv"), _read(tmp_path / "gauss-seidel" / "results.csv")
    diff = np.abs(a["plant.theta[3]"] - b["plant.theta[3]"]).max()
    assert 0 < diff < 1e-3  # no delay in the loop with Gauss-Seidel: different, and close


def test_run_user_errors_are_one_line(tmp_path):
    done = _cli("run", "paper", "--step", "0.03", "--stop", "1", "--out", str(tmp_path / "x"))
    assert done.returncode == 2 and "whole number of steps" in done.stderr and "Traceback" not in done.stderr
    done = _cli("run", "paper", "--algorithm", "euler")
    assert done.returncode == 2 and "euler" in done.stderr and "Traceback" not in done.stderr


def test_plot_writes_the_papers_figures_and_refuses_an_empty_folder(tmp_path, capsys):
    from uvms.orchestration.cli import main
    simulate(load_scenario("paper"), tmp_path / "sim", stop=0.5, feasibility=False)
    assert main(["plot", str(tmp_path / "sim")]) == 0
    for name in ("fig3_tasks.png", "fig4_actuators.png", "fig5_errors.png"):
        png = tmp_path / "sim" / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    capsys.readouterr()
    assert main(["plot", str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err
    assert "no results file" in err and err.count("\n") == 1


def test_the_shipped_system_file_runs_and_matches_the_scenario_run(tmp_path):
    from pathlib import Path
    import shutil
    from uvms.fmus.build import build_fmus
    from uvms.orchestration.ssp import read_ssd

    shipped = Path(__file__).parents[1] / "fmus" / "systems" / "paper-aiauv.ssd"
    (tmp_path / "systems").mkdir()
    shutil.copy(shipped, tmp_path / "systems" / shipped.name)
    build_fmus("paper", out_dir=tmp_path / "dist")  # where the shipped file's sources point
    system = read_ssd(tmp_path / "systems" / shipped.name)
    assert set(system.components) == {"plant", "controller", "reference"} and len(system.connections) == 86
    assert system.start_values["plant"]["theta_start[3]"] == -1.0  # the scenario's initial shape
    done = _cli("run", str(tmp_path / "systems" / shipped.name), "--stop", "1", "--out", str(tmp_path / "ssd"))
    assert done.returncode == 0, done.stderr[-2000:]
    done = _cli("run", "paper", "--stop", "1", "--out", str(tmp_path / "scen"))
    assert done.returncode == 0, done.stderr[-2000:]
    a, b = _read(tmp_path / "ssd" / "results.csv"), _read(tmp_path / "scen" / "results.csv")
    for c in [c for c in b.dtype.names if c.startswith("plant.theta")]:
        assert np.abs(a[c] - b[c]).max() < 1e-12, c


def test_bad_system_files_are_one_line_errors(tmp_path):
    from pathlib import Path
    shipped = (Path(__file__).parents[1] / "fmus" / "systems" / "paper-aiauv.ssd").read_text()
    cases = {
        "missing-fmu.ssd": (shipped, "does not exist (build it with `uvms-cosim build`)"),
        "dangling.ssd": (shipped.replace('endElement="plant"', 'endElement="nobody"', 1), "is not a component"),
        "broken.ssd": (shipped[:500], "not well-formed XML"),
        "invalid.ssd": (shipped.replace("<ssd:Elements>", "<ssd:Elementz>", 1).replace("</ssd:Elements>", "</ssd:Elementz>", 1),
                        "not a valid SSP 1.0 system description"),
        "entity.ssd": (shipped.replace("?>", "?><!DOCTYPE x [<!ENTITY e \"boom\">]>", 1), "DTDs and entities are not allowed"),
    }
    for name, (text, reason) in cases.items():
        (tmp_path / name).write_text(text)
        done = _cli("run", str(tmp_path / name), "--stop", "0.1", "--out", str(tmp_path / "o"))
        assert done.returncode == 2 and reason in done.stderr and "Traceback" not in done.stderr, (name, done.stderr)
        assert done.stderr.count("\n") == 1


def test_validate_names_contract_problems_of_a_plant(tmp_path, capsys):
    import zipfile
    from uvms.fmus.build import build_fmus
    from uvms.orchestration.cli import main

    fmus = build_fmus("paper", out_dir=tmp_path / "fmus")
    assert main(["validate", str(fmus["plant"])]) == 0 and "ok:" in capsys.readouterr().out
    bad = tmp_path / "bad.fmu"  # the same plant with p[1] in the wrong unit and theta_dot[8] missing
    with zipfile.ZipFile(fmus["plant"]) as src, zipfile.ZipFile(bad, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                text = text.replace('name="p[1]"', 'name="p[1]"', 1)
                i = text.index('name="p[1]"')
                j = text.index('unit="m"', i)
                text = text[:j] + 'unit="rad"' + text[j + len('unit="m"'):]
                text = text.replace('name="theta_dot[8]"', 'name="theta_rate8"')
                data = text.encode()
            dst.writestr(item, data)
    assert main(["validate", str(bad)]) == 2
    out = capsys.readouterr()
    assert "p[1]: unit rad, expected m" in out.out and "theta_dot: expected 8 elements" in out.out
    assert out.err.startswith("error: ") and out.err.count("\n") == 1


def test_results_are_also_written_as_parquet_with_the_same_values(tmp_path):
    import pyarrow.parquet as pq
    simulate(load_scenario("paper"), tmp_path, stop=0.3, feasibility=False)
    table = pq.read_table(tmp_path / "results.parquet")
    csv = _read(tmp_path / "results.csv")
    assert table.num_rows == len(csv) == 31 and table.column_names == list(csv.dtype.names)
    for name in ("time", "plant.theta[3]", "controller.tau_thr[1]"):
        assert np.array_equal(table.column(name).to_numpy(), csv[name])


def test_plant_swap_runs_the_controller_against_another_plant(tmp_path):
    for plant in ("aiauv", "aiauv-rigid"):
        done = _cli("run", "paper", "--plant", plant, "--stop", "1", "--out", str(tmp_path / plant))
        assert done.returncode == 0, done.stderr[-2000:]
    a, b = _read(tmp_path / "aiauv" / "results.csv"), _read(tmp_path / "aiauv-rigid" / "results.csv")
    assert np.abs(a["plant.p_cg[1]"] - b["plant.p_cg[1]"]).max() > 1e-6  # added mass changes the response
    done = _cli("run", "paper", "--plant", "uvms-heavy", "--stop", "1", "--out", str(tmp_path / "x"))
    assert done.returncode == 2 and "does not match the plant" in done.stderr
