"""A fixed-step co-simulation master on fmpy, for FMI 1.0, 2.0 and 3.0 co-simulation FMUs.

Model description and FMI calls live in orchestration.cosim.fmi (``Component``, ``Port``), the system in
orchestration.cosim.system (``SystemDescription``, ``Connection``), and this module is the loop: ``Wiring``
moves outputs to inputs (with the connections' linear transformations), ``initialize`` propagates
values to a fixed point, and the stepping policy is a small swappable function:

- ``jacobi``: every component steps from t_k with the inputs of t_k (the semantics of
  ``uvms-cosim simulate`` and of libcosim);
- ``gauss_seidel``: components step in the order of the connection graph, each with the outputs its
  predecessors have just produced.

Both are multi-rate: a component of rate r steps over r base steps every r base steps, and under
Jacobi its outputs are published when its step ends. Every instance is terminated and freed on
every exit path.
"""

from __future__ import annotations

import logging
import signal
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from .fmi import Component, CosimError, Terminated
from .system import Connection, SystemDescription

log = logging.getLogger(__name__)

__all__ = ["CosimError", "Interrupted", "Settings", "Outcome", "run", "POLICIES"]


class Interrupted(CosimError):
    """A run stopped by SIGINT or SIGTERM (taken between steps); ``signal`` is its number."""

    def __init__(self, message: str, signum: int):
        super().__init__(message)
        self.signal = signum


@dataclass(frozen=True)
class Settings:
    step: float
    stop: float
    algorithm: str = "jacobi"
    max_init_iterations: int = 20
    real_time: bool = False  # pace the loop to the wall clock


@dataclass(frozen=True)
class Outcome:
    rows: int
    end_time: float
    terminated_by: str | None = None  # a component that ended the run early
    setup_s: float = 0.0  # wall time to load, instantiate and initialise the FMUs
    loop_s: float = 0.0  # wall time of the stepping loop
    rates: dict | None = None  # the components' steps in base steps


class Wiring:
    """Which outputs feed which inputs, as index arrays over the components' ports; checks that
    every connection joins an output to an input of the same unit (or says how to convert)."""

    def __init__(self, components: dict[str, Component], links: list[Connection], record: list[tuple[str, str]]):
        fed = {}
        for c in links:
            _check_link(components, c)
            other = fed.setdefault((c.target, c.input), c)
            if other is not c:
                raise CosimError(f"connections: {c.target}.{c.input} is fed twice ({other.source}.{other.output} "
                                 f"and {c.source}.{c.output})")
        for comp, var in record:
            if var not in components[comp].vars:
                raise CosimError(f"record: no variable {comp}.{var}")
        self.outputs = {}
        for name, comp in components.items():
            names = [c.output for c in links if c.source == name] + [v for c, v in record if c == name]
            self.outputs[name] = comp.port(list(dict.fromkeys(names)))
        self.inputs, self.gather = {}, {}
        for name, comp in components.items():
            feeds = [c for c in links if c.target == name]
            self.inputs[name] = comp.port([c.input for c in feeds])
            self.gather[name] = []
            for src in dict.fromkeys(c.source for c in feeds):
                mine = [(i, c) for i, c in enumerate(feeds) if c.source == src]
                where = {n: k for k, n in enumerate(self.outputs[src].names)}
                out_idx = np.array([where[c.output] for _, c in mine], dtype=int)
                in_idx = np.array([i for i, _ in mine], dtype=int)
                factor, offset = np.array([c.factor for _, c in mine]), np.array([c.offset for _, c in mine])
                affine = None if np.all(factor == 1.0) and np.all(offset == 0.0) else (factor, offset)
                self.gather[name].append((src, out_idx, in_idx, affine, [c for _, c in mine]))
        recorded = list(dict.fromkeys(c for c, _ in record))
        where = {c: {n: k for k, n in enumerate(self.outputs[c].names)} for c in recorded}  # O(1) lookups
        by_component = {c: [] for c in recorded}
        for i, (c, v) in enumerate(record):
            by_component[c].append((i, where[c][v]))
        self._record = [(self.outputs[c].values, np.array([k for _, k in by_component[c]], dtype=int)) for c in recorded]
        self._order = np.argsort(np.array([i for c in recorded for i, _ in by_component[c]], dtype=int),
                                 kind="stable") if record else np.zeros(0, dtype=int)

    def set_inputs(self, components: dict[str, Component], name: str, t: float) -> None:
        port = self.inputs[name]
        if port.names:
            for src, out_idx, in_idx, affine, links in self.gather[name]:
                values = self.outputs[src].values[out_idx]
                if affine is not None:
                    with np.errstate(over="ignore", invalid="ignore"):
                        values = affine[0] * values + affine[1]
                    if not np.isfinite(values).all():
                        c = links[int(np.flatnonzero(~np.isfinite(values))[0])]
                        raise CosimError(f"connection {c.source}.{c.output} -> {c.target}.{c.input}: its linear "
                                         f"transformation gives a non-finite value at t = {t:g} s")
                port.values[in_idx] = values
            components[name].time = t
            port.write()

    def get_outputs(self, components: dict[str, Component], name: str, t: float) -> None:
        """Read a component's outputs; a non-finite value ends the run, naming it and the time."""
        components[name].time = t
        port = self.outputs[name]
        port.read()
        if not np.isfinite(port.values).all():
            i = int(np.flatnonzero(~np.isfinite(port.values))[0])
            raise CosimError(f"{name}: output {port.names[i]} is {port.values[i]} at t = {t:g} s")

    def row(self) -> np.ndarray:
        """The recorded values, in the order of ``record``."""
        if not self._record:
            return np.zeros(0)
        return np.concatenate([values[idx] for values, idx in self._record])[self._order]


