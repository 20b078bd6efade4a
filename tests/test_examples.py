"""Issue #22: the README's section on examples/ runs as written, in a fresh copy of the examples (each
command as the README gives it, from the repository's root), and its results say what the README
says: the pythonfmu plant equals the built-in plant, the OSP system of mixed generators runs, the
vehicle derived with ``extends`` goes through check, draw, simulate and build. And the checks the
section describes: units, the buoyancy warning, the model-mismatch notice, the divergence hint."""

from __future__ import annotations

import json
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


def readme_commands() -> list[str]:
    """The commands of the README's examples/ section, in order."""
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Use your own vehicle, plant or system"):]
    block = section[section.index("```sh\n") + 6:section.index("```\n", section.index("```sh\n") + 6)]
    return [line for line in block.splitlines() if line.strip() and not line.startswith("#")]


def _read(path: Path):
    return np.genfromtxt(path, delimiter=",", names=True, deletechars="")


@pytest.fixture(scope="module")
def ran(tmp_path_factory):
    """Every command of the section, run in a copy of the repository's examples (and what they use)."""
    root = tmp_path_factory.mktemp("clone")
    shutil.copytree(ROOT / "examples", root / "examples", ignore=shutil.ignore_patterns("*.fmu"))
    (root / "tests").mkdir()
    shutil.copy(ROOT / "tests" / "foreign_fmus.py", root / "tests")
    shutil.copytree(ROOT / "tests" / "foreign", root / "tests" / "foreign")
    done = {}
    for line in readme_commands():
        args = shlex.split(line)
        assert args[0] in ("uvms-cosim", "python"), line  # with .venv/bin on the PATH, as the README says
        args[0] = str(BIN / args[0])
        proc = subprocess.run(args, cwd=root, capture_output=True, text=True, timeout=900)
        assert proc.returncode == 0, (line, proc.stdout[-2000:], proc.stderr[-3000:])
        assert "deprecated" not in proc.stderr, (line, proc.stderr)  # written in the current spelling
        done[line] = proc
    return root, done


def _output(done: dict, start: str) -> subprocess.CompletedProcess:
    return next(p for line, p in done.items() if line.startswith(start))


@pytest.mark.slow
def test_every_command_of_the_examples_section_runs_as_written(ran):
    root, done = ran
    assert len(done) == 10
    assert (root / "results" / "my-rov" / "my-rov.png").stat().st_size > 10_000
    assert (root / "results" / "my-rov" / "fmus" / "UVMSPlant_my_rov.fmu").is_file()
    assert json.loads((root / "results" / "osp-system" / "summary.json").read_text())["complete"] is True


@pytest.mark.slow
def test_the_pythonfmu_plant_equals_the_built_in_plant_and_says_so_about_units(ran, tmp_path):
    root, done = ran
    validate = _output(done, "uvms-cosim validate")
    assert validate.stdout.splitlines()[-2] == "run --plant: accepts this FMU"
    assert "46 variable(s) declare no unit (tau_thr[1..9], tau_joint[1..8], p[1..3], q[1..4], theta[1..8], " \
           "nu[1..6], theta_dot[1..8])" in validate.stdout
    run = _output(done, "uvms-cosim run paper --plant")
    units = [line for line in run.stderr.splitlines() if "declare no unit" in line]
    assert len(units) == 1 and "tau_thr[1..9]" in units[0], run.stderr  # one warning, naming the variables
    builtin = subprocess.run([str(BIN / "uvms-cosim"), "run", "paper", "--stop", "5", "--out", str(tmp_path / "builtin")],
                             capture_output=True, text=True, timeout=900)
    assert builtin.returncode == 0, builtin.stderr[-2000:]
    a, b = _read(root / "results" / "third-party" / "results.csv"), _read(tmp_path / "builtin" / "results.csv")
    signals = [c for c in a.dtype.names if c.startswith(("plant.p[", "plant.q[", "plant.theta", "plant.nu[",
                                                         "controller.tau_"))]
    assert len(signals) == 46 and len(a) == len(b) == 501
    assert max(np.abs(a[c] - b[c]).max() for c in signals) < 1e-9


