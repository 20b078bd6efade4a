"""The options every run has, checked once: the base step and the stop time (``check_times``), for
``simulate``, ``run`` (scenarios and system files), a sweep's points, compare's runs and open-loop."""

from __future__ import annotations

import math
from pathlib import Path

from uvms.common.errors import UvmsError
from uvms.controller.scenario import MAX_STEPS  # (a scenario's duration has the same limit)

FEASIBILITY = "checking Assumption 3 (the feasibility pre-simulation)"  # the phase (uvms.common.phases)


def check_assumption_3(scen, t_end: float, sample_step: float, controller=None, trajectories=None):
    """Assumption 3 along the scenario's references up to ``t_end`` (the feasibility pre-simulation,
    sampled every ``sample_step``; usually max(step, 0.02)), on the controller's model; its report, or
    a one-line UvmsError naming the task and the time where the hierarchy becomes singular."""
    from uvms.controller.feasibility import check_feasibility
    from uvms.controller.scenario import build_controller

    if controller is None:
        controller, trajectories = build_controller(scen)
    return check_feasibility(controller.model, controller.tasks, trajectories, scen.xi0, t_end, sample_step,
                             scen.min_singular_value, scen.source, scen.check_joint_limits)


def steps_of(h: float, t_end: float) -> int:
    """The number of steps K of a run checked by ``check_times``: t_K = K h = t_end."""
    return int(round(t_end / h))


def time_options(scen, step: float | None, stop: float | None) -> tuple[str, str]:
    """How messages name the step and the stop time: the option the user gave, else the scenario's
    field (a duration that does not fit a --step is not blamed on a --stop never given)."""
    name = Path(str(scen.source)).name
    return ("--step" if step is not None else f"{name}: step", "--stop" if stop is not None else f"{name}: duration")


def check_times(h: float, t_end: float, step_option: str = "--step", stop_option: str = "--stop") -> None:
    """A positive finite step, a finite stop time of a whole number of steps, at least one and at most
    MAX_STEPS; else a one-line error naming the options (as the user spelt them)."""
    if not (math.isfinite(h) and h > 0):
        if math.isnan(h) or h == math.inf:
            raise UvmsError(f"{step_option}: need a finite step > 0 (got {h:g})")
        raise UvmsError(f"{step_option}: must be a positive number of seconds (got {h:g})")
    if not math.isfinite(t_end):
        raise UvmsError(f"{stop_option}: need a finite stop time (got {t_end:g})")
    if t_end <= 0:
        raise UvmsError(f"{stop_option}: must be positive (got {t_end:g})")
    if t_end < h:
        raise UvmsError(f"{stop_option}: must be at least one step ({h:g} s) (got {t_end:g})")
    if t_end / h > MAX_STEPS:
        raise UvmsError(f"{stop_option}/{step_option}: {t_end / h:.3g} steps, more than the {MAX_STEPS:.0e} a run may have")
    if abs(round(t_end / h) * h - t_end) > 1e-9 * max(1.0, t_end):
        raise UvmsError(f"{stop_option}: {t_end:g} s is not a whole number of {h:g} s steps (a run's stop time "
                        f"must be a whole number of steps)")
