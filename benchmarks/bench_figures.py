"""Benchmark of the pictures (issue #15): the animation of a 40 s run (target: under a minute), the
viewer page, the workspace of each shipped vehicle at the default resolution and Fig. 1, with the
CPU time other processes took meanwhile (the machine is shared: compare within one run).
Run: ``.venv/bin/python benchmarks/bench_figures.py``."""

from __future__ import annotations

import os
import platform
import shutil
import tempfile
import time
from pathlib import Path

from uvms.controller.scenario import load_scenario
from uvms.orchestration.figures.animation import animate
from uvms.orchestration.figures.figure1 import run_cases
from uvms.orchestration.figures.motion import motion_of
from uvms.orchestration.figures.runs import read_run, run_vehicle
from uvms.orchestration.figures.viewer import write_viewer
from uvms.orchestration.run.simulate import simulate
from uvms.plant import build_model, load_vehicle
from uvms.plant.workspace import compute_workspace


def _timed(label: str, fn):
    load0, cpu0, t0 = os.getloadavg()[0], time.process_time(), time.perf_counter()
    value = fn()
    wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    print(f"  {label:44s} wall {wall:6.2f} s  (this process's CPU {cpu:5.2f} s; load average {load0:.1f} -> "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")
    return value


def main() -> None:
    print(f"machine: {platform.machine()}, {platform.processor() or platform.platform()}, python {platform.python_version()}")
    with tempfile.TemporaryDirectory() as tmp:
        simulate(load_scenario("paper"), tmp, feasibility=False)  # 40 s at 100 Hz
        run = read_run(tmp)
        model = run_vehicle(run)
        motion = motion_of(run, model, fps=10.0, speed=1.0)
        print(f"paper scenario, {run.time[-1]:g} s simulated, {len(motion.t)} frames at 10 frames per simulated second:")
        if shutil.which("ffmpeg"):
            _timed("animate -> motion.mp4 (ffmpeg)", lambda: animate(motion, tmp, fmt="mp4"))
        _timed("animate -> motion.gif (Pillow)", lambda: animate(motion, tmp, fmt="gif"))
        page = _timed("viewer.html", lambda: write_viewer(motion, tmp))
        print(f"    viewer.html {Path(page).stat().st_size / 1e6:.1f} MB (plotly.js {4.8:.1f} MB of it)")
    print("workspace at the default resolution (chain length / 40):")
    for name in ("aiauv", "space-robot", "uvms-heavy"):
        ws = _timed(name, lambda: compute_workspace(build_model(load_vehicle(name))))
        print(f"    fixed {ws.volume_fixed:.4g} m3, PIW {ws.volume_piw:.4g} m3, ratio {ws.ratio:.3f}, "
              f"base attitude kept {ws.cg_relative.volume:.4g} m3 (voxel {ws.resolution:.3g} m)")
        finer = compute_workspace(build_model(load_vehicle(name)), resolution=ws.resolution / 1.5)
        print(f"    at {finer.resolution:.3g} m: fixed {finer.volume_fixed:.4g} m3, PIW {finer.volume_piw:.4g} m3, "
              f"ratio {finer.ratio:.3f}")
    _timed("Fig. 1 (four cases, 5 s each)", run_cases)


if __name__ == "__main__":
    main()
