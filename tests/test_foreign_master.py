"""The master is generic (issue #5, section 5): FMUs this project did not make (FMI 1.0, 2.0 and
3.0, tests/foreign_fmus.py) run from their own SSP and OSP system files, with linear
transformations and multi-rate, and give the closed-form recurrences of tests/foreign/README.md."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from foreign_fmus import build_foreign_fmus, expected  # noqa: E402

from uvms.orchestration.run.cosimulate import run_system  # noqa: E402
from uvms.plant.errors import UvmsError  # noqa: E402

SIGNALS = ("fmi1_integrator.x", "fmi2_gain.y", "fmi3_template.y0")


@pytest.fixture(scope="module")
def foreign(tmp_path_factory):
    return build_foreign_fmus(tmp_path_factory.mktemp("foreign"))


def _read(path):
    return np.genfromtxt(path, delimiter=",", names=True, deletechars="")


CASES = [  # system file, algorithm, expected recurrence, with the linear transformation
    ("ssd", "jacobi", "jacobi", True),
    ("ssd", "gauss-seidel", "gauss-seidel", True),
    ("ssd_plain", "jacobi", "jacobi", False),
    ("osp", "jacobi", "jacobi", True),
    ("osp_plain", "gauss-seidel", "gauss-seidel", False),
    ("osp_multirate", "jacobi", "multirate", True),
    ("osp_plain_multirate", "jacobi", "multirate", False),
]


@pytest.mark.parametrize("system,algorithm,recurrence,transform", CASES)
def test_foreign_fmus_follow_the_recurrence_of_their_system(foreign, tmp_path, system, algorithm, recurrence, transform):
    summary = run_system(foreign[system], tmp_path, algorithm=algorithm, stop=2.0)
    assert summary["complete"] and summary["step_s"] == 0.1  # the base step from the system or the FMUs
    data, ref = _read(tmp_path / "results.csv"), expected(recurrence, transform=transform)
    assert len(data) == 21
    for name in SIGNALS:
        assert np.abs(data[name] - ref[name]).max() < 1e-12, name
    if "multirate" in system:
        assert summary["step_multiples"] == {"fmi1_integrator": 2, "fmi2_gain": 1, "fmi3_template": 1}


def test_a_transformation_changes_the_answer(foreign, tmp_path):
    """Guard for the test above: the master's results with and without the transformation differ."""
    for system in ("ssd", "ssd_plain"):
        run_system(foreign[system], tmp_path / system, stop=2.0)
    a, b = _read(tmp_path / "ssd" / "results.csv"), _read(tmp_path / "ssd_plain" / "results.csv")
    assert np.abs(a["fmi1_integrator.x"] - b["fmi1_integrator.x"]).max() > 0.1


def test_multi_rate_publishes_a_slow_component_only_when_its_step_ends(foreign, tmp_path):
    for algorithm in ("jacobi", "gauss-seidel"):
        run_system(foreign["osp_plain_multirate"], tmp_path / algorithm, algorithm=algorithm, stop=2.0)
        x = _read(tmp_path / algorithm / "results.csv")["fmi1_integrator.x"]
        assert np.array_equal(x[1::2], x[0:-1:2]), algorithm  # odd rows hold the last published value
        assert np.all(x[2::2] != x[0:-2:2]), algorithm  # and it changes when the 0.2 s step ends


def test_the_base_step_does_not_rescale_a_components_step(foreign, tmp_path):
    summary = run_system(foreign["osp_plain_multirate"], tmp_path / "a", step=0.05, stop=2.0)
    assert summary["step_multiples"]["fmi1_integrator"] == 4  # 0.2 s = 4 x 0.05 s
    with pytest.raises(UvmsError, match="not a whole number of fmi1_integrator's 0.2 s steps"):
        run_system(foreign["osp_plain_multirate"], tmp_path / "b", stop=0.3)
    with pytest.raises(UvmsError, match="its step 0.2 s is not a whole multiple of the base step 0.15 s"):
        run_system(foreign["osp_plain_multirate"], tmp_path / "c", step=0.15, stop=0.3)


