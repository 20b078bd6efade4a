"""The compiled controller equals what the numba controller gave (tests/data/controller/, recorded before
its port to C by tests/data/controller/generate.py): every stage at 200 random states of every case,
to 1e-12 relative to each array's scale."""

from __future__ import annotations

import numpy as np
import pytest

from controller_cases import CASES, DATA, build_case, evaluate, sketch, unstack_refs

TOL = 1e-12


def _close(key: str, got: np.ndarray, want: np.ndarray, where: str) -> None:
    got, want = np.asarray(got), np.asarray(want)
    if want.dtype == bool:
        assert (got == want).all(), f"{where}: {key} differs"
        return
    scale = max(float(np.abs(want).max()), 1e-300)
    err = float(np.abs(got - want).max())
    assert err <= TOL * scale, f"{where}: {key} differs by {err:.3g}, {err / scale:.3g} of its scale {scale:.3g}"


@pytest.mark.parametrize("name", CASES)
def test_every_stage_equals_the_recorded_numba_controller(name, tmp_path):
    golden = np.load(DATA / f"{name}.npz")
    ctrl = build_case(name, tmp_path)
    rng = np.random.default_rng(1000 + CASES.index(name) + 1)  # the generator's stream of helper inputs
    keys = [k for k in golden.files if not k.startswith(("in.", "full."))]
    assert len(golden["in.xi"]) >= 200
    for k, (xi, zeta, refs, clip) in enumerate(zip(golden["in.xi"], golden["in.zeta"], golden["in.refs"],
                                                   golden["in.clip"])):
        out = evaluate(ctrl, xi, zeta, unstack_refs(ctrl.tasks, refs), bool(clip), rng)
        where = f"{name}, state {k}"
        for key in keys:
            if key.startswith("sketch."):
                base = key.removeprefix("sketch.")
                s, want = sketch(base, out[base]), golden[key][k]
                assert abs(s[0] - want[0]) <= TOL * want[1], \
                    f"{where}: {base} differs (sketch {s[0]!r} against {want[0]!r}, scale {want[1]:.3g})"
                if f"full.{base}" in golden.files and k < len(golden[f"full.{base}"]):
                    _close(base, out[base], golden[f"full.{base}"][k], where)
            else:
                _close(key, out[key], golden[key][k], where)
