"""The references, now evaluated by the compiled core (controller/core/references.c, issue 19), give
the numbers of the numpy implementation of issue 13's start (loaded from git at the commit before the
plain-float rewrite) to 1e-12 of the magnitude of the terms: elementwise IEEE arithmetic with libm's
sin and cos where that was elementwise (MinJerk, Hold, Periodic, Sum, the held orientation: a few ulps
apart, where the C compiler turns pow(u, 2) into u * u), BLAS where that summed with BLAS (Quintic's
Hermite combination, the orientation's rotation of omega and its norm). The golden data recorded
before the move (tests/test_references_core.py) pins them tighter."""

from __future__ import annotations

import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from uvms.controller import references as new
from uvms.controller.rotations import quat_from_rpy
from uvms.controller.scenario import build_controller, load_scenario

OLD_REV = "063e0c5466dcfb2c851afc98145604fd49ec393a"  # main before the plain-float references
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def old():
    """controller/references.py at OLD_REV as a sibling module of uvms.controller.references."""
    try:
        src = subprocess.run(["git", "show", f"{OLD_REV}:controller/references.py"], cwd=ROOT, check=True,
                             capture_output=True, text=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:  # e.g. a shallow clone without that commit
        pytest.skip(f"the numpy references of {OLD_REV[:7]} are not in this clone: {exc}")
    mod = types.ModuleType("uvms.controller._references_old")
    mod.__package__ = "uvms.controller"
    sys.modules[mod.__name__] = mod
    exec(compile(src, f"{OLD_REV[:7]}:controller/references.py", "exec"), mod.__dict__)
    yield mod
    del sys.modules[mod.__name__]


def _in(module, obj):
    """The same trajectory built from ``module``'s classes, field by field."""
    if isinstance(obj, tuple):
        return tuple(_in(module, o) for o in obj)
    if type(obj).__module__ != new.__name__:
        return obj
    return getattr(module, type(obj).__name__)(**{f: _in(module, getattr(obj, f)) for f in obj.__dataclass_fields__})


def _times(*knots: float) -> list[float]:
    """A dense grid, every knot exactly and its neighbours one ulp away, and times outside."""
    ts = list(np.linspace(min(knots) - 2.0, max(knots) + 2.0, 1201)) + [k * 0.01 for k in range(0, 4001, 7)]
    for k in knots:
        ts += [k, np.nextafter(k, -np.inf), np.nextafter(k, np.inf), k - 1e-9, k + 1e-9]
    return [float(t) for t in ts] + [np.float64(knots[0] + 0.3), -np.inf, np.inf]


def _assert_same(t, got, want, exact: bool, scale: float = 1.0):
    for g, w, what in zip(got, want, ("x", "xd", "xdd")):
        assert isinstance(g, np.ndarray) and g.dtype == np.float64 and g.shape == np.shape(w), (t, what)
        if exact:  # 1e-12 of the magnitude, nan where nan, zeros where zeros (the rest-to-rest ends)
            nan = np.isnan(g)
            assert np.array_equal(nan, np.isnan(w)) and np.array_equal(g[~nan] == 0, w[~nan] == 0) and \
                np.allclose(g[~nan], w[~nan], rtol=1e-12, atol=1e-12 * max(1.0, np.abs(w[~nan]).max(initial=0))), \
                f"t = {t!r}: {what} {g} != {w}"
        else:  # a few ulps of the magnitude of the summed terms
            assert np.allclose(g, w, rtol=0, atol=1e-15 * scale * max(1.0, np.abs(w).max())), f"t = {t!r}: {what} {g} != {w}"


P3 = np.array([[0.0, 0.0, 0.0], [1.0, -0.5, 0.3], [1.2, 2.0, -0.7], [0.3, 0.3, 0.3]])
T4 = np.array([0.0, 2.0, 5.0, 6.5])
CASES = {  # name: (trajectory, knots, bit-exact)
    "min-jerk": (new.MinJerk(T4, P3), T4, True),
    "min-jerk, one segment, late start": (new.MinJerk(np.array([1.3, 20.0]), P3[:2] + 0.1), (1.3, 20.0), True),
    "hold": (new.Hold(np.array([0.25, -1.0])), (0.0,), True),
    "periodic with ramps": (new.Periodic(np.array([1.0, 0.0, -2.0]), np.array([0.2, 0.1, 0.0]), np.array([0.5, 0.25, 0.05]),
                                         np.array([0.0, 1.0, 1.5707963267948966]), start=1.0, stop=5.0, ramp=1.0),
                            (1.0, 2.0, 4.0, 5.0), True),
    "periodic, no ramp, no stop": (new.Periodic(np.zeros(2), np.array([0.3, 0.1]), np.array([1.5, 0.2]), np.array([0.1, 0.0]),
                                                start=0.5), (0.5,), True),
    "sum of three": (new.Sum((new.MinJerk(T4, P3), new.Periodic(np.zeros(3), np.full(3, 0.07), np.full(3, 0.05),
                                                                 np.array([0.0, 0.0, 1.57]), 4.0, 36.0, 4.0),
                              new.Hold(np.array([0.5, 0.0, -0.5])))), (0.0, 2.0, 4.0, 5.0, 6.5, 8.0, 32.0, 36.0), True),
    "quintic": (new.Quintic(T4, P3), T4, False),
}


@pytest.mark.filterwarnings("ignore:invalid value encountered in sin:RuntimeWarning")  # the old one at t = inf
@pytest.mark.filterwarnings("ignore:invalid value encountered in cos:RuntimeWarning")
@pytest.mark.parametrize("name", list(CASES))
def test_vector_trajectories_sample_as_the_numpy_implementation(old, name):
    tr, knots, exact = CASES[name]
    ref = _in(old, tr)
    for t in _times(*knots):
        _assert_same(t, tr.sample(t), ref.sample(t), exact, scale=8.0)


def test_orientation_keyframes_sample_as_the_numpy_implementation(old):
    q = [quat_from_rpy(r) for r in ([0.1, -0.2, 0.3], [0.5, 0.2, -0.4], [0.5, 0.2, -0.4], [-2.5, 1.0, 3.0], [0.1, -0.2, 0.3])]
    q[3] = -q[3]  # a keyframe in the other hemisphere: the shortest rotation is taken
    times = np.array([0.0, 3.0, 4.0, 7.5, 9.0])
    tr = new.OrientationMinJerk(times, np.array(q))
    ref = _in(old, tr)
    for t in _times(*times):
        _assert_same(t, tr.sample(t), ref.sample(t), exact=False, scale=8.0)
    held = new.OrientationMinJerk(np.array([0.0]), q[1][None, :])
    for t in (-1.0, 0.0, 3.0, 1e9):
        _assert_same(t, held.sample(t), _in(old, held).sample(t), exact=True)


@pytest.mark.parametrize("scenario", ["paper", "space-robot", "uvms-heavy"])
def test_shipped_scenarios_task_references_are_the_numpy_ones(old, scenario):
    """What the closed loop sees: every task's TaskReference on the run's grid and at the knots."""
    scen = load_scenario(scenario)
    _, trajectories = build_controller(scen)
    pairs = [(tr, _in(old, tr)) for tr in trajectories]
    grid = [k * scen.step for k in range(int(round(scen.duration / scen.step)) + 1)]
    for t in grid[::3] + _times(0.0, 4.0, 8.0, 14.0, 20.0, 24.0, 32.0, 36.0):
        for tr, ref in pairs:
            a, b = tr.at(t), ref.at(t)
            _assert_same(t, (a.x, a.xd, a.xdd), (b.x, b.xd, b.xdd), exact=True)


def test_references_are_new_arrays_each_call():
    """Callers may write into what they get (the reference FMU copies, others may not): no aliasing."""
    _, trajectories = build_controller(load_scenario("paper"))
    for tr in trajectories:
        for t in (0.0, 10.0, 50.0):
            a = tr.at(t)
            before = tr.at(t)
            a.x[:] = np.nan
            a.xd[:] = np.nan
            a.xdd[:] = np.nan
            again = tr.at(t)
            assert np.array_equal(again.x, before.x) and np.array_equal(again.xdd, before.xdd)
    h = new.Hold(np.array([1.0, 2.0]))
    x, xd, _ = h.sample(0.0)
    x[:] = 7.0
    xd[:] = 7.0
    assert np.array_equal(h.sample(1.0)[0], [1.0, 2.0]) and not h.sample(1.0)[1].any()


def test_foreign_trajectories_with_only_sample_still_work():
    """A user's own vector trajectory (anything with ``sample``) in a Sum or a TaskTrajectory."""
    class Ramp:
        def sample(self, t):
            return np.array([t, 2 * t]), np.array([1.0, 2.0]), np.zeros(2)

    tr = new.TaskTrajectory(new.Sum((Ramp(), new.Hold(np.array([1.0, 1.0])))))
    ref = tr.at(3.0)
    assert np.array_equal(ref.x, [4.0, 7.0]) and np.array_equal(ref.xd, [1.0, 2.0]) and ref.xdd.dtype == np.float64
