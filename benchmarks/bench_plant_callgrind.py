"""Instruction counts of the plant's hot calls and of Pinocchio's, under valgrind's callgrind.

Wall-clock figures on a shared machine move with the load; instruction counts do not. This script
runs itself under ``valgrind --tool=callgrind`` once per case, with instrumentation switched on only
around N calls from Python (callgrind client requests from a tiny C helper built with gcc), and
prints instructions per call and the ratios. Instructions are not time (Pinocchio's Eigen code does
more per instruction), so read these beside bench_dynamics.py's timings.
Run: ``.venv/bin/python benchmarks/bench_plant_callgrind.py`` (about a minute per case).
"""

from __future__ import annotations

import ctypes
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

CASES = ("empty", "forward_dynamics", "pinocchio_aba", "mass_matrix", "pinocchio_crba", "plant_interval")
N = 300
HELPER = """#include <valgrind/callgrind.h>
void cg_start(void) { CALLGRIND_ZERO_STATS; CALLGRIND_START_INSTRUMENTATION; }
void cg_stop(void) { CALLGRIND_STOP_INSTRUMENTATION; CALLGRIND_DUMP_STATS; }
"""


def _calls(case: str):
    """The zero-argument call of a case, on aiauv (Pinocchio: the rigid URDF), at a fixed random state."""
    import numpy as np

    from uvms.plant import Plant, build_model, forward_dynamics, load_vehicle, mass_matrix, to_urdf

    model = build_model(load_vehicle("aiauv"))
    n, m = model.n, model.m
    rng = np.random.default_rng(0)
    q = rng.normal(size=4)
    xi = np.concatenate([rng.normal(size=3), q / np.linalg.norm(q), rng.uniform(-1, 1, n)])
    zeta, u = 0.3 * rng.normal(size=6 + n), rng.normal(size=m + n)
    if case == "empty":
        return lambda: None
    if case == "forward_dynamics":
        return lambda: forward_dynamics(model, xi, zeta, u)
    if case == "mass_matrix":
        theta = xi[7:]
        return lambda: mass_matrix(model, theta)
    if case == "plant_interval":
        plant = Plant(model)
        x = np.concatenate([xi, zeta])
        tau_thr, tau_joint = u[:m], u[m:]

        def interval():
            plant.restore(x, 0.0)
            plant.advance(0.01, tau_thr, tau_joint, checked=True)
        return interval
    import pinocchio as pin
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "aiauv.urdf"
        path.write_text(to_urdf(load_vehicle("aiauv-rigid")))
        pm = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    pd = pm.createData()
    pq = np.concatenate([xi[0:3], xi[4:7], xi[3:4], xi[7:]])
    tau = np.concatenate([np.zeros(6), u[m:]])
    if case == "pinocchio_aba":
        return lambda: pin.aba(pm, pd, pq, zeta, tau)
    return lambda: pin.crba(pm, pd, pq)


def inner(case: str, helper: str) -> None:
    lib = ctypes.CDLL(helper)
    fn = _calls(case)
    for _ in range(3):  # load the compiled kernels and warm up
        fn()
    lib.cg_start()
    for _ in range(N):
        fn()
    lib.cg_stop()


def main() -> None:
    if not shutil.which("valgrind") or not shutil.which("gcc") or not Path("/usr/include/valgrind/callgrind.h").exists():
        print("needs valgrind (with its headers) and gcc: apt-get install valgrind gcc")
        return
    with tempfile.TemporaryDirectory() as tmp:
        helper = Path(tmp) / "libcg.so"
        (Path(tmp) / "cg.c").write_text(HELPER)
        subprocess.run(["gcc", "-O2", "-shared", "-fPIC", "-o", str(helper), str(Path(tmp) / "cg.c")], check=True)
        counts = {}
        for case in CASES:
            out = subprocess.run(["valgrind", "--tool=callgrind", "--instr-atstart=no",
                                  f"--callgrind-out-file={tmp}/cg.out", sys.executable, __file__, "--inner", case,
                                  str(helper)], capture_output=True, text=True)
            found = re.findall(r"Collected : (\d+)", out.stderr)
            if out.returncode != 0 or not found:
                print(f"  {case}: failed ({out.stderr.strip().splitlines()[-1] if out.stderr.strip() else out.returncode})")
                continue
            counts[case] = int(found[0]) / N
            print(f"  {case:18s} {counts[case] - counts.get('empty', 0):10.0f} instructions per call", flush=True)
    base = counts.get("empty", 0.0)
    net = {k: v - base for k, v in counts.items()}
    if "forward_dynamics" in net and "pinocchio_aba" in net:
        print(f"  forward dynamics / Pinocchio aba: {net['forward_dynamics'] / net['pinocchio_aba']:.2f} (instructions)")
    if "mass_matrix" in net and "pinocchio_crba" in net:
        print(f"  mass matrix / Pinocchio crba:     {net['mass_matrix'] / net['pinocchio_crba']:.2f} (instructions)")
    if "plant_interval" in net and "forward_dynamics" in net:
        print(f"  plant interval (12 evaluations) / forward dynamics: {net['plant_interval'] / net['forward_dynamics']:.1f}")


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "--inner":
        inner(sys.argv[2], sys.argv[3])
    else:
        main()
