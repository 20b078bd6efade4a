"""Safe reading of the zip archives the tool is handed (FMUs, .ssp, the same caps for both):
entries with absolute paths, '..' components or symbolic links are refused, as are archives with
too many entries, that unpack to more than a size limit, or with an entry compressed more than a
ratio no real file reaches (a zip bomb), before anything is written to disk; XML is parsed with
entity expansion and DTDs refused (defusedxml); and names read from these files are checked for
control characters (``control_character``) or shown escaped (``printable``)."""

from __future__ import annotations

import logging
import math
import stat
import unicodedata
import zipfile
from pathlib import Path, PurePosixPath

from uvms.common.text import one_line, regular_file_problem, shown_name, whole_sentences
from uvms.common.errors import UvmsError

log = logging.getLogger(__name__)

MAX_UNPACKED_BYTES = 4 * 2**30  # 4 GiB: far beyond any FMU of this project, short of filling a disk
MAX_ENTRIES = 100_000
MAX_XML_BYTES = 64 * 2**20  # a modelDescription.xml or system file: parsed in memory
MAX_RATIO = 200  # unpacked / packed size of one entry: text deflates 5 to 20 times, zeros about 1000 times
MAX_NAME_BYTES = 255  # one part of an entry's path: NAME_MAX of Linux's file systems
RATIO_FLOOR = 2**20  # entries unpacking to less than this are not ratio-checked (harmless whatever their ratio)


def control_character(name: str | None) -> str | None:
    """The first control character (or line or paragraph separator) in ``name``, escaped (``\\n``);
    None if there is none. Such a name would split a one-line message or the CSV's header line."""
    for ch in name or "":
        if unicodedata.category(ch) in ("Cc", "Zl", "Zp"):
            return repr(ch)[1:-1]
    return None


def printable(name: str | None) -> str:
    """``name`` with its control characters escaped as Python writes them (``a\\nb``), else as it is."""
    text = name or ""
    if control_character(text) is None:
        return text
    return "".join(repr(ch)[1:-1] if unicodedata.category(ch) in ("Cc", "Zl", "Zp") else ch for ch in text)


def check_archive(path: Path) -> list[zipfile.ZipInfo]:
    """The entries of a zip archive, if every one of them is safe to extract; else a one-line error."""
    problem = regular_file_problem(Path(path), limit=MAX_UNPACKED_BYTES)
    if problem is not None:
        raise UvmsError(f"{path}: {problem}")
    try:
        with zipfile.ZipFile(path) as zf:
            entries = zf.infolist()
    except (zipfile.BadZipFile, OSError) as exc:
        raise UvmsError(f"{path}: not a readable zip archive ({exc})") from None
    if len(entries) > MAX_ENTRIES:
        raise UvmsError(f"{path}: {len(entries)} entries, more than the {MAX_ENTRIES} an archive may have")
    total = 0
    for e in entries:
        name = e.filename.replace("\\", "/")
        parts = PurePosixPath(name).parts
        if name.startswith("/") or (parts and ":" in parts[0]) or ".." in parts:
            raise UvmsError(f"{path}: entry {e.filename!r} points outside the archive (absolute path or '..'); refused")
        if stat.S_ISLNK(e.external_attr >> 16):
            raise UvmsError(f"{path}: entry {e.filename!r} is a symbolic link; refused")
        longest = max((len(part.encode()) for part in parts), default=0)
        if longest > MAX_NAME_BYTES:  # no file system extracts it: refused before anything is written
            raise UvmsError(f"{path}: entry {shown_name(repr(e.filename))} has a name of {longest} bytes, more than "
                            f"the {MAX_NAME_BYTES} a file system allows; refused")
        if e.file_size > RATIO_FLOOR and e.file_size > MAX_RATIO * max(e.compress_size, 1):
            raise UvmsError(f"{path}: entry {e.filename!r} unpacks {e.file_size / max(e.compress_size, 1):.0f} times "
                            f"its packed size ({e.file_size / 2**20:.0f} MiB), more than the {MAX_RATIO} an archive "
                            f"entry may (a zip bomb?); refused")
        total += e.file_size
    if total > MAX_UNPACKED_BYTES:
        raise UvmsError(f"{path}: unpacks to {total / 2**20:.0f} MiB, more than the {MAX_UNPACKED_BYTES / 2**20:.0f} MiB "
                        f"limit")
    return entries


