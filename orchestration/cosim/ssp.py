"""SSP 1.0 system structure descriptions: SystemStructure.ssd files and .ssp archives, written with
ElementTree and read with fmpy's SSP reader (which validates against the SSP schema).

What is kept: components (name, FMU source relative to the .ssd), their connectors, the
connections with their linear transformations (``ssc:LinearTransformation``, SSP 1.0 section 5.3.6),
parameter bindings with inline values of every SSV type (Real, Integer, Boolean, String,
Enumeration by item name, Binary) as start values, and the stop time of the default experiment.
Connections are oriented by the connectors' kinds (SSP: start and end do not say the direction).
An .ssp archive is the .ssd as ``SystemStructure.ssd`` and its FMUs under ``resources/``; it is
extracted with archives.safe_extract into one folder (``OUT/system`` for a run), its components'
sources must resolve inside it (an absolute path or a ``..`` that leaves it is refused), and
messages name its files as ``archive.ssp!entry``. Names with control characters and systems without
components are refused.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from uvms.common.text import shown_name
from uvms.common.errors import UvmsError

from .archives import check_archive, exists, names_checked, one_line, parse_xml_safely, safe_extract
from .system import Connection, SystemDescription
from .values import system_type, system_value

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
ET.register_namespace("ssd", SSD)
ET.register_namespace("ssc", SSC)
ET.register_namespace("ssv", SSV)

__all__ = ["SystemDescription", "write_ssd", "write_ssp", "read_ssd", "read_ssp"]


def _q(ns: str, tag: str) -> str:
    return f"{{{ns}}}{tag}"


def ssd_text(system: SystemDescription, connectors: dict[str, list[tuple[str, str]]],
             sources: dict[str, str]) -> str:
    """The SystemStructure.ssd of ``system``; ``connectors`` lists (name, kind) per component,
    ``sources`` the FMU reference written for each component."""
    root = ET.Element(_q(SSD, "SystemStructureDescription"), version="1.0", name=system.name)
    sys_el = ET.SubElement(root, _q(SSD, "System"), name=system.name)
    elements = ET.SubElement(sys_el, _q(SSD, "Elements"))
    for name in system.components:
        comp = ET.SubElement(elements, _q(SSD, "Component"), name=name, source=sources[name],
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
                kind = system_type(value)
                text = {"Real": lambda v: repr(float(v)), "Boolean": lambda v: "true" if v else "false",
                        "Binary": bytes.hex}.get(kind, str)(value)
                ET.SubElement(p, _q(SSV, kind), value=text)
    conns = ET.SubElement(sys_el, _q(SSD, "Connections"))
    for c in system.connections:
        el = ET.SubElement(conns, _q(SSD, "Connection"), startElement=c.source, startConnector=c.output,
                           endElement=c.target, endConnector=c.input)
        if c.factor != 1.0 or c.offset != 0.0:
            ET.SubElement(el, _q(SSC, "LinearTransformation"), factor=repr(c.factor), offset=repr(c.offset))
    if system.stop is not None:
        ET.SubElement(root, _q(SSD, "DefaultExperiment"), startTime="0.0", stopTime=repr(float(system.stop)))
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def write_ssd(path: Path, system: SystemDescription, connectors: dict[str, list[tuple[str, str]]]) -> None:
    """Write ``system`` to ``path``, FMU sources relative to it."""
    sources = {n: os.path.relpath(f, path.parent).replace(os.sep, "/") for n, f in system.components.items()}
    _write(path, lambda p: p.write_text(ssd_text(system, connectors, sources)))


def write_ssp(path: Path, system: SystemDescription, connectors: dict[str, list[tuple[str, str]]]) -> None:
    """Write ``system`` as an .ssp archive: SystemStructure.ssd and the FMUs in resources/."""
    sources = {n: f"resources/{Path(f).name}" for n, f in system.components.items()}

    def write(p: Path) -> None:  # fixed dates and modes: the same system gives the same archive (reproducible)
        entries = {"SystemStructure.ssd": ssd_text(system, connectors, sources).encode()}
        entries.update({sources[name]: Path(fmu).read_bytes() for name, fmu in system.components.items()})
        with zipfile.ZipFile(p, "w", zipfile.ZIP_DEFLATED) as zf:
            for entry, data in entries.items():
                info = zipfile.ZipInfo(entry, date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type, info.external_attr = zipfile.ZIP_DEFLATED, 0o644 << 16
                zf.writestr(info, data)
    _write(path, write)


def _write(path: Path, fn) -> None:
    try:
        fn(path)
    except OSError as exc:
        raise UvmsError(f"{path}: cannot be written ({exc.strerror})") from None


EXTRACTED_MARK = ".uvms-extracted"  # in a folder this tool extracted an .ssp archive into (safe to replace)


def read_ssp(path: Path, into: Path | None = None) -> SystemDescription:
    """Read an .ssp archive, extracted (safely) into the folder ``into`` (a new temporary folder by
    default). ``into`` is replaced if this tool extracted an archive there before, and refused if it
    holds anything else; the caller removes it after the run (``SystemDescription.extracted``)."""
    path = Path(path)
    if not path.is_file():
        raise UvmsError(f"{path}: no such system archive")
    check_archive(path)  # before anything is made on disk
    dest = Path(into) if into is not None else None
    try:
        if dest is None:
            dest = Path(tempfile.mkdtemp(prefix="uvms-ssp-"))
        else:
            if dest.exists() and any(dest.iterdir()):  # (an empty folder: made for this, orchestration.run.cosimulate)
                if not (dest / EXTRACTED_MARK).is_file():
                    raise UvmsError(f"{dest}: exists and is not a folder this tool extracted a system into "
                                    f"(move it, or choose another --out)")
                shutil.rmtree(dest)
            dest.mkdir(parents=True, exist_ok=True)
        (dest / EXTRACTED_MARK).write_text(f"{path}\n")
    except OSError as exc:
        raise UvmsError(f"{dest}: the folder for the extracted system cannot be made ({exc.strerror})") from None
    try:
        safe_extract(path, dest)
        ssd = dest / "SystemStructure.ssd"
        if not ssd.is_file():
            raise UvmsError(f"{path}: no SystemStructure.ssd in the archive")
        system = read_ssd(ssd, shown_as=f"{path}!SystemStructure.ssd", inside=dest.resolve())
    except BaseException:
        shutil.rmtree(dest, ignore_errors=True)
        raise
    system.source, system.extracted = path, dest
    system.shown = {name: f"{path}!{fmu.relative_to(dest.resolve()).as_posix()}"
                    for name, fmu in system.components.items() if fmu.is_relative_to(dest.resolve())}
    return system


def _refuse_unsupported(root, where: str) -> None:
    """What this reader does not implement is refused by name rather than silently ignored."""
    q = {"ssd": SSD, "ssv": SSV, "ssc": SSC}
    mapping = "ssd:System/ssd:Connections/ssd:Connection/ssc:"
    checks = [("ssd:System/ssd:Elements/ssd:System", "nested systems are not supported"),
              *((mapping + kind, f"connection {kind}s are not supported (linear transformations are)")
                for kind in ("BooleanMappingTransformation", "IntegerMappingTransformation",
                             "EnumerationMappingTransformation")),
              ("ssd:System/ssd:ParameterBindings", "system-level parameter bindings are not supported "
                                                   "(bind the values on the components)"),
              (".//ssd:ParameterMapping", "parameter mappings are not supported"),
              (".//ssd:ParameterBinding[@source]", "external parameter files (.ssv) are not supported "
                                                   "(give the values inline)"),
              ("ssd:System/ssd:Elements/ssd:SignalDictionaryReference", "signal dictionaries are not supported")]
    for xpath, reason in checks:
        if root.find(xpath, namespaces=q) is not None:
            raise UvmsError(f"{where}: {reason}")
    experiment = root.find("ssd:DefaultExperiment", namespaces=q)
    if experiment is not None and float(experiment.get("startTime", 0.0)) != 0.0:
        raise UvmsError(f"{where}: DefaultExperiment startTime {experiment.get('startTime')}: only 0 is supported")


NAMES = ("name", "startElement", "startConnector", "endElement", "endConnector", "source")


def read_ssd(path: Path, shown_as: str | None = None, inside: Path | None = None) -> SystemDescription:
    """Read a SystemStructure.ssd (validated by fmpy against the SSP 1.0 schema); ``inside``: the
    folder of an extracted .ssp, which every component's FMU must be in."""
    from fmpy.ssp.ssd import handle_system, ns, validate_tree

    path = Path(path)
    where = shown_as or str(path)
    if not path.exists():
        raise UvmsError(f"{where}: no such system description")
    if path.suffix == ".ssp":
        return read_ssp(path)
    try:
        root = parse_xml_safely(path)
        validate_tree(root, "SystemStructureDescription.xsd")
        _refuse_unsupported(root, where)
        names_checked(root, NAMES, where)
        system = handle_system(root.find("ssd:System", namespaces=ns), filename=str(path))
    except UvmsError as exc:
        raise UvmsError(str(exc).replace(str(path), where, 1)) from None
    except Exception as exc:
        raise UvmsError(f"{where}: not a valid SSP 1.0 system description ({one_line(exc)})") from None
    kinds = {(e.name, c.name): c.kind for e in system.elements for c in (e.connectors or [])}
    names = [e.name for e in system.elements if e.source is not None]
    if not names:
        raise UvmsError(f"{where}: the system has no components (no Component with a source in its Elements): "
                        f"nothing to co-simulate")
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise UvmsError(f"{where}: two components are named {duplicates[0]!r}")
    links = []
    for c, el in zip(system.connections, root.findall("ssd:System/ssd:Connections/ssd:Connection", namespaces=ns)):
        what = f"{where}: connection {c.startElement}.{c.startConnector} -> {c.endElement}.{c.endConnector}"
        for end, role in ((c.startElement, "startElement"), (c.endElement, "endElement")):
            if end not in names:
                raise UvmsError(f"{what}: {role} {end!r} is not a component")
        lt = el.find("ssc:LinearTransformation", namespaces={"ssc": SSC})
        try:
            factor, offset = (1.0, 0.0) if lt is None else (float(lt.get("factor", 1.0)), float(lt.get("offset", 0.0)))
        except ValueError:
            raise UvmsError(f"{what}: LinearTransformation factor/offset are not numbers") from None
        link = Connection(c.startElement, c.startConnector, c.endElement, c.endConnector, factor, offset)
        if kinds.get((c.startElement, c.startConnector)) == "input" and \
                kinds.get((c.endElement, c.endConnector)) == "output":
            link = Connection(c.endElement, c.endConnector, c.startElement, c.startConnector, factor, offset)
        links.append(link)
    components, starts = {}, {}
    for element in system.elements:
        if element.source is None:
            continue
        fmu = (path.parent / element.source).resolve()
        if inside is not None and not fmu.is_relative_to(inside):
            raise UvmsError(f"{where}: component {element.name!r}: its source {element.source!r} is outside the "
                            f"archive (an absolute path or a '..' that leaves it); an .ssp's FMUs must be in it")
        if not exists(fmu, f"{where}: component {element.name!r}: its FMU {shown_name(element.source)}"):
            raise UvmsError(f"{where}: component {element.name!r}: its FMU {shown_name(element.source)} does not exist "
                            f"(build it with `uvms-cosim build`)")
        components[element.name] = fmu
        values = {}
        for binding in getattr(element, "parameterBindings", []) or []:
            for pset in binding.parameterValues:
                for p in pset.parameters:
                    if p.name in values:
                        raise UvmsError(f"{where}: component {element.name!r}: parameter {p.name!r} is bound twice")
                    try:
                        values[p.name] = system_value(p.type or "Real", p.value)
                    except ValueError as exc:
                        raise UvmsError(f"{where}: component {element.name!r}: parameter {p.name!r} "
                                        f"({p.type or 'no type'}): {exc}") from None
        if values:
            starts[element.name] = values
    stop = None
    experiment = root.find("ssd:DefaultExperiment", namespaces=ns)
    if experiment is not None and experiment.get("stopTime") is not None:
        stop = float(experiment.get("stopTime"))
    connectors = {}  # component -> connector -> (kind, its ssc type element or None)
    for comp in root.findall("ssd:System/ssd:Elements/ssd:Component", namespaces=ns):
        for c in comp.findall("ssd:Connectors/ssd:Connector", namespaces=ns):
            typed = next((t.tag.split("}")[-1] for t in c if isinstance(t.tag, str) and t.tag.startswith(f"{{{SSC}}}")),
                         None)
            connectors.setdefault(comp.get("name"), {})[c.get("name")] = (c.get("kind"), typed)
    return SystemDescription(system.name, components, links, starts, None, stop, source=path, connectors=connectors)
