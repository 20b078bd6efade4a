"""Benchmark of the figure commands' memory on a long run (issue #24: under 1 GB for one hour): a results
folder of one simulated hour at 100 Hz (360 001 rows of the paper scenario's 144 columns, the rows of
a 1 s simulate repeated with the time running on), then ``plot`` and ``animate --still`` in processes of
their own, each with its peak resident memory (the kernel's maxrss) and wall time.
Run: ``.venv/bin/python benchmarks/bench_figure_memory.py``."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from uvms.controller.scenario import load_scenario
from uvms.orchestration.run.simulate import simulate

ROWS = 360_001  # one hour at 0.01 s


def hour_folder(folder: Path) -> None:
    short = folder / "short"
    simulate(load_scenario("paper"), short, stop=1.0, feasibility=False)
    header, *body = (short / "results.csv").read_text().splitlines()
    rows = np.array([[float(x) for x in line.split(",")] for line in body])
    with open(folder / "results.csv", "w") as f:
        f.write(header + "\n")
        for start in range(0, ROWS, 10_000):
            k = np.arange(start, min(ROWS, start + 10_000))
            block = rows[k % len(rows)].copy()
            block[:, 0] = k * 0.01
            np.savetxt(f, block, delimiter=",", fmt="%.17g")
    summary = json.loads((short / "summary.json").read_text()) | {"rows": ROWS, "stop_s": 3600.0}
    (folder / "summary.json").write_text(json.dumps(summary))


def peak(args: list[str]) -> tuple[float, float]:
    """(peak RSS in MB, wall time in s) of ``uvms-cosim ARGS`` in a process of its own."""
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "uvms.orchestration.cli", *args], stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0, args
    return usage.ru_maxrss / 1024, time.perf_counter() - t0


if __name__ == "__main__":
    print(f"{platform.node()} {platform.machine()} {os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        hour_folder(folder)
        size = (folder / "results.csv").stat().st_size / 2**20
        print(f"results.csv: {ROWS} rows, {size:.0f} MiB")
        for label, args in (("plot", ["plot", str(folder)]),
                            ("animate --still 1800", ["animate", str(folder), "--still", "1800", "-o",
                                                      str(folder / "frame.png"), "--no-viewer"])):
            rss, wall = peak(args)
            print(f"  {label:24s} peak RSS {rss:7.0f} MB   wall {wall:5.1f} s")
