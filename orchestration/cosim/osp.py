"""OSP system structures (OspSystemStructure.xml, the Open Simulation Platform's format read by
libcosim) as OSP users write them: simulators with their FMU source, step size and initial values
of every type; variable connections; variable-group connections, which connect the variable groups
of each FMU's ``<modelName>_OspModelDescription.xml`` (OSP-IS); the functions LinearTransformation,
Sum and VectorSum fed and read through signal and signal-group connections; the base step size.
A simulator's ``stepSize`` must be a whole multiple of ``BaseStepSize`` (multi-rate; checked
against the base step actually used, so ``--step`` cannot rescale them). ``<Algorithm>`` absent
means fixedStep, as in libcosim; ecco (variable step) is refused.

Variable groups (OSP-IS): a group's element name is its type (``Force``, ``LinearVelocity``,
``LinearMechanicalPort`` -- one Force and one LinearVelocity of opposite causalities --, ``Generic``,
...), and it holds ``Variable ref=...`` elements and other groups. Two groups connect when they
have the same type and the same structure: their sub-groups pair up in the order the model
description gives, recursively, then their own variables in that order (libcosim's order); each
pair becomes a variable connection, oriented by causality, so the force of a mechanical port flows
one way and its velocity the other. A signal group (VectorSum's ``in[i]`` and ``out``) takes the
variables of a group in that same order, sub-groups flattened.
"""

from __future__ import annotations

import math
from pathlib import Path

from uvms.common.text import shown_name
from uvms.common.errors import UvmsError

from .archives import control_character, exists, model_name, names_checked, parse_xml_safely
from .system import Connection, SystemDescription
from .values import system_value

OSP = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"
_NS = {"osp": OSP}


def _local(el) -> str | None:
    """The element's name without its namespace (None for comments and processing instructions)."""
    return el.tag.split("}")[-1] if isinstance(el.tag, str) else None


# What an OspSystemStructure may hold, as far as this reader implements libcosim's schema: element ->
# (its attributes, its child elements). Anything else is refused by name rather than dropped: a
# misspelled element or a wrong-case attribute would otherwise leave a connection or a value out.
_VALUE = ({"value"}, set())
_STRUCTURE = {
    "OspSystemStructure": ({"version"}, {"StartTime", "BaseStepSize", "Algorithm", "Simulators", "Functions",
                                         "Connections"}),
    "StartTime": (set(), set()), "BaseStepSize": (set(), set()), "Algorithm": (set(), set()),
    "Simulators": (set(), {"Simulator"}),
    "Simulator": ({"name", "source", "stepSize"}, {"InitialValues"}),
    "InitialValues": (set(), {"InitialValue"}),
    "InitialValue": ({"variable"}, {"Real", "Integer", "Boolean", "String", "Enumeration"}),
    "Real": _VALUE, "Integer": _VALUE, "Boolean": _VALUE, "String": _VALUE, "Enumeration": _VALUE,
    "Functions": (set(), None),  # any function element: _functions names the kinds it supports
    "LinearTransformation": ({"name", "factor", "offset"}, set()),
    "Sum": ({"name", "inputCount"}, set()),
    "VectorSum": ({"name", "inputCount", "numericType", "dimension"}, set()),
    "Connections": (set(), {"VariableConnection", "SignalConnection", "VariableGroupConnection",
                            "SignalGroupConnection"}),
    "VariableConnection": (set(), {"Variable"}), "SignalConnection": (set(), {"Variable", "Signal"}),
    "VariableGroupConnection": (set(), {"VariableGroup"}),
    "SignalGroupConnection": (set(), {"VariableGroup", "SignalGroup"}),
    "Variable": ({"simulator", "name"}, set()), "VariableGroup": ({"simulator", "name"}, set()),
    "Signal": ({"function", "name"}, set()), "SignalGroup": ({"function", "name"}, set()),
}


def _check_structure(el, path: Path, parent: str = "") -> None:
    """Refuse an element or attribute the OSP structure does not have at its place (``_STRUCTURE``);
    attributes of other namespaces (xsi:schemaLocation) are no concern of the structure."""
    name = _local(el)
    where = f"{path}: <{name}>" + (f" in <{parent}>" if parent else "")
    if el.tag != f"{{{OSP}}}{name}":
        raise UvmsError(f"{where}: not an element of the OSP system structure (namespace {OSP})")
    attributes, children = _STRUCTURE.get(name, (None, None))
    for attribute in el.attrib:
        if not attribute.startswith("{") and attribute not in attributes:
            known = ", ".join(sorted(attributes)) or "none"
            raise UvmsError(f"{where}: unknown attribute {attribute!r} (it has {known}; names are case-sensitive)")
    for child in _children(el):
        if children is not None and _local(child) not in children:
            raise UvmsError(f"{path}: <{_local(child)}> in <{name}>: unknown element (expected "
                            f"{', '.join(sorted(children)) or 'none'})")
        if children is not None or _local(child) in _STRUCTURE:
            _check_structure(child, path, name)


