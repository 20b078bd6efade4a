"""Issue #7: the bad-input catalogue, across every interface, as a user meets it on the command line.

Every case must give a non-zero exit, exactly one line on stderr that names the file, field or time
and the reason, no traceback, and no results folder that looks complete (no summary.json, or one
that says ``"complete": false``). Cases that never load an FMU run in this process through the CLI's
``main`` (any exception it let through would fail the test: that is what a user would see as a
traceback); cases that load FMUs run the CLI in a process of their own.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
import test_scenarios  # noqa: E402
import test_vehicle_files  # noqa: E402
from faults import faulty_plant  # noqa: E402
from foreign_fmus import build_foreign_fmus  # noqa: E402

from uvms.orchestration.cli import main  # noqa: E402

PAPER = test_scenarios.PAPER


def _no_complete_results(out: Path | None) -> None:
    summary = out / "summary.json" if out is not None else None
    if summary is not None and summary.exists():
        assert json.loads(summary.read_text())["complete"] is False


def _in_process(capsys, args: list[str], reason: str, out: Path | None = None) -> None:
    capsys.readouterr()
    assert main(args) != 0
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert len(lines) == 1 and reason in lines[0] and "Traceback" not in err, err
    _no_complete_results(out)


def _cli(args: list[str], reason: str, out: Path | None = None) -> None:
    done = subprocess.run([sys.executable, "-m", "uvms.orchestration.cli", *args], capture_output=True, text=True,
                          timeout=300)
    lines = done.stderr.splitlines()
    assert done.returncode != 0 and "Traceback" not in done.stderr, done.stderr[-3000:]
    assert len(lines) == 1 and reason in lines[0], done.stderr[-3000:]
    _no_complete_results(out)


# -- vehicle files (uvms-cosim vehicle check) ----------------------------------------------------
VEHICLE_CASES = {c[0]: c for c in test_vehicle_files.CASES}
VEHICLE_CASES["wrong-units"] = ("wrong-units", [("limits = [-1.5708, 1.5708]", "limits = [-90.0, 90.0]")],
                                "joints[joint1].limits", "radians (degrees given?)")


@pytest.mark.parametrize("case", ["syntax", "missing-field", "negative-mass", "inertia-not-pd", "axis-not-unit",
                                  "cyclic-or-disconnected", "assumption-1", "wrong-units"])
def test_vehicle_file(tmp_path, capsys, case):
    _, edits, field, reason = VEHICLE_CASES[case]
    text = test_vehicle_files.AIAUV
    for old, new in edits:
        assert old in text
        text = text.replace(old, new)
    (tmp_path / "bad.toml").write_text(text)
    _in_process(capsys, ["vehicle", "check", str(tmp_path / "bad.toml")], f"bad.toml: {field}")
    _in_process(capsys, ["vehicle", "check", str(tmp_path / "bad.toml")], reason)


# -- scenario files (uvms-cosim simulate) ---------------------------------------------------------
SCENARIO_CASES = {c[0]: c for c in test_scenarios.CASES}
SINGULAR = [("min_singular_value = 0.003", "min_singular_value = 0.003\ncheck_joint_limits = false"),
            ('reference = { type = "hold" }',
             'reference = { type = "min-jerk", times = [0.0, 10.0], points = [[0.0, 0.0], [1.5, 0.0]] }')]


@pytest.mark.parametrize("case", ["through-a-singularity", "assumption-2", "unknown-type", "unknown-frame",
                                  "negative-gain", "convergence-past-end"])
def test_scenario_file(tmp_path, capsys, case):
    if case == "through-a-singularity":
        edits, reason = SINGULAR, "task 'tail' (priority 3) becomes singular"
    else:
        _, edits, field, reason = SCENARIO_CASES[case]
        reason = f"bad.toml: {field}"
    text = PAPER
    for old, new in edits:
        assert old in text
        text = text.replace(old, new, 1)
    (tmp_path / "bad.toml").write_text(text)
    out = tmp_path / "out"
    _in_process(capsys, ["simulate", str(tmp_path / "bad.toml"), "--out", str(out)], reason, out)
    assert not (out / "summary.json").exists()  # refused before any run


# -- the command line -------------------------------------------------------------------------------
@pytest.mark.parametrize("args,reason", [
    (["simulate", "paper", "--step", "-0.01"], "--step: must be a positive number"),
    (["simulate", "paper", "--step", "0.03", "--stop", "1"], "is not a whole number of 0.03 s steps"),
    (["run", "paper", "--step", "0.03", "--stop", "1"], "whole number of steps"),
    (["run", "paper", "--stop", "nan"], "--step/--stop"),
    (["run", "paper", "--stop", "inf"], "need a finite step > 0 and a finite stop time"),
    (["simulate", "paper", "--stop", "0.05", "--out", "{file}/sub"], "cannot be written"),
    (["run", "paper", "--algorithm", "rk4"], "'rk4' is not one of"),
], ids=["negative-step", "stop-not-multiple", "run-stop-not-multiple", "run-nan-stop", "run-inf-stop", "unwritable-out",
        "unknown-algorithm"])
def test_command_line(tmp_path, capsys, args, reason):
    (tmp_path / "file").write_text("")
    _in_process(capsys, [a.replace("{file}", str(tmp_path / "file")) for a in args], reason)


# -- system descriptions and FMUs -------------------------------------------------------------------
@pytest.fixture(scope="module")
def foreign(tmp_path_factory):
    return build_foreign_fmus(tmp_path_factory.mktemp("foreign"))


def _variant(foreign, tmp_path, ssd=None, fmus=None) -> Path:
    """A copy of the foreign system with its .ssd (``ssd(text)``) or FMUs (``fmus[file](path)``) changed."""
    folder = tmp_path / "system"
    shutil.copytree(foreign["ssd"].parent, folder)
    if ssd is not None:
        (folder / "foreign.ssd").write_text(ssd((folder / "foreign.ssd").read_text()))
    for name, edit in (fmus or {}).items():
        edit(folder / name)
    return folder / "foreign.ssd"


def _rezip(fmu: Path, edit) -> None:
    """Rewrite an FMU archive entry by entry; ``edit(name, data)`` returns the (name or ZipInfo, data) to write."""
    with zipfile.ZipFile(fmu) as zf:
        entries = [e for info in zf.infolist() for e in edit(info.filename, zf.read(info.filename))]
    with zipfile.ZipFile(fmu, "w") as zf:
        for name, data in entries:
            zf.writestr(name, data)


def _xml(*pairs: str):
    """An FMU edit: replacements (old, new, old, new, ...) in its modelDescription.xml (each must apply)."""
    def edit(name, data):
        if name != "modelDescription.xml":
            return [(name, data)]
        text = data.decode()
        for old, new in zip(pairs[::2], pairs[1::2]):
            assert old in text, old
            text = text.replace(old, new, 1)
        return [(name, text.encode())]
    return lambda fmu: _rezip(fmu, edit)


def _extra_entry(entry, data=b"x"):
    return lambda fmu: _rezip(fmu, lambda n, d: [(n, d)] + ([(entry, data)] if n == "modelDescription.xml" else []))


def _symlink():
    link = zipfile.ZipInfo("resources/passwd")
    link.external_attr = 0o120777 << 16  # a symbolic link to /etc/passwd
    return _extra_entry(link, b"/etc/passwd")


GAIN_U = '<ScalarVariable name="u" valueReference="1" description="input" causality="input" variability="continuous">\n      <Real start="0"/>'
INTEGRATOR_X = 'causality="output">\n      <Real/>'
SYSTEM_CASES = {
    "missing-fmu": (dict(fmus={"gain2.fmu": Path.unlink}), "its FMU gain2.fmu does not exist"),
    "dangling-connection": (dict(ssd=lambda t: t.replace('endElement="fmi2_gain"', 'endElement="fmi9_gain"', 1)),
                            "endElement 'fmi9_gain' is not a component"),
    "type-mismatch": (dict(fmus={"gain2.fmu": _xml(GAIN_U, GAIN_U.replace('variability="continuous"', 'variability="discrete"')
                                                  .replace("<Real", "<Integer"))}),
                      "connection fmi1_integrator.x -> fmi2_gain.u: type mismatch, Real -> Integer"),
    "unit-mismatch": (dict(fmus={"gain2.fmu": _xml(GAIN_U, GAIN_U.replace('<Real start="0"/>', '<Real start="0" unit="m"/>'),
                                                   "<LogCategories>",
                                                   '<UnitDefinitions><Unit name="m"/></UnitDefinitions>\n  <LogCategories>'),
                                 "integrator1.fmu": _xml(INTEGRATOR_X, INTEGRATOR_X.replace("<Real/>", '<Real unit="s"/>'))}),
                      "connection fmi1_integrator.x -> fmi2_gain.u: unit mismatch, s -> m"),
    "input-to-input": (dict(ssd=lambda t: t.replace('startConnector="y"', 'startConnector="u"', 1)),
                       "fmi2_gain.u is not an output"),
    "corrupt-zip": (dict(fmus={"gain2.fmu": lambda f: f.write_bytes(f.read_bytes()[:300])}),
                    "gain2.fmu: not a readable zip archive"),
    "absolute-path-entry": (dict(fmus={"gain2.fmu": _extra_entry("/tmp/evil.txt")}),
                            "entry '/tmp/evil.txt' points outside the archive"),
    "dotdot-entry": (dict(fmus={"gain2.fmu": _extra_entry("resources/../../evil.txt")}),
                     "entry 'resources/../../evil.txt' points outside the archive"),
    "symlink-entry": (dict(fmus={"gain2.fmu": _symlink()}), "entry 'resources/passwd' is a symbolic link"),
    "model-exchange-only": (dict(fmus={"gain2.fmu": _xml("<CoSimulation", "<ModelExchange",
                                                         '''canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"''', "")}),
                            "gain2.fmu: not a co-simulation FMU"),
    "no-binary-for-this-platform": (dict(fmus={"gain2.fmu": lambda f: _rezip(f, lambda n, d: [(n.replace(
        "binaries/linux64/", "binaries/win64/"), d)])}), "fmi2_gain: load failed at t = 0 s (Cannot find shared library"),
    "wrong-guid": (dict(fmus={"gain2.fmu": _xml('guid="{8c4e810f', 'guid="{00000000')}),
                   "fmi2_gain: fmi2Instantiate failed at t = 0 s (gain2: wrong GUID)"),
    "nested-system": (dict(ssd=lambda t: t.replace("<ssd:Elements>", '<ssd:Elements>\n      <ssd:System name="inner"/>', 1)),
                      "nested systems are not supported"),
    "system-level-binding": (dict(ssd=lambda t: t.replace("<ssd:Elements>", '<ssd:ParameterBindings><ssd:ParameterBinding>'
                                                          '<ssd:ParameterValues><ssv:ParameterSet version="1.0" name="s">'
                                                          '<ssv:Parameters/></ssv:ParameterSet></ssd:ParameterValues>'
                                                          '</ssd:ParameterBinding></ssd:ParameterBindings>\n    <ssd:Elements>', 1)),
                             "system-level parameter bindings are not supported"),
    "entity-in-model-description": (dict(fmus={"gain2.fmu": _xml("?>", '?><!DOCTYPE x [<!ENTITY big "boom">]>')}),
                                    "DTDs and entities are not allowed"),
}


@pytest.mark.parametrize("case", list(SYSTEM_CASES))
def test_system_description_or_fmu(foreign, tmp_path, case):
    spec, reason = SYSTEM_CASES[case]
    ssd = _variant(foreign, tmp_path, **spec)
    out = tmp_path / "out"
    _cli(["run", str(ssd), "--stop", "1", "--out", str(out)], reason, out)


def test_an_ssp_archive_with_a_dotdot_entry_is_refused_before_extraction(foreign, tmp_path):
    ssp = tmp_path / "evil.ssp"
    with zipfile.ZipFile(ssp, "w") as zf:
        zf.writestr("SystemStructure.ssd", foreign["ssd"].read_text())
        zf.writestr("../outside.txt", "x")
    _cli(["run", str(ssp), "--stop", "1", "--out", str(tmp_path / "out")], "entry '../outside.txt' points outside")
    assert not (tmp_path / "outside.txt").exists() and not list((tmp_path / "out").glob("system*"))


# -- run time: a plant that fails, saturating thrusters ---------------------------------------------
@pytest.fixture(scope="module")
def paper_fmus(tmp_path_factory):
    from uvms.fmus.build import build_fmus
    return build_fmus("paper", out_dir=tmp_path_factory.mktemp("paper"))


@pytest.mark.parametrize("kind,reason", [
    ("nan", "plant: output p[1] is nan at t = 0.21 s"),
    ("raise", "plant: doStep failed at t = 0.2 s (plant: at t = 0.2 s: injected fault)"),
])
def test_a_plant_failing_mid_run(paper_fmus, tmp_path, kind, reason):
    bad = faulty_plant(paper_fmus["plant"], tmp_path / "UVMSPlant_faulty.fmu", kind, at=0.2)
    out = tmp_path / "out"
    _cli(["run", "paper", "--plant", str(bad), "--stop", "1", "--out", str(out)], reason, out)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is False and summary["last_time_s"] == 0.2
    rows = (out / "results.csv").read_text().splitlines()
    assert len(rows) == 1 + summary["rows"]  # the rows up to the failure, readable


def test_thrusters_saturating_in_a_run_that_stops_on_saturation(tmp_path, capsys):
    text = PAPER.replace('format = "uvms-scenario"', 'format = "uvms-scenario"\nstop_on_saturation = true')
    cg_ref = 'times = [0.0, 20.0], points = [[0.0, 0.0, 0.0], [1.0, 0.5, 0.3]] }\n\n[[tasks]]\nname = "ee"'
    assert cg_ref in text  # the CG asked to move 5 m in 2 s: more thrust than the thrusters have
    text = text.replace(cg_ref, cg_ref.replace("[0.0, 20.0]", "[0.0, 2.0]").replace("[1.0, 0.5, 0.3]", "[5.0, 0.0, 0.0]"))
    (tmp_path / "sat.toml").write_text(text)
    out = tmp_path / "out"
    args = ["simulate", str(tmp_path / "sat.toml"), "--out", str(out), "--no-feasibility-check", "--stop", "3"]
    _in_process(capsys, args, "saturated: command", out)
    main(args)
    err = capsys.readouterr().err
    assert err.startswith("error: sat.toml: t = ") and "thruster" in err and "beyond [" in err, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is False and "saturated" in summary["reason"]
    # the same through the co-simulation: the controller FMU refuses, naming itself and the time
    _cli(["run", str(tmp_path / "sat.toml"), "--out", str(tmp_path / "run"), "--no-feasibility-check", "--stop", "3"],
         "(controller: at t = ", tmp_path / "run")


# -- hostile documents, stale results, limits, a disk that fills up ----------------------------------
@pytest.mark.parametrize("text,reason", [
    ("x = " + "[" * 100_000 + "]" * 100_000 + "\n", "bad.toml: syntax: nested too deeply"),
    (test_vehicle_files.AIAUV.replace("mass = 25.761059759", "mass = 1" + "0" * 400, 1),
     "must be finite (got an integer beyond the float range)"),
    (test_vehicle_files.AIAUV.replace('format = "uvms-vehicle"', 'format = "uvms-vehicle"\nextends = 5', 1),
     "bad.toml: extends: must be a vehicle name or a .toml path"),
], ids=["deep-nesting", "huge-integer", "extends-not-a-name"])
def test_hostile_vehicle_documents(tmp_path, capsys, text, reason):
    (tmp_path / "bad.toml").write_text(text)
    _in_process(capsys, ["vehicle", "check", str(tmp_path / "bad.toml")], reason)


def test_a_device_is_not_a_document(capsys):
    _in_process(capsys, ["vehicle", "check", "/dev/zero"], "file: is not a regular file")
    _in_process(capsys, ["simulate", "/dev/zero"], "file: is not a regular file")


def test_a_failed_run_leaves_no_earlier_complete_summary_behind(foreign, tmp_path):
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "-m", "uvms.orchestration.cli", "run", str(foreign["ssd"]), "--stop", "1",
                           "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and json.loads((out / "summary.json").read_text())["complete"] is True
    _cli(["run", str(foreign["ssd"]), "--step", "0.3", "--stop", "1", "--out", str(out)], "whole number of steps", out)
    assert "superseded" in json.loads((out / "summary.json").read_text())["reason"]


def test_a_model_description_that_unpacks_too_large_is_refused(foreign, tmp_path):
    ssd = _variant(foreign, tmp_path, fmus={"gain2.fmu": _xml("</fmiModelDescription>",
                                                              "<!--" + "x" * (65 * 2**20) + "-->\n</fmiModelDescription>")})
    _cli(["run", str(ssd), "--stop", "1", "--out", str(tmp_path / "out")], "modelDescription.xml unpacks to 65 MiB")


def test_a_connection_between_arrays_of_different_sizes_is_refused(paper_fmus, tmp_path):
    from uvms.controller.scenario import load_scenario
    from uvms.orchestration.cosimulate import default_system
    from uvms.orchestration.cosim.ssp import write_ssd
    system, connectors = default_system(load_scenario("paper"), paper_fmus)
    ssd = Path(paper_fmus["plant"]).parent / "size.ssd"
    write_ssd(ssd, system, connectors)
    text = ssd.read_text().replace("</ssd:Connections>", '  <ssd:Connection startElement="controller" startConnector='
                                   '"tau_joint" endElement="plant" endConnector="tau_thr"/>\n    </ssd:Connections>', 1)
    ssd.write_text(text)
    _cli(["run", str(ssd), "--stop", "0.1", "--out", str(tmp_path / "out")],
         "connection controller.tau_joint -> plant.tau_thr: size mismatch (8 -> 9 elements)", tmp_path / "out")


def test_a_disk_that_fills_up_mid_run_is_a_one_line_error_and_the_run_is_marked(foreign, tmp_path):
    import resource
    import signal

    def small_files():  # files of at most 200 kB: the results stop fitting after a few thousand rows
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (200_000, 200_000))

    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "-m", "uvms.orchestration.cli", "run", str(foreign["ssd"]), "--stop", "2000",
                           "--out", str(out)], capture_output=True, text=True, timeout=300, preexec_fn=small_files)
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr[-2000:]
    assert done.stderr.count("\n") == 1 and "the results cannot be written at t = " in done.stderr, done.stderr
    _no_complete_results(out)


@pytest.mark.parametrize("name", ['x"""\nimport os\n"""', "../../escaped/evil"], ids=["code", "path"])
def test_a_scenario_name_can_carry_neither_code_nor_a_path(tmp_path, capsys, name):
    """The scenario's name goes into file names and the FMUs it builds: only a plain identifier is taken."""
    text = PAPER.replace('name = "paper"', f"name = {json.dumps(name)}", 1)
    (tmp_path / "bad.toml").write_text(text)
    _in_process(capsys, ["build", "--scenario", str(tmp_path / "bad.toml"), "--out", str(tmp_path / "dist")],
                "bad.toml: name:")
    assert not (tmp_path / "dist").exists() and not (tmp_path.parent / "escaped").exists()