def test_an_output_the_fmu_cannot_deliver_fails_naming_it_and_record_can_leave_it_out(foreign, tmp_path):
    """gain2.fmu with an Integer output declared that its binary does not have: every output of every
    type is recorded, so the run fails naming the FMI call and the FMU's message; --record globs
    that leave it out run."""
    import shutil
    import zipfile
    folder = tmp_path / "system"
    shutil.copytree(foreign["ssd"].parent, folder)
    fmu = folder / "gain2.fmu"
    with zipfile.ZipFile(fmu) as zf:
        entries = {i.filename: zf.read(i.filename) for i in zf.infolist()}
    xml = entries["modelDescription.xml"].decode()
    count = ('    <ScalarVariable name="count" valueReference="9" causality="output" variability="discrete" '
             'initial="exact">\n      <Integer start="0"/>\n    </ScalarVariable>\n  </ModelVariables>')
    xml = xml.replace("  </ModelVariables>", count, 1).replace('<Unknown index="3" dependencies="2" dependenciesKind="fixed"/>',
                                                                '<Unknown index="3" dependencies="2" dependenciesKind="fixed"/>'
                                                                '\n      <Unknown index="4" dependencies=""/>', 1)
    entries["modelDescription.xml"] = xml.encode()
    with zipfile.ZipFile(fmu, "w") as zf:
        for name, data in entries.items():
            zf.writestr(name, data)
    with pytest.raises(UvmsError, match=r"fmi2_gain: fmi2GetInteger failed at t = 0 s \(fmi2GetInteger: this FMU has "
                                        r"no variable of that type\)"):
        run_system(folder / "foreign.ssd", tmp_path / "out", stop=2.0)
    summary = run_system(folder / "foreign.ssd", tmp_path / "out", stop=2.0, record_patterns=["*.x", "*.y", "*.y0"])
    assert summary["complete"] and "fmi2_gain.count" not in _read(tmp_path / "out" / "results.csv").dtype.names


def test_system_errors_name_the_file_and_the_reason(foreign, tmp_path):
    osp = foreign["osp"].read_text()
    ssd = foreign["ssd"].read_text()
    cases = {
        "rate.xml": (osp.replace('name="fmi1_integrator" source="integrator1.fmu" stepSize="0.1"',
                                 'name="fmi1_integrator" source="integrator1.fmu" stepSize="0.15"'),
                     "fmi1_integrator: its step 0.15 s is not a whole multiple of the base step 0.1 s"),
        "nofmu.xml": (osp.replace('source="gain2.fmu"', 'source="nothere.fmu"'), "its FMU nothere.fmu does not exist"),
        "product.xml": (osp.replace('<LinearTransformation name="scale" factor="2.0" offset="0.5"/>',
                                    '<Product name="scale" inputCount="2"/>'), "Product is not supported"),
        "kind.ssd": (ssd.replace('endConnector="u0"', 'endConnector="y0"', 1), "is not an input"),
    }
    for name, (text, reason) in cases.items():
        path = foreign["ssd"].parent / name
        path.write_text(text)
        with pytest.raises(UvmsError, match=reason.replace("(", r"\(").replace(")", r"\)")) as err:
            run_system(path, tmp_path / name, stop=1.0)
        assert "\n" not in str(err.value)


def test_run_and_inspect_from_the_command_line(foreign, tmp_path):
    cli = [sys.executable, "-m", "uvms.orchestration.cli"]
    done = subprocess.run(cli + ["run", str(foreign["osp_multirate"]), "--stop", "2", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert json.loads((tmp_path / "summary.json").read_text())["complete"] is True
    done = subprocess.run(cli + ["inspect", str(foreign["ssd"])], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and "fmi2_gain.y -> fmi3_template.u0  (x 2 + 0.5)" in done.stdout, done.stdout


def test_a_discarded_step_ends_the_run_if_the_fmu_terminated_else_fails_naming_it(foreign, tmp_path):
    from foreign_fmus import build_discarding_gain
    import shutil
    for terminate in (True, False):
        folder = tmp_path / f"terminate-{terminate}"
        shutil.copytree(foreign["ssd"].parent, folder)
        build_discarding_gain(folder / "gain2.fmu", 1.0, terminate)
        if terminate:
            summary = run_system(folder / "foreign.ssd", folder / "out", stop=2.0)
            assert summary["complete"] and summary["terminated_by"] == "fmi2_gain" and summary["stop_s"] == 1.0
            data = _read(folder / "out" / "results.csv")
            ref = expected("jacobi")
            assert len(data) == 11 and np.abs(data["fmi1_integrator.x"] - ref["fmi1_integrator.x"][:11]).max() < 1e-12
        else:
            with pytest.raises(UvmsError, match=r"fmi2_gain: discarded the step from t = 1 s over 0.1 s "
                                                r"\(fmi2DoStep: cannot step past t = 1\)"):
                run_system(folder / "foreign.ssd", folder / "out", stop=2.0)
            summary = json.loads((folder / "out" / "summary.json").read_text())
            assert summary["complete"] is False and summary["rows"] == 11 and summary["last_time_s"] == 1.0
            assert len(_read(folder / "out" / "results.csv")) == 11  # the rows up to the failure stay
