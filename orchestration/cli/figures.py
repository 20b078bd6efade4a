"""``uvms-cosim vehicle draw``, ``figure1``, ``workspace`` and ``animate``: pictures (issue #15).

Registered on the main group by ``cli/commands.py``; as there, only these commands print and a
UvmsError becomes one line. The drawing is in orchestration/figures/, the computations in
uvms.plant (reaction, workspace).
"""

from __future__ import annotations

import time
from pathlib import Path

import click
import numpy as np

from uvms.common.phases import announce, phase

from .progress import Bar
from .vocabulary import renamed, spelling


def _theta(text: str | None, model, scenario: str | None) -> np.ndarray | None:
    """--theta "a,b,c" (rad, one per joint, within the limits) or a scenario's initial shape."""
    from uvms.plant import UvmsError

    v = model.vehicle
    if text is not None and scenario is not None:
        raise UvmsError("--theta and --scenario: give one of them")
    if scenario is not None:
        from uvms.controller.scenario import load_scenario
        scen = load_scenario(scenario)
        if scen.plant_vehicle.n != v.n:
            raise UvmsError(f"--scenario {scenario}: its vehicle {scen.plant_vehicle.name} has {scen.plant_vehicle.n} "
                            f"joints, {v.name} has {v.n}")
        return scen.theta0
    if text is None:
        return None
    try:
        theta = np.array([float(x) for x in text.replace(",", " ").split()])
    except ValueError:
        raise UvmsError(f"--theta {text}: give {v.n} joint angles in radians, separated by commas") from None
    if theta.size != v.n or not np.all(np.isfinite(theta)):
        raise UvmsError(f"--theta: {v.name} has {v.n} joints, give {v.n} finite angles in radians (got {theta.size})")
    for j, x in zip(v.joints, theta):
        if not j.limits[0] <= x <= j.limits[1]:
            raise UvmsError(f"--theta: {j.name} = {x:g} rad is outside its limits [{j.limits[0]:g}, {j.limits[1]:g}]")
    return theta


@click.command("draw", short_help="Fig. 2: the body, joint axes and thrusters of a vehicle, as PNG.")
@click.argument("name")
@click.option("-o", "--output", type=click.Path(dir_okay=False), help="PNG file (default: NAME.png here).")
@click.option("--theta", help="Joint angles in rad, comma-separated, one per joint (default: all zero).")
@click.option("--scenario", help="Draw the body in this scenario's initial shape.")
def draw(name: str, output: str | None, theta: str | None, scenario: str | None) -> None:
    """Fig. 2 for a vehicle (shipped NAME or a .toml file): the body, joint axes (blue) and thrusters
    (orange), numbered, in three views and an isometric one."""
    from uvms.plant import build_model, load_vehicle
    from ..figures.vehicle import draw_vehicle

    model = build_model(load_vehicle(name))
    path = Path(output or f"{model.vehicle.name}.png")
    click.echo(str(draw_vehicle(model, path, _theta(theta, model, scenario))))


@click.command("figure1", short_help="Fig. 1: the same joint motion on a fixed, a heavy and light bases.")
@click.option("--out", "out_dir", default="results/figure1", show_default=True, type=click.Path(file_okay=False))
@click.option("--angle", default=0.6, show_default=True, type=float, help="Every joint turns by this angle [rad].")
@click.option("--stop", "duration", type=float, help="End of the joint motion [s]  [default: 4].")
@renamed("--duration", "--stop", "duration", type=float)
def figure1(out_dir: str, angle: float, duration: float | None) -> None:
    """Fig. 1: the same joint motion with thrusters off on a fixed base, uvms-heavy, aiauv and
    space-robot; overlaid snapshots and how far the base and the CG moved."""
    from ..figures.figure1 import figure1 as make

    from uvms.common.errors import UvmsError

    duration = 4.0 if duration is None else duration
    if not (np.isfinite(duration) and duration > 0):
        raise UvmsError(f"{spelling('duration', '--stop')}: must be a positive number of seconds (got {duration:g})")

    with Bar("case") as bar:
        cases, paths = make(out_dir, angle=angle, duration=duration, progress=bar)
    click.echo(f"every joint +{angle:g} rad (min-jerk, {duration:g} s, then 1 s held), thrusters off:")
    click.echo(f"  {'case':30s} {'base share':>10s} {'base moved':>11s} {'base turned':>11s} {'CG moved':>10s} "
               f"{'CG, no fluid':>12s}")
    for c in cases:
        r = c.reaction
        dry = "-" if c.cg_displacement_no_fluid is None else f"{c.cg_displacement_no_fluid:.2e} m"
        click.echo(f"  {c.label:30s} {c.base_share:10.3f} {r.base_displacement:9.4f} m {np.degrees(r.base_rotation):7.1f} deg "
                   f"{r.cg_displacement:8.2e} m {dry:>12s}")
    for p in paths:
        click.echo(str(p))


@click.command("workspace", short_help="The workspace with the CG held against the fixed-base one.")
@click.argument("name")
@click.option("--out", "out_dir", type=click.Path(file_okay=False), help="Output folder (default: results/workspace/NAME).")
@click.option("--resolution", type=float, help="Voxel edge [m] (default: the chain's length / 40).")
@click.option("--samples", default=2000, show_default=True, type=int,
              help="Joint configurations sampled (scrambled Halton, seed 0) to cross-check the sets with the plant's kinematics.")