def test_overflowing_derived_vehicle_values_and_non_finite_start_values_are_refused(foreign, tmp_path, capsys):
    (tmp_path / "bad.toml").write_text(test_vehicle_files.AIAUV.replace('inertia = "from-geometry"    # solid cylinder about the CG',
                                                                      'inertia = { ixx = 1e200, iyy = 1e200, izz = 1e200 }', 1))
    _in_process(capsys, ["vehicle", "check", str(tmp_path / "bad.toml")], "bad.toml: links[link0].")
    ssd = foreign["ssd"].read_text()
    i = ssd.index('<ssv:Real value="')
    j = ssd.index('"', i + len('<ssv:Real value="'))
    (foreign["ssd"].parent / "nan.ssd").write_text(ssd[:i] + '<ssv:Real value="nan' + ssd[j:])
    _cli(["run", str(foreign["ssd"].parent / "nan.ssd"), "--stop", "1", "--out", str(tmp_path / "out")],
         "only finite real values are supported (got 'nan')")


@pytest.mark.parametrize("gain,reason", [("[[1.0, 2.0], [3.0]]", "rows of one length"), ("1e308", "at most 1e150")],
                         ids=["ragged-matrix", "huge"])
def test_gains_that_are_no_matrix_or_absurd_name_their_field(tmp_path, capsys, gain, reason):
    text = PAPER.replace("gains = { Lambda = 1.0, K = 10.0, D = 10.0 }", f"gains = {{ Lambda = 1.0, K = {gain}, D = 10.0 }}")
    (tmp_path / "bad.toml").write_text(text)
    _in_process(capsys, ["simulate", str(tmp_path / "bad.toml"), "--out", str(tmp_path / "out")],
                f"bad.toml: tasks[tail].gains.K: ")
    _in_process(capsys, ["simulate", str(tmp_path / "bad.toml"), "--out", str(tmp_path / "out")], reason)
