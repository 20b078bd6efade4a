"""Benchmark of one controller update (issues #3, #13): paper scenario, 3 tasks on aiauv-rigid.

Prints microseconds per update split into hierarchy (eqs. 8-15 with J_bar_dot and G_dot), control law
(25-35) and allocation (36-38): the median over ``--repeats`` calls at each of 20 states along a
closed-loop run of the paper scenario, then the median, min and max over the states; wall-clock and
CPU time of the thread, the latter less sensitive to other load on a shared machine. Beside them, in
the same run, Pinocchio's ``aba`` for the aiauv (rigid URDF), and the update scaled to a machine on
which that ``aba`` takes 2.9 us (issue #19's reference machine), against the target of 25 us there.

``--against REV`` also times the controller of another git revision (its ``controller/`` folder,
extracted under ``results/bench/``, with the current plant), alternating the two state by state in the
same run, and prints the ratio. ``--callgrind`` counts instructions per update instead, which other
load on the machine does not change: 1000 updates at one state under ``valgrind --tool=callgrind``, less
a run without them (code compiled for a generic x86-64, which valgrind runs; some ten minutes).
Run: ``.venv/bin/python benchmarks/bench_controller.py [--against REV] [--callgrind]``.
"""

from __future__ import annotations

import argparse
import importlib
import io
import os
import platform
import re
import subprocess
import sys
import tarfile
import time
from pathlib import Path

import numpy as np

from uvms.controller import scenario as this_tree
from uvms.controller.scenario import build_controller, load_scenario
from uvms.plant import Plant, build_model

ROOT = Path(__file__).resolve().parents[1]
KEYS = ("hierarchy", "law", "allocation")  # the stages; this tree also reports "overhead" (marshalling)
REFERENCE_ABA_US = 2.9  # Pinocchio aba for the aiauv on issue #19's reference machine
TARGET_US = 25.0  # the controller update there


def pinocchio_aba_us(repeats: int = 50, number: int = 500) -> float | None:
    """Pinocchio's aba for the aiauv (rigid URDF, free flyer) from Python: the minimum over ``repeats``
    batches, microseconds per call; None without Pinocchio."""
    try:
        import pinocchio as pin
    except ImportError:
        return None
    import tempfile
    from uvms.plant import load_vehicle
    from uvms.plant.urdf import to_urdf
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "aiauv.urdf"
        path.write_text(to_urdf(load_vehicle("aiauv-rigid")))
        pm = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    pd, rng = pm.createData(), np.random.default_rng(0)
    q = np.r_[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, rng.uniform(-0.5, 0.5, pm.nq - 7)]
    v, tau = 0.3 * rng.normal(size=pm.nv), rng.normal(size=pm.nv)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(number):
            pin.aba(pm, pd, q, v, tau)
        best = min(best, (time.perf_counter() - t0) / number)
    return best * 1e6


def controller_at(rev: str):
    """The ``scenario`` module of the controller at a git revision, importable beside this one."""
    sha = subprocess.run(["git", "rev-parse", "--short", rev], cwd=ROOT, check=True, capture_output=True,
                         text=True).stdout.strip()
    folder = ROOT / "results" / "bench" / f"controller-{sha}"
    package = f"controller_{sha}"
    if not (folder / package).is_dir():
        archive = subprocess.run(["git", "archive", sha, "controller"], cwd=ROOT, check=True, capture_output=True).stdout
        folder.mkdir(parents=True, exist_ok=True)
        with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
            tar.extractall(folder, filter="data")
        (folder / "controller").rename(folder / package)
    sys.path.insert(0, str(folder))
    return sha, importlib.import_module(f"{package}.scenario")


def states_along_the_run(scen, ctrl, trajs, samples: int):
    """(xi, zeta, t) once a second along the first ``samples`` seconds of the closed loop."""
    plant = Plant(build_model(scen.plant_vehicle))
    plant.set_state(p=scen.p0, q=scen.q0, theta=scen.theta0)
    states = []
    per_second = int(round(1.0 / scen.step))
    for k in range(samples * per_second):
        t = k * scen.step
        out = ctrl.update(plant.xi, plant.zeta, [tr.at(t) for tr in trajs])
        if k % per_second == 0:
            states.append((plant.xi, plant.zeta, t))
        plant.advance(scen.step, out.tau_thr, out.tau_joint)
    return states


def time_updates(ctrl, trajs, xi, zeta, t, repeats: int) -> dict[str, float]:
    """Median microseconds of ``repeats`` updates at one state: total (wall), CPU, and the split."""
    refs = [tr.at(t) for tr in trajs]
    ctrl.update(xi, zeta, refs)
    wall, cpu, split = [], [], {key: [] for key in ctrl.update(xi, zeta, refs).timings}
    for _ in range(repeats):
        c0, t0 = time.thread_time(), time.perf_counter()
        out = ctrl.update(xi, zeta, refs)
        t1, c1 = time.perf_counter(), time.thread_time()
        wall.append(t1 - t0)
        cpu.append(c1 - c0)
        for key in split:
            split[key].append(out.timings[key])
    med = {key: float(np.median(v)) * 1e6 for key, v in split.items()}
    med["total"] = float(np.median(wall)) * 1e6
    med["cpu"] = float(np.median(cpu)) * 1e6  # CPU time of this thread
    return med


