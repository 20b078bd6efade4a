"""Safe reading of the zip archives the tool is handed (FMUs, .ssp): entries with absolute paths,
'..' components or symbolic links are refused, as are archives that unpack to more than a size
limit, before anything is written to disk; and XML is parsed with entity expansion and DTDs
refused (defusedxml)."""

from __future__ import annotations

import stat
import zipfile
from pathlib import Path, PurePosixPath

from uvms.plant.documents import regular_file_problem
from uvms.plant.errors import UvmsError

MAX_UNPACKED_BYTES = 4 * 2**30  # 4 GiB: far beyond any FMU of this project, short of filling a disk
MAX_ENTRIES = 100_000
MAX_XML_BYTES = 64 * 2**20  # a modelDescription.xml or system file: parsed in memory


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
        total += e.file_size
    if total > MAX_UNPACKED_BYTES:
        raise UvmsError(f"{path}: unpacks to {total / 2**30:.1f} GiB, more than the {MAX_UNPACKED_BYTES / 2**30:g} GiB limit")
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
        raise UvmsError(f"{path}: cannot be extracted ({exc})") from None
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


def read_model_description(path: Path):
    """fmpy's model description of an FMU, once the archive is checked and its modelDescription.xml
    has passed defusedxml (fmpy's own parser would expand entities)."""
    from fmpy import read_model_description as fmpy_read

    path = Path(path)
    if not path.exists():
        raise UvmsError(f"{path}: no such FMU")
    check_archive(path)
    try:
        with zipfile.ZipFile(path) as zf:
            size = zf.getinfo("modelDescription.xml").file_size
            if size > MAX_XML_BYTES:
                raise UvmsError(f"{path}: modelDescription.xml unpacks to {size / 2**20:.0f} MiB, more than "
                                f"{MAX_XML_BYTES / 2**20:.0f} MiB")
            xml = zf.read("modelDescription.xml")
    except KeyError:
        raise UvmsError(f"{path}: not an FMU (no modelDescription.xml)") from None
    except (zipfile.BadZipFile, OSError) as exc:
        raise UvmsError(f"{path}: modelDescription.xml cannot be read ({exc})") from None
    parse_xml_safely(Path(f"{path}!modelDescription.xml"), xml)
    try:
        return fmpy_read(str(path))
    except Exception as exc:
        raise UvmsError(f"{path}: not a valid FMU model description ({' '.join(str(exc).split())[:160]})") from None