def safe_extract(path: Path, dest: Path) -> Path:
    """Extract a checked archive into ``dest``."""
    check_archive(path)
    dest = Path(dest)
    try:
        dest.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(path) as zf:
            zf.extractall(dest)
    except (zipfile.BadZipFile, OSError, EOFError) as exc:
        raise UvmsError(f"{path}: cannot be extracted ({getattr(exc, 'strerror', None) or exc})") from None
    return dest


def parse_xml_safely(path: Path, text: bytes | None = None):
    """An lxml tree of the file, after defusedxml has refused DTDs, entities and external references."""
    import defusedxml.ElementTree as safe_et
    from defusedxml import DefusedXmlException
    from lxml import etree

    if text is None:
        problem = regular_file_problem(Path(path), limit=MAX_XML_BYTES)
        if problem is not None:
            raise UvmsError(f"{path}: {problem}")
    data = Path(path).read_bytes() if text is None else text
    try:
        safe_et.fromstring(data, forbid_dtd=True)
    except DefusedXmlException as exc:
        raise UvmsError(f"{path}: refused: {type(exc).__name__} (DTDs and entities are not allowed)") from None
    except safe_et.ParseError as exc:
        raise UvmsError(f"{path}: not well-formed XML ({exc})") from None
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False)
    return etree.fromstring(data, parser)


def names_checked(root, attributes: tuple[str, ...], where: str) -> None:
    """Refuse, in one line, a system file whose names (the ``attributes`` of any element: component,
    connector, variable names, FMU sources) hold a control character (XML keeps one written as a
    character reference, ``&#10;``): a name is passed to the FMUs as an instance name, heads every
    message and becomes a column of the results' header."""
    for el in root.iter():
        if not isinstance(el.tag, str):
            continue
        for attribute in attributes:
            value = el.get(attribute)
            ch = control_character(value)
            if ch is not None:
                tag = el.tag.split("}")[-1]
                raise UvmsError(f"{where}: {tag} {attribute}='{printable(value)}': a name with a control character "
                                f"({ch}) is refused (it would reach the FMUs and split messages and the results' "
                                f"header line)")


def exists(path: Path, shown: str) -> bool:
    """Whether ``path`` exists; a path no file system allows (a name too long) is a one-line error."""
    try:
        return Path(path).exists()
    except OSError as exc:
        raise UvmsError(f"{shown}: not a possible file name ({exc.strerror})") from None


_WARNED: set[tuple[str, str]] = set()  # (FMU, problem) pairs already warned about: each once per process


def warn_once(shown: str, problem: str) -> None:
    """Log a model-description problem of an FMU loaded with --lenient, once per process."""
    if (shown, problem) not in _WARNED:
        _WARNED.add((shown, problem))
        log.warning("%s: model-description problem, loaded anyway (--lenient): %s", shown, problem)


_UNITS_WARNED: set[str] = set()  # FMUs already warned about for units they leave undeclared


def compact(names: list[str]) -> str:
    """Variable names with runs of array elements shortened: ``tau_thr[1..9], p[1..3], x``."""
    runs: list[list] = []
    for name in names:
        base, _, index = name.partition("[")
        k = int(index[:-1]) if index.endswith("]") and index[:-1].isdigit() else None
        if k is not None and runs and runs[-1][0] == base and runs[-1][2] == k - 1:
            runs[-1][2] = k
        else:
            runs.append([base if k is not None else name, k, k])
    return ", ".join(b if k is None else (f"{b}[{k}]" if k == e else f"{b}[{k}..{e}]") for b, k, e in runs)


def warn_undeclared_units(fmu, shown: str, names: list[str], why: str) -> None:
    """The one warning per FMU and process about the variables it connects without declaring a unit
    (pythonfmu 0.7 declares none): accepted, and taken to be in the unit ``why`` says."""
    key = str(Path(fmu).resolve())
    if names and key not in _UNITS_WARNED:
        _UNITS_WARNED.add(key)
        log.warning("%s: %d variable(s) declare no unit (%s); accepted, %s", shown, len(names), compact(names), why)