def report(name: str, per_state: list[dict[str, float]]) -> dict[str, float]:
    print(f"{name}:")
    out = {}
    for key in [k for k in per_state[0] if k not in ("total", "cpu")] + ["total", "cpu"]:
        vals = np.array([s[key] for s in per_state])
        out[key] = float(np.median(vals))
        label = {"total": "total (wall)", "cpu": "total (CPU)"}.get(key, key)
        print(f"  {label:13s} median {np.median(vals):7.1f}   min {vals.min():7.1f}   max {vals.max():7.1f}")
    return out


def run_updates(rev: str | None, count: int) -> None:
    """``count`` updates of the paper scenario's controller at one state (the callgrind worker)."""
    scenario = controller_at(rev)[1] if rev else this_tree
    scen = scenario.load_scenario("paper")
    ctrl, trajs = scenario.build_controller(scen)
    rng = np.random.default_rng(0)
    xi = np.concatenate([scen.p0, scen.q0, scen.theta0 + 0.1 * rng.normal(size=scen.theta0.size)])
    zeta, refs = 0.2 * rng.normal(size=xi.size - 1), [tr.at(5.0) for tr in trajs]
    for _ in range(20 + count):
        ctrl.update(xi, zeta, refs)


def instructions_per_update(rev: str | None, count: int = 1000) -> float:
    """Instructions per update under callgrind: a run with ``count`` updates less one without them."""
    env = dict(os.environ, NUMBA_CPU_NAME="generic")  # an older, numba controller (--against): no AVX-512 in valgrind
    worker = [sys.executable, __file__] + (["--against", rev] if rev else []) + ["--updates"]
    subprocess.run(worker + ["10"], env=env, check=True)  # compile (or load) the generic kernels first
    counts = []
    for k in (0, count):
        out = subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null"] + worker + [str(k)],
                             env=env, check=True, capture_output=True, text=True).stderr
        counts.append(int(re.search(r"Collected : (\d+)", out).group(1)))
    return (counts[1] - counts[0]) / count


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--against", metavar="REV", help="also time the controller of this git revision")
    ap.add_argument("--samples", type=int, default=20, help="states along the run (one a second)")
    ap.add_argument("--repeats", type=int, default=200, help="updates timed at each state")
    ap.add_argument("--callgrind", action="store_true", help="count instructions per update instead")
    ap.add_argument("--updates", type=int, help=argparse.SUPPRESS)  # the callgrind worker
    args = ap.parse_args()
    if args.updates is not None:
        return run_updates(args.against, args.updates)
    if args.callgrind:
        ours = instructions_per_update(None)
        print(f"instructions per update (callgrind, generic x86-64 code): this tree {ours / 1e6:.3f} M", end="")
        if args.against:
            theirs = instructions_per_update(args.against)
            print(f", controller at {args.against} {theirs / 1e6:.3f} M, ratio {ours / theirs:.3f}", end="")
        print()
        return
    scen = load_scenario("paper")
    runs = [("this tree", build_controller(scen))]
    if args.against:
        sha, other = controller_at(args.against)
        runs.append((f"controller at {sha}", other.build_controller(other.load_scenario("paper"))))
    states = states_along_the_run(scen, *runs[0][1], args.samples)
    results = {name: [] for name, _ in runs}
    for xi, zeta, t in states:  # alternate the controllers state by state: the same load for both
        for name, (ctrl, trajs) in runs:
            results[name].append(time_updates(ctrl, trajs, xi, zeta, t, args.repeats))
    print(f"machine: {platform.machine()}, {platform.processor() or platform.platform()}, python {platform.python_version()}")
    print(f"controller update, paper scenario (3 tasks, aiauv-rigid model), median over {args.repeats} calls at "
          f"each of {len(states)} states along the run; microseconds:")
    medians = {name: report(name, per_state) for name, per_state in results.items()}
    if args.against:
        a, b = (medians[name] for name, _ in runs)
        print("ratio this tree / " + runs[1][0] + ": " +
              ", ".join(f"{key} {a[key] / b[key]:.3f}" for key in KEYS + ("total", "cpu")) +
              " (the stages of this tree exclude the marshalling, reported apart as overhead)")
    aba = pinocchio_aba_us()
    ours = medians["this tree"]["total"]
    if aba is None:
        print(f"  Pinocchio not installed: no aba time to scale by; target total <= {TARGET_US:g} where aba takes "
              f"{REFERENCE_ABA_US} us")
    else:
        print(f"Pinocchio aba (aiauv, rigid URDF) in this run: {aba:.2f} us; update / aba = {ours / aba:.2f}; "
              f"scaled to aba = {REFERENCE_ABA_US} us: {ours * REFERENCE_ABA_US / aba:.1f} us (target <= {TARGET_US:g})")


if __name__ == "__main__":
    main()
