"""The compiled controller equals what the numba controller gave (tests/data/controller/, recorded before
its port to C by tests/data/controller/generate.py): every stage at 200 random states of every case.

Equal means: to 1e-12 relative to each array's scale, or, at states where the stage is ill conditioned,
to 100 times the change that a 2-ulp relative perturbation of the inputs (xi, zeta, the references)
makes in it. The numba kernels summed through BLAS in an order the C cannot reproduce, so the two differ
by rounding, and rounding is amplified by the stage's conditioning (cond J_q^aug up to 1e7 for the long
snakes, the CG rows' scale of the mass against joint rows of 1); the perturbation measures that
amplification at each state. Saturation flags are equal exactly.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from controller_cases import CASES, DATA, build_case, evaluate, sketch, unstack_refs

TOL = 1e-12
ULPS = 4e-16  # the inputs' relative perturbation
NOISE = 100.0


def _perturbed(rng: np.random.Generator, a: np.ndarray) -> np.ndarray:
    return a * (1.0 + ULPS * rng.choice([-1.0, 1.0], a.size))


def _check(where: str, key: str, err: float, scale: float, noise: float) -> None:
    assert err <= TOL * scale + NOISE * noise, (f"{where}: {key} differs by {err:.3g} ({err / max(scale, 1e-300):.3g} of its "
                                               f"scale {scale:.3g}; rounding noise {noise:.3g})")


@pytest.mark.parametrize("name", CASES)
def test_every_stage_equals_the_recorded_numba_controller(name, tmp_path):
    golden = np.load(DATA / f"{name}.npz")
    ctrl = build_case(name, tmp_path)
    rng = np.random.default_rng(1000 + CASES.index(name) + 1)  # the generator's stream of helper inputs
    shake = np.random.default_rng(7)
    keys = [k for k in golden.files if not k.startswith(("in.", "full."))]
    assert len(golden["in.xi"]) >= 200
    for k, (xi, zeta, refs, clip) in enumerate(zip(golden["in.xi"], golden["in.zeta"], golden["in.refs"],
                                                   golden["in.clip"])):
        same_draws = copy.deepcopy(rng)
        out = evaluate(ctrl, xi, zeta, unstack_refs(ctrl.tasks, refs), bool(clip), rng)
        near = evaluate(ctrl, _perturbed(shake, xi), _perturbed(shake, zeta),
                        unstack_refs(ctrl.tasks, _perturbed(shake, refs)), bool(clip), same_draws)
        where = f"{name}, state {k}"
        for key in keys:
            if key.startswith("sketch."):
                base = key.removeprefix("sketch.")
                s, want = sketch(base, out[base]), golden[key][k]
                _check(where, base, abs(s[0] - want[0]), want[1], abs(sketch(base, near[base])[0] - s[0]))
                full = golden.get(f"full.{base}")
                if full is not None and k < len(full):
                    got = np.asarray(out[base], float)
                    _check(where, base, float(np.abs(got - full[k]).max()), float(np.abs(full[k]).max()),
                           float(np.abs(np.asarray(near[base], float) - got).max()))
            elif golden[key].dtype == bool:
                assert (np.asarray(out[key]) == golden[key][k]).all(), f"{where}: {key} differs"
            else:
                got = np.asarray(out[key], float)
                _check(where, key, float(np.abs(got - golden[key][k]).max()), float(np.abs(golden[key][k]).max()),
                       float(np.abs(np.asarray(near[key], float) - got).max()))
