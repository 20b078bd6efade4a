"""``uvms-cosim sweep`` and ``uvms-cosim compare``: studies of many co-simulations (issue #6).

Registered on the main group by ``cli/commands.py``; as there, only these commands print and a
UvmsError becomes one line.
"""

from __future__ import annotations

import time
from pathlib import Path

import click

from .progress import Points


def _cluster_options(f):
    f = click.option("--scheduler", metavar="ADDRESS",
                     help="Address of a running Dask scheduler (tcp://host:8786) instead of a local cluster.")(f)
    f = click.option("--workers", type=int, help="Worker processes of the local cluster (default: one per core).")(f)
    return f


@click.command("sweep")
@click.argument("spec", type=click.Path(dir_okay=False))
@_cluster_options
@click.option("--out", "out_dir", type=click.Path(file_okay=False),
              help="Output folder (default: results/sweeps/<sweep name>); run again with the same folder to resume.")
@click.option("--keep-timeseries", is_flag=True, default=None,
              help="Keep every point's results.csv/.parquet (default: the sweep file's keep_timeseries).")
@click.option("--retry-failed", is_flag=True, help="Run the points recorded as failed again.")
def sweep(spec: str, workers: int | None, scheduler: str | None, out_dir: str | None, keep_timeseries: bool | None,
          retry_failed: bool) -> None:
    """Co-simulate every point of a sweep file (docs/sweep-format.md) on a Dask cluster; per-point
    metrics go to OUT/points.parquet as points finish."""
    from ..studies.sweep import load_sweep, run_sweep, sample_points

    s = load_sweep(spec)
    out = Path(out_dir or f"results/sweeps/{s.name}")
    t0 = time.perf_counter()
    with Points(len(sample_points(s))) as bar:  # SIGTERM acts as Ctrl-C: cli.main
        r = run_sweep(s, out, workers=workers, scheduler=scheduler, keep_timeseries=keep_timeseries,
                      retry_failed=retry_failed, progress=bar)
    click.echo(f"{s.name}: {r.total} points, {r.ok} ok, {len(r.failed)} failed"
               + (f", {len(r.lost)} lost (run again to retry them)" if r.lost else "")
               + (f" ({r.skipped} finished before)" if r.skipped else "")
               + f" in {time.perf_counter() - t0:.1f} s -> {r.table}")
    for pid, params, error in r.failed[:10]:
        click.echo(f"  failed {pid} " + " ".join(f"{k}={v}" for k, v in params.items()) + f": {error}")
    if len(r.failed) > 10:
        click.echo(f"  ... {len(r.failed) - 10} more failed points in the table")


@click.command("compare")
@click.argument("scenario", default="paper")
@_cluster_options
@click.option("--out", "out_dir", default="results/compare", show_default=True, type=click.Path(file_okay=False))
@click.option("--added-mass", "scales", default="0,0.5,1,1.5", show_default=True, metavar="S1,S2,...",
              help="Scales of the plant's added mass (0: the controller's rigid model is exact).")
@click.option("--stop", type=float, help="Stop time [s] (default: the scenario's duration).")
@click.option("--hold-joints", metavar="J1,J2,...",
              help="Joints held by the base-first stack's last task (default: chosen by the feasibility check).")
def compare(scenario: str, workers: int | None, scheduler: str | None, out_dir: str, scales: str,
            stop: float | None, hold_joints: str | None) -> None:
    """The proposed hierarchy (CG and rotational momentum first) against base pose first, with the
    same end-effector task and references, over a sweep of the plant's added mass: a Markdown
    report with its plots in OUT."""
    from uvms.common.errors import UvmsError

    from ..studies.compare import compare as run_compare

    try:
        values = tuple(float(x) for x in scales.split(",") if x.strip())
    except ValueError:
        raise UvmsError(f"--added-mass: a comma-separated list of numbers (got {scales!r})") from None
    joints = tuple(j.strip() for j in hold_joints.split(",")) if hold_joints else None
    with Points(2 * len(values)) as bar:  # SIGTERM acts as Ctrl-C: cli.main
        r = run_compare(scenario, Path(out_dir), added_mass_scales=values, stop=stop, workers=workers,
                        scheduler=scheduler, hold_joints=joints, progress=bar)
    click.echo(f"{r.report}")
    for line in r.lines:
        click.echo(f"  {line}")
