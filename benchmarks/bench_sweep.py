"""Benchmark of sweeps (issue #6): throughput of an 8-point sweep of the paper scenario on a Dask
LocalCluster of 2 worker processes against 1, measured side by side (cluster start, FMU builds and
the per-point table writes included: the wall time of ``run_sweep``). Target: ratio >= 1.7 on a
2-core machine.
Run: ``.venv/bin/python benchmarks/bench_sweep.py [--stop 10] [--points 8]``."""

from __future__ import annotations

import argparse
import multiprocessing
import os
import platform
import tempfile
import time
from pathlib import Path

import psutil
import pyarrow.parquet as pq

from uvms.orchestration.studies.sweep import run_sweep, sweep_from_dict


def _spec(points: int, stop: float):
    doc = {"format": "uvms-sweep", "version": 1, "name": "bench", "scenario": "paper", "stop": stop,
           "parameters": [{"name": "ee_K", "target": "tasks.ee.gains.K", "range": [300.0, 500.0], "count": points}]}
    return sweep_from_dict(doc, "bench", Path("."))


def _busy() -> tuple[float, float]:
    """CPU seconds used so far by the whole machine and by this process with its finished children."""
    c, own = psutil.cpu_times(), os.times()
    return c.user + c.system + c.nice + c.irq + c.softirq, own.user + own.system + own.children_user + own.children_system


def _run(workers: int, points: int, stop: float) -> tuple[float, list[float], float]:
    """Wall time, per-point wall times, and the cores other processes of the machine kept busy meanwhile."""
    with tempfile.TemporaryDirectory() as tmp:
        busy0, t0 = _busy(), time.perf_counter()
        r = run_sweep(_spec(points, stop), Path(tmp), workers=workers)
        wall, busy1 = time.perf_counter() - t0, _busy()
        assert r.ok == points, f"{r.ok} of {points} points ok: {r.failed} {r.lost}"
        rows = pq.read_table(r.table).to_pylist()
    others = max(0.0, (busy1[0] - busy0[0]) - (busy1[1] - busy0[1])) / wall
    return wall, [row["point_wall_time_s"] for row in rows], others


def _spin(n: int) -> float:
    t0 = time.perf_counter()
    x = 0
    for i in range(n):
        x += i
    return time.perf_counter() - t0


def _machine_parallelism(n: int = 30_000_000) -> float:
    """The speed-up of two CPU-bound processes over one on this machine (2.0 on two free cores)."""
    one = _spin(n)
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        t0 = time.perf_counter()
        pool.map(_spin, [n, n])
        two = time.perf_counter() - t0
    return 2 * one / two


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=8)
    ap.add_argument("--stop", type=float, default=10.0, help="simulated time per point [s]")
    args = ap.parse_args()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, python {platform.python_version()}")
    print(f"{args.points} points of the paper scenario, {args.stop:g} s each at 100 Hz (FMU build included):")
    _run(1, 1, 1.0)  # compile caches warm, as after the first run on a machine
    results = {}
    for workers in (1, 2, 1, 2):  # alternating, the best of two each: the machine is noisy
        results.setdefault(workers, []).append(_run(workers, args.points, args.stop))
    for workers, runs in sorted(results.items()):
        wall, per_point, others = min(runs)
        print(f"  {workers} worker{'s' if workers > 1 else ' '}  wall {wall:6.2f} s   {args.points / wall:5.2f} points/s   "
              f"point wall time median {sorted(per_point)[len(per_point) // 2]:.2f} s, max {max(per_point):.2f} s   "
              f"(other processes meanwhile: {others:.2f} cores)")
    ratio = min(results[1])[0] / min(results[2])[0]
    print(f"  throughput ratio 2 workers / 1 worker  {ratio:5.2f}   (target >= 1.7)")
    print(f"  for reference, two CPU-bound Python processes against one on this machine: {_machine_parallelism():.2f}")


if __name__ == "__main__":
    main()
