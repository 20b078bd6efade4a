"""FMI calls: one co-simulation FMU instance, of FMI 1.0, 2.0 or 3.0, behind one small interface.

fmpy's ``FMU1Slave``, ``FMU2Slave`` and ``FMU3Slave`` do the calls; this module hides their
differences from the master (orchestration.cosim.master): the life cycle (FMI 1.0 has no initialisation
mode, FMI 3.0 takes the start time in ``enterInitializationMode``), batched real-valued get/set through
preallocated buffers (``Port``), FMI 3.0 arrays seen element by element as ``name[k]`` (the names of
FMI 2.0 array elements, so connections read the same across versions), and statuses: an error names
the component, the FMI function, the time and the FMU's own last message; a discarded step asks the
FMU whether it wants the simulation to end (``Terminated``).
"""

from __future__ import annotations

import ctypes
import logging
import math
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
from fmpy.fmi1 import FMICallException

from uvms.plant.errors import UvmsError

from .archives import read_model_description, safe_extract

log = logging.getLogger(__name__)

REAL_TYPES = {"Real", "Float64"}
DISCARD = 2


class CosimError(UvmsError):
    """A component failed: the message names the component and the time."""


class Terminated(Exception):
    """A component asked to end the simulation (fmi2Terminated, fmi3 terminateSimulation)."""

    def __init__(self, component: str, t: float):
        super().__init__(f"{component} ended the simulation at t = {t:g} s")
        self.component, self.t = component, t


@dataclass(frozen=True)
class Variable:
    """One real-valued element as the master sees it: ``name`` or ``name[k]`` for FMI 3.0 arrays."""

    name: str
    vr: int
    offset: int  # index of the element in its FMI 3.0 array (0 for scalars)
    size: int  # number of elements behind ``vr``
    causality: str
    type: str
    unit: str | None
    start: float | None


MAX_ELEMENTS = 1_000_000  # variables and array elements of one FMU the master will handle


def variables(md) -> dict[str, Variable]:
    """The variables of a model description by element name (FMI 3.0 arrays expanded, 1-based)."""
    out = {}
    total = sum(math.prod(getattr(v, "shape", ()) or (1,)) for v in md.modelVariables)
    if total > MAX_ELEMENTS:
        raise CosimError(f"{md.modelName}: {total} variables and array elements, more than the {MAX_ELEMENTS} "
                         f"this master handles")
    for v in md.modelVariables:
        unit = v.unit or (v.declaredType.unit if getattr(v, "declaredType", None) is not None else None)
        shape = getattr(v, "shape", ()) or ()
        size = int(np.prod(shape)) if shape else 1
        starts = _starts(v.start, size)
        if shape:
            for k in range(size):
                name = f"{v.name}[{k + 1}]"
                out[name] = Variable(name, v.valueReference, k, size, v.causality, v.type, unit, starts[k])
        else:
            out[v.name] = Variable(v.name, v.valueReference, 0, 1, v.causality, v.type, unit, starts[0])
    return out


def _starts(text, size: int) -> list[float | None]:
    try:
        values = [float(s) for s in str(text).split()] if text is not None else []
    except ValueError:  # a String or Boolean start
        values = []
    return values if len(values) == size else [None] * size


@dataclass
class Port:
    """One batched get or set of real values of a component, through preallocated buffers:
    ``values`` holds them in the order of ``names``."""

    names: list[str]
    values: np.ndarray
    read: Callable[[], None]
    write: Callable[[], None]


