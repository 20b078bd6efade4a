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
from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2True, fmi2ValueReference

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


@dataclass
class Port:
    """Preallocated ctypes buffers for one batched fmi2GetReal or fmi2SetReal of a component,
    with a numpy view of the values."""

    names: list[str]
    vr: object
    buffer: object
    values: np.ndarray

    @staticmethod
    def of(component: Component, names: list[str]) -> "Port":
        vr = (fmi2ValueReference * len(names))(*[component.vr[n] for n in names])
        buffer = (fmi2Real * len(names))()
        values = np.ctypeslib.as_array(buffer) if names else np.zeros(0)
        return Port(names, vr, buffer, values)


class Wiring:
    """Which outputs feed which inputs, as index arrays over the components' ports."""

    def __init__(self, components: dict[str, Component], links: list[Connection], record: list[tuple[str, str]]):
        missing = [f"{c.source}.{c.output}" for c in links if c.output not in components[c.source].vr] + \
                  [f"{c.target}.{c.input}" for c in links if c.input not in components[c.target].vr] + \
                  [f"{c}.{v}" for c, v in record if v not in components[c].vr]
        if missing:
            raise CosimError(f"connections: no variable {missing[0]} in that FMU")
        self.outputs = {}
        for name, comp in components.items():
            names = list(dict.fromkeys([c.output for c in links if c.source == name] + [v for c, v in record if c == name]))
            self.outputs[name] = Port.of(comp, names)
        self.inputs, self.gather = {}, {}
        for name, comp in components.items():
            feeds = [c for c in links if c.target == name]
            self.inputs[name] = Port.of(comp, [c.input for c in feeds])
            self.gather[name] = [(src, np.array([self.outputs[src].names.index(c.output) for c in feeds if c.source == src]),
                                  np.array([i for i, c in enumerate(feeds) if c.source == src]))
                                 for src in dict.fromkeys(c.source for c in feeds)]
        self.record = [(c, self.outputs[c].names.index(v)) for c, v in record]

    def set_inputs(self, components: dict[str, Component], name: str, t: float) -> None:
        port = self.inputs[name]
        if not port.names:
            return
        for src, out_idx, in_idx in self.gather[name]:
            port.values[in_idx] = self.outputs[src].values[out_idx]
        comp = components[name]
        comp.call("fmi2SetReal", t, lambda: comp.fmu.fmi2SetReal(comp.fmu.component, port.vr, len(port.names), port.buffer))

    def get_outputs(self, components: dict[str, Component], name: str, t: float) -> None:
        port = self.outputs[name]
        if port.names:
            comp = components[name]
            comp.call("fmi2GetReal", t, lambda: comp.fmu.fmi2GetReal(comp.fmu.component, port.vr, len(port.names),
                                                                      port.buffer))

    def row(self) -> list[float]:
        return [float(self.outputs[c].values[i]) for c, i in self.record]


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


def initialize(components: dict[str, Component], wiring: Wiring, settings: Settings,
               start_values: dict[str, dict[str, float]]) -> None:
    """Enter initialisation, apply start values, propagate values through the connections until a
    fixed point, and leave initialisation. Non-convergence is an error naming the variable."""
    for comp in components.values():
        comp.call("fmi2SetupExperiment", 0.0, lambda c=comp: c.fmu.setupExperiment(startTime=0.0,
                                                                                     stopTime=settings.stop))
        comp.call("fmi2EnterInitializationMode", 0.0, lambda c=comp: c.fmu.enterInitializationMode())
        values = start_values.get(comp.name, {})
        unknown = [n for n in values if n not in comp.vr]
        if unknown:
            raise CosimError(f"{comp.name}: start value for {unknown[0]!r}: no such variable")
        comp.set(list(values), list(values.values()), 0.0)
    for name in components:
        wiring.get_outputs(components, name, 0.0)
    for _ in range(settings.max_init_iterations):
        before = {k: p.values.copy() for k, p in wiring.outputs.items()}
        for name in components:
            wiring.set_inputs(components, name, 0.0)
        for name in components:
            wiring.get_outputs(components, name, 0.0)
        changed = [(k, i) for k, p in wiring.outputs.items() for i in np.flatnonzero(p.values != before[k])]
        if not changed:
            break
    else:
        k, i = changed[0]
        raise CosimError(f"initialisation: the values did not converge in {settings.max_init_iterations} "
                         f"iterations (still changing: {k}.{wiring.outputs[k].names[i]})")
    for comp in components.values():
        comp.call("fmi2ExitInitializationMode", 0.0, lambda c=comp: c.fmu.exitInitializationMode())
    for name in components:
        wiring.get_outputs(components, name, 0.0)


def jacobi(components, wiring: Wiring, links, t, h) -> None:
    """Every component steps from t with the inputs of t."""
    for name in components:
        wiring.set_inputs(components, name, t)
    for comp in components.values():
        comp.call("fmi2DoStep", t, lambda c=comp: c.fmu.fmi2DoStep(c.fmu.component, t, h, fmi2True))
    for name in components:
        wiring.get_outputs(components, name, t + h)


def gauss_seidel(components, wiring: Wiring, links, t, h) -> None:
    """Components step one after the other in graph order, with their predecessors' new outputs."""
    for name in order(components, links):
        wiring.set_inputs(components, name, t)
        comp = components[name]
        comp.call("fmi2DoStep", t, lambda c=comp: c.fmu.fmi2DoStep(c.fmu.component, t, h, fmi2True))
        wiring.get_outputs(components, name, t + h)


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
        wiring = Wiring(components, links, record)
        initialize(components, wiring, settings, start_values or {})
        K = int(round(settings.stop / settings.step))
        for k in range(K + 1):
            t = k * settings.step  # the time grid by multiplication
            row = wiring.row()
            rows.append([t] + row)
            if on_row is not None:
                on_row(t, row)
            if k == K:
                break
            step(components, wiring, links, t, settings.step)
    finally:
        for comp in components.values():
            comp.close()
    return np.array(rows)
