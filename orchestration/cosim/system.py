"""The system a co-simulation runs, as plain data: what the system-file readers (SSP, OSP) produce
and the master (orchestration.cosim.master) consumes."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Connection", "SystemDescription"]


@dataclass(frozen=True)
class Connection:
    """``target.input = factor * source.output + offset`` (an SSP linear transformation; identity by
    default). ``summed``: one term of a sum -- the input takes the sum of every term that feeds it
    (OSP's Sum and VectorSum functions). ``via``: the OSP function it passes through (its name), which
    sets when a multi-rate system transfers it (orchestration.cosim.wiring.transfer_periods)."""

    source: str  # instance name
    output: str  # variable name
    target: str
    input: str
    factor: float = 1.0
    offset: float = 0.0
    summed: bool = False
    via: str = ""


@dataclass
class SystemDescription:
    """Components (instance name -> FMU file), connections, start values per component (of any
    type: float, int, bool, str, bytes or an enumeration item's name), optional step sizes of
    components that step slower than the base step (multi-rate: whole multiples of it), the base
    step and the stop time; ``shown``: how messages name a component's FMU when its file is not
    the user's (an FMU extracted from an .ssp archive: ``archive.ssp!resources/x.fmu``)."""

    name: str
    components: dict[str, Path]
    connections: list[Connection]
    start_values: dict[str, dict[str, object]] = field(default_factory=dict)
    step: float | None = None
    stop: float | None = None
    step_sizes: dict[str, float] = field(default_factory=dict)
    source: Path | None = None  # the file it was read from (for error messages)
    shown: dict[str, str] = field(default_factory=dict)
    extracted: Path | None = None  # the folder an .ssp archive was extracted into (removed after the run)
    # what the system file says of the components' connectors: component -> connector -> (kind, type or
    # None), checked against the FMUs once they are loaded (an SSD's connectors)
    connectors: dict[str, dict[str, tuple[str, str | None]]] = field(default_factory=dict)
