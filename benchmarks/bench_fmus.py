"""Benchmark of the FMI overhead of the three FMUs (issues #4, #12).

One communication step = for each FMU: set its inputs (one batched fmi2SetReal), fmi2DoStep, get
its outputs (one batched fmi2GetReal), with the values exchanged by the interface wiring through
preallocated buffers (fmpy's raw FMI functions, as a lean master calls them). The same
step is measured in process (Plant.advance, TaskPriorityController.update, the reference sample),
in the same run; the difference is the FMI overhead per step (also as the median of the rounds'
differences: each round's two loops ran back to back under about the same load of the machine). Also the time a host takes to load,
instantiate and initialise the three FMUs from fresh extraction folders in a fresh process (numpy
imported by the host before), and the first ``fmi2Instantiate`` of each FMU on a machine that never
saw it (issue 19, target <= 1 s): a fresh process whose home and caches are new empty folders, the
FMU extracted into a new folder, only fmpy (and so numpy) imported by the host before.
Run: ``.venv/bin/python benchmarks/bench_fmus.py`` (builds the FMUs into a temporary folder).
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2True, fmi2ValueReference

from uvms.controller.references import reference_set
from uvms.controller.scenario import build_controller, load_scenario
from uvms.fmus.build import build_fmus
from uvms.orchestration.run.interface import interface_connections
from uvms.plant import Plant, build_model

STEPS = 1000
H = 0.01


def fmi_loop(paths, theta0) -> float:
    mds = {k: read_model_description(str(p)) for k, p in paths.items()}
    vr = {k: {v.name: v.valueReference for v in md.modelVariables} for k, md in mds.items()}
    fmus = {}
    for k, p in paths.items():
        f = FMU2Slave(guid=mds[k].guid, unzipDirectory=extract(str(p)),
                      modelIdentifier=mds[k].coSimulation.modelIdentifier, instanceName=k)
        f.instantiate()
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        if k == "plant":
            f.setReal([vr[k][f"theta_start[{i + 1}]"] for i in range(len(theta0))], list(theta0))
        f.exitInitializationMode()
        fmus[k] = f
    links = interface_connections(mds["plant"], mds["controller"], mds["reference"])
    # preallocated ctypes buffers, viewed as numpy arrays: one fmi2GetReal / fmi2SetReal per FMU
    outputs = {k: sorted({c.output for c in links if c.source == k}) for k in fmus}
    out_vr = {k: (fmi2ValueReference * len(outputs[k]))(*[vr[k][n] for n in outputs[k]]) for k in fmus}
    out_buf = {k: (fmi2Real * len(outputs[k]))() for k in fmus}
    out_np = {k: np.ctypeslib.as_array(out_buf[k]) for k in fmus}
    inputs = {k: [c for c in links if c.target == k] for k in fmus}
    in_vr = {k: (fmi2ValueReference * len(inputs[k]))(*[vr[k][c.input] for c in inputs[k]]) for k in fmus}
    in_buf = {k: (fmi2Real * len(inputs[k]))() for k in fmus}
    in_np = {k: np.ctypeslib.as_array(in_buf[k]) for k in fmus}
    gather = {k: [(c.source, outputs[c.source].index(c.output)) for c in inputs[k]] for k in fmus}
    gather = {k: [(s, np.array([i for src, i in g if src == s])) for s in fmus if any(src == s for src, _ in g)]
              for k, g in gather.items()}
    scatter = {k: {s: np.array([j for j, c in enumerate(inputs[k]) if c.source == s]) for s in fmus} for k in fmus}
    for k, f in fmus.items():
        f.fmi2GetReal(f.component, out_vr[k], len(outputs[k]), out_buf[k])
    t0 = time.perf_counter()
    for step in range(STEPS):
        t = step * H
        for k, f in fmus.items():  # Jacobi: inputs from the outputs of t_k
            if inputs[k]:
                for source, idx in gather[k]:
                    in_np[k][scatter[k][source]] = out_np[source][idx]
                f.fmi2SetReal(f.component, in_vr[k], len(inputs[k]), in_buf[k])
        for k, f in fmus.items():
            f.fmi2DoStep(f.component, t, H, fmi2True)
        for k, f in fmus.items():
            f.fmi2GetReal(f.component, out_vr[k], len(outputs[k]), out_buf[k])
    wall = (time.perf_counter() - t0) / STEPS
    for f in fmus.values():
        f.terminate()
        f.freeInstance()
    return wall


def in_process_loop(scen) -> float:
    controller, trajectories = build_controller(scen)
    references = reference_set(trajectories)
    plant = Plant(build_model(scen.plant_vehicle))
    plant.set_state(p=scen.p0, q=scen.q0, theta=scen.theta0)
    held = controller.update(plant.xi, plant.zeta, references.at(0.0))
    t0 = time.perf_counter()
    for step in range(STEPS):
        t = step * H
        refs = references.at(t)
        now = controller.update(plant.xi, plant.zeta, refs)
        plant.advance(H, held.tau_thr, held.tau_joint)
        held = now
    return (time.perf_counter() - t0) / STEPS


_LOAD = r'''
import json, sys, tempfile, time, zipfile
import numpy  # the host's own imports, not counted
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
paths = json.loads(sys.argv[1])
t0 = time.perf_counter()
for k, p in paths.items():
    folder = tempfile.mkdtemp(prefix="uvms-load-")
    with zipfile.ZipFile(p) as z:
        z.extractall(folder)
    md = read_model_description(p)
    f = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=k)
    f.instantiate()
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.exitInitializationMode()
print(json.dumps(time.perf_counter() - t0))
'''


_FIRST = r'''
import json, sys, tempfile, time, zipfile
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
k, p = sys.argv[1], sys.argv[2]
folder = tempfile.mkdtemp(prefix="uvms-first-")
with zipfile.ZipFile(p) as z:
    z.extractall(folder)
md = read_model_description(p)
f = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=k)
t0 = time.perf_counter()
f.instantiate()
print(json.dumps(time.perf_counter() - t0))
'''


def first_instantiate(name: str, path) -> float:
    """Seconds of the first fmi2Instantiate of the FMU ``path`` in a fresh process of a fresh 'machine':
    HOME and the XDG cache new and empty."""
    with tempfile.TemporaryDirectory(prefix="uvms-fresh-") as home:
        env = {**os.environ, "HOME": home, "XDG_CACHE_HOME": f"{home}/cache"}
        done = subprocess.run([sys.executable, "-c", _FIRST, name, str(path)], capture_output=True, text=True,
                              env=env, check=True)
    return float(done.stdout.strip().splitlines()[-1])


def load_time(paths) -> float:
    """Seconds to extract, load, instantiate and initialise the three FMUs in a fresh process."""
    done = subprocess.run([sys.executable, "-c", _LOAD, json.dumps({k: str(p) for k, p in paths.items()})],
                          capture_output=True, text=True, check=True)
    return float(done.stdout.strip().splitlines()[-1])


def main(rounds: int = 9) -> None:
    scen = load_scenario("paper")
    fmi, inproc = [], []
    with tempfile.TemporaryDirectory() as tmp:
        paths = build_fmus("paper", out_dir=tmp)
        in_process_loop(scen)  # warm up the compiled kernels
        for _ in range(rounds):  # alternate, so that both see the same machine load
            inproc.append(in_process_loop(scen))
            fmi.append(fmi_loop(paths, scen.theta0))
        loads = sorted(load_time(paths) for _ in range(3))
        firsts = {k: first_instantiate(k, p) for k, p in paths.items()}
    f, m = float(np.median(fmi)), float(np.median(inproc))
    print(f"machine: {platform.machine()}, {platform.processor() or platform.platform()}, python {platform.python_version()}")
    print(f"paper scenario, {STEPS} communication steps of {H} s, median of {rounds} alternating rounds, "
          f"microseconds per step:")
    print(f"  three FMUs through FMI (fmpy)   {f * 1e6:8.1f}")
    print(f"  the same models in process      {m * 1e6:8.1f}")
    per_round = [(a - b) * 1e6 for a, b in zip(fmi, inproc)]  # each pair ran under about the same load
    print(f"  FMI overhead                    {(f - m) * 1e6:8.1f}   (target <= 40; per round: "
          f"{', '.join(f'{d:.0f}' for d in per_round)})")
    print(f"  FMI overhead, median of the rounds' differences {float(np.median(per_round)):5.1f}")
    print(f"  ratio FMI / in process          {f / m:8.2f}")
    print(f"loading, instantiating and initialising the three FMUs in a fresh process: "
          f"{loads[1]:.2f} s (median of 3: {', '.join(f'{x:.2f}' for x in loads)})")
    print("first fmi2Instantiate of each FMU on a fresh machine (empty home and caches; target <= 1 s): " +
          ", ".join(f"{k} {v:.2f} s" for k, v in firsts.items()))


if __name__ == "__main__":
    main()
