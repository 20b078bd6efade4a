"""System files as other tools write them (issue #11, sections 2, 3 and 5): OSP variable groups,
signal and signal-group connections through Sum and VectorSum (libcosim agrees, in
test_foreign_fmus.py), FMUs whose model descriptions have defects (--lenient), .ssp archives
extracted to OUT/system, and what inspect and validate say."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
import foreign_fmus as ff  # noqa: E402

from uvms.orchestration.run.cosimulate import run_system  # noqa: E402
from uvms.plant.errors import UvmsError  # noqa: E402

CLI = [sys.executable, "-m", "uvms.orchestration.cli"]


@pytest.fixture(scope="module")
def foreign(tmp_path_factory):
    return ff.build_foreign_fmus(tmp_path_factory.mktemp("foreign"))


def _read(path):
    return np.genfromtxt(path, delimiter=",", names=True, deletechars="")


def _copy(foreign, tmp_path) -> Path:
    folder = tmp_path / "system"
    shutil.copytree(foreign["ssd"].parent, folder)
    return folder


# -- OSP ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_variable_groups_sums_and_vector_sums_expand_to_the_connections_they_mean(foreign, tmp_path, algorithm):
    summary = run_system(foreign["osp_groups"], tmp_path, stop=2.0, algorithm=algorithm)
    assert summary["complete"] and summary["step_s"] == 0.1  # no <Algorithm>: fixed step
    data = _read(tmp_path / "results.csv")
    if algorithm == "jacobi":
        for name, values in ff.expected_groups().items():
            assert np.abs(data[name] - values).max() < 1e-12, name
    else:  # Gauss-Seidel: the loop mass-damper broken by name, damper first; then the mass with the new y;
        X, G = data["mass.x"], data["damper.y"]  # the probes see both new values
        assert np.allclose(G[1:], ff.K * X[:-1], atol=1e-14) and np.allclose(X[1:], X[:-1] + 0.1 * G[1:], atol=1e-14)
        assert np.allclose(data["probe_sum.y"], ff.KP * (X + G), atol=1e-14)
    assert np.array_equal(data["probe_sum.y"], data["probe_vector.y"])  # Sum and VectorSum of the same terms


def test_the_groups_expand_in_model_description_order_and_inspect_shows_it(foreign, tmp_path):
    done = subprocess.run(CLI + ["inspect", str(foreign["osp_groups"])], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    connections = done.stdout.split("  connections:\n")[1].splitlines()
    assert connections == ["  damper.y -> mass.u", "  mass.x -> damper.u",  # the port: Force, then LinearVelocity
                           "  mass.x -> probe_sum.u  (a term of a sum)", "  damper.y -> probe_sum.u  (a term of a sum)",
                           "  mass.x -> probe_vector.u  (a term of a sum)",
                           "  damper.y -> probe_vector.u  (a term of a sum)"]


GROUP_CASES = {  # the damper's end of the port connection replaced by another group
    "type": ("in", "VariableGroupConnection mass.flange (LinearMechanicalPort) <-> damper.in (Generic): the groups "
                   "are of different types"),
    "nested": ("force", "VariableGroupConnection mass.flange (LinearMechanicalPort) <-> damper.force (Force): the "
                        "groups are of different types"),
    "missing": ("nothere", "variable group damper.nothere: no such group in its OSP model description (groups: "
                           "flange, in, out)"),
}


@pytest.mark.parametrize("case", list(GROUP_CASES))
def test_group_connection_errors_name_both_ends(foreign, tmp_path, case):
    group, reason = GROUP_CASES[case]
    folder = _copy(foreign, tmp_path)
    text = (folder / "OspSystemStructure-groups.xml").read_text()
    old = '<VariableGroup simulator="damper" name="flange"/>'
    assert text.count(old) == 1
    (folder / "bad.xml").write_text(text.replace(old, f'<VariableGroup simulator="damper" name="{group}"/>'))
    with pytest.raises(UvmsError) as err:
        run_system(folder / "bad.xml", tmp_path / "out", stop=1.0)
    assert str(err.value).startswith(f"{folder / 'bad.xml'}: ") and reason in str(err.value), str(err.value)


def test_a_group_connection_without_the_model_description_says_where_it_looked(foreign, tmp_path):
    folder = _copy(foreign, tmp_path)
    (folder / "gain2_OspModelDescription.xml").unlink()
    with pytest.raises(UvmsError, match="damper has no OSP model description .gain2_OspModelDescription.xml is "
                                        "neither next to its FMU nor next to the system structure."):
        run_system(folder / "OspSystemStructure-groups.xml", tmp_path / "out", stop=1.0)


def test_groups_of_different_sizes_are_refused(foreign, tmp_path):
    folder = _copy(foreign, tmp_path)
    md = folder / "gain2_OspModelDescription.xml"
    md.write_text(md.read_text().replace('<Force name="force"><Variable ref="y" unit="N"/></Force>',
                                         '<Force name="force"><Variable ref="y"/><Variable ref="k"/></Force>'))
    with pytest.raises(UvmsError, match=r"mass.force \(Force\) <-> damper.force \(Force\): the groups differ in size "
                                        r"\(0 groups and 1 variables against 0 and 2\)"):
        run_system(folder / "OspSystemStructure-groups.xml", tmp_path / "out", stop=1.0)


def test_an_unknown_osp_function_is_refused_by_name(foreign, tmp_path):
    folder = _copy(foreign, tmp_path)
    text = (folder / "OspSystemStructure.xml").read_text().replace(
        '<LinearTransformation name="scale" factor="2.0" offset="0.5"/>', '<Multiply name="scale"/>')
    (folder / "bad.xml").write_text(text)
    with pytest.raises(UvmsError, match="function 'scale': Multiply is not supported .LinearTransformation, Sum and "
                                        "VectorSum are."):
        run_system(folder / "bad.xml", tmp_path / "out", stop=1.0)


# -- --lenient ------------------------------------------------------------------------------------

def test_an_fmu_with_a_duplicate_name_runs_with_lenient_by_value_reference(foreign, tmp_path):
    folder = _copy(foreign, tmp_path)
    ff.build_duplicate_name_gain(folder / "gain2.fmu")
    run = CLI + ["run", str(folder / "foreign.ssd"), "--out", str(tmp_path / "out")]
    done = subprocess.run(run, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
    assert done.stderr == (f'error: {folder / "gain2.fmu"}: its model description has 1 problem, the first: The '
                           f'variable name "u" (line 38) is not unique. Run with --lenient to load it anyway (by value '
                           f'reference, the problems as warnings).\n')
    done = subprocess.run(run + ["--lenient"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    warnings = [line for line in done.stderr.splitlines() if "WARNING" in line]
    assert warnings == [f'WARNING uvms.orchestration.cosim.archives: {folder / "gain2.fmu"}: model-description problem, '
                        f'loaded anyway (--lenient): The variable name "u" (line 38) is not unique.']  # once
    data, want = _read(tmp_path / "out" / "results.csv"), ff.expected("jacobi")
    for name in ("fmi1_integrator.x", "fmi2_gain.y", "fmi3_template.y0"):  # u means value reference 1, the input
        assert np.abs(data[name] - want[name]).max() < 1e-12, name


def test_validate_and_inspect_say_whether_run_accepts_an_fmu(foreign, tmp_path):
    folder = _copy(foreign, tmp_path)
    ff.build_duplicate_name_gain(folder / "gain2.fmu")
    scheduled = ff.build_scheduled_execution_fmu(folder / "scheduled3.fmu")
    done = subprocess.run(CLI + ["validate", str(folder / "gain2.fmu")], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "run: refuses this FMU: its model description has 1 problem" in done.stdout
    assert "Run with --lenient to load it anyway" in done.stdout
    done = subprocess.run(CLI + ["validate", "--lenient", str(folder / "gain2.fmu")], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0 and "run --lenient: accepts this FMU" in done.stdout, done.stdout + done.stderr
    assert done.stderr.count("not unique") == 1  # the problem as a warning, once
    done = subprocess.run(CLI + ["validate", str(folder / "integrator1.fmu")], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and "run: accepts this FMU" in done.stdout
    reason = ("an FMI 3.0 scheduled-execution FMU (no CoSimulation interface): its model partitions run when a "
              "scheduler activates their clocks, which this fixed-step co-simulation master does not do")
    done = subprocess.run(CLI + ["validate", str(scheduled)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and f"run: refuses this FMU: {reason}" in done.stdout, done.stdout
    done = subprocess.run(CLI + ["inspect", str(scheduled)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and f"  run: refuses this FMU: {reason}" in done.stdout
    system = folder / "scheduled.ssd"
    system.write_text(foreign["ssd"].read_text().replace('source="gain2.fmu"', 'source="scheduled3.fmu"'))
    with pytest.raises(UvmsError, match=re.escape(f"scheduled3.fmu: {reason}")):
        run_system(system, tmp_path / "out", stop=1.0)


# -- .ssp archives, inspect, step and stop --------------------------------------------------------

def _ssp(foreign, path: Path, gain: Path | None = None) -> Path:
    text = foreign["ssd"].read_text()
    for fmu in ff.COMPONENTS.values():
        text = text.replace(f'source="{fmu}"', f'source="resources/{fmu}"')
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("SystemStructure.ssd", text)
        for fmu in ff.COMPONENTS.values():
            zf.write(gain if gain is not None and fmu == "gain2.fmu" else foreign["ssd"].parent / fmu, f"resources/{fmu}")
    return path


def test_an_ssp_archive_is_extracted_to_out_system_and_removed_unless_kept(foreign, tmp_path):
    ssp = _ssp(foreign, tmp_path / "loop.ssp")
    summary = run_system(ssp, tmp_path / "a", stop=2.0)
    assert summary["complete"] and not (tmp_path / "a" / "system").exists()
    data, want = _read(tmp_path / "a" / "results.csv"), ff.expected("jacobi")
    assert np.abs(data["fmi1_integrator.x"] - want["fmi1_integrator.x"]).max() < 1e-12
    run_system(ssp, tmp_path / "b", stop=2.0, keep=True)
    assert (tmp_path / "b" / "system" / "SystemStructure.ssd").is_file()
    assert (tmp_path / "b" / "system" / "resources" / "gain2.fmu").is_file()
    run_system(ssp, tmp_path / "b", stop=2.0, keep=True)  # again into the same folder: replaced
    (tmp_path / "c" / "system").mkdir(parents=True)  # not ours: refused, not overwritten
    (tmp_path / "c" / "system" / "mine.txt").write_text("x")
    with pytest.raises(UvmsError, match="system: exists and is not a folder this tool extracted a system into"):
        run_system(ssp, tmp_path / "c", stop=2.0)
    assert (tmp_path / "c" / "system" / "mine.txt").read_text() == "x"


def test_messages_about_an_fmu_in_an_archive_name_the_archive_and_the_entry(foreign, tmp_path):
    bad = ff.build_duplicate_name_gain(shutil.copy(foreign["fmi2_gain"], tmp_path / "gain2.fmu"))
    ssp = _ssp(foreign, tmp_path / "loop.ssp", gain=bad)
    with pytest.raises(UvmsError) as err:
        run_system(ssp, tmp_path / "out", stop=2.0)
    assert str(err.value).startswith(f"{ssp}!resources/gain2.fmu: its model description has 1 problem")
    assert "/system/" not in str(err.value) and not (tmp_path / "out" / "system").exists()
    done = subprocess.run(CLI + ["inspect", "--lenient", str(ssp)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and f"FMU {ssp}!resources/gain2.fmu" in done.stdout, done.stdout + done.stderr
    assert f"{ssp}!resources/gain2.fmu: model-description problem, loaded anyway (--lenient)" in done.stderr


def test_inspect_shows_versions_generators_instances_files_bindings_and_the_base_step(foreign):
    done = subprocess.run(CLI + ["inspect", str(foreign["osp_multirate"])], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    out = done.stdout
    assert "  base step 0.1 s, the system structure's base step" in out
    assert "  fmi1_integrator  FMI 1.0, integrator1, generated by uvms-cosim tests/foreign (hand-written C)" in out
    assert f"FMU {foreign['fmi1_integrator']}" in out and "step 0.2 s, 2 x the base step" in out
    assert "  fmi3_template    FMI 3.0, model, generated by FMPy" in out and "parameter bindings: p0 = 0.75" in out
    done = subprocess.run(CLI + ["inspect", str(foreign["ssd"])], capture_output=True, text=True, timeout=60)
    assert "  base step 0.1 s, the smallest default-experiment step of the FMUs" in done.stdout
    assert "  stop time 2 s, the system's default experiment" in done.stdout


def test_give_step_and_stop_says_which_is_missing(foreign, tmp_path):
    from foreign_typed import ssd_text

    folder = _copy(foreign, tmp_path)
    ssd = folder / "alone.ssd"
    ssd.write_text(ssd_text("alone", {"i": "integrator1.fmu"}, [], {}))  # FMI 1.0 has no step; the system a stop
    with pytest.raises(UvmsError, match=r"alone.ssd: give --step \(neither the system nor its FMUs say it\)$"):
        run_system(ssd, tmp_path / "out")
    assert run_system(ssd, tmp_path / "ok", step=0.5)["stop_s"] == 2.0
    ssd.write_text(ssd.read_text().replace('  <ssd:DefaultExperiment startTime="0.0" stopTime="2.0"/>\n', ""))
    with zipfile.ZipFile(folder / "integrator1.fmu") as zf:
        entries = {i.filename: zf.read(i.filename) for i in zf.infolist()}
    xml = entries["modelDescription.xml"]
    entries["modelDescription.xml"] = xml.replace(b'  <DefaultExperiment startTime="0" stopTime="1" tolerance="1e-6"/>\n', b"")
    assert entries["modelDescription.xml"] != xml
    with zipfile.ZipFile(folder / "integrator1.fmu", "w") as zf:
        for name, data in entries.items():
            zf.writestr(name, data)
    with pytest.raises(UvmsError, match=r"give --step and --stop \(neither the system nor its FMUs say them\)$"):
        run_system(ssd, tmp_path / "out")
    with pytest.raises(UvmsError, match=r"give --stop \(neither the system nor its FMUs say it\)$"):
        run_system(ssd, tmp_path / "out", step=0.5)


def test_an_ssp_mapping_transformation_is_refused_by_name(foreign, tmp_path):
    folder = _copy(foreign, tmp_path)
    text = (folder / "foreign.ssd").read_text().replace(
        '<ssc:LinearTransformation factor="2.0" offset="0.5"/>',
        '<ssc:IntegerMappingTransformation><ssc:MapEntry source="1" target="2"/></ssc:IntegerMappingTransformation>')
    (folder / "mapping.ssd").write_text(text)
    with pytest.raises(UvmsError, match="mapping.ssd: connection IntegerMappingTransformations are not supported "
                                        r"\(linear transformations are\)"):
        run_system(folder / "mapping.ssd", tmp_path / "out", stop=1.0)
