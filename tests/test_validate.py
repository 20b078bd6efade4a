"""``uvms-cosim validate`` (issue #21): it recognises the contract an FMU claims from its interface
(plant, controller-allocator, reference generator) and checks that one; an FMU claiming none gets FMI
compliance only, and says so; its verdict (the last line) never contradicts the exit status."""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest

from uvms.orchestration.cli import main


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    from uvms.fmus.build import build_fmus

    return build_fmus("paper", out_dir=tmp_path_factory.mktemp("validate") / "fmus")


def _edited(src: Path, dst: Path, *pairs: str) -> Path:
    """A copy of the FMU whose model description has each (old, new) replaced everywhere."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                for old, new in zip(pairs[::2], pairs[1::2]):
                    assert old in text, old
                    text = text.replace(old, new)
                data = text.encode()
            zout.writestr(item, data)
    return dst


def _validate(capsys, path: Path) -> tuple[int, list[str], str]:
    capsys.readouterr()
    code = main(["validate", str(path)])
    out = capsys.readouterr()
    lines = out.out.splitlines()
    # the verdict: "ok:" last exactly when the status is 0, else one error line and no "accepts"
    assert (code == 0) == lines[-1].startswith("ok: "), (code, lines)
    if code:
        assert out.err.count("\n") == 1 and out.err.startswith("error: ") and "run: accepts" not in out.out
    return code, lines, out.err


@pytest.mark.parametrize("kind,contract", [("plant", "the plant (UVMSPlant)"),
                                           ("controller", "the controller-allocator (TaskPriorityController)"),
                                           ("reference", "the reference generator (ReferenceGenerator)")])
def test_each_of_the_three_fmus_meets_the_contract_it_claims(fmus, capsys, kind, contract):
    code, lines, _ = _validate(capsys, fmus[kind])
    assert code == 0 and lines[0].endswith(f"claims the contract of {contract} (docs/interface.md)"), lines
    run = "run --plant" if kind == "plant" else "run"  # a plant is given to run with --plant
    assert lines[1:] == [f"{run}: accepts this FMU", f"ok: {fmus[kind]}"]  # no problem line (it used to print 46)


def test_a_controller_missing_a_saturation_flag_fails_its_own_contract(fmus, capsys, tmp_path):
    bad = _edited(fmus["controller"], tmp_path / "bad.fmu", 'name="sat_joint[8]"', 'name="sat_joint_8"')
    code, lines, err = _validate(capsys, bad)
    assert code == 2 and "controller-allocator" in lines[0]
    assert "sat_joint: expected 8 elements sat_joint[1..8], found 7" in lines
    assert not any("expected input" in line or "expected output" in line for line in lines)  # its own contract only
    assert "of the controller contract" in err


def test_a_reference_generator_missing_an_acceleration_fails_its_own_contract(fmus, capsys, tmp_path):
    bad = _edited(fmus["reference"], tmp_path / "bad.fmu", 'name="ee.xdd_d[', 'name="ee.acc[')
    code, lines, _ = _validate(capsys, bad)
    assert code == 2 and "reference generator" in lines[0] and "ee.xdd_d: task ee has no output ee.xdd_d[...]" in lines


def test_an_fmu_claiming_no_contract_gets_fmi_compliance_only(fmus, capsys, tmp_path):
    plain = _edited(fmus["reference"], tmp_path / "plain.fmu", '.x_d[', '.x_des[')
    code, lines, _ = _validate(capsys, plain)
    assert code == 0 and "claims no contract of docs/interface.md" in lines[0] and "FMI compliance only" in lines[0]
