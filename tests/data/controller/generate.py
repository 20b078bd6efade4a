"""Record the controller's golden data: every stage at 200 random states of every case.

Run from the repository root: ``.venv/bin/python tests/data/controller/generate.py [CASE ...]``.
Deterministic (fixed seeds): writes one ``<case>.npz`` per case (``tests/controller_cases.CASES``),
with the inputs (xi, zeta, the stacked references, whether the update clips) and each stage's result
per state; arrays of more than ``SKETCH_ABOVE`` entries per state are stored as sketches
(``controller_cases.sketch``) at every state, and in full (``full.<key>``) at the first
``FULL_STATES`` states of the cases with at most ``FULL_UP_TO`` DOF.

Recorded with the numba controller, before its port to C: the npz files are of commit 6a370d5 (its
controller/ still numba) run with this script and tests/controller_cases.py as they are now; the
controller of later commits is C, and this script run on them records the C instead.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # tests/, for controller_cases
from controller_cases import (CASES, DATA, FULL_STATES, FULL_UP_TO, SKETCH_ABOVE, build_case, evaluate,  # noqa: E402
                              sketch, stack_refs, states)


def record(name: str, tmp: Path) -> Path:
    ctrl = build_case(name, tmp)
    seed = 1000 + CASES.index(name)
    rng = np.random.default_rng(seed + 1)
    results: dict[str, list] = {}
    inputs = {"xi": [], "zeta": [], "refs": [], "clip": []}
    for xi, zeta, refs, clip in states(ctrl, seed):
        for key, value in evaluate(ctrl, xi, zeta, refs, clip, rng).items():
            results.setdefault(key, []).append(value)
        for key, value in zip(inputs, (xi, zeta, stack_refs(refs), clip)):
            inputs[key].append(value)
    arrays = {f"in.{k}": np.array(v) for k, v in inputs.items()}
    for key, values in results.items():
        if values[0].size > SKETCH_ABOVE:
            arrays[f"sketch.{key}"] = np.array([sketch(key, v) for v in values])
            if ctrl.model.dof <= FULL_UP_TO:
                arrays[f"full.{key}"] = np.array(values[:FULL_STATES])
        else:
            arrays[key] = np.array(values)
    path = DATA / f"{name}.npz"
    np.savez_compressed(path, **arrays)
    return path


def main() -> None:
    names = sys.argv[1:] or CASES
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            path = record(name, Path(tmp))
            print(f"{path}: {path.stat().st_size / 1e6:.2f} MB")


if __name__ == "__main__":
    main()