@dataclass
class Component:
    """One co-simulation FMU instance; ``rate``: it steps every ``rate`` base steps (multi-rate)."""

    name: str
    path: Path
    rate: int = 1
    md: object = None
    fmu: object = None
    vars: dict[str, Variable] = field(default_factory=dict)
    version: str = ""
    last_message: str = ""
    time: float = 0.0  # the communication point of the current call (for error messages)
    _initialized: bool = False
    _error: int = 0  # the worst status an FMI call returned (3 error, 4 fatal)

    def load(self) -> None:
        if not Path(self.path).is_file():
            raise CosimError(f"{self.path}: no such FMU (component {self.name!r})")
        self.md = read_model_description(self.path)
        self.version = self.md.fmiVersion
        if self.md.coSimulation is None:
            raise CosimError(f"{self.path}: not a co-simulation FMU (model exchange only)")
        if self.version not in ("1.0", "2.0", "3.0"):
            raise CosimError(f"{self.path}: FMI version {self.version} is not supported (1.0, 2.0, 3.0)")
        self.vars = variables(self.md)
        self._unzipped = Path(tempfile.mkdtemp(prefix=f"uvms-{self.name}-"))  # removed by close(), whatever happens
        safe_extract(self.path, self._unzipped)
        unzipped = str(self._unzipped)
        kwargs = dict(guid=self.md.guid, unzipDirectory=unzipped, instanceName=self.name,
                      modelIdentifier=self.md.coSimulation.modelIdentifier)
        if self.version == "1.0":
            from fmpy.fmi1 import FMU1Slave
            self.fmu = self.call("load", 0.0, lambda: FMU1Slave(**kwargs))
            _fmi1_status_checked(self.fmu)
            _LISTENERS[self.name] = self
            self.call("fmiInstantiateSlave", 0.0, lambda: self.fmu.instantiate(functions=_callbacks("1.0")))
        elif self.version == "2.0":
            from fmpy.fmi2 import FMU2Slave
            self.fmu = self.call("load", 0.0, lambda: FMU2Slave(**kwargs))
            _LISTENERS[self.name] = self
            self.call("fmi2Instantiate", 0.0, lambda: self.fmu.instantiate(callbacks=_callbacks("2.0")))
        else:
            from fmpy.fmi3 import FMU3Slave
            kwargs["guid"] = self.md.guid or getattr(self.md, "instantiationToken", None)
            self.fmu = self.call("load", 0.0, lambda: FMU3Slave(**kwargs))
            self.call("fmi3InstantiateCoSimulation", 0.0, lambda: self.fmu.instantiate(logMessage=self._log_fmi3))
        if not getattr(self.fmu, "component", None):
            raise CosimError(f"{self.name}: the FMU refused to instantiate ({self.last_message or 'no message'})")
        self._component = self.fmu.component
        if self.version != "3.0":
            self._do_step = self._raw("fmi1DoStep" if self.version == "1.0" else "fmi2DoStep")

    # -- the FMU's log messages go to logging; the last warning or error goes into error messages
    def _log_fmi3(self, environment, status, category, message) -> None:
        self._note(status, message)

    def _note(self, status: int, message: bytes) -> None:
        text = " ".join((message or b"").decode("utf-8", "replace").split())
        if status >= 1:
            self.last_message = text
        # a discard or an error message goes into the error the master raises: logged at info only
        log.log({0: logging.DEBUG, 1: logging.WARNING}.get(status, logging.INFO), "%s: %s", self.name, text)

    def call(self, what: str, t: float, fn: Callable):
        try:
            return fn()
        except FMICallException as exc:
            self._error = max(self._error, exc.status)
            detail = self.last_message or " ".join(str(exc).split())
            raise CosimError(f"{self.name}: {what} failed at t = {t:g} s ({detail})") from None
        except Exception as exc:  # fmpy raises plain Exceptions too (no binary for this platform, ...)
            detail = self.last_message or " ".join(str(exc).split())
            raise CosimError(f"{self.name}: {what} failed at t = {t:g} s ({detail})") from None

    # -- life cycle
    def enter_initialization(self, start: float, stop: float) -> None:
        if self.version == "2.0":
            self.call("fmi2SetupExperiment", start, lambda: self.fmu.setupExperiment(startTime=start, stopTime=stop))
            self.call("fmi2EnterInitializationMode", start, self.fmu.enterInitializationMode)
        elif self.version == "3.0":
            self.call("fmi3EnterInitializationMode", start,
                      lambda: self.fmu.enterInitializationMode(startTime=start, stopTime=stop))
        self._start, self._stop = start, stop

    def exit_initialization(self) -> None:
        """FMI 1.0: fmiInitializeSlave (after the start values, before any output is read)."""
        what = {"1.0": "fmiInitializeSlave", "2.0": "fmi2ExitInitializationMode", "3.0": "fmi3ExitInitializationMode"}
        fn = (lambda: self.fmu.initialize(tStart=self._start, stopTime=self._stop)) if self.version == "1.0" \
            else self.fmu.exitInitializationMode
        self.call(what[self.version], self._start, fn)
        self._initialized = True

    def step(self, t: float, h: float) -> None:
        """One doStep from t over h. A discarded step is an error, unless the FMU says it has
        terminated (then ``Terminated``): a fixed-step master cannot redo a step."""
        if self.version == "3.0":
            try:
                _, terminate, _, _ = self.fmu.doStep(t, h)
            except FMICallException as exc:
                self._step_failed(t, h, exc.status)
            if terminate:
                raise Terminated(self.name, t + h)
            return
        status = self._do_step(self._component, t, h, 1)
        if status > 1:
            self._step_failed(t, h, status)

    def _step_failed(self, t: float, h: float, status: int) -> None:
        self._error = max(self._error, status)
        if status == DISCARD and self._terminated():
            raise Terminated(self.name, t)
        detail = self.last_message or f"status {status}"
        if status == DISCARD:
            raise CosimError(f"{self.name}: discarded the step from t = {t:g} s over {h:g} s ({detail}); "
                             f"a fixed-step master cannot redo it (try a smaller --step)")
        raise CosimError(f"{self.name}: doStep failed at t = {t:g} s ({detail})")

    def _raw(self, name: str):
        """fmpy's ctypes function ``name`` itself, its status checked by the caller (the hot path:
        no Python wrapper per call); fmpy's wrapper if fmpy does not expose it."""
        fn = getattr(self.fmu, "_functions", {}).get(name)
        if fn is not None and fn.restype is ctypes.c_int:
            return fn
        wrapper = getattr(self.fmu, name)

        def checked(*args):
            try:
                wrapper(*args)
                return 0
            except FMICallException as exc:
                return exc.status
        return checked

    def _failed(self, what: str, status: int) -> None:
        self._error = max(self._error, status)
        detail = self.last_message or f"status {status}"
        raise CosimError(f"{self.name}: {what} failed at t = {self.time:g} s ({detail})")

    def _terminated(self) -> bool:
        """FMI 2.0's fmi2GetBooleanStatus(fmi2Terminated) (FMI 1.0 has no such status)."""
        if self.version != "2.0":
            return False
        try:
            return bool(self.fmu.getBooleanStatus(3))  # fmi2Terminated = 3
        except Exception:
            return False

    def close(self) -> None:
        """Terminate and free the instance, whatever state it is in."""
        if self.fmu is not None and getattr(self.fmu, "component", None):
            # fmiTerminate only in a state that allows it; no call at all after fmiFatal (FMI 2.0, 4.2.4)
            calls = ([self.fmu.terminate] if self._initialized and self._error < 3 else []) + \
                    ([self.fmu.freeInstance] if self._error < 4 else [])
            for fn in calls:
                try:
                    fn()
                except Exception:  # already failed: free what can be freed
                    pass
        elif self.fmu is not None:
            try:
                self.fmu.freeLibrary()
            except Exception:
                pass
        self.fmu = None
        if _LISTENERS.get(self.name) is self:
            del _LISTENERS[self.name]
        if getattr(self, "_unzipped", None) is not None:
            shutil.rmtree(self._unzipped, ignore_errors=True)
            self._unzipped = None

    # -- values
    def port(self, names: list[str]) -> Port:
        """A batched get/set of the real elements ``names``."""
        for n in names:
            v = self.vars[n]
            if v.type not in REAL_TYPES:
                raise CosimError(f"{self.name}.{n}: type {v.type}: only real variables can be connected")
        if self.version in ("1.0", "2.0"):
            return self._port12(names)
        return self._port3(names)

    def _port12(self, names: list[str]) -> Port:
        n = len(names)
        vr = (ctypes.c_uint * n)(*[self.vars[k].vr for k in names])
        buffer = (ctypes.c_double * n)()
        values = np.ctypeslib.as_array(buffer) if n else np.zeros(0)
        prefix = "fmi1" if self.version == "1.0" else "fmi2"
        get, put = self._raw(f"{prefix}GetReal"), self._raw(f"{prefix}SetReal")
        component = self._component

        def read():
            status = get(component, vr, n, buffer) if n else 0
            if status > 1:
                self._failed(f"{prefix}GetReal", status)

        def write():
            status = put(component, vr, n, buffer) if n else 0
            if status > 1:
                self._failed(f"{prefix}SetReal", status)
        return Port(names, values, read, write)

    def _port3(self, names: list[str]) -> Port:
        """FMI 3.0: whole arrays are got and set; the elements not named keep their start values."""
        refs = list(dict.fromkeys(self.vars[k].vr for k in names))
        sizes = {self.vars[k].vr: self.vars[k].size for k in names}
        first = dict(zip(refs, np.cumsum([0] + [sizes[r] for r in refs])[:-1]))
        total = int(sum(sizes.values()))
        vr = (ctypes.c_uint * len(refs))(*refs)
        buffer = (ctypes.c_double * total)()
        whole = np.ctypeslib.as_array(buffer) if total else np.zeros(0)
        for v in self.vars.values():
            if v.vr in first and v.start is not None:
                whole[first[v.vr] + v.offset] = v.start
        index = np.array([first[self.vars[k].vr] + self.vars[k].offset for k in names], dtype=int)
        values = np.zeros(len(names))

        get, put, component = self._raw("fmi3GetFloat64"), self._raw("fmi3SetFloat64"), self._component

        def read():
            if names:
                status = get(component, vr, len(refs), buffer, total)
                if status > 1:
                    self._failed("fmi3GetFloat64", status)
                values[:] = whole[index]

        def write():
            if names:
                whole[index] = values
                status = put(component, vr, len(refs), buffer, total)
                if status > 1:
                    self._failed("fmi3SetFloat64", status)
        return Port(names, values, read, write)

    def set_start_values(self, values: dict[str, float]) -> None:
        unknown = [n for n in values if n not in self.vars]
        if unknown:
            raise CosimError(f"{self.name}: start value for {unknown[0]!r}: no such variable")
        port = self.port(list(values))
        port.values[:] = list(values.values())
        port.write()