def model_description_problems(md, root) -> list[str]:
    """What fmpy's strict reading refuses: the XML schema of the FMI version, then the rules of
    fmpy.validation (unique names, start values, causality/variability, units)."""
    import os

    import fmpy
    from fmpy.validation import validate_model_description
    from lxml import etree

    schema = {"1.0": ("fmi1", "fmiModelDescription.xsd"), "2.0": ("fmi2", "fmi2ModelDescription.xsd")}.get(
        md.fmiVersion, ("fmi3", "fmi3ModelDescription.xsd"))
    xsd = etree.XMLSchema(file=os.path.join(os.path.dirname(fmpy.__file__), "schema", *schema))
    problems = [] if xsd.validate(root) else ["%s (line %d, column %d): %s" % (e.level_name, e.line, e.column, e.message)
                                              for e in xsd.error_log]  # as fmpy words them
    try:
        problems += validate_model_description(md)
    except Exception as exc:  # a check fmpy could not complete on a defective description
        problems.append(one_line(exc))
    return problems + name_problems(md) + value_problems(md)


def structure_problem(root, version: str) -> str | None:
    """A defect fmpy's reader cannot read past (it would end in "invalid literal for int()" or "list
    index out of range"): a value reference that is no unsigned integer, a ModelStructure index or
    dependency that names no variable. Refused even with --lenient: there is nothing to load by."""
    variables = list(root.iterfind("ModelVariables/ScalarVariable" if version != "3.0" else "ModelVariables/*"))
    for v in variables:
        vr = (v.get("valueReference") or "").strip()
        if not vr.isdigit() or int(vr) > 0xFFFFFFFF:
            return f"variable {printable(v.get('name') or '?')!r}: valueReference {vr!r} is not an unsigned integer"
    if version != "2.0":
        return None
    for unknown in root.iterfind("ModelStructure/*/Unknown"):
        where = f"ModelStructure/{unknown.getparent().tag}/Unknown"
        refs = [unknown.get("index") or ""] + (unknown.get("dependencies") or "").split()
        for ref in refs:
            if not ref.isdigit() or not 1 <= int(ref) <= len(variables):
                return (f"{where}: index {ref!r} names no variable (the indices are 1 to {len(variables)}, the "
                        f"ScalarVariables in order)")
    return None


def value_problems(md) -> list[str]:
    """Start values outside their variable's [min, max], and (FMI 3.0, where value references are
    unique across types) two variables of different types sharing one value reference."""
    problems = []
    for v in md.modelVariables:
        declared = getattr(v, "declaredType", None)
        low, high = v.min if v.min is not None else getattr(declared, "min", None), \
            v.max if v.max is not None else getattr(declared, "max", None)
        if v.start is None or isinstance(v.start, list) or (low is None and high is None):
            continue
        try:
            starts = [float(x) for x in str(v.start).split()]
            low, high = float(low) if low is not None else -math.inf, float(high) if high is not None else math.inf
        except ValueError:
            continue  # a start that is no number: the schema's and fmpy's checks name it
        bad = next((x for x in starts if not low <= x <= high), None)
        if bad is not None:
            problems.append(f"variable '{printable(v.name)}' (vr {v.valueReference}): its start value {bad:g} is "
                            f"outside [{low:g}, {high:g}] (min, max)")
    if md.fmiVersion == "3.0":
        types: dict[int, object] = {}
        for v in md.modelVariables:
            other = types.setdefault(v.valueReference, v)
            if other.type != v.type:
                problems.append(f"variables '{printable(other.name)}' ({other.type}) and '{printable(v.name)}' "
                                f"({v.type}) share value reference {v.valueReference}, which FMI 3.0 makes unique")
    return problems


def name_problems(md) -> list[str]:
    """Names with a control character: FMI forbids CR, LF and TAB in variable names (FMI 2.0,
    section 2.2.9; 3.0, 2.4.7.5), and any would split messages and the results' header."""
    named = [("modelName", md.modelName)] + [(f"variable '{printable(v.name)}' (vr {v.valueReference})", v.name)
                                             for v in md.modelVariables]
    return [f"{what}: its name has a control character ({ch}), which FMI does not allow in names"
            for what, name in named if (ch := control_character(name))]


