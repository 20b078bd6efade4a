"""The system a co-simulation runs, as plain data: what the system-file readers (SSP, OSP) produce
and the master (orchestration.cosim.master) consumes."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Connection", "SystemDescription"]


@dataclass(frozen=True)
class Connection:
    """``target.input = factor * source.output + offset`` (an SSP linear transformation; identity by default)."""

    source: str  # instance name
    output: str  # variable name
    target: str
    input: str
    factor: float = 1.0
    offset: float = 0.0


@dataclass
class SystemDescription:
    """Components (instance name -> FMU file), connections, start values per component, optional
    step sizes of components that step slower than the base step (multi-rate: whole multiples of
    it), the base step and the stop time."""

    name: str
    components: dict[str, Path]
    connections: list[Connection]
    start_values: dict[str, dict[str, float]] = field(default_factory=dict)
    step: float | None = None
    stop: float | None = None
    step_sizes: dict[str, float] = field(default_factory=dict)
    source: Path | None = None  # the file it was read from (for error messages)
