"""A run's summary as the CLI prints it: every number with its unit, and a pose task's error as its
position (m) and orientation (rad) parts, never their mixed norm (docs/summary.md)."""

from __future__ import annotations

from uvms.orchestration.run.metrics import ERROR_UNITS, POSE_TYPES


def _task_errors(s: dict) -> list[str]:
    tasks = s.get("tasks") or {name: "" for name in s["task_error_max"]}
    parts, out = s.get("task_error_max_parts") or {}, []
    for name, kind in tasks.items():
        if kind in POSE_TYPES and parts.get(f"{name}.position") is not None:
            out.append(f"{name} position {parts[f'{name}.position']:.3g} m, "
                       f"{name} orientation {parts[f'{name}.orientation']:.3g} rad")
        elif s["task_error_max"].get(name) is not None:
            unit = ERROR_UNITS.get(kind, "")
            out.append(f"{name} {s['task_error_max'][name]:.3g}" + (f" {unit}" if unit else " (unitless)"))
    return out


def metrics_lines(s: dict) -> list[str]:
    """The metrics of a scenario run's summary, in lines of the CLI's report."""
    lines = []
    if s.get("cg_error_after") is not None:
        lines.append(f"  cg_error_after {s['cg_error_after']:.4g} m (after {s['convergence_time_s']:g} s)")
    errors = _task_errors(s)
    if errors:
        lines.append("  task_error_max " + ", ".join(errors))
    elif "convergence_time_s" in s:
        lines.append(f"  (the run ends before the convergence time {s['convergence_time_s']:g} s: no error metrics)")
    if "thruster_energy" in s:
        lines.append(f"  thruster_energy {s['thruster_energy']:.4g} N^2 s, joint_energy {s['joint_energy']:.4g} "
                     f"N^2 m^2 s, saturation_count {s['saturation_count']} actuator-samples")
    return lines


def timing_line(s: dict) -> str:
    """Wall time and the loop's real-time factor, with building and setting up beside them."""
    built = f"building and checking {s['build_time_s']:.2f} s, " if "build_time_s" in s else ""
    rtf = s.get("real_time_factor")
    return (f"  wall time {s['wall_time_s']:.2f} s ({built}setup {s['setup_time_s']:.2f} s), "
            f"real-time factor {'n/a' if rtf is None else f'{rtf:.1f}'} (stepping loop)")