def read_model_description(path: Path, lenient: bool = False, shown_as: str | None = None, quiet: bool = False):
    """fmpy's model description of an FMU, once the archive is checked and its modelDescription.xml
    has passed defusedxml (fmpy's own parser would expand entities). Problems fmpy's validation finds
    refuse the FMU, saying that ``--lenient`` exists; with ``lenient`` they are warnings (each once)
    and the FMU is used as its binary defines it, by value reference. ``shown_as`` names the FMU in
    messages (an FMU extracted from an .ssp archive is named by the archive and the entry);
    ``quiet``: no warnings (the caller reports the problems itself)."""
    from fmpy import read_model_description as fmpy_read
    from fmpy.model_description import ValidationError

    path = Path(path)
    shown = shown_as or str(path)
    if not path.exists():
        raise UvmsError(f"{shown}: no such FMU")
    try:
        check_archive(path)
        with zipfile.ZipFile(path) as zf:
            size = zf.getinfo("modelDescription.xml").file_size
            if size > MAX_XML_BYTES:
                raise UvmsError(f"{path}: modelDescription.xml unpacks to {size / 2**20:.0f} MiB, more than "
                                f"{MAX_XML_BYTES / 2**20:.0f} MiB")
            xml = zf.read("modelDescription.xml")
        root = parse_xml_safely(Path(f"{path}!modelDescription.xml"), xml)
    except KeyError:
        raise UvmsError(f"{shown}: not an FMU (no modelDescription.xml)") from None
    except (zipfile.BadZipFile, OSError) as exc:
        raise UvmsError(f"{shown}: modelDescription.xml cannot be read ({exc})") from None
    except UvmsError as exc:
        raise UvmsError(str(exc).replace(str(path), shown, 1)) from None
    structure = structure_problem(root, root.get("fmiVersion", ""))
    if structure is not None:
        raise UvmsError(f"{shown}: its model description cannot be read: {structure}")
    try:
        md = fmpy_read(str(path), validate=not lenient)
    except ValidationError as exc:
        n, first = len(exc.problems), one_line(exc.problems[0]).rstrip(".")
        raise UvmsError(f"{shown}: its model description has {n} problem{'s' if n > 1 else ''}, the first: "
                        f"{first}. Run with --lenient to load it anyway (by value reference, the problems as "
                        f"warnings).") from None
    except Exception as exc:
        raise UvmsError(f"{shown}: not a valid FMU model description ({one_line(exc)})") from None
    names, values = (name_problems(md), value_problems(md)) if not lenient else ([], [])
    if names or values:
        n, first = len(names) + len(values), (names + values)[0]
        how = "the names escaped, the problems as warnings" if names else "the problems as warnings"
        raise UvmsError(f"{shown}: its model description has {n} problem{'s' if n > 1 else ''}, the first: "
                        f"{first}. Run with --lenient to load it anyway ({how}).")
    if lenient and not quiet:
        for problem in model_description_problems(md, root):
            warn_once(shown, one_line(problem))
    if md.fmiVersion == "3.0":
        _array_starts(md, root)
    return md


def _array_starts(md, root) -> None:
    """FMI 3.0 String and Binary arrays give one <Start value=.../> per element; fmpy keeps the first."""
    starts = {v.get("name"): [s.get("value") for s in v.findall("Start")]
              for v in root.iterfind("ModelVariables/*") if v.tag in ("String", "Binary") and v.find("Dimension") is not None}
    for v in md.modelVariables:
        if starts.get(v.name):
            v.start = starts[v.name]


def model_name(path: Path) -> str | None:
    """The modelName of an FMU's model description, read without validating it (OSP names its
    extended model description ``<modelName>_OspModelDescription.xml``)."""
    try:
        with zipfile.ZipFile(path) as zf:
            xml = zf.read("modelDescription.xml")
    except (KeyError, zipfile.BadZipFile, OSError):
        return None
    return parse_xml_safely(Path(f"{path}!modelDescription.xml"), xml).get("modelName")