def _count(path: Path, tag: str, text: str | None) -> int:
    """A whole number of at least 1 (inputCount, dimension): 2.7 or 0.5 is refused, not rounded."""
    try:
        value = int(text)
    except (TypeError, ValueError):
        raise UvmsError(f"{path}: {tag}: not a whole number ({text!r})") from None
    if value < 1:
        raise UvmsError(f"{path}: {tag}: must be at least 1 (got {value})")
    return value


def _children(el, name: str | None = None) -> list:
    return [c for c in (el if el is not None else []) if _local(c) is not None and (name is None or _local(c) == name)]


class Group:
    """One variable group of an OspModelDescription: its type (element name), name, variables
    (``ref``) and sub-groups, in document order."""

    def __init__(self, el, where: str = ""):
        self.type, self.name = _local(el), el.get("name")
        if not self.name:  # a nameless group would match every nameless reference
            raise UvmsError(f"{where}: a <{self.type}> variable group without a name")
        self.variables = [c.get("ref") for c in _children(el, "Variable")]
        self.groups = [Group(c, where) for c in _children(el) if _local(c) != "Variable"]

    def flat(self) -> list[str]:
        """Every variable: the sub-groups' (in order, recursively), then the group's own."""
        return [v for g in self.groups for v in g.flat()] + self.variables

    def find(self, name: str) -> "Group | None":
        return self if self.name == name else next((f for g in self.groups if (f := g.find(name))), None)


def read_groups(path: Path) -> dict[str, Group]:
    """The variable groups of an OspModelDescription.xml by name (top-level and nested)."""
    root = parse_xml_safely(path)
    if _local(root) != "OspModelDescription":
        raise UvmsError(f"{path}: not an OspModelDescription (root element {_local(root)})")
    top = next(iter(_children(root, "VariableGroups")), None)
    groups = {}
    for g in (Group(el, str(path)) for el in _children(top)):
        groups[g.name] = g
    return groups


def connect_groups(a: tuple[str, Group], b: tuple[str, Group], where: str) -> list[Connection]:
    """The variable connections of a variable-group connection (libcosim's and OSP-IS's rules)."""
    (sa, ga), (sb, gb) = a, b
    what = f"{where}: VariableGroupConnection {sa}.{ga.name} ({ga.type}) <-> {sb}.{gb.name} ({gb.type})"
    if ga.type != gb.type:
        raise UvmsError(f"{what}: the groups are of different types")
    if len(ga.groups) != len(gb.groups) or len(ga.variables) != len(gb.variables):
        raise UvmsError(f"{what}: the groups differ in size ({len(ga.groups)} groups and {len(ga.variables)} "
                        f"variables against {len(gb.groups)} and {len(gb.variables)})")
    links = [c for x, y in zip(ga.groups, gb.groups) for c in connect_groups((sa, x), (sb, y), where)]
    return links + [Connection(sa, x, sb, y) for x, y in zip(ga.variables, gb.variables)]


