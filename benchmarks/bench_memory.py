"""Benchmark (issue #7): memory of a long co-simulation. One simulated hour of the paper system at
100 Hz (360 000 steps, every output recorded to results.csv and results.parquet) through the fmpy
master; the resident set size is sampled every 5 simulated minutes. Target: growth < 10 MB from the
warm state (5 simulated minutes: FMUs loaded, the first Parquet row groups of 10 000 rows written and
pyarrow's memory pool grown to its working size) to the last step.
Run: ``.venv/bin/python benchmarks/bench_memory.py [--minutes 60]`` (about 5 minutes of wall time)."""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

from uvms.orchestration.run.cosimulate import run_system


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=60.0, help="simulated minutes (default 60)")
    args = parser.parse_args()
    stop = args.minutes * 60.0
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, "-m", "uvms.orchestration.cli", "build", "--out", f"{tmp}/dist"],
                       check=True, capture_output=True)
        samples: list[tuple[float, float]] = []

        def progress(t: float, total: float) -> None:
            if t >= 300.0 * (len(samples) + 1) - 1e-9:
                samples.append((t, rss_mb()))
                print(f"  t = {t / 60:5.1f} min  RSS {samples[-1][1]:7.1f} MB", flush=True)

        s = run_system(Path(tmp) / "dist" / "paper-aiauv.ssd", Path(tmp) / "out", stop=stop, progress=progress)
        size = sum(p.stat().st_size for p in (Path(tmp) / "out").iterdir() if p.is_file()) / 2**20
    print(f"machine: {platform.machine()}, {platform.processor() or platform.platform()}, python {platform.python_version()}")
    print(f"{args.minutes:g} simulated minutes at 100 Hz: {s['rows']} rows, {size:.0f} MB of results, "
          f"wall {s['wall_time_s']:.0f} s (RTF {s['real_time_factor']:.1f})")
    growth = samples[-1][1] - samples[0][1]
    low, high = min(r for _, r in samples), max(r for _, r in samples)
    print(f"RSS {samples[0][1]:.1f} MB at 5 min, {samples[-1][1]:.1f} MB at the last step: growth {growth:+.1f} MB "
          f"(target < 10 MB); range over the run {low:.1f}-{high:.1f} MB")
    os._exit(0)  # without the interpreter's teardown of the FMUs (see tests/fmu_cases.py)


if __name__ == "__main__":
    main()
