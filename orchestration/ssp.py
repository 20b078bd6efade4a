"""SSP 1.0 system structure descriptions (SystemStructure.ssd): written with ElementTree, read with
fmpy's SSP reader (which validates against the SSP schema).

What is kept: components (name, FMU source relative to the .ssd), their connectors, the
connections, parameter bindings with inline values (start values), and a fixed-step default
experiment (as an annotation-free ``ssd:DefaultExperiment``). Not yet: linear transformations,
units checks, .ssp archives, OSP's OspSystemStructure.xml (issue #5).
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from uvms.fmus.connections import Connection
from uvms.plant.errors import UvmsError

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
ET.register_namespace("ssd", SSD)
ET.register_namespace("ssc", SSC)
ET.register_namespace("ssv", SSV)


@dataclass
class SystemDescription:
    name: str
    components: dict[str, Path]  # instance name -> FMU file
    connections: list[Connection]
    start_values: dict[str, dict[str, float]]
    step: float | None = None
    stop: float | None = None


def _q(ns: str, tag: str) -> str:
    return f"{{{ns}}}{tag}"


def write_ssd(path: Path, system: SystemDescription, connectors: dict[str, list[tuple[str, str]]]) -> None:
    """Write ``system`` to ``path``; ``connectors`` lists (name, kind) per component."""
    root = ET.Element(_q(SSD, "SystemStructureDescription"), version="1.0", name=system.name)
    sys_el = ET.SubElement(root, _q(SSD, "System"), name=system.name)
    elements = ET.SubElement(sys_el, _q(SSD, "Elements"))
    for name, fmu in system.components.items():
        source = os.path.relpath(fmu, path.parent).replace(os.sep, "/")
        comp = ET.SubElement(elements, _q(SSD, "Component"), name=name, source=source,
                             type="application/x-fmu-sharedlibrary")
        conns = ET.SubElement(comp, _q(SSD, "Connectors"))
        for cname, kind in connectors.get(name, []):
            c = ET.SubElement(conns, _q(SSD, "Connector"), name=cname, kind=kind)
            ET.SubElement(c, _q(SSC, "Real"))
        values = system.start_values.get(name)
        if values:
            bindings = ET.SubElement(comp, _q(SSD, "ParameterBindings"))
            binding = ET.SubElement(bindings, _q(SSD, "ParameterBinding"))
            pv = ET.SubElement(binding, _q(SSD, "ParameterValues"))
            pset = ET.SubElement(pv, _q(SSV, "ParameterSet"), version="1.0", name=f"{name}-start")
            params = ET.SubElement(pset, _q(SSV, "Parameters"))
            for vname, value in values.items():
                p = ET.SubElement(params, _q(SSV, "Parameter"), name=vname)
                ET.SubElement(p, _q(SSV, "Real"), value=repr(float(value)))
    conns = ET.SubElement(sys_el, _q(SSD, "Connections"))
    for c in system.connections:
        ET.SubElement(conns, _q(SSD, "Connection"), startElement=c.source, startConnector=c.output,
                      endElement=c.target, endConnector=c.input)
    if system.step is not None or system.stop is not None:
        ET.SubElement(root, _q(SSD, "DefaultExperiment"), startTime="0.0", stopTime=repr(float(system.stop or 0.0)))
    ET.indent(root)
    try:
        path.write_text('<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n")
    except OSError as exc:
        raise UvmsError(f"{path}: cannot be written ({exc.strerror})") from None


def read_ssd(path: Path) -> SystemDescription:
    """Read a SystemStructure.ssd (validated by fmpy against the SSP 1.0 schema)."""
    from fmpy.ssp.ssd import handle_system, ns, validate_tree
    from lxml import etree

    path = Path(path)
    if not path.exists():
        raise UvmsError(f"{path}: no such system description")
    if path.suffix != ".ssd":
        raise UvmsError(f"{path}: only SystemStructure.ssd files are read so far (not .ssp archives)")
    try:
        root = etree.parse(str(path), etree.XMLParser(resolve_entities=False, no_network=True)).getroot()
        validate_tree(root, "SystemStructureDescription.xsd")
        system = handle_system(root.find("ssd:System", namespaces=ns), filename=str(path))
    except Exception as exc:
        raise UvmsError(f"{path}: not a valid SSP 1.0 system description ({' '.join(str(exc).split())[:200]})") from None
    ssd = type("SSD", (), {"defaultExperiment": None})()
    names = {e.name for e in system.elements if e.source is not None}
    for c in system.connections:
        for end, role in ((c.startElement, "startElement"), (c.endElement, "endElement")):
            if end not in names:
                raise UvmsError(f"{path}: connection {c.startElement}.{c.startConnector} -> {c.endElement}."
                                f"{c.endConnector}: {role} {end!r} is not a component")
    components, starts = {}, {}
    for element in system.elements:
        if element.source is None:
            continue
        fmu = (path.parent / element.source).resolve()
        if not fmu.exists():
            raise UvmsError(f"{path}: component {element.name!r}: its FMU {element.source} does not exist "
                            f"(build it with `uvms-cosim build`)")
        components[element.name] = fmu
        values = {}
        for binding in getattr(element, "parameterBindings", []) or []:
            for pset in binding.parameterValues:
                for p in pset.parameters:
                    values[p.name] = float(p.value)
        if values:
            starts[element.name] = values
    links = [Connection(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in system.connections]
    stop = None
    if getattr(ssd, "defaultExperiment", None) is not None and ssd.defaultExperiment.stopTime is not None:
        stop = float(ssd.defaultExperiment.stopTime)
    return SystemDescription(system.name, components, links, starts, None, stop)