def read_osp(path: Path) -> SystemDescription:
    """Read an OspSystemStructure.xml into a SystemDescription (sources relative to the file)."""
    path = Path(path)
    if not path.is_file():
        raise UvmsError(f"{path}: no such system structure")
    root = parse_xml_safely(path)
    if root.tag != f"{{{OSP}}}OspSystemStructure":
        raise UvmsError(f"{path}: not an OspSystemStructure (root element {root.tag})")
    names_checked(root, ("name", "simulator", "source", "variable", "function"), str(path))
    _check_structure(root, path)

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
    algorithm = (root.findtext("osp:Algorithm", namespaces=_NS) or "").strip() or "fixedStep"
    if algorithm.lower() != "fixedstep":
        raise UvmsError(f"{path}: Algorithm {algorithm!r}: only fixedStep is supported")
    base_text = root.findtext("osp:BaseStepSize", namespaces=_NS)
    base = number("BaseStepSize", base_text, positive=True) if base_text is not None else None
    components, starts, step_sizes = {}, {}, {}
    for sim in root.findall("osp:Simulators/osp:Simulator", namespaces=_NS):
        name, source = sim.get("name"), sim.get("source")
        if not name or not source:
            raise UvmsError(f"{path}: a Simulator needs both name and source")
        if name in components:
            raise UvmsError(f"{path}: two simulators are named {name!r}")
        fmu = (path.parent / source).resolve()
        if not exists(fmu, f"{path}: simulator {name!r}: its FMU {shown_name(source)}"):
            raise UvmsError(f"{path}: simulator {name!r}: its FMU {shown_name(source)} does not exist")
        components[name] = fmu
        if sim.get("stepSize") is not None:
            step_sizes[name] = number(f"simulator {name!r} stepSize", sim.get("stepSize"), positive=True)
        values = {}
        for iv in sim.findall("osp:InitialValues/osp:InitialValue", namespaces=_NS):
            variable, typed = iv.get("variable"), next(iter(_children(iv)), None)
            if not variable:
                raise UvmsError(f"{path}: simulator {name!r}: an InitialValue without a variable")
            if variable in values:
                raise UvmsError(f"{path}: simulator {name!r}: two InitialValues for {variable!r}")
            if typed is None:
                raise UvmsError(f"{path}: simulator {name!r}: initial value of {variable!r}: no value")
            try:
                values[variable] = system_value(_local(typed), typed.get("value"))
            except ValueError as exc:
                raise UvmsError(f"{path}: simulator {name!r}: initial value of {variable!r} ({_local(typed)}): "
                                f"{exc}") from None
        if values:
            starts[name] = values
    if not components:
        raise UvmsError(f"{path}: the system has no simulators (no Simulator in Simulators): nothing to co-simulate")
    functions = _functions(root, path, number)
    groups = _model_groups(components, path)
    links = []
    signals: dict[tuple[str, str], list[tuple[str, str]]] = {}  # (function, signal) -> simulator variables
    connections = root.find("osp:Connections", namespaces=_NS)
    for el in _children(connections):
        kind = _local(el)
        if kind == "VariableConnection":
            ends = el.findall("osp:Variable", namespaces=_NS)
            if len(ends) != 2:
                raise UvmsError(f"{path}: a VariableConnection needs two Variable elements")
            (a, x), (b, y) = [(v.get("simulator"), v.get("name")) for v in ends]
            for sim_name in (a, b):
                if sim_name not in components:
                    raise UvmsError(f"{path}: connection {a}.{x} -> {b}.{y}: {sim_name!r} is not a simulator")
            links.append(Connection(a, x, b, y))
        elif kind == "VariableGroupConnection":
            ends = el.findall("osp:VariableGroup", namespaces=_NS)
            if len(ends) != 2:
                raise UvmsError(f"{path}: a VariableGroupConnection needs two VariableGroup elements")
            a, b = (_group(groups, v.get("simulator"), v.get("name"), components, path) for v in ends)
            links += connect_groups(a, b, str(path))
        elif kind in ("SignalConnection", "SignalGroupConnection"):
            grouped = kind == "SignalGroupConnection"
            var = el.find("osp:VariableGroup" if grouped else "osp:Variable", namespaces=_NS)
            sig = el.find("osp:SignalGroup" if grouped else "osp:Signal", namespaces=_NS)
            if var is None or sig is None:
                raise UvmsError(f"{path}: a {kind} needs one {'VariableGroup' if grouped else 'Variable'} and one "
                                f"{'SignalGroup' if grouped else 'Signal'}")
            simulator, fname = var.get("simulator"), sig.get("function")
            if simulator not in components:
                raise UvmsError(f"{path}: {kind}: {simulator!r} is not a simulator")
            if fname not in functions:
                raise UvmsError(f"{path}: {kind} to {fname!r}: no such function")
            names = _group(groups, simulator, var.get("name"), components, path)[1].flat() if grouped \
                else [var.get("name")]
            if sig.get("name") not in functions[fname].signals:
                raise UvmsError(f"{path}: {kind} to {fname}.{sig.get('name')}: the function has no such signal "
                                f"({', '.join(functions[fname].signals)})")
            signals.setdefault((fname, sig.get("name")), []).extend((simulator, n) for n in names)
    fed: dict[tuple[str, str], str] = {}  # an input fed through a function: by which one
    for fname, fn in functions.items():
        made = fn(signals, f"{path}: function {fname!r}")
        for c in made:
            other = fed.setdefault((c.target, c.input), fname)
            if other != fname:
                raise UvmsError(f"{path}: {c.target}.{c.input} is fed by two functions ({other!r} and {fname!r}); "
                                f"sum them in one Sum")
        links += made
    return SystemDescription(path.stem, components, links, starts, base, None, step_sizes, source=path)