def expand_arrays(components: dict[str, Component], links: list[Connection]) -> list[Connection]:
    """A connection between whole arrays (``x`` to ``y``, FMI 3.0 arrays or FMI 2.0 ``x[k]`` element
    families) becomes one connection per element; the sizes must match."""
    out = []
    for c in map(lambda c: _oriented(components, c), links):
        sizes = [_elements(components[e].vars, v) if e in components else 0
                 for e, v in ((c.source, c.output), (c.target, c.input))]
        known = all(e in components and (v in components[e].vars or n)
                    for (e, v), n in zip(((c.source, c.output), (c.target, c.input)), sizes))
        if sizes == [0, 0] or not known:  # plain scalars, or a missing variable (_check_link names it)
            out.append(c)
            continue
        if 0 in sizes or sizes[0] != sizes[1]:
            raise CosimError(f"connection {c.source}.{c.output} -> {c.target}.{c.input}: size mismatch "
                             f"({sizes[0] or 1} -> {sizes[1] or 1} elements)")
        out += [Connection(c.source, f"{c.output}[{k}]", c.target, f"{c.input}[{k}]", c.factor, c.offset)
                for k in range(1, sizes[0] + 1)]
    return out


def _oriented(components: dict[str, Component], c: Connection) -> Connection:
    """Output to input, whichever end the system file named first (SSP and OSP do not say)."""
    def causality(comp, var):
        vs = components[comp].vars if comp in components else {}
        v = vs.get(var) or vs.get(f"{var}[1]")
        return v.causality if v is not None else None
    if causality(c.source, c.output) == "input" and causality(c.target, c.input) == "output":
        return Connection(c.target, c.input, c.source, c.output, c.factor, c.offset)
    return c


def _elements(variables: dict, name: str) -> int:
    """How many elements ``name[1]``, ``name[2]``, ... there are (0 if ``name`` is itself a variable)."""
    if name in variables:
        return 0
    k = 0
    while f"{name}[{k + 1}]" in variables:
        k += 1
    return k


def _check_link(components: dict[str, Component], c: Connection) -> None:
    what = f"connection {c.source}.{c.output} -> {c.target}.{c.input}"
    for end, var, role in ((c.source, c.output, "output"), (c.target, c.input, "input")):
        if end not in components:
            raise CosimError(f"{what}: {end!r} is not a component")
        if var not in components[end].vars:
            raise CosimError(f"{what}: {end} has no variable {var!r}")
    out, inp = components[c.source].vars[c.output], components[c.target].vars[c.input]
    if out.causality != "output":
        raise CosimError(f"{what}: {c.source}.{c.output} is not an output (causality {out.causality})")
    if inp.causality != "input":
        raise CosimError(f"{what}: {c.target}.{c.input} is not an input (causality {inp.causality}; parameters "
                         f"take start values, not connections)")
    identity = c.factor == 1.0 and c.offset == 0.0
    if identity and out.unit and inp.unit and out.unit != inp.unit:
        raise CosimError(f"{what}: unit mismatch, {out.unit} -> {inp.unit} (give the connection a "
                         f"linear transformation that converts them)")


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
    unknown = [n for n in start_values if n not in components]
    if unknown:
        raise CosimError(f"start values for {unknown[0]!r}: not a component")
    for comp in components.values():
        comp.set_start_values(start_values.get(comp.name, {}))  # before initialisation (initial="approx" too)
        comp.enter_initialization(0.0, settings.stop)
        if comp.version == "1.0":  # no initialisation mode: outputs exist once initialised
            comp.exit_initialization()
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
                         f"iterations (an algebraic loop? still changing: {k}.{wiring.outputs[k].names[i]})")
    for comp in components.values():
        if comp.version != "1.0":
            comp.exit_initialization()
    for name in components:
        wiring.get_outputs(components, name, 0.0)


