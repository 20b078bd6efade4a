"""Hosts that end without freeing the FMUs, as users' scripts do (issue #12), and the loop that runs
many of them in fresh processes and counts how they ended.

``python tests/exit_hosts.py libcosim|fmpy FMU_FOLDER STOP``: the three FMUs of FMU_FOLDER run closed
loop until STOP, then the process ends with everything still instantiated (libcosim: the
execution is left to the interpreter's teardown, which destroys it and so frees the instances
while Python finalises; fmpy: the instances are never freed). The C host (tests/c_host, `-k`)
ends the same way with no Python in the process. ``exit_loop`` runs N of each and counts exit
statuses; benchmarks/bench_exit.py runs it for the figures in the README.
"""

from __future__ import annotations

import collections
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

HERE = Path(__file__).parent
ROLES = {"plant": "UVMSPlant_", "controller": "TaskPriorityController_", "reference": "ReferenceGenerator_"}
STEP = 0.01


def fmu_paths(folder: Path) -> dict[str, Path]:
    return {role: next(Path(folder).glob(f"{prefix}*.fmu")) for role, prefix in ROLES.items()}


def libcosim_host(folder: Path, stop: float) -> None:
    from fmpy import read_model_description
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimSlave import CosimLocalSlave

    from uvms.controller.scenario import load_scenario
    from uvms.orchestration.run.interface import interface_connections

    log_output_level(CosimLogLevel.ERROR)
    paths = fmu_paths(folder)
    mds = {k: read_model_description(str(p)) for k, p in paths.items()}
    vr = {k: {v.name: v.valueReference for v in md.modelVariables} for k, md in mds.items()}
    execution = CosimExecution.from_step_size(int(STEP * 1e9))
    index = {k: execution.add_local_slave(CosimLocalSlave(fmu_path=str(p), instance_name=k)) for k, p in paths.items()}
    for c in interface_connections(mds["plant"], mds["controller"], mds["reference"]):
        execution.connect_real_variables(index[c.source], vr[c.source][c.output], index[c.target], vr[c.target][c.input])
    for k, v in enumerate(load_scenario("paper").theta0, start=1):
        execution.real_initial_value(index["plant"], vr["plant"][f"theta_start[{k}]"], float(v))
    assert execution.simulate_until(int(round(stop * 1e9)))
    print("done", flush=True)
    globals()["kept"] = execution  # torn down with the interpreter


def fmpy_host(folder: Path, stop: float) -> None:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from uvms.controller.scenario import load_scenario
    from uvms.orchestration.run.interface import interface_connections

    paths = fmu_paths(folder)
    mds = {k: read_model_description(str(p)) for k, p in paths.items()}
    vr = {k: {v.name: v.valueReference for v in md.modelVariables} for k, md in mds.items()}
    fmus = {}
    for k, p in paths.items():
        f = FMU2Slave(guid=mds[k].guid, unzipDirectory=extract(str(p)), modelIdentifier=mds[k].coSimulation.modelIdentifier,
                      instanceName=k)
        f.instantiate()
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        if k == "plant":
            theta0 = load_scenario("paper").theta0
            f.setReal([vr[k][f"theta_start[{i + 1}]"] for i in range(len(theta0))], [float(x) for x in theta0])
        f.exitInitializationMode()
        fmus[k] = f
    links = interface_connections(mds["plant"], mds["controller"], mds["reference"])
    for step in range(int(round(stop / STEP))):
        values = [(c, fmus[c.source].getReal([vr[c.source][c.output]])[0]) for c in links]
        for c, v in values:
            fmus[c.target].setReal([vr[c.target][c.input]], [v])
        for f in fmus.values():
            f.doStep(step * STEP, STEP)
    print("done", flush=True)
    globals()["kept"] = fmus  # never terminated nor freed


def compile_c_host(folder: Path) -> Path:
    import fmpy

    host = Path(folder) / "fmi2_host"
    headers = Path(fmpy.__file__).parent / "c-code"
    subprocess.run([shutil.which("cc") or "gcc", "-O2", f"-I{headers}", str(HERE / "c_host" / "fmi2_host.c"),
                    "-o", str(host), "-ldl"], check=True)
    return host


def exit_loop(fmu_folder: Path, runs: int, hosts=("libcosim", "fmpy", "c"), stop: float = 0.2,
              timeout: float = 300) -> dict[str, collections.Counter]:
    """Run each host ``runs`` times in fresh processes; exit statuses counted per host (a run that
    did not print its results counts as 'no output')."""
    from fmpy import read_model_description

    counts = {h: collections.Counter() for h in hosts}
    with tempfile.TemporaryDirectory(prefix="uvms-exit-") as tmp:
        tmp = Path(tmp)
        commands = {h: [sys.executable, str(Path(__file__).resolve()), h, str(fmu_folder), str(stop)]
                    for h in hosts if h != "c"}
        if "c" in hosts:
            plant = fmu_paths(fmu_folder)["plant"]
            with zipfile.ZipFile(plant) as z:
                z.extractall(tmp / "plant")
            md = read_model_description(str(plant))
            out = next(v for v in md.modelVariables if v.causality == "output")
            commands["c"] = ["env", "-i", str(compile_c_host(tmp)), "-k", str(tmp / "plant"),
                             md.coSimulation.modelIdentifier, md.guid, str(int(round(stop / STEP))), str(STEP),
                             str(out.valueReference)]
        for _ in range(runs):
            for h in hosts:
                done = subprocess.run(commands[h], capture_output=True, text=True, timeout=timeout)
                status = done.returncode if done.returncode >= 0 else 128 - done.returncode
                ok_output = done.stdout.startswith(("done", "t="))
                counts[h][status if ok_output or status else "no output"] += 1
    return counts


if __name__ == "__main__":
    kind, where, until = sys.argv[1], Path(sys.argv[2]), float(sys.argv[3])
    {"libcosim": libcosim_host, "fmpy": fmpy_host}[kind](where, until)
