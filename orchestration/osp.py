"""OSP system structures (OspSystemStructure.xml, the Open Simulation Platform's format read by
libcosim): simulators with their FMU source, step size and initial values; variable connections;
the base step size. A simulator's ``stepSize`` must be a whole multiple of ``BaseStepSize``
(multi-rate). Functions, signal and variable-group connections (OSP's model descriptions) are
refused with a message rather than ignored.
"""

from __future__ import annotations

from pathlib import Path

from uvms.plant.errors import UvmsError

from .archives import parse_xml_safely
from .system import Connection, SystemDescription

OSP = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"
_NS = {"osp": OSP}
UNSUPPORTED = ("SignalConnection", "VariableGroupConnection", "SignalGroupConnection")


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
    components, starts, rates = {}, {}, {}
    for sim in root.findall("osp:Simulators/osp:Simulator", namespaces=_NS):
        name, source = sim.get("name"), sim.get("source")
        if not name or not source:
            raise UvmsError(f"{path}: a Simulator needs both name and source")
        fmu = (path.parent / source).resolve()
        if not fmu.exists():
            raise UvmsError(f"{path}: simulator {name!r}: its FMU {source} does not exist")
        components[name] = fmu
        if sim.get("stepSize") is not None:
            step = number(f"simulator {name!r} stepSize", sim.get("stepSize"), positive=True)
            if base is None:
                raise UvmsError(f"{path}: simulator {name!r} has a stepSize but there is no BaseStepSize")
            ratio = step / base
            if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
                raise UvmsError(f"{path}: simulator {name!r}: stepSize {step:g} is not a whole multiple "
                                f"of BaseStepSize {base:g}")
            rates[name] = int(round(ratio))
        values = {}
        for iv in sim.findall("osp:InitialValues/osp:InitialValue", namespaces=_NS):
            real = iv.find("osp:Real", namespaces=_NS)
            if real is None:
                raise UvmsError(f"{path}: simulator {name!r}: initial value of {iv.get('variable')!r}: "
                                f"only Real values are supported")
            values[iv.get("variable")] = number(f"initial value of {name}.{iv.get('variable')}", real.get("value"))
        if values:
            starts[name] = values
    links = []
    connections = root.find("osp:Connections", namespaces=_NS)
    for el in (connections if connections is not None else []):
        kind = el.tag.split("}")[-1]
        if kind in UNSUPPORTED:
            raise UvmsError(f"{path}: {kind}: not supported (use VariableConnection)")
        if kind != "VariableConnection":
            continue
        ends = el.findall("osp:Variable", namespaces=_NS)
        if len(ends) != 2:
            raise UvmsError(f"{path}: a VariableConnection needs two Variable elements")
        (a, x), (b, y) = [(v.get("simulator"), v.get("name")) for v in ends]
        for sim_name in (a, b):
            if sim_name not in components:
                raise UvmsError(f"{path}: connection {a}.{x} -> {b}.{y}: {sim_name!r} is not a simulator")
        links.append(Connection(a, x, b, y))
    if root.find("osp:Functions", namespaces=_NS) is not None and len(root.find("osp:Functions", namespaces=_NS)):
        raise UvmsError(f"{path}: Functions: not supported")
    return SystemDescription(path.stem, components, links, starts, base, None, rates, source=path)