def _functions(root, path: Path, number) -> dict:
    """The OSP functions by name, each a function of the signal connections that returns the
    variable connections it makes."""
    functions = {}
    for fn in _children(root.find("osp:Functions", namespaces=_NS)):
        kind, name = _local(fn), fn.get("name")
        if name in functions:
            raise UvmsError(f"{path}: two functions are named {name!r}")
        if kind == "LinearTransformation":
            factor = number(f"function {name!r} factor", fn.get("factor", "1"))
            offset = number(f"function {name!r} offset", fn.get("offset", "0"))
            functions[name] = _linear(name, factor, offset)
        elif kind in ("Sum", "VectorSum"):
            count = _count(path, f"function {name!r} inputCount", fn.get("inputCount"))
            dimension = _count(path, f"function {name!r} dimension", fn.get("dimension", "1"))
            functions[name] = _sum(name, count, dimension if kind == "VectorSum" else None)
        else:
            raise UvmsError(f"{path}: function {name!r}: {kind} is not supported "
                            f"(LinearTransformation, Sum and VectorSum are)")
    return functions


def _linear(name: str, factor: float, offset: float):
    """out = factor * in + offset: a variable into ``in``, ``out`` into one or more variables."""
    def links(signals, where):
        sources, targets = signals.get((name, "in"), []), signals.get((name, "out"), [])
        if len(sources) != 1 or not targets:
            raise UvmsError(f"{where}: needs one input signal and at least one output signal")
        return [Connection(*sources[0], *target, factor, offset, via=name) for target in targets]
    links.signals = ("in", "out")
    return links


def _sum(name: str, count: int, dimension: int | None):
    """Sum (``in[0]`` ... ``in[n-1]`` -> ``out``) or VectorSum (signal groups of ``dimension``):
    every input term feeds each output element it sums into (``Connection.summed``)."""
    def links(signals, where):
        size = dimension or 1
        outs = signals.get((name, "out"), [])
        if len(outs) != size:
            raise UvmsError(f"{where}: its output 'out' is connected to {len(outs)} variable(s), it needs {size}")
        out = []
        for i in range(count):
            ins = signals.get((name, f"in[{i}]"), [])
            if len(ins) != size:
                raise UvmsError(f"{where}: its input 'in[{i}]' is connected to {len(ins)} variable(s), it needs {size}")
            out += [Connection(*src, *dst, summed=True, via=name) for src, dst in zip(ins, outs)]
        return out
    links.signals = (*(f"in[{i}]" for i in range(count)), "out")
    return links


def _model_groups(components: dict[str, Path], path: Path) -> dict[str, dict[str, Group] | Path]:
    """Each simulator's variable groups, from ``<modelName>_OspModelDescription.xml`` next to its
    FMU or, as libcosim looks, next to the system structure (the expected file when there is none)."""
    groups = {}
    for name, fmu in components.items():
        model = model_name(fmu)
        if not model or "/" in model or "\\" in model or control_character(model) or len(model.encode()) > 200:
            model = fmu.stem  # a modelName that is no file name (a path, 10 000 characters) is not looked up
        file = f"{model}_OspModelDescription.xml"
        for folder in (fmu.parent, path.parent):
            if (folder / file).is_file():
                groups[name] = read_groups(folder / file)
                break
        else:
            groups[name] = fmu.parent / file
    return groups


def _group(groups, simulator: str, name: str, components, path: Path) -> tuple[str, Group]:
    if not name:
        raise UvmsError(f"{path}: a VariableGroup of {simulator} without a name")
    if simulator not in components:
        raise UvmsError(f"{path}: variable group {simulator}.{name}: {simulator!r} is not a simulator")
    mine = groups[simulator]
    if isinstance(mine, Path):
        raise UvmsError(f"{path}: variable group {simulator}.{name}: {simulator} has no OSP model description "
                        f"({mine.name} is neither next to its FMU nor next to the system structure)")
    found = next((g for top in mine.values() if (g := top.find(name))), None)
    if found is None:
        raise UvmsError(f"{path}: variable group {simulator}.{name}: no such group in its OSP model description "
                        f"(groups: {', '.join(mine) or 'none'})")
    return simulator, found
