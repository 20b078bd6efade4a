"""The compiled core (C11 sources in plant/core, controller/core and orchestration/cosim/core) as one
ctypes library.

``pip install`` compiles the sources into ``plant/_core*.so`` (``setup.py``: the extension is named
``uvms.plant._core``); this loader finds it by path, beside the ``plant`` folder next to this one (as in
the source tree, an installed ``uvms`` and an FMU's carried code), so that the FMI engine
(orchestration/cosim) loads the core without importing uvms.plant. An FMU that carries the core names
its own copy with ``UVMS_CORE_LIBRARY``. Standard library only (the arrays are numpy's, used through
their ``flags`` and ``ctypes`` attributes). Calls go through ctypes with the
argument types declared once (``declare``) and the arrays' addresses taken once, where the arrays are
allocated (``address``), so that a call costs well under a microsecond of marshalling.
"""

from __future__ import annotations

import ctypes
import importlib.machinery
import os
from pathlib import Path

from typing import TYPE_CHECKING

from .errors import UvmsError

if TYPE_CHECKING:
    import numpy as np

ABI = 1  # UVMS_CORE_ABI in plant/core/uvms_core.h
LIBRARY_ENV = "UVMS_CORE_LIBRARY"

_lib: ctypes.CDLL | None = None
_pylib: ctypes.PyDLL | None = None


def library_path() -> Path:
    """The shared library to load: $UVMS_CORE_LIBRARY, else the one pip built in the plant folder."""
    if os.environ.get(LIBRARY_ENV):
        return Path(os.environ[LIBRARY_ENV])
    here = Path(__file__).resolve().parent.parent / "plant"
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        candidate = here / f"_core{suffix}"
        if candidate.is_file():
            return candidate
    raise UvmsError(f"{here}: the compiled core (_core*.so) is not built; run `pip install -e .` (or `make setup`)")


def lib() -> ctypes.CDLL:
    """The loaded core (loaded once per process), its ABI checked against this module's."""
    global _lib
    if _lib is None:
        path = library_path()
        try:
            loaded = ctypes.CDLL(str(path))
        except OSError as exc:
            raise UvmsError(f"{path}: cannot load the compiled core ({exc})") from None
        loaded.uvms_core_abi.restype = ctypes.c_int
        found = loaded.uvms_core_abi()
        if found != ABI:
            raise UvmsError(f"{path}: compiled core ABI {found}, expected {ABI}; rebuild with `pip install -e .`")
        _lib = loaded
    return _lib


def declare(name: str, argtypes: list, restype=ctypes.c_int, gil: bool = False):
    """The core's function ``name`` with its C signature declared (ctypes then converts no more than it must).
    ``gil``: called with the GIL held (ctypes.PyDLL), for functions on scratch shared between threads and
    short enough that releasing the GIL would cost more than it frees."""
    global _pylib
    if gil and _pylib is None:
        _pylib = ctypes.PyDLL(lib()._name)
    fn = (_pylib if gil else lib())[name]  # a function object of its own (its argtypes are not shared)
    if argtypes is not None:  # None: undeclared, the caller passes ctypes objects (no conversion per call)
        fn.argtypes = argtypes
    fn.restype = restype
    return fn


def address(array: np.ndarray) -> int:
    """The data address of a C-contiguous array, taken once where the array is allocated."""
    if not array.flags.c_contiguous:
        raise ValueError("the core takes C-contiguous arrays only")
    return array.ctypes.data
