"""How hosts that end without freeing the FMUs end (issue #12): N fresh processes of each of the
hosts of tests/exit_hosts.py (libcosim via libcosimpy, fmpy, a C host without Python under env -i),
each stepping the paper scenario's FMUs and exiting with them still instantiated; the exit statuses
are counted (0: clean; 134: abort, as 'corrupted double-linked list' was).
Run: ``.venv/bin/python benchmarks/bench_exit.py [N] [HOSTS...]`` (default 200 of each; builds the
FMUs into a temporary folder)."""

from __future__ import annotations

import platform
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from exit_hosts import exit_loop  # noqa: E402

from uvms.fmus.build import build_fmus  # noqa: E402


def main(runs: int = 200, hosts: tuple[str, ...] = ("libcosim", "fmpy", "c")) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(build_fmus("paper", out_dir=tmp)["plant"]).parent
        print(f"machine: {platform.machine()}, {platform.platform()}, python {platform.python_version()}")
        print(f"{runs} fresh processes per host, paper scenario stepped 0.2 s, then exit with the FMUs instantiated:")
        for host in hosts:
            t0 = time.perf_counter()
            counts = exit_loop(folder, runs, hosts=(host,))[host]
            statuses = ", ".join(f"exit {k}: {v}" for k, v in sorted(counts.items(), key=str))
            print(f"  {host:9s} {statuses}   ({(time.perf_counter() - t0) / runs:.1f} s per process)", flush=True)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 200, tuple(sys.argv[2:]) or ("libcosim", "fmpy", "c"))
