"""The FMI layer of every FMU this project builds (issue #24): the runtime started once per process from
any number of threads, the GUID and resource URI checks, the state machine of FMI 2.0 section 4.2.4
and the per-call checks (tests/fmi_layer_cases.py). Generic over FMU files: ``fmu_files`` lists
them, and a new FMU flavour joins by adding its files there."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from uvms.fmus.build import build_fmus

HERE = Path(__file__).parent
CC = shutil.which("cc") or shutil.which("gcc")


@pytest.fixture(scope="module")
def fmu_files(tmp_path_factory) -> list[Path]:
    """The FMI 2.0 co-simulation FMUs this project builds: the pythonfmu flavour's three."""
    return list(build_fmus("paper", out_dir=tmp_path_factory.mktemp("fmus")).values())


def test_every_fmu_enforces_the_fmi2_state_machine_and_checks_each_call(fmu_files):
    for path in fmu_files:
        done = subprocess.run([sys.executable, str(HERE / "fmi_layer_cases.py"), str(path)], capture_output=True,
                              text=True, timeout=600)
        assert done.returncode == 0 and "CASE OK" in done.stdout, (path.name, done.stderr[-3000:])


@pytest.mark.skipif(CC is None, reason="no C compiler")
def test_a_host_without_python_instantiating_from_8_threads_at_once_starts_the_runtime_once(fmu_files, tmp_path):
    """8 threads of a C host without Python (env -i) call fmi2Instantiate for the first time at the same
    moment, over the three FMUs (three copies of the binary), then initialise, step and free: 50 fresh
    processes, every one exits 0 with every thread done."""
    import fmpy

    host = tmp_path / "fmi2_threads"
    subprocess.run([CC, "-std=c11", "-O2", "-Wall", "-Wextra", "-Werror", f"-I{Path(fmpy.__file__).parent / 'c-code'}",
                    str(HERE / "c_host" / "fmi2_threads.c"), "-o", str(host), "-ldl", "-lpthread"], check=True)
    args = []
    for path in fmu_files:
        folder = tmp_path / path.stem
        with zipfile.ZipFile(path) as z:
            z.extractall(folder)
        md = read_model_description(str(path))
        args += [str(folder), md.coSimulation.modelIdentifier, md.guid]
    failures = []
    for run in range(50):
        done = subprocess.run(["env", "-i", str(host), "8", "2", "0.01", *args], capture_output=True, text=True,
                              timeout=300)
        if done.returncode != 0 or done.stdout.strip() != "ok 8":
            failures.append((run, done.returncode, done.stderr[-500:]))
    assert not failures, failures