def jacobi(components: dict[str, Component], wiring: Wiring, sequence: list[str], k: int, h: float) -> None:
    """Every component due at base step k steps from t_k with the inputs of t_k; outputs are
    published when a component's step ends."""
    t = k * h
    due = [name for name in components if k % components[name].rate == 0]
    for name in due:
        wiring.set_inputs(components, name, t)
    for name in due:
        comp = components[name]
        comp.step(t, comp.rate * h)
    for name, comp in components.items():
        if (k + 1) % comp.rate == 0:
            wiring.get_outputs(components, name, (k + 1) * h)


def gauss_seidel(components: dict[str, Component], wiring: Wiring, sequence: list[str], k: int, h: float) -> None:
    """Components due at base step k step one after the other in graph order, with the outputs
    their predecessors have just published; a multi-rate component's outputs are published when
    its step ends (at the base step that reaches its end time), never ahead of time."""
    t = k * h
    for name in sequence:
        comp = components[name]
        if k % comp.rate == 0:
            wiring.set_inputs(components, name, t)
            comp.step(t, comp.rate * h)
        if (k + 1) % comp.rate == 0:
            wiring.get_outputs(components, name, (k + 1) * h)


POLICIES = {"jacobi": jacobi, "gauss-seidel": gauss_seidel}


@contextmanager
def deferred_signals():
    """SIGINT and SIGTERM noted, not raised where they land: a KeyboardInterrupt raised inside an FMU's
    own Python code (pythonfmu) would crash the process. The loop checks ``pending`` between steps."""
    pending: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield pending
        return
    previous = {sig: signal.signal(sig, lambda signum, frame: pending.append(signum))
                for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield pending
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def step_multiples(system: SystemDescription, settings: Settings) -> dict[str, int]:
    """Each slower component's step as a whole number of base steps, and one that ends on the stop time."""
    rates, K = {}, int(round(settings.stop / settings.step))
    for name, size in system.step_sizes.items():
        if name not in system.components:
            raise CosimError(f"step size of {name!r}: not a component")
        ratio = size / settings.step
        if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise CosimError(f"{name}: its step {size:g} s is not a whole multiple of the base step {settings.step:g} s")
        rates[name] = int(round(ratio))
        if K % rates[name]:
            raise CosimError(f"--stop {settings.stop:g}: not a whole number of {name}'s {size:g} s steps "
                             f"(it would step past the stop time)")
    return rates


def run(system: SystemDescription, settings: Settings, record: list[tuple[str, str]], on_row=None) -> Outcome:
    """Co-simulate ``system``; ``record`` lists (component, variable) to record at every base
    communication point, ``on_row(t, values)`` receives each row as it is made (to stream it to disk)."""
    if settings.algorithm not in POLICIES:
        raise CosimError(f"--algorithm: {settings.algorithm!r} is not one of {', '.join(POLICIES)}")
    policy = POLICIES[settings.algorithm]
    rates = step_multiples(system, settings)
    components = {name: Component(name, path, rates.get(name, 1)) for name, path in system.components.items()}
    with deferred_signals() as pending:  # the instances are closed with the signals still deferred
        try:
            return _loop(components, system, settings, record, on_row, policy, pending)
        finally:
            for comp in components.values():
                comp.close()


def _loop(components, system, settings, record, on_row, policy, pending) -> Outcome:
    """Load, wire, initialise, then record and step over the time grid until the stop time."""
    K = int(round(settings.stop / settings.step))
    rows, t = 0, 0.0
    start = time.perf_counter()
    try:
        for comp in components.values():
            comp.load()
        links = expand_arrays(components, system.connections)
        wiring = Wiring(components, links, record)
        sequence = order(components, links)
        initialize(components, wiring, settings, system.start_values)
        wall0 = time.perf_counter()
        setup = wall0 - start
        for k in range(K + 1):
            t = k * settings.step  # the time grid by multiplication
            if on_row is not None:
                on_row(t, wiring.row())
            rows += 1
            if k == K:
                break
            if pending:
                raise Interrupted(f"interrupted (signal {signal.Signals(pending[0]).name} at t = {t:g} s)", pending[0])
            policy(components, wiring, sequence, k, settings.step)
            if settings.real_time:
                time.sleep(max(0.0, (k + 1) * settings.step - (time.perf_counter() - wall0)))
    except Terminated as done:
        log.info("%s", done)
        return Outcome(rows, t, done.component, setup, time.perf_counter() - wall0,
                       {n: c.rate for n, c in components.items()})
    return Outcome(rows, t, None, setup, time.perf_counter() - wall0, {n: c.rate for n, c in components.items()})
