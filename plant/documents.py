"""Reading the project's TOML documents (vehicles, scenarios): syntax, JSON Schema and finiteness
checks with one-line errors naming the file and the field."""

from __future__ import annotations

import os
import re
import tomllib
from pathlib import Path
from typing import Callable

import jsonschema
import numpy as np

from uvms.common.text import MAX_DOCUMENT_BYTES, regular_file_problem, shown_name  # noqa: F401  (used by importers)

ErrorFactory = Callable[[str, str, str], Exception]  # (file, field, reason) -> the exception to raise


SHIPPED_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]{0,63}")  # the names of shipped documents (and of any document)


def names_a_file(name_or_path: str | Path) -> bool:
    """The one rule for a document argument (a vehicle, a scenario, ``extends``, ``--plant``): a
    ``Path``, or text with a ``/`` or ending in ``.toml``, is a file; any other text names a shipped
    document. So a file or folder called ``paper`` or ``aiauv`` in the working directory never shadows
    the shipped one: write ``./paper`` (or ``paper.toml``) for the file."""
    if isinstance(name_or_path, Path):
        return True
    text = str(name_or_path)
    return "/" in text or (os.sep in text) or text.endswith(".toml")


def read_toml(path: Path, error: ErrorFactory) -> dict:
    """The parsed document; a missing, unreadable or malformed file raises ``error``."""
    src = shown_name(path.name)
    problem = regular_file_problem(path)
    if problem is not None:
        raise error(shown_name(path) if problem == "does not exist" else src, "file", problem)
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise error(src, "syntax", str(exc)) from None
    except RecursionError:
        raise error(src, "syntax", "nested too deeply") from None
    except ValueError as exc:  # e.g. an integer of more digits than Python converts
        raise error(src, "syntax", " ".join(str(exc).split())[:160]) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error(src, "file", f"cannot be read ({exc})") from None


def check_document(doc: dict, schema: dict, src: str, error: ErrorFactory) -> None:
    """The most relevant schema violation, or the first inf/nan number, as one ``error``."""
    err = jsonschema.exceptions.best_match(jsonschema.Draft202012Validator(schema).iter_errors(doc))
    if err is not None:
        raise error(src, field_name(doc, err.absolute_path) or "(top level)", _short(err))
    bad = first_non_finite(doc)
    if bad is not None:
        raise error(src, field_name(doc, bad[0]), f"must be finite (got {bad[1]})")


def first_non_finite(node, path=()):
    """(path, value) of the first inf or nan number in a parsed TOML document (TOML allows them), or
    of an integer beyond the range of a float."""
    if isinstance(node, float) and not np.isfinite(node):
        return path, node
    if isinstance(node, int) and not isinstance(node, bool) and abs(node) > 1e300:
        return path, "an integer beyond the float range"
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for key, child in items:
        found = first_non_finite(child, path + (key,))
        if found is not None:
            return found
    return None


def field_name(doc: dict, path) -> str:
    """A readable field path: links[name=link3].mass rather than links.2.mass."""
    parts, node = [], doc
    for key in path:
        if isinstance(key, int):
            item = node[key] if isinstance(node, list) and key < len(node) else None
            label = item.get("name") if isinstance(item, dict) else None
            parts[-1] += f"[{label}]" if isinstance(label, str) else f"[{key}]"
            node = item
        else:
            parts.append(str(key))
            node = node.get(key) if isinstance(node, dict) else None
    return ".".join(parts)


def _brief(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _short(err: jsonschema.ValidationError) -> str:
    if err.validator == "oneOf":
        return f"{_brief(err.instance)} is not of an accepted form"
    if err.validator == "additionalProperties":
        return err.message.replace("Additional properties are not allowed", "unknown field(s)")
    return err.message