@pytest.mark.slow
def test_the_osp_system_mixes_generators_and_holds_the_pose(ran):
    root, done = ran
    data = _read(root / "results" / "osp-system" / "results.csv")
    assert len(data) == 501 and "depth.y" in data.dtype.names  # the C FMU's output, recorded beside the plant's
    # y = k u, k = -1, fed p[3] at every step: under Jacobi its output at t_n is the input of t_(n-1)
    assert np.array_equal(data["depth.y"][1:], -data["plant.p[3]"][:-1]) and data["depth.y"][0] == 0.0
    theta0 = [-0.3, -0.8, -1.0, -1.0, -1.0, -0.8, -1.0, -0.1]
    assert max(np.abs(data[f"plant.theta[{k + 1}]"] - t).max() for k, t in enumerate(theta0)) < 1e-9


@pytest.mark.slow
def test_the_derived_vehicle_passes_check_and_simulate_names_the_model_difference(ran):
    root, done = ran
    check = _output(done, "uvms-cosim vehicle check")
    assert check.stdout.startswith("ok: my-rov.toml: my-rov, n = 5, m = 8") and "warning" not in check.stdout
    simulate = _output(done, "uvms-cosim simulate")
    notice = [line for line in simulate.stderr.splitlines() if "differs from the controller's model" in line]
    assert len(notice) == 1 and "my-rov" in notice[0] and "uvms-heavy-rigid" in notice[0] \
        and "net buoyancy -75 N against +0 N" in notice[0], simulate.stderr
    summary = json.loads((root / "results" / "my-rov" / "simulate" / "summary.json").read_text())
    assert summary["complete"] and summary["plant"] == "my-rov"


# -- the checks themselves, on cases of their own ----------------------------------------------------

