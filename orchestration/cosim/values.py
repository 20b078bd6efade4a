"""FMI value types as the master moves them: every type of FMI 1.0/2.0 (Real, Integer, Boolean,
String, Enumeration) and FMI 3.0 (Float32/64, Int8...UInt64, Boolean, String, Binary, Enumeration),
each a ``Kind`` (a category and the numpy type of its values), how start values of each are read
from model descriptions and system files, and which connections between kinds are allowed.

Conversion rules (docs/systems.md, "Types and conversions"): a connection joins the same category,
or converts without loss of meaning -- an integer, enumeration or Boolean into a real (Boolean as
0/1), a Boolean into an integer, an integer into an enumeration and back, a real of one precision
into another; integers of different ranges are connected and checked at run time (a value out of
the input's range ends the run naming the connection). A linear transformation needs a real input.
Strings connect to strings and binaries to binaries only. Anything else is refused naming both ends.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Kind", "kind_of", "start_values", "coerce", "connection_problem", "EnumItem"]


@dataclass(frozen=True)
class Kind:
    """A value type: ``category`` one of real, integer, enumeration, boolean, string, binary;
    ``dtype`` the numpy type of its values in the master (object for strings and binaries)."""

    category: str
    dtype: np.dtype

    @property
    def numeric(self) -> bool:
        return self.category in ("real", "integer", "enumeration", "boolean")


def _k(category: str, dtype) -> Kind:
    return Kind(category, np.dtype(dtype))


# FMI type name -> Kind; FMI 1.0/2.0 Integer and Enumeration are 32-bit (fmi2Integer), FMI 3.0
# enumerations are got and set as Int64
KINDS_12 = {"Real": _k("real", np.float64), "Integer": _k("integer", np.int32), "Boolean": _k("boolean", np.bool_),
            "String": _k("string", object), "Enumeration": _k("enumeration", np.int32)}
KINDS_3 = {"Float64": _k("real", np.float64), "Float32": _k("real", np.float32),
           **{f"{s}Int{b}": _k("integer", f"{s.lower()}int{b}") for s in ("", "U") for b in (8, 16, 32, 64)},
           "Boolean": _k("boolean", np.bool_), "String": _k("string", object), "Binary": _k("binary", object),
           "Enumeration": _k("enumeration", np.int64)}


def kind_of(fmi_type: str, version: str) -> Kind | None:
    """The kind of an FMI variable type (None: not a value the master moves, e.g. FMI 3.0 Clock)."""
    return (KINDS_3 if version == "3.0" else KINDS_12).get(fmi_type)


class EnumItem(str):
    """An enumeration value given by its item name (SSP's ``ssv:Enumeration``), resolved against
    the variable's declared type when the start value is applied."""


def _parse_one(text: str, kind: Kind):
    if kind.category == "real":
        return float(text)
    if kind.category in ("integer", "enumeration"):
        return int(text)
    if kind.category == "boolean":
        if text.strip().lower() in ("true", "1"):
            return True
        if text.strip().lower() in ("false", "0"):
            return False
        raise ValueError(text)
    if kind.category == "binary":
        return bytes.fromhex(text.strip().removeprefix("0x"))
    return text


def start_values(text: str | list[str] | None, kind: Kind, size: int) -> list:
    """The ``size`` start values of a variable (an FMI 3.0 array has them separated by spaces;
    strings and binaries come as one value per <Start> element); None for each when absent or
    unreadable."""
    if text is None:
        return [None] * size
    try:
        if isinstance(text, list):  # FMI 3.0 String / Binary arrays: <Start value="..."/> per element
            values = [_parse_one(t, kind) for t in text]
        elif kind.category == "string":
            values = [text]
        else:
            values = [_parse_one(t, kind) for t in str(text).split()]
    except ValueError:
        return [None] * size
    if len(values) == 1 and size > 1:  # one start for every element
        values = values * size
    return values if len(values) == size else [None] * size


def coerce(value, kind: Kind, enum_items: dict[str, int] | None = None):
    """``value`` (from a system file: float, int, bool, str, bytes or EnumItem) as a value of
    ``kind``; ValueError with the reason when it does not fit."""
    c = kind.category
    if isinstance(value, EnumItem):
        if c != "enumeration":
            raise ValueError(f"the enumeration item {str(value)!r} given for a {_name(kind)} variable")
        if not enum_items or value not in enum_items:
            known = ", ".join(enum_items or {}) or "none declared"
            raise ValueError(f"no enumeration item {str(value)!r} (items: {known})")
        value = enum_items[value]
    if c == "real":
        if isinstance(value, (bool, str, bytes)):
            raise ValueError(f"{value!r} is not a number")
        return float(value)
    if c in ("integer", "enumeration"):
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if isinstance(value, (bool, str, bytes, float)):
            raise ValueError(f"{value!r} is not an integer")
        info = np.iinfo(kind.dtype)
        if not info.min <= value <= info.max:
            raise ValueError(f"{value} is out of the range of {kind.dtype} [{info.min}, {info.max}]")
        if c == "enumeration" and enum_items and value not in enum_items.values():
            items = ", ".join(f"{name} = {number}" for name, number in enum_items.items())
            raise ValueError(f"{value} is not an item of the enumeration ({items})")
        return int(value)
    if c == "boolean":
        if isinstance(value, bool):
            return value
        if isinstance(value, (int, float)) and value in (0, 1):
            return bool(value)
        raise ValueError(f"{value!r} is not a Boolean")
    if c == "string":
        if not isinstance(value, str):
            raise ValueError(f"{value!r} is not a string")
        return str(value)
    if not isinstance(value, bytes):
        raise ValueError(f"{value!r} is not binary data")
    return value


def _name(kind: Kind) -> str:
    return {"real": "real", "integer": "integer", "enumeration": "enumeration", "boolean": "Boolean",
            "string": "String", "binary": "Binary"}[kind.category]


# (output category, input category) pairs connected without a transformation
_ALLOWED = {("real", "real"), ("integer", "integer"), ("enumeration", "enumeration"), ("boolean", "boolean"),
            ("string", "string"), ("binary", "binary"),
            ("integer", "real"), ("enumeration", "real"), ("boolean", "real"),
            ("boolean", "integer"), ("integer", "enumeration"), ("enumeration", "integer")}


def connection_problem(out: Kind, inp: Kind, transformed: bool) -> str | None:
    """Why an output of kind ``out`` cannot feed an input of kind ``inp`` (None: it can)."""
    if (out.category, inp.category) not in _ALLOWED:
        return {("real", "integer"): "a real value has no implicit integer conversion",
                ("real", "enumeration"): "a real value has no implicit enumeration conversion",
                ("real", "boolean"): "a real value has no implicit Boolean conversion",
                ("integer", "boolean"): "an integer has no implicit Boolean conversion",
                }.get((out.category, inp.category), "these types do not convert")
    if transformed and (inp.category != "real" or not out.numeric):
        return "a linear transformation needs a numeric output and a real input"
    return None


def narrowing(out: Kind, inp: Kind) -> bool:
    """Whether an integer value of ``out`` may fall outside the range of ``inp`` (checked at run time)."""
    return inp.category in ("integer", "enumeration") and out.category in ("integer", "enumeration") and \
        not np.can_cast(out.dtype, inp.dtype, "safe")


def system_value(type_name: str, text: str | None):
    """A start value as a system file gives it (SSP ``ssv:<Type value=...>``, OSP ``<Type value=...>``):
    Real -> float (finite), Integer -> int, Boolean -> bool (true/false/1/0), String -> str,
    Enumeration -> the item's name (``EnumItem``) or its number, Binary -> bytes (hexadecimal);
    ValueError with the reason otherwise."""
    if text is None:
        raise ValueError("no value")
    if type_name == "Real":
        value = float(text)
        if not np.isfinite(value):
            raise ValueError(f"only finite real values are supported (got {text!r})")
        return value
    if type_name == "Integer":
        return int(text)
    if type_name == "Boolean":
        if text.strip().lower() in ("true", "1"):
            return True
        if text.strip().lower() in ("false", "0"):
            return False
        raise ValueError(f"{text!r} is not a Boolean (true, false, 1 or 0)")
    if type_name == "String":
        return text
    if type_name == "Enumeration":
        try:
            return int(text)
        except ValueError:
            return EnumItem(text)
    if type_name == "Binary":
        return bytes.fromhex(text)
    raise ValueError(f"{type_name} values are not supported")


def system_type(value) -> str:
    """The system-file type of a start value (the inverse of ``system_value``)."""
    if isinstance(value, EnumItem):
        return "Enumeration"
    if isinstance(value, bool):
        return "Boolean"
    if isinstance(value, int):
        return "Integer"
    if isinstance(value, str):
        return "String"
    if isinstance(value, bytes):
        return "Binary"
    return "Real"
