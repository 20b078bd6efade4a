"""OSP system structures (OspSystemStructure.xml, the Open Simulation Platform's format read by
libcosim): simulators with their FMU source, step size and initial values; variable connections;
the base step size. A simulator's ``stepSize`` must be a whole multiple of ``BaseStepSize``
(multi-rate; checked against the base step actually used, so ``--step`` cannot rescale them). A LinearTransformation function between two signal connections becomes a connection
with a linear transformation; other functions, and the variable-group connections of OSP's model
descriptions, are refused with a message rather than ignored.
"""

from __future__ import annotations

import math
from pathlib import Path

from uvms.plant.errors import UvmsError

from .archives import parse_xml_safely
from .system import Connection, SystemDescription

OSP = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"
_NS = {"osp": OSP}
UNSUPPORTED = ("VariableGroupConnection", "SignalGroupConnection")


def _local(el) -> str | None:
    """The element's name without its namespace (None for comments and processing instructions)."""
    return el.tag.split("}")[-1] if isinstance(el.tag, str) else None


def read_osp(path: Path) -> SystemDescription:
    """Read an OspSystemStructure.xml into a SystemDescription (sources relative to the file)."""
    path = Path(path)
    if not path.is_file():
        raise UvmsError(f"{path}: no such system structure")
    root = parse_xml_safely(path)
    if root.tag != f"{{{OSP}}}OspSystemStructure":
        raise UvmsError(f"{path}: not an OspSystemStructure (root element {root.tag})")

    def number(tag: str, text: str | None, positive: bool = False) -> float:
        try:
            value = float(text)
        except (TypeError, ValueError):
            raise UvmsError(f"{path}: {tag}: not a number ({text!r})") from None
        if not math.isfinite(value):
            raise UvmsError(f"{path}: {tag}: must be finite (got {text})")
        if positive and not value > 0:
            raise UvmsError(f"{path}: {tag}: must be positive (got {value:g})")
        return value

    start = root.findtext("osp:StartTime", namespaces=_NS)
    if start is not None and number("StartTime", start) != 0.0:
        raise UvmsError(f"{path}: StartTime {start}: only 0 is supported")
    algorithm = (root.findtext("osp:Algorithm", namespaces=_NS) or "fixedStep").strip()
    if algorithm != "fixedStep":
        raise UvmsError(f"{path}: Algorithm {algorithm!r}: only fixedStep is supported")
    base_text = root.findtext("osp:BaseStepSize", namespaces=_NS)
    base = number("BaseStepSize", base_text, positive=True) if base_text is not None else None
    components, starts, step_sizes, components_seen = {}, {}, {}, set()
    for sim in root.findall("osp:Simulators/osp:Simulator", namespaces=_NS):
        name, source = sim.get("name"), sim.get("source")
        if not name or not source:
            raise UvmsError(f"{path}: a Simulator needs both name and source")
        fmu = (path.parent / source).resolve()
        if not fmu.exists():
            raise UvmsError(f"{path}: simulator {name!r}: its FMU {source} does not exist")
        components[name] = fmu
        if name in components_seen:
            raise UvmsError(f"{path}: two simulators are named {name!r}")
        components_seen.add(name)
        if sim.get("stepSize") is not None:
            step_sizes[name] = number(f"simulator {name!r} stepSize", sim.get("stepSize"), positive=True)
        values = {}
        for iv in sim.findall("osp:InitialValues/osp:InitialValue", namespaces=_NS):
            real = iv.find("osp:Real", namespaces=_NS)
            if real is None:
                raise UvmsError(f"{path}: simulator {name!r}: initial value of {iv.get('variable')!r}: "
                                f"only Real values are supported")
            if not iv.get("variable"):
                raise UvmsError(f"{path}: simulator {name!r}: an InitialValue without a variable")
            values[iv.get("variable")] = number(f"initial value of {name}.{iv.get('variable')}", real.get("value"))
        if values:
            starts[name] = values
    functions = {}
    for fn in root.find("osp:Functions", namespaces=_NS) if root.find("osp:Functions", namespaces=_NS) is not None else []:
        kind = _local(fn)
        if kind is None:
            continue
        if kind != "LinearTransformation":
            raise UvmsError(f"{path}: function {fn.get('name')!r}: {kind} is not supported (LinearTransformation is)")
        functions[fn.get("name")] = (number(f"function {fn.get('name')!r} factor", fn.get("factor", "1")),
                                     number(f"function {fn.get('name')!r} offset", fn.get("offset", "0")))
    links, signal_in, signal_out = [], {}, {}
    connections = root.find("osp:Connections", namespaces=_NS)
    for el in connections if connections is not None else []:
        kind = _local(el)
        if kind in UNSUPPORTED:
            raise UvmsError(f"{path}: {kind}: not supported (use VariableConnection, or SignalConnection "
                            f"through a LinearTransformation)")
        if kind == "VariableConnection":
            ends = el.findall("osp:Variable", namespaces=_NS)
            if len(ends) != 2:
                raise UvmsError(f"{path}: a VariableConnection needs two Variable elements")
            (a, x), (b, y) = [(v.get("simulator"), v.get("name")) for v in ends]
            for sim_name in (a, b):
                if sim_name not in components:
                    raise UvmsError(f"{path}: connection {a}.{x} -> {b}.{y}: {sim_name!r} is not a simulator")
            links.append(Connection(a, x, b, y))
        elif kind == "SignalConnection":
            var, sig = el.find("osp:Variable", namespaces=_NS), el.find("osp:Signal", namespaces=_NS)
            if var is None or sig is None:
                raise UvmsError(f"{path}: a SignalConnection needs one Variable and one Signal")
            fname = sig.get("function")
            if fname not in functions:
                raise UvmsError(f"{path}: SignalConnection to {fname!r}: no such function")
            if var.get("simulator") not in components:
                raise UvmsError(f"{path}: SignalConnection: {var.get('simulator')!r} is not a simulator")
            side = signal_in if sig.get("name") == "in" else signal_out
            side.setdefault(fname, []).append((var.get("simulator"), var.get("name")))
    for fname, (factor, offset) in functions.items():  # variable -> in, out -> variables: one link each
        sources, targets = signal_in.get(fname, []), signal_out.get(fname, [])
        if len(sources) != 1 or not targets:
            raise UvmsError(f"{path}: function {fname!r}: needs one input signal and at least one output signal")
        links += [Connection(*sources[0], *target, factor, offset) for target in targets]
    return SystemDescription(path.stem, components, links, starts, base, None, step_sizes, source=path)