def test_vehicle_check_warns_about_net_buoyancy_and_says_how_much(tmp_path):
    text = (ROOT / "plant" / "vehicles" / "uvms-heavy.toml").read_text()
    light = tmp_path / "light.toml"  # a copy with a 250 kg base and the 300 kg base's displaced volume
    light.write_text(text.replace('name = "uvms-heavy"', 'name = "light"').replace("mass = 300.0", "mass = 250.0", 1))
    done = subprocess.run([str(BIN / "uvms-cosim"), "vehicle", "check", str(light)], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0
    ok, warning = done.stdout.splitlines()
    # B - W = 50 kg x 9.81 = 490.5 N up, on a weight of 264.3 kg x 9.81 = 2593 N
    assert re.search(r"net buoyancy \+491 N \(19 % of the weight 2593 N, rises\)", warning), warning
    assert "neutral would be a mass of 314.3 kg" in warning and ok.startswith("ok: light.toml")
    heavier = tmp_path / "heavier.toml"  # 4 % heavier than neutral: within "a few percent", no warning
    heavier.write_text(text.replace('name = "uvms-heavy"', 'name = "heavier"').replace("mass = 300.0", "mass = 312.5", 1))
    done = subprocess.run([str(BIN / "uvms-cosim"), "vehicle", "check", str(heavier)], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0 and "warning" not in done.stdout, done.stdout
    for shipped in ("uvms-heavy", "aiauv", "space-robot"):  # neutral, or no fluid: no warning
        done = subprocess.run([str(BIN / "uvms-cosim"), "vehicle", "check", shipped], capture_output=True,
                              text=True, timeout=120)
        assert "warning" not in done.stdout, (shipped, done.stdout)


def test_the_model_mismatch_names_both_vehicles_and_the_largest_difference(tmp_path):
    from uvms.plant import load_vehicle
    from uvms.plant.plausibility import divergence_hint, model_mismatch

    heavy, rigid, aiauv, aiauv_rigid = (load_vehicle(n) for n in ("uvms-heavy", "uvms-heavy-rigid", "aiauv", "aiauv-rigid"))
    assert model_mismatch(heavy, rigid) is None  # added mass only: the controller's model by Assumption 4
    assert model_mismatch(aiauv, aiauv_rigid) is None
    text = (ROOT / "plant" / "vehicles" / "uvms-heavy.toml").read_text()
    light = tmp_path / "light.toml"
    light.write_text(text.replace('name = "uvms-heavy"', 'name = "light"').replace("mass = 300.0", "mass = 250.0", 1))
    line = model_mismatch(load_vehicle(light), rigid)
    assert line.startswith("the plant light differs from the controller's model uvms-heavy-rigid: net buoyancy "
                           "+491 N against +0 N") and "mass 264.3 / 314.3 kg" in line, line
    hint = divergence_hint(load_vehicle(light), rigid, saturated=0.25)
    assert hint.startswith("likely cause: the plant light differs") and "25 % of the last commands" in hint
    assert "singular configuration" in divergence_hint(heavy, rigid)  # nothing else to see


def test_a_declared_unit_that_differs_is_refused_and_an_undeclared_one_warned_once(tmp_path, caplog):
    """Connections: declared units that disagree are refused (tests/test_bad_inputs.py); one left
    undeclared on one side is accepted with one warning per FMU naming its variables."""
    import zipfile

    import foreign_fmus as ff
    from uvms.orchestration.cosim.master import Settings, run
    from uvms.orchestration.cosim.system import Connection, SystemDescription

    ff.build_foreign_fmus(tmp_path)
    dimensioned = tmp_path / "gain-m.fmu"  # gain2 with u and y in m
    with zipfile.ZipFile(tmp_path / "gain2.fmu") as src, zipfile.ZipFile(dimensioned, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode().replace('<Real start="0"/>', '<Real start="0" unit="m"/>', 1)
                text = text.replace("<Real/>", '<Real unit="m"/>', 1)
                data = text.replace("<LogCategories>", '<UnitDefinitions><Unit name="m"/></UnitDefinitions>\n  <LogCategories>', 1).encode()
            dst.writestr(item, data)
    system = SystemDescription("units", {"a": tmp_path / "gain2.fmu", "b": dimensioned, "c": tmp_path / "gain2.fmu"},
                               [Connection("a", "y", "b", "u"), Connection("b", "y", "c", "u")])
    with caplog.at_level("WARNING"):
        run(system, Settings(0.1, 0.3), [])
        run(system, Settings(0.1, 0.3), [])  # again in the same process: no second warning
    lines = [r.getMessage() for r in caplog.records if "declare no unit" in r.getMessage()]
    assert len(lines) == 1 and "gain2.fmu: 2 variable(s) declare no unit (y, u)" in lines[0], lines


@pytest.mark.slow
def test_validate_and_run_give_the_same_verdict_on_a_plant_with_a_wrong_declared_unit(ran, tmp_path):
    """The example plant with p[1] declared in rad (the contract says m): refused by both, for the
    same reason, from the one check they share (orchestration/run/contract.py, ``verdict``)."""
    import zipfile

    root, _ = ran
    good, bad = root / "examples" / "pythonfmu-plant" / "ThirdPartyPlant.fmu", tmp_path / "WrongUnit.fmu"
    with zipfile.ZipFile(good) as src, zipfile.ZipFile(bad, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                i = text.index('name="p[1]"')
                j = text.index("<Real/>", i)
                text = text[:j] + '<Real unit="rad"/>' + text[j + len("<Real/>"):]
                data = text.replace("<LogCategories>", '<UnitDefinitions><Unit name="rad"/></UnitDefinitions>\n\t<LogCategories>', 1).encode()
            dst.writestr(item, data)
    reason = "does not meet the plant interface (docs/interface.md): p[1]: unit rad, expected m"
    validate = subprocess.run([str(BIN / "uvms-cosim"), "validate", str(bad)], capture_output=True, text=True, timeout=300)
    assert validate.returncode == 2 and f"run --plant: refuses this FMU: {reason}" in validate.stdout, validate.stdout
    run = subprocess.run([str(BIN / "uvms-cosim"), "run", "paper", "--plant", str(bad), "--stop", "0.1", "--out",
                          str(tmp_path / "run")], capture_output=True, text=True, timeout=600)
    assert run.returncode == 2 and f"--plant {bad}: {reason}" in run.stderr, run.stderr[-2000:]
    # and the FMU with no unit at all is accepted by both (the section's own commands, above)


def test_a_diverged_run_reads_the_share_of_saturated_commands_from_its_results(tmp_path):
    """run's divergence hint counts the saturated commands among the last rows on disk, as simulate's
    does in process: 25 of the last 100 rows saturated is 25 %, earlier rows do not count."""
    from uvms.orchestration.run.metrics import recent_saturation_of_results

    rows = 300
    sat = np.zeros((rows, 2))
    sat[:150, 0] = 1.0  # early saturation, outside the last 100 rows
    sat[-25:, 1] = 1.0
    path = tmp_path / "results.csv"
    with open(path, "w") as f:
        f.write("time,plant.p[1],controller.sat_thr[1],controller.sat_joint[1]\n")
        for k in range(rows):
            f.write(f"{0.01 * k},{np.nan if k == rows - 1 else 0.0},{sat[k, 0]},{sat[k, 1]}\n")
    assert recent_saturation_of_results(path) == 0.25
    assert recent_saturation_of_results(path, last=300) == 0.5 + 25 / 300
    plain = tmp_path / "plain.csv"
    plain.write_text("time,a\n0,1\n")
    assert recent_saturation_of_results(plain) == 0.0
