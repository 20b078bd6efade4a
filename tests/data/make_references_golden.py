"""Records what the references give before their evaluation moved to the compiled core (issue 19):
tests/data/references_golden.npz, read by tests/test_references_core.py.

For every shipped scenario, the stacked references [x_d; x_d_dot^aug; x_d_ddot^aug] of all tasks (as
``stack_references`` of ``TaskTrajectory.at``) on the run's grid, at every knot, one ulp either side,
and outside the trajectories' times; for each trajectory kind (and a branch of each: late start,
single keyframe, ramps, no stop, a keyframe in the other hemisphere, sums) x, x_dot, x_ddot at the
same kind of times. Run from the repository root with the implementation to record:

    .venv/bin/python tests/data/make_references_golden.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from uvms.controller.control_law import stack_references
from uvms.controller.scenario import build_controller, load_scenario

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from reference_cases import SCENARIOS, cases, times  # noqa: E402

OUT = Path(__file__).resolve().parent / "references_golden.npz"


def main() -> None:
    data = {}
    for name in SCENARIOS:
        scen = load_scenario(name)
        _, trajectories = build_controller(scen)
        ts = np.array(times(scen))
        data[f"scenario/{name}/t"] = ts
        data[f"scenario/{name}/stacked"] = np.array([stack_references([tr.at(float(t)) for tr in trajectories])
                                                     for t in ts])
    for name, (tr, knots) in cases().items():
        ts = np.array(times(None, knots))
        data[f"case/{name}/t"] = ts
        for k, what in enumerate(("x", "xd", "xdd")):
            data[f"case/{name}/{what}"] = np.array([tr.sample(float(t))[k] for t in ts])
    np.savez_compressed(OUT, **data)
    print(f"{OUT}: {len(data)} arrays, {OUT.stat().st_size / 1e3:.0f} kB")


if __name__ == "__main__":
    main()
