"""The references evaluated by the compiled core (controller/core/references.c) equal what the Python
implementation gave before the move (tests/data/references_golden.npz, recorded by
tests/data/make_references_golden.py) to 1e-12 relative; the core refuses bad model buffers with a
status, never a crash."""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from reference_cases import SCENARIOS, cases
from uvms.controller import references as R
from uvms.controller.control_law import stack_references
from uvms.controller.errors import ControllerError
from uvms.controller.scenario import build_controller, load_scenario
from uvms.plant import ccore

GOLDEN = np.load(__import__("pathlib").Path(__file__).parent / "data" / "references_golden.npz")


def _assert_close(got: np.ndarray, want: np.ndarray, what: str) -> None:
    """Equal to 1e-12 relative (of each row's magnitude, so that a value crossing zero compares), nan where nan."""
    assert got.shape == want.shape, what
    nan = np.isnan(want)
    assert np.array_equal(np.isnan(got), nan), what
    scale = np.maximum(1.0, np.abs(np.where(nan, 0.0, want)).max(axis=-1, keepdims=True))
    err = np.abs(np.where(nan, 0.0, got - want)) / scale
    assert err.max(initial=0.0) <= 1e-12, f"{what}: relative error {err.max():.3g}"


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_scenario_references_equal_the_recorded_ones(scenario):
    """All tasks in one core call (what the closed loop takes), and task by task through ``at``."""
    _, trajectories = build_controller(load_scenario(scenario))
    refs = R.reference_set(trajectories)
    assert isinstance(refs, R.References)
    ts, want = GOLDEN[f"scenario/{scenario}/t"], GOLDEN[f"scenario/{scenario}/stacked"]
    assert len(ts) >= 200
    _assert_close(np.array([refs.stacked(float(t)).copy() for t in ts]), want, f"{scenario}: stacked")
    _assert_close(np.array([stack_references([tr.at(float(t)) for tr in trajectories]) for t in ts]), want,
                  f"{scenario}: at")


@pytest.mark.parametrize("name", list(cases()))
def test_each_trajectory_kind_equals_the_recorded_one(name):
    tr, _ = cases()[name]
    ts = GOLDEN[f"case/{name}/t"]
    samples = [tr.sample(float(t)) for t in ts]
    for k, what in enumerate(("x", "xd", "xdd")):
        _assert_close(np.array([s[k] for s in samples]), GOLDEN[f"case/{name}/{what}"], f"{name}: {what}")


def test_views_of_one_call_are_the_stacked_array():
    """``at`` gives views into the stacked array: the tasks' blocks in the controller's order."""
    _, trajectories = build_controller(load_scenario("paper"))
    refs = R.References(trajectories)
    views = refs.at(12.3)
    assert np.array_equal(stack_references(views), refs.out)
    assert all(np.shares_memory(v.x, refs.out) for v in views)


def _init(ints, reals) -> int:
    ints, reals = np.asarray(ints, np.int32), np.asarray(reals, float)
    m = np.zeros(R._core()["sizeof_model"](), np.uint8)
    return R._core()["model_init"](ccore.address(m), ccore.address(ints), ints.size,
                                   ccore.address(reals) if reals.size else None, reals.size)


GOOD_INTS = [1, 1, 6, 0, -1, 0, R.MIN_JERK, 2, 2, 0, 0, 0]  # one task: a min-jerk of 2 coordinates, 2 waypoints
GOOD_REALS = [0.0, 1.0, 0.0, 0.0, 1.0, 2.0]


@pytest.mark.parametrize("what, ints, reals", [
    ("times not increasing", GOOD_INTS, [1.0, 1.0, 0.0, 0.0, 1.0, 2.0]),
    ("a nan waypoint", GOOD_INTS, [0.0, 1.0, 0.0, np.nan, 1.0, 2.0]),
    ("reals too short", GOOD_INTS, GOOD_REALS[:5]),
    ("ints too short", GOOD_INTS[:-1], GOOD_REALS),
    ("a node index out of range", [1, 1, 6, 1, -1, 0] + GOOD_INTS[6:], GOOD_REALS),
    ("an unknown kind", GOOD_INTS[:6] + [9] + GOOD_INTS[7:], GOOD_REALS),
    ("scratch too small", [1, 1, 5] + GOOD_INTS[3:], GOOD_REALS),
    ("a sum that is its own child", [1, 1, 6, 0, -1, 0, R.SUM, 2, 1, 0, 0, 0, 0], []),
    ("a periodic stop before its start", [1, 1, 6, 0, -1, 0, R.PERIODIC, 1, 0, 0, 0, 0],
     [0.0, 1.0, 1.0, 0.0, 5.0, 2.0, 0.0]),
])
def test_bad_model_buffers_are_refused_with_a_status(what, ints, reals):
    assert _init(GOOD_INTS, GOOD_REALS) == 0
    assert _init(ints, reals) == 2, what  # UVMS_BAD_INPUT


def test_bad_trajectory_is_refused_in_one_line():
    with pytest.raises(ControllerError, match="strictly increasing"):
        R.MinJerk(np.array([0.0, 0.0]), np.zeros((2, 3))).sample(0.5)
    with pytest.raises(ControllerError, match="times for points"):
        R.Quintic(np.array([0.0, 1.0, 2.0]), np.zeros((2, 3))).sample(0.5)
