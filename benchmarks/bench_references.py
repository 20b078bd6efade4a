"""Sampling the paper scenario's task references (issue 13): us per control step, the current
implementation against the numpy one it replaced, side by side in one run.

A step samples every task's reference once, as orchestration/run/simulate.py does
(``[tr.at(t) for tr in trajectories]``). The old implementation is loaded from git (``--old``, by
default the commit before the plain-float rewrite) into a temporary module, so nothing of it stays
in the package. Both sample the same time grid (the scenario's 40 s at 100 Hz); the rounds
alternate old and new and the figures are medians over rounds, with their ratio.

    .venv/bin/python benchmarks/bench_references.py [--scenario paper] [--rounds 7]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
import types
from pathlib import Path

import numpy as np

from uvms.controller import references
from uvms.controller.scenario import build_controller, load_scenario

OLD_REV = "063e0c5466dcfb2c851afc98145604fd49ec393a"  # main before the plain-float references
ROOT = Path(__file__).resolve().parents[1]


def old_references(rev: str = OLD_REV) -> types.ModuleType:
    """controller/references.py as of ``rev``, imported as a sibling of uvms.controller.references."""
    src = subprocess.run(["git", "show", f"{rev}:controller/references.py"], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout
    mod = types.ModuleType("uvms.controller._references_old")
    mod.__package__ = "uvms.controller"
    sys.modules[mod.__name__] = mod  # dataclasses look their module up
    exec(compile(src, f"{rev[:7]}:controller/references.py", "exec"), mod.__dict__)
    return mod


def rebuild(trajectories: list, module: types.ModuleType) -> list:
    """The same trajectories as instances of ``module``'s classes (field by field)."""
    def conv(obj):
        if isinstance(obj, tuple):
            return tuple(conv(o) for o in obj)
        cls = getattr(module, type(obj).__name__, None) if type(obj).__module__ == references.__name__ else None
        if cls is None:
            return obj
        return cls(**{f: conv(getattr(obj, f)) for f in obj.__dataclass_fields__})
    return [conv(tr) for tr in trajectories]


def per_step_us(trajectories: list, times: np.ndarray) -> float:
    t0 = time.perf_counter()
    for t in times:
        [tr.at(t) for tr in trajectories]
    return (time.perf_counter() - t0) / len(times) * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="paper")
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--old", default=OLD_REV, help="git revision of the implementation compared against")
    args = ap.parse_args()
    scen = load_scenario(args.scenario)
    _, new = build_controller(scen)
    old = rebuild(new, old_references(args.old))
    times = [k * scen.step for k in range(int(round(scen.duration / scen.step)) + 1)]  # Python floats, as simulate
    per_step_us(old, times[:200]), per_step_us(new, times[:200])  # warm-up
    res = {"old": [], "new": []}
    for _ in range(args.rounds):
        res["old"].append(per_step_us(old, times))
        res["new"].append(per_step_us(new, times))
    o, n = statistics.median(res["old"]), statistics.median(res["new"])
    ratio = statistics.median(a / b for a, b in zip(res["old"], res["new"]))
    kinds = ", ".join(f"{type(tr.position).__name__}{'+orientation' if tr.orientation is not None else ''}" for tr in new)
    print(f"references of {scen.name!r} ({len(new)} tasks: {kinds}), {len(times)} steps, {args.rounds} rounds")
    print(f"  old (numpy, {args.old[:7]}): {o:7.2f} us per step")
    print(f"  new (plain floats):     {n:7.2f} us per step")
    print(f"  speed-up (median of the rounds' ratios): {ratio:.1f}x")


if __name__ == "__main__":
    main()
