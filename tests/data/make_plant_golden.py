"""Record the plant's golden data: every output of ``tests/plant_cases.evaluate`` at random states
(fixed seeds) of every model of ``plant_cases.golden_models``, one compressed npz per model under
tests/data/plant/. Deterministic: the same code gives the same files.

    python tests/data/make_plant_golden.py [model ...]

Recorded from the numba kernels before they were ported to C (issue #19), so that the C core is held
to what they gave: the files come from commit 50a2bb7 (run there, with the numba plant, to reproduce
them); run on later code, this script records what the C core gives. To keep the files small (a few MB in all):
* an output equal, at every state, to one recorded before it (to rounding: a numpy and a compiled
  evaluation of one formula) is stored as an alias of it (``aliases``: "name=earlier");
* every output is stored in full for the first ``full_states`` states (as many as fit in FULL_BUDGET
  bytes, 1 to FULL_MAX), and as a sketch (``plant_cases.sketch``: 4 random projections and the norm)
  for all ``sketch_states`` states: 200 for the shipped vehicles of PRIMARY.
"""

from __future__ import annotations

import sys
import zlib
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from plant_cases import evaluate, golden_models, random_states, sketch  # noqa: E402

PRIMARY = ("aiauv", "aiauv-rigid", "space-robot", "uvms-heavy")
SKETCH_STATES = {True: 200, False: 50}
FULL_BUDGET = {True: 4.0e5, False: 1.0e5}  # bytes of full outputs per file
FULL_MAX = 10


def seed_of(name: str) -> int:
    return zlib.crc32(name.encode())


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal but for rounding."""
    return bool(np.all(np.abs(a - b) <= 1e-14 * max(1.0, float(np.abs(b).max(initial=0.0)))))


def record(name: str, model) -> Path:
    primary = name in PRIMARY
    states = SKETCH_STATES[primary]
    s = random_states(model, states, seed_of(name))
    rows = [evaluate(model, s, k) for k in range(states)]
    keys = list(rows[0])
    stacked = {key: np.stack([r[key] for r in rows]) for key in keys}
    aliases, kept = [], []
    for key in keys:
        same = next((k for k in kept if stacked[k].shape == stacked[key].shape and _same(stacked[k], stacked[key])),
                    None)
        if same is not None:
            aliases.append(f"{key}={same}")
        else:
            kept.append(key)
    per_state = sum(stacked[key][0].size * 8 for key in kept)
    full = int(max(1, min(FULL_MAX, FULL_BUDGET[primary] // per_state)))
    data = {f"out/{key}": stacked[key][:full] for key in kept}
    data.update({f"sketch/{key}": sketch(key, stacked[key]) for key in kept})
    data.update({f"in/{key}": value for key, value in s.items()})
    data["aliases"] = np.array(aliases)
    data["full_states"] = np.array(full)
    path = HERE / "plant" / f"{name}.npz"
    path.parent.mkdir(exist_ok=True)
    np.savez_compressed(path, **data)
    return path


def main(names: list[str]) -> None:
    models = golden_models()
    for name in names or list(models):
        path = record(name, models[name])
        with np.load(path) as z:
            counts = f"{len(z['in/xi'])} states, {int(z['full_states'])} in full"
        print(f"{path.relative_to(HERE.parent.parent)}: {path.stat().st_size / 1e6:.2f} MB ({counts})", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