def _fmi1_status_checked(fmu) -> None:
    """fmpy 0.3 declares some FMI 1.0 functions (fmiInitializeSlave, fmiDoStep, ...) as returning a
    string, so a non-OK status is read as a pointer and crashes the process. Every FMI 1.0 function
    but the version queries returns fmiStatus: declared so, fmpy checks it (FMICallException)."""
    for name, fn in getattr(fmu, "_functions", {}).items():
        if fn.restype is ctypes.c_char_p and name not in ("fmi1GetVersion", "fmi1GetTypesPlatform"):
            fn.restype = ctypes.c_int


_LISTENERS: dict[str, Component] = {}  # instance name -> the component its FMI 1.0/2.0 messages are for
_CALLBACKS: dict[str, object] = {}


def _fmi12_logger(component, instance_name: bytes, status: int, category: bytes, message: bytes) -> None:
    name = (instance_name or b"").decode("utf-8", "replace")
    listener = _LISTENERS.get(name)
    if listener is not None:
        listener._note(status, message)
    else:
        log.log(logging.WARNING if status >= 1 else logging.DEBUG, "%s: %s", name,
                (message or b"").decode("utf-8", "replace"))


def _callbacks(version: str):
    """The FMI 1.0 / 2.0 callback structures, made once per process and kept alive: fmpy's native
    logger proxy (which formats the variadic message) holds on to the Python logger it was given,
    so a per-instance logger freed with its instance would be called after it is gone."""
    if version not in _CALLBACKS:
        from fmpy.logging import addLoggerProxy
        if version == "1.0":
            from fmpy.fmi1 import defaultCallbacks as d, fmi1CallbackFunctions as Functions
            from fmpy.fmi1 import fmi1CallbackLoggerTYPE as Logger
        else:
            from fmpy.fmi2 import defaultCallbacks as d, fmi2CallbackFunctions as Functions
            from fmpy.fmi2 import fmi2CallbackLoggerTYPE as Logger
        callbacks = Functions()
        callbacks.logger = Logger(_fmi12_logger)
        callbacks.allocateMemory, callbacks.freeMemory = d.allocateMemory, d.freeMemory
        addLoggerProxy(ctypes.byref(callbacks))
        _CALLBACKS[version] = (callbacks, callbacks.logger)
    return _CALLBACKS[version][0]
