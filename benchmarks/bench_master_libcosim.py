"""Benchmark of the master's own overhead (issue #11): wall time per communication step of the
fmpy master against OSP's libcosim (libcosimpy) on the same system of small C FMUs, side by side
in one run. The system is the closed loop of tests/foreign_fmus.py in the form libcosim reads
(FMI 1.0 integrator1, FMI 2.0 gain2 twice: their doStep costs nanoseconds, so the time is the
masters'), 20 000 steps of 0.1 s, Jacobi. Two comparisons, each the median of alternating rounds:

- recording included: the master writing every output to results.csv and results.parquet,
  libcosim with its file observer writing every variable of every simulator to CSV;
- bare: the master recording nothing, libcosim with no observer.

Run: ``.venv/bin/python benchmarks/bench_master_libcosim.py [STEPS]`` (needs libcosimpy: the test extra).
"""

from __future__ import annotations

import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1] / "tests"))

from foreign_fmus import STEP, build_foreign_fmus, osp_text  # noqa: E402

from uvms.orchestration.cosim.master import Settings, run  # noqa: E402
from uvms.orchestration.cosim.osp import read_osp  # noqa: E402
from uvms.orchestration.run.cosimulate import run_system  # noqa: E402

ROUNDS = 5


def master(system_file: Path, out: Path, steps: int, record: bool) -> float:
    """Seconds per step of the master's stepping loop (loading and initialisation excluded)."""
    if record:
        summary = run_system(system_file, out, stop=steps * STEP)
        return summary["loop_time_s"] / steps
    outcome = run(read_osp(system_file), Settings(STEP, steps * STEP), record=[])
    return outcome.loop_s / steps


def libcosim(system_file: Path, out: Path, steps: int, record: bool) -> float:
    """Seconds per step of libcosim's simulate_until (the execution built beforehand)."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    execution = CosimExecution.from_osp_config_file(str(system_file))
    if record:
        out.mkdir(parents=True, exist_ok=True)
        execution.add_observer(CosimObserver.create_to_dir(str(out)))
    t0 = time.perf_counter()
    assert execution.simulate_until(int(round(steps * STEP * 1e9)))
    return (time.perf_counter() - t0) / steps


def main() -> None:
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.ERROR)
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 20_000
    with tempfile.TemporaryDirectory(prefix="bench-master-libcosim-") as tmp:
        folder = Path(tmp)
        build_foreign_fmus(folder)
        system = folder / "libcosim.xml"  # fmi3_template made of gain2.fmu: libcosim reads FMI 1.0 and 2.0 only
        system.write_text(osp_text(False, transform=True, fmi3_as_gain2=True))
        times: dict[tuple[str, bool], list[float]] = {}
        for r in range(ROUNDS):
            for record in (True, False):
                for name, fn in (("master", master), ("libcosim", libcosim)):
                    times.setdefault((name, record), []).append(fn(system, folder / f"{name}-{record}-{r}", steps, record))
    print(f"machine: {platform.machine()}, {platform.processor() or platform.platform()}, "
          f"{os.cpu_count()} cores, python {platform.python_version()}")
    print(f"3 C FMUs (FMI 1.0 integrator, 2 x FMI 2.0 gain), closed loop, {steps} steps, Jacobi, "
          f"median of {ROUNDS} alternating rounds; microseconds per step:")
    for record, what in ((True, "recording included (master: results.csv + .parquet; libcosim: file observer)"),
                         (False, "bare (nothing recorded)")):
        m, c = (statistics.median(times[(n, record)]) * 1e6 for n in ("master", "libcosim"))
        spread = {n: f"{min(times[(n, record)]) * 1e6:.1f}-{max(times[(n, record)]) * 1e6:.1f}"
                  for n in ("master", "libcosim")}
        print(f"  {what}:")
        print(f"    master {m:7.1f} µs ({spread['master']}), libcosim {c:7.1f} µs ({spread['libcosim']}), "
              f"ratio master / libcosim {m / c:.2f} (target <= 1)")
    sys.stdout.flush()
    os._exit(0)  # without libcosim's teardown at exit (see tests/fmu_cases.py)


if __name__ == "__main__":
    main()
