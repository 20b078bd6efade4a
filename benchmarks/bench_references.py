"""Sampling the paper scenario's task references: us per control step, the compiled core (issue 19,
target <= 3 us) against the Python implementations it replaced, side by side in one run.

A step evaluates every task's reference once: with the core, one call for all tasks
(``References.stacked``, what the closed loop takes); the earlier implementations as
``[tr.at(t) for tr in trajectories]``. Those are loaded from git (``--old``: the numpy one of issue
13's start; ``--floats``: the plain-float one the core replaced) into temporary modules, so nothing of
them stays in the package. All sample the same time grid (the scenario's 40 s at 100 Hz); the rounds
alternate and the figures are medians over rounds, with the ratios.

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
FLOATS_REV = "db13a48"  # the plain-float references, before the core
ROOT = Path(__file__).resolve().parents[1]


def old_references(rev: str = OLD_REV) -> types.ModuleType:
    """controller/references.py as of ``rev``, imported as a sibling of uvms.controller.references."""
    src = subprocess.run(["git", "show", f"{rev}:controller/references.py"], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout
    mod = types.ModuleType(f"uvms.controller._references_{rev[:7]}")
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


def stacked_us(refs: references.References, times: list[float]) -> float:
    t0 = time.perf_counter()
    for t in times:
        refs.stacked(t)
    return (time.perf_counter() - t0) / len(times) * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="paper")
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--old", default=OLD_REV, help="git revision of the numpy implementation")
    ap.add_argument("--floats", default=FLOATS_REV, help="git revision of the plain-float implementation")
    args = ap.parse_args()
    scen = load_scenario(args.scenario)
    _, new = build_controller(scen)
    core = references.References(new)
    old, floats = rebuild(new, old_references(args.old)), rebuild(new, old_references(args.floats))
    times = [k * scen.step for k in range(int(round(scen.duration / scen.step)) + 1)]  # Python floats, as simulate
    per_step_us(old, times[:200]), per_step_us(floats, times[:200]), stacked_us(core, times[:200])  # warm-up
    res = {"old": [], "floats": [], "core": [], "at": []}
    for _ in range(args.rounds):
        res["old"].append(per_step_us(old, times))
        res["floats"].append(per_step_us(floats, times))
        res["core"].append(stacked_us(core, times))
        res["at"].append(per_step_us(new, times))
    o, f, c, a = (statistics.median(res[k]) for k in ("old", "floats", "core", "at"))
    ratio_o = statistics.median(x / y for x, y in zip(res["old"], res["core"]))
    ratio_f = statistics.median(x / y for x, y in zip(res["floats"], res["core"]))
    kinds = ", ".join(f"{type(tr.position).__name__}{'+orientation' if tr.orientation is not None else ''}" for tr in new)
    print(f"references of {scen.name!r} ({len(new)} tasks: {kinds}), {len(times)} steps, {args.rounds} rounds")
    print(f"  numpy ({args.old[:7]}):        {o:7.2f} us per step")
    print(f"  plain floats ({args.floats[:7]}): {f:7.2f} us per step")
    print(f"  core, each task's at(t):  {a:7.2f} us per step (new arrays)")
    print(f"  core, one call (stacked): {c:7.2f} us per step (target <= 3)")
    print(f"  speed-up of the core's call (median of the rounds' ratios): {ratio_o:.1f}x numpy, {ratio_f:.1f}x plain floats")


if __name__ == "__main__":
    main()
