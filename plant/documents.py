"""Reading the project's TOML documents (vehicles, scenarios): syntax, JSON Schema and finiteness
checks with one-line errors naming the file and the field."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Callable

import jsonschema
import numpy as np

ErrorFactory = Callable[[str, str, str], Exception]  # (file, field, reason) -> the exception to raise


def read_toml(path: Path, error: ErrorFactory) -> dict:
    """The parsed document; a missing, unreadable or malformed file raises ``error``."""
    src = path.name
    if not path.exists():
        raise error(str(path), "file", "does not exist")
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise error(src, "syntax", str(exc)) from None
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
    """(path, value) of the first inf or nan number in a parsed TOML document (TOML allows them)."""
    if isinstance(node, float) and not np.isfinite(node):
        return path, node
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
