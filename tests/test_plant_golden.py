"""The compiled core equals what the numba kernels gave (issue #19, "equality before deletion"): every
public output of uvms.plant at the recorded random states of every shipped vehicle, the synthetic
chains of 4-64 links and the branched vehicle with tilted axes (tests/data/plant, recorded by
tests/data/make_plant_golden.py before the port), to 1e-12 relative to each output's magnitude."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from plant_cases import evaluate, golden_models, sketch, sketch_weights

DATA = Path(__file__).parent / "data" / "plant"
RTOL = 1e-12
MODELS = golden_models()
FILES = sorted(DATA.glob("*.npz"))


def test_every_model_is_recorded():
    assert {p.stem for p in FILES} == set(MODELS)
    primary = [np.load(DATA / f"{name}.npz")["in/xi"].shape[0] for name in ("aiauv", "aiauv-rigid", "space-robot",
                                                                           "uvms-heavy")]
    assert min(primary) >= 200


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_core_equals_the_recorded_kernels(path: Path):
    model = MODELS[path.stem]
    with np.load(path) as z:
        s = {key[3:]: z[key] for key in z.files if key.startswith("in/")}
        full = int(z["full_states"])
        recorded = {key[4:]: z[key] for key in z.files if key.startswith("out/")}
        sketches = {key[7:]: z[key] for key in z.files if key.startswith("sketch/")}
        aliases = dict(a.split("=") for a in z["aliases"])
    states = s["xi"].shape[0]
    rows = [evaluate(model, s, k) for k in range(states)]
    assert set(rows[0]) == set(recorded) | set(aliases)
    bad = []
    for key in rows[0]:
        ref = aliases.get(key, key)
        now = np.stack([r[key] for r in rows])
        # in full at the first states: elementwise, relative to the output's magnitude
        b = recorded[ref]
        scale = np.abs(b).reshape(full, -1).max(axis=1)
        err = np.abs(now[:full] - b).reshape(full, -1).max(axis=1)
        if np.any(err > RTOL * scale):
            k = int(np.argmax(err - RTOL * scale))
            bad.append(f"{key} state {k}: |error| {err[k]:.3g} > {RTOL:g} x {scale[k]:.3g}")
            continue
        # at every state: the sketch (4 random projections), within what the elementwise bound implies
        size = b[0].size
        w = np.linalg.norm(sketch_weights(ref, size), axis=1)
        got, rec = sketch(ref, now), sketches[ref]
        limit = RTOL * np.sqrt(size) * rec[:, -1:] * np.append(w, 1.0)
        excess = np.abs(got - rec) - limit
        if np.any(excess > 0):
            k = int(np.unravel_index(np.argmax(excess), excess.shape)[0])
            bad.append(f"{key} state {k}: sketch differs by {np.abs(got - rec)[k].max():.3g} (|y| {rec[k, -1]:.3g})")
    assert not bad, f"{path.stem}: " + "; ".join(bad[:8])