@click.option("--scenario", help="Check that this scenario's end-effector reference stays inside.")
@click.option("--frame", default="end_effector", show_default=True, help="The frame whose workspace is computed.")
def workspace(name: str, out_dir: str | None, resolution: float | None, samples: int, scenario: str | None,
              frame: str) -> None:
    """The workspace reachable with the CG held (Vafa and Dubowsky's path-independent workspace)
    against the same arm with the base fixed: sections as PNG, volumes in JSON and here."""
    from uvms.plant import UvmsError, build_model, load_vehicle
    from uvms.plant.workspace import compute_workspace, cross_check
    from ..figures.workspace import check_scenario, draw_workspace, volume_text

    with phase("loading the vehicle"):
        model = build_model(load_vehicle(name))
    scen = None
    if scenario is not None:
        from uvms.controller.scenario import load_scenario
        scen = load_scenario(scenario)
        names = {scen.plant_vehicle.name, scen.controller_vehicle.name}
        if model.vehicle.name not in names:
            raise UvmsError(f"--scenario {scenario}: it is for {' and '.join(sorted(names))}, not {model.vehicle.name}")
    t0 = time.perf_counter()
    with phase("computing the workspace"), Bar("joint") as bar:
        ws = compute_workspace(model, resolution=resolution, frame=frame, progress=bar)
    with phase(f"cross-checking it on {samples} sampled configurations"):
        check = cross_check(model, ws, samples) if samples else None
    ref = check_scenario(ws, scen) if scen is not None else None
    out = Path(out_dir or f"results/workspace/{model.vehicle.name}")
    with phase("drawing the sections"):
        paths = draw_workspace(model, ws, out, None if scen is None else scen.theta0, ref, check)
    for line in volume_text(ws):
        click.echo(line)
    if check is not None:
        click.echo(f"  cross-check: {check['inside_fixed']}/{check['samples']} sampled configurations in the fixed-base "
                   f"set, {check['inside_cg']}/{check['samples']} in the CG-relative set (within a voxel)")
    if ref is not None:
        s = ref.summary()
        click.echo(f"  {scen.name}: the end-effector reference is {s['distance_from_cg_m'][0]:.3f}-"
                   f"{s['distance_from_cg_m'][1]:.3f} m from the CG reference: "
                   + ("inside the PIW at all times" if s["inside_piw"] else
                      f"outside the PIW from t = {s['first_time_outside_piw_s']:g} s "
                      f"({100 * (1 - s['fraction_inside_piw']):.1f} % of the time)"))
    click.echo(f"  ({time.perf_counter() - t0:.1f} s)")
    for p in paths:
        click.echo(str(p))


@click.command("animate", short_help="A run in 3-D: motion.mp4/.gif and a self-contained viewer.html.")
@click.argument("folder", type=click.Path(file_okay=False))
@click.option("--plant", "vehicle", help="The plant's vehicle, if the folder does not say (shipped name or .toml).")
@renamed("--vehicle", "--plant", "vehicle")
@click.option("--fps", default=10.0, show_default=True, type=float, help="Frames per second of the video.")
@click.option("--speed", default=1.0, show_default=True, type=float, help="Simulated seconds per second of video.")
@click.option("--format", "fmt", type=click.Choice(["auto", "mp4", "gif"]), default="auto", show_default=True,
              help="auto: mp4 where ffmpeg is on the PATH, else gif.")
@click.option("--still", type=float, metavar="T", help="Write only the frame nearest simulated time T, as PNG (-o).")
@click.option("-o", "--output", type=click.Path(dir_okay=False), help="With --still: the PNG (default: FOLDER/frame.png).")
@click.option("--no-viewer", is_flag=True, help="Do not write FOLDER/viewer.html.")
def animate(folder: str, vehicle: str | None, fps: float, speed: float, fmt: str, still: float | None,
            output: str | None, no_viewer: bool) -> None:
    """The run in FOLDER (of `simulate` or `run`) in 3-D: FOLDER/motion.mp4 or .gif, and FOLDER/viewer.html,
    a self-contained page that plays it (rotate, zoom, play/pause, time slider)."""
    from ..figures.animation import animate as render, still as render_still
    from ..figures.motion import motion_of
    from ..figures.runs import read_run, run_vehicle
    from ..figures.viewer import write_viewer

    with phase("reading the run"):
        run = read_run(folder)
    if run.incomplete_note:
        click.echo(f"{folder}: {run.incomplete_note}; drawing what is there")
    with phase("computing the motion (the links' poses at each frame)"):
        model = run_vehicle(run, vehicle)
        motion = motion_of(run, model, fps=fps, speed=speed)
    if still is not None:
        click.echo(str(render_still(motion, still, Path(output or Path(folder) / "frame.png"))))
        return
    t0 = time.perf_counter()
    with phase(f"rendering {len(motion.t)} frames"), Bar("frame") as bar:
        path = render(motion, folder, fps=fps, fmt=fmt, progress=bar)
    click.echo(f"{path}  ({len(motion.t)} frames, {motion.t[-1] - motion.t[0]:g} s simulated, "
               f"rendered in {time.perf_counter() - t0:.1f} s)")
    if not no_viewer:
        announce("writing the viewer")
        click.echo(str(write_viewer(motion_of(run, model, fps=10.0, speed=1.0), folder)))
