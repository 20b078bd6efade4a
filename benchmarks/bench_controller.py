"""Benchmark of one controller update (issue #3): paper scenario, 3 tasks on aiauv-rigid.

Prints microseconds per update split into hierarchy (eqs. 8-15 with the directional derivatives),
control law (25-35) and allocation (36-38), the best of several repeats at states taken along a
closed-loop run of the paper scenario. Run: ``.venv/bin/python benchmarks/bench_controller.py``.
"""

from __future__ import annotations

import platform
import time

import numpy as np

from uvms.controller.scenario import build_controller, load_scenario
from uvms.plant import Plant, build_model


def main(samples: int = 20, repeats: int = 200) -> None:
    scen = load_scenario("paper")
    ctrl, trajs = build_controller(scen)
    plant = Plant(build_model(scen.plant_vehicle))
    plant.set_state(p=scen.p0, q=scen.q0, theta=scen.theta0)
    states = []
    for k in range(int(20.0 / scen.step)):  # 20 s of the closed loop, sampled every second
        t = k * scen.step
        out = ctrl.update(plant.xi, plant.zeta, [tr.at(t) for tr in trajs])
        if k % int(1.0 / scen.step) == 0:
            states.append((plant.xi, plant.zeta, [tr.at(t) for tr in trajs]))
        plant.advance(scen.step, out.tau_thr, out.tau_joint)
    best = {"hierarchy": np.inf, "law": np.inf, "allocation": np.inf, "total": np.inf}
    per_state = []
    for xi, zeta, refs in states[:samples]:
        acc = {key: [] for key in best}
        for _ in range(repeats):
            t0 = time.perf_counter()
            out = ctrl.update(xi, zeta, refs)
            acc["total"].append(time.perf_counter() - t0)
            for key in ("hierarchy", "law", "allocation"):
                acc[key].append(out.timings[key])
        med = {key: float(np.median(v)) * 1e6 for key, v in acc.items()}
        per_state.append(med)
    print(f"machine: {platform.machine()}, {platform.processor() or platform.platform()}, python {platform.python_version()}")
    print(f"controller update, paper scenario (3 tasks, aiauv-rigid model), median over {repeats} calls, "
          f"{len(per_state)} states along the run; microseconds:")
    for key in ("hierarchy", "law", "allocation", "total"):
        vals = np.array([s[key] for s in per_state])
        print(f"  {key:10s} median {np.median(vals):7.1f}   min {vals.min():7.1f}   max {vals.max():7.1f}")
    print("  target: total <= 300")


if __name__ == "__main__":
    main()
