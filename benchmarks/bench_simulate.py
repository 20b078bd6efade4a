"""Benchmark of the in-process closed loop (issue #13): ``simulate paper`` (40 s at 100 Hz, every signal
written to results.csv and results.parquet), its real-time factor over the stepping loop and where a
10 ms step goes: the controller update, the plant interval, the references, writing the results, and
the rest of the loop (simulate's own glue). Best of ``--repeats`` runs (the machine may be shared), with
the split of that run. Run: ``.venv/bin/python benchmarks/bench_simulate.py [--repeats 2]``.
"""

from __future__ import annotations

import argparse
import platform
import tempfile
from pathlib import Path

from uvms.controller.scenario import load_scenario
from uvms.orchestration.simulate import simulate

TARGET_RTF = 50.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    scen = load_scenario("paper")
    with tempfile.TemporaryDirectory() as tmp:
        simulate(scen, Path(tmp) / "warm", stop=0.5, feasibility=False)  # kernels loaded, files warm
        runs = [simulate(scen, Path(tmp) / f"run{k}", feasibility=False).summary for k in range(args.repeats)]
    best = max(runs, key=lambda s: s["real_time_factor"])
    step = best["step_time_us"]
    total = best["loop_time_s"] / (best["stop_s"] / best["step_s"]) * 1e6
    print(f"machine: {platform.machine()}, {platform.processor() or platform.platform()}, python {platform.python_version()}")
    print(f"simulate paper: {best['stop_s']:g} s at {best['step_s']:g} s, every signal recorded, best of {len(runs)}:")
    print(f"  real-time factor {best['real_time_factor']:6.1f} over the stepping loop ({best['loop_time_s']:.2f} s; "
          f"setting up {best['setup_time_s']:.2f} s beside it); target >= {TARGET_RTF:g}")
    print(f"  microseconds per 10 ms step: {total:6.1f}")
    owner = {"controller": "controller update (uvms.controller)", "plant": "plant interval (Plant.advance)",
             "references": "references sampled (uvms.controller.references)",
             "results": "results row built and written (results.csv, .parquet)", "other": "the rest of the loop"}
    for key, label in owner.items():
        print(f"    {label:55s} {step[key]:7.1f}   {100 * step[key] / total:4.0f}%")
    ctrl = best["controller_update_us"]
    print("  controller update: " + ", ".join(f"{k} {v:.1f}" for k, v in ctrl.items()))
    budget = 1e6 * best["step_s"] / TARGET_RTF
    print(f"  the target leaves {budget:.0f} us per step; the plant takes {step['plant'] / budget:.2f} of it, "
          f"simulate's own glue (the rest of the loop) {step['other'] / budget:.2f}")


if __name__ == "__main__":
    main()
