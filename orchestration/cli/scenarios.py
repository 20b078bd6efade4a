"""``uvms-cosim scenario list`` and ``uvms-cosim scenario info NAME``: the shipped scenarios, and what a
scenario (shipped or a .toml file) runs, as ``simulate`` and ``run`` load it."""

from __future__ import annotations

import click
import numpy as np

from uvms.orchestration.run.metrics import ERROR_UNITS, POSE_TYPES


@click.group("scenario")
def scenario() -> None:
    """Scenarios: list the shipped ones, show one."""


@scenario.command("list")
def scenario_list() -> None:
    """The shipped scenarios: name, plant, duration and description."""
    from uvms.controller.scenario import load_scenario, shipped_scenarios

    for name in shipped_scenarios():
        s = load_scenario(name)
        click.echo(f"{name:14s} plant {s.plant_vehicle.name:12s} {s.duration:g} s  {s.description}")


@scenario.command("info")
@click.argument("name", metavar="NAME|FILE")
def scenario_info(name: str) -> None:
    """What scenario NAME (shipped name or .toml) runs: vehicles, times, initial state and tasks."""
    from uvms.controller.scenario import load_scenario

    s = load_scenario(name)
    click.echo(f"{s.name}: {s.description}")
    click.echo(f"  source {s.source}")
    click.echo(f"  plant {s.plant_vehicle.name}, controller model {s.controller_vehicle.name}")
    click.echo(f"  duration {s.duration:g} s, control step {s.step:g} s, convergence time {s.convergence_time:g} s "
               f"(the error metrics are taken after it)")
    click.echo(f"  initial base position {np.array2string(np.asarray(s.p0), precision=3)} m, "
               f"joint angles {np.array2string(np.asarray(s.theta0), precision=3)} rad")
    if np.any(np.asarray(s.current)):
        click.echo(f"  current {np.array2string(np.asarray(s.current), precision=3)} m/s")
    click.echo("  tasks, highest priority first (error units):")
    for priority, t in enumerate(s.tasks, start=1):
        unit = "m, rad" if t["type"] in POSE_TYPES else (ERROR_UNITS.get(t["type"]) or "unitless")
        where = f" of {t['frame']}" if t.get("frame") else ""
        click.echo(f"    {priority}. {t['name']:10s} {t['type']}{where} ({unit})")
