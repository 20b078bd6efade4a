"""A fixed-step co-simulation master on fmpy (issue #5, first part: FMI 2.0 co-simulation FMUs).

Model description, FMI calls and the loop are kept apart, as in fmpy: ``Component`` wraps one FMU
instance, ``Connection`` (uvms.fmus.connections) says which output feeds which input, and
``run`` is the loop. The stepping policy is a small swappable function: ``jacobi`` (every component
steps from t_k with the inputs of t_k; the semantics of ``uvms-cosim simulate`` and of libcosim)
or ``gauss_seidel`` (components step in the order of the connection graph, each with the outputs its
predecessors have just produced). Every instance is terminated and freed on every exit path.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2True

from uvms.fmus.connections import Connection
from uvms.plant.errors import UvmsError

log = logging.getLogger(__name__)


class CosimError(UvmsError):
    """A component failed: the message names the component and the time."""


@dataclass
class Component:
    """One FMU instance with its value references."""

    name: str
    path: Path
    md: object = None
    fmu: FMU2Slave | None = None
    vr: dict[str, int] = field(default_factory=dict)

    def load(self) -> None:
        try:
            self.md = read_model_description(str(self.path))
        except Exception as exc:
            raise CosimError(f"{self.path}: not a readable FMU ({exc})") from None
        if self.md.coSimulation is None or self.md.fmiVersion != "2.0":
            raise CosimError(f"{self.path}: not an FMI 2.0 co-simulation FMU")
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=extract(str(self.path)),
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)
        self.call("instantiate", 0.0, lambda: self.fmu.instantiate())

    def call(self, what: str, t: float, fn: Callable):
        try:
            return fn()
        except FMICallException as exc:
            raise CosimError(f"{self.name}: {what} failed at t = {t:g} s ({exc})") from None
        except Exception as exc:
            raise CosimError(f"{self.name}: {what} failed at t = {t:g} s ({exc})") from None

    def get(self, names: list[str], t: float) -> list[float]:
        return self.call("fmi2GetReal", t, lambda: self.fmu.getReal([self.vr[n] for n in names]))

    def set(self, names: list[str], values, t: float) -> None:
        if names:
            self.call("fmi2SetReal", t, lambda: self.fmu.setReal([self.vr[n] for n in names], list(values)))

    def close(self) -> None:
        if self.fmu is None:
            return
        for fn in (self.fmu.terminate, self.fmu.freeInstance):
            try:
                fn()
            except Exception:  # already failed: free what can be freed
                pass
        self.fmu = None


@dataclass(frozen=True)
class Settings:
    step: float
    stop: float
    algorithm: str = "jacobi"
    max_init_iterations: int = 20


def _transfer(components: dict[str, Component], links: list[Connection], values: dict, t: float,
              targets: set[str] | None = None) -> None:
    """Set the inputs of (some) components from the outputs in ``values``."""
    by_target: dict[str, tuple[list, list]] = {}
    for c in links:
        if targets is None or c.target in targets:
            names, vals = by_target.setdefault(c.target, ([], []))
            names.append(c.input)
            vals.append(values[c.source][c.output])
    for target, (names, vals) in by_target.items():
        components[target].set(names, vals, t)


def _outputs(components: dict[str, Component], links: list[Connection], t: float, only: set[str] | None = None):
    wanted: dict[str, list[str]] = {}
    for c in links:
        wanted.setdefault(c.source, [])
        if c.output not in wanted[c.source]:
            wanted[c.source].append(c.output)
    out = {}
    for name, names in wanted.items():
        if only is None or name in only:
            out[name] = dict(zip(names, components[name].get(names, t)))
    return out


def order(components: dict[str, Component], links: list[Connection]) -> list[str]:
    """Components in the order of the connection graph (sources first; cycles broken by name order)."""
    remaining = set(components)
    result = []
    while remaining:
        ready = sorted(n for n in remaining
                       if not any(c.target == n and c.source in remaining and c.source != n for c in links))
        pick = ready[0] if ready else sorted(remaining)[0]
        result.append(pick)
        remaining.remove(pick)
    return result


def initialize(components: dict[str, Component], links: list[Connection], settings: Settings,
               start_values: dict[str, dict[str, float]]) -> dict:
    """Enter initialisation, apply start values, propagate values through the connections until a
    fixed point, and leave initialisation. Non-convergence is an error naming the connection."""
    for comp in components.values():
        comp.call("fmi2SetupExperiment", 0.0, lambda c=comp: c.fmu.setupExperiment(startTime=0.0,
                                                                                     stopTime=settings.stop))
        comp.call("fmi2EnterInitializationMode", 0.0, lambda c=comp: c.fmu.enterInitializationMode())
        values = start_values.get(comp.name, {})
        comp.set(list(values), list(values.values()), 0.0)
    values = _outputs(components, links, 0.0)
    for iteration in range(settings.max_init_iterations):
        _transfer(components, links, values, 0.0)
        new = _outputs(components, links, 0.0)
        changed = [(s, n) for s in new for n in new[s] if new[s][n] != values[s][n]]
        values = new
        if not changed:
            break
    else:
        s, n = changed[0]
        raise CosimError(f"initialisation: the values did not converge in {settings.max_init_iterations} "
                         f"iterations (still changing: {s}.{n})")
    for comp in components.values():
        comp.call("fmi2ExitInitializationMode", 0.0, lambda c=comp: c.fmu.exitInitializationMode())
    return _outputs(components, links, 0.0)


def jacobi(components, links, values, t, h):
    """Every component steps from t with the inputs of t."""
    _transfer(components, links, values, t)
    for comp in components.values():
        comp.call("fmi2DoStep", t, lambda c=comp: c.fmu.doStep(t, h))
    return _outputs(components, links, t + h)


def gauss_seidel(components, links, values, t, h):
    """Components step one after the other in graph order, with their predecessors' new outputs."""
    values = {k: dict(v) for k, v in values.items()}
    for name in order(components, links):
        _transfer(components, links, values, t, targets={name})
        comp = components[name]
        comp.call("fmi2DoStep", t, lambda c=comp: c.fmu.doStep(t, h))
        values.update(_outputs(components, links, t + h, only={name}))
    return values


POLICIES = {"jacobi": jacobi, "gauss-seidel": gauss_seidel}


def run(fmus: dict[str, Path], links: list[Connection], settings: Settings, record: list[tuple[str, str]],
        start_values: dict[str, dict[str, float]] | None = None, on_row=None) -> np.ndarray:
    """Co-simulate; ``record`` lists (component, variable) to record at every communication point,
    ``on_row(t, values)`` receives each row as it is made (for streaming to disk). Returns the rows."""
    if settings.algorithm not in POLICIES:
        raise CosimError(f"--algorithm: {settings.algorithm!r} is not one of {', '.join(POLICIES)}")
    step = POLICIES[settings.algorithm]
    components = {name: Component(name, Path(path)) for name, path in fmus.items()}
    rows = []
    try:
        for comp in components.values():
            comp.load()
        values = initialize(components, links, settings, start_values or {})
        K = int(round(settings.stop / settings.step))
        for k in range(K + 1):
            t = k * settings.step  # the time grid by multiplication
            recorded = {}
            for name in {c for c, _ in record}:
                names = [v for c, v in record if c == name]
                recorded[name] = dict(zip(names, components[name].get(names, t)))
            row = [recorded[c][v] for c, v in record]
            rows.append([t] + row)
            if on_row is not None:
                on_row(t, row)
            if k == K:
                break
            values = step(components, links, values, t, settings.step)
    finally:
        for comp in components.values():
            comp.close()
    return np.array(rows)
