"""summary.json of a run, whose keys and meanings are written down once in docs/summary.md (and tested
against it): the scenario's keys (``scenario_info``) and the summary of a run that did not finish
(``incomplete``). ``simulate`` and ``run`` write the same keys with the same meanings; the keys only
one of them can have (the in-process loop's time split, a system file, swapped FMUs) are marked
so there."""

from __future__ import annotations

from uvms.common.errors import UvmsError


def scenario_info(scen, plant: str) -> dict:
    """The keys saying what ran: the scenario, the plant (a vehicle's name or a plant FMU's), the
    controller's model, the convergence time and the tasks by name with their types."""
    return {"scenario": scen.name, "plant": plant, "controller_model": scen.controller_vehicle.name,
            "convergence_time_s": scen.convergence_time, "tasks": {t["name"]: t["type"] for t in scen.tasks}}


def reason(exc: BaseException) -> str:
    """Why a run ended early, in one line: a user error's message, "interrupted", or the exception."""
    if isinstance(exc, UvmsError):
        return str(exc)
    if isinstance(exc, KeyboardInterrupt):
        return "interrupted"
    return f"{type(exc).__name__}: {exc}"


def incomplete(exc: BaseException | str, info: dict, rows: int, last_time: float | None) -> dict:
    """summary.json of a run that failed or was interrupted: its rows so far stay in results.csv."""
    return {"complete": False, "reason": exc if isinstance(exc, str) else reason(exc), **info, "rows": rows,
            "last_time_s": last_time}
