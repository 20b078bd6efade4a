"""FMI calls: one co-simulation FMU instance, of FMI 1.0, 2.0 or 3.0, behind one small interface.

fmpy's ``FMU1Slave``, ``FMU2Slave`` and ``FMU3Slave`` do the calls; this module hides their
differences from the master (orchestration.cosim.master): the life cycle (FMI 1.0 has no
initialisation mode, FMI 3.0 takes the start time in ``enterInitializationMode``), batched get/set
of every variable type through preallocated buffers (a ``Port`` of one ``Block`` per FMI type, each
one fmiGet<Type>/fmiSet<Type> call), FMI 3.0 arrays seen element by element as ``name[k]`` (the
names of FMI 2.0 array elements, so connections read the same across versions), and statuses: an
error names the component, the FMI function, the time and the FMU's own last message; a status
outside the FMI enumeration (a negative value, say) is an error too, as if fatal: the functions'
results are read as unsigned, so every value but OK and Warning fails the check; a discarded
step asks the FMU whether it wants the simulation to end (``Terminated``); FMI 3.0's
``terminateSimulation`` is noted (``terminate_at``) so that the master records the values the FMU
ended with. Before each call the component says which call it is in (``guard.HERE``), for the
watchdog of ``--step-timeout`` and for an FMU that ends the process.
"""

from __future__ import annotations

import ctypes
import logging
import math
import re
import shutil
import tempfile
import zipfile
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Callable

import numpy as np
from fmpy.fmi1 import FMICallException

from uvms.common.errors import UvmsError

from .archives import one_line, printable, read_model_description, safe_extract
from .guard import HERE, CallSite
from .values import Kind, coerce, kind_of, start_values

log = logging.getLogger(__name__)

DISCARD = 2
FATAL = 4
STATUSES = {"1.0": ("fmiOK", "fmiWarning", "fmiDiscard", "fmiError", "fmiFatal", "fmiPending"),
            "2.0": ("fmi2OK", "fmi2Warning", "fmi2Discard", "fmi2Error", "fmi2Fatal", "fmi2Pending"),
            "3.0": ("fmi3OK", "fmi3Warning", "fmi3Discard", "fmi3Error", "fmi3Fatal")}


def invalid_status(status: int, version: str) -> str | None:
    """What a status outside the FMI enumeration of ``version`` is, for a message (None: a valid one)."""
    names = STATUSES.get(version, STATUSES["2.0"])
    if 0 <= status < len(names):
        return None
    signed = ctypes.c_int32(status & 0xFFFFFFFF).value
    return f"it returned {signed}, which is not an {names[0][:-2]}Status (0 to {len(names) - 1})"


class CosimError(UvmsError):
    """A component failed: the message names the component and the time."""


class Terminated(Exception):
    """A component asked to end the simulation at ``t`` (fmi2Terminated after a discarded step)."""

    def __init__(self, component: str, t: float):
        super().__init__(f"{component} ended the simulation at t = {t:g} s")
        self.component, self.t = component, t


@dataclass(frozen=True)
class Variable:
    """One element as the master sees it: ``name`` or ``name[k]`` for FMI 3.0 arrays; ``type`` its
    FMI type name (Real, Integer, Float32, ...), ``kind`` how its values move (None: a Clock)."""

    name: str
    vr: int
    offset: int  # index of the element in its FMI 3.0 array (0 for scalars)
    size: int  # number of elements behind ``vr``
    causality: str
    type: str
    unit: str | None
    start: object  # the start value, of the variable's kind (None: none given)
    kind: Kind | None = None
    items: dict[str, int] | None = None  # an enumeration's items by name


MAX_ELEMENTS = 1_000_000  # variables and array elements of one FMU the master will handle


def variables(md) -> dict[str, Variable]:
    """The variables of a model description by element name (FMI 3.0 arrays expanded, 1-based).
    A name declared twice (a defect only ``--lenient`` loads) means its first declaration; later
    ones are named ``<name> (vr <value reference>)``. A name with a control character (FMI forbids
    CR, LF and TAB; only ``--lenient`` loads it) is known with the character escaped (``a\\nb``)."""
    out = {}
    total = sum(math.prod(getattr(v, "shape", ()) or (1,)) for v in md.modelVariables)
    if total > MAX_ELEMENTS:
        raise CosimError(f"{printable(md.modelName)}: {total} variables and array elements, more than the {MAX_ELEMENTS} "
                         f"this master handles")
    for v in md.modelVariables:
        declared = getattr(v, "declaredType", None)
        unit = v.unit or (declared.unit if declared is not None else None)
        kind = kind_of(v.type, md.fmiVersion)
        shape = getattr(v, "shape", ()) or ()
        size = int(np.prod(shape)) if shape else 1
        starts = start_values(v.start, kind, size) if kind is not None else [None] * size
        items = _items(declared) if v.type == "Enumeration" else None
        name = printable(v.name)
        if name in out or f"{name}[1]" in out:
            if out.get(name, out.get(f"{name}[1]")).vr == v.valueReference:
                continue  # the same variable declared twice
            name = f"{printable(v.name)} (vr {v.valueReference})"
        if shape:
            for k in range(size):
                element = f"{name}[{k + 1}]"
                out[element] = Variable(element, v.valueReference, k, size, v.causality, v.type, unit, starts[k],
                                        kind, items)
        else:
            out[name] = Variable(name, v.valueReference, 0, 1, v.causality, v.type, unit, starts[0], kind, items)
    return out


def _items(declared) -> dict[str, int] | None:
    if declared is None or not getattr(declared, "items", None):
        return None
    return {item.name: int(item.value) if item.value is not None else k + 1 for k, item in enumerate(declared.items)}


def refusal(md) -> str | None:
    """Why ``run`` will not run an FMU of this model description (None: it will)."""
    if md.fmiVersion not in ("1.0", "2.0", "3.0"):
        return f"FMI version {md.fmiVersion} is not supported (1.0, 2.0, 3.0)"
    if md.coSimulation is not None:
        return None
    if getattr(md, "scheduledExecution", None) is not None:
        return ("an FMI 3.0 scheduled-execution FMU (no CoSimulation interface): its model partitions run when a "
                "scheduler activates their clocks, which this fixed-step co-simulation master does not do")
    return "not a co-simulation FMU (model exchange only)"


def binary_problem(path: Path, md) -> str | None:
    """Whether the FMU has a binary for this platform (the one fmpy would load)."""
    import fmpy

    platform = fmpy.platform_tuple if md.fmiVersion == "3.0" else fmpy.platform
    identifier = md.coSimulation.modelIdentifier
    entry = f"binaries/{platform}/{identifier}{fmpy.sharedLibraryExtension}"
    with zipfile.ZipFile(path) as zf:
        if entry not in zf.namelist():
            return f"no binary for this platform ({entry} is not in the archive)"
    return None


def acceptance(path: Path, lenient: bool = False) -> str | None:
    """Why ``run`` (with ``lenient``) would refuse the FMU at ``path``; None if it would accept it."""
    try:
        md = read_model_description(path, lenient=lenient)
    except UvmsError as exc:
        return str(exc).removeprefix(f"{path}: ")
    return refusal(md) or binary_problem(Path(path), md)


# ------------------------------------------------------------------------------------------------
# batched get/set
# ------------------------------------------------------------------------------------------------

@dataclass
class Block:
    """One batched get or set of one FMI type: ``values`` holds the elements ``names`` in order (a
    numpy array viewing the C buffer, or a list for strings and binaries)."""

    names: list[str]
    kind: Kind
    values: object
    read: Callable[[], None]
    write: Callable[[], None]
    buffer: object = None  # the C buffer ``values`` views, when it does (element access without numpy)
    get_call: Callable[[], int] | None = None  # the C get / set itself, returning the status (the hot path
    set_call: Callable[[], int] | None = None  # checks it); None where the block does more than one call
    functions: tuple[str, str] = ("", "")  # the FMI functions' names, for messages
    c_call: tuple | None = None  # FMI 1.0/2.0 Reals: (get, set, value references, count, buffer) as addresses
    sites: tuple = (None, None)  # the get and the set as guard.CallSites (entered before the inline calls)

    def failed(self, component: "Component", which: int, status: int) -> None:
        component._failed(self.functions[which], status)


@dataclass
class Port:
    """A batched get or set of any elements of a component: one ``Block`` per FMI type, and where
    each name is (block index, index in the block)."""

    names: list[str]
    blocks: list[Block]
    where: dict[str, tuple[int, int]]
    read: Callable[[], None]
    write: Callable[[], None]

    @property
    def values(self) -> np.ndarray:
        """The values of a single-block numeric port (the common all-real case)."""
        return self.blocks[0].values if self.blocks else np.zeros(0)


# FMI type -> (function suffix, ctypes element type) per FMI version
_C12 = {"Real": ("Real", ctypes.c_double), "Integer": ("Integer", ctypes.c_int),
        "Enumeration": ("Integer", ctypes.c_int), "String": ("String", ctypes.c_char_p)}
_C3 = {"Float64": ctypes.c_double, "Float32": ctypes.c_float, "Int8": ctypes.c_int8, "UInt8": ctypes.c_uint8,
       "Int16": ctypes.c_int16, "UInt16": ctypes.c_uint16, "Int32": ctypes.c_int32, "UInt32": ctypes.c_uint32,
       "Int64": ctypes.c_int64, "UInt64": ctypes.c_uint64, "Boolean": ctypes.c_bool, "String": ctypes.c_char_p,
       "Enumeration": ctypes.c_int64}


def _view(buffer, ctype) -> np.ndarray:
    """A numpy array over a ctypes buffer (fmi1Boolean is a char: viewed as bytes 0/1)."""
    if ctype is ctypes.c_char:
        return np.frombuffer(buffer, dtype=np.uint8)
    return np.ctypeslib.as_array(buffer)


def _decode(raw) -> str | None:
    """A string an FMU gave, which FMI says is UTF-8: one that is not is refused, not repaired with
    U+FFFD (UnicodeDecodeError; the block names the variable)."""
    return raw.decode("utf-8") if raw is not None else None


def _decoded(component: str, names: list[str], raws, now: Callable[[], float]) -> list[str | None]:
    try:
        return [_decode(b) for b in raws]
    except UnicodeDecodeError:
        k = next(i for i, b in enumerate(raws) if b is not None and not _utf8(b))
        raise CosimError(f"{component}: output {names[k]} at t = {now():g} s: the string {raws[k][:40]!r} is not valid "
                         f"UTF-8") from None


def _utf8(raw: bytes) -> bool:
    try:
        raw.decode("utf-8")
        return True
    except UnicodeDecodeError:
        return False


@dataclass
class Component:
    """One co-simulation FMU instance; ``rate``: it steps every ``rate`` base steps (multi-rate);
    ``shown``: how messages name its FMU (``archive.ssp!resources/x.fmu`` for an extracted one)."""

    name: str
    path: Path
    rate: int = 1
    lenient: bool = False
    shown: str | None = None
    md: object = None
    fmu: object = None
    vars: dict[str, Variable] = field(default_factory=dict)
    version: str = ""
    last_message: str = ""
    time: float = 0.0  # the communication point of the current call (for error messages)
    terminate_at: float | None = None  # FMI 3.0: the FMU asked to end the simulation here
    _bound: dict = field(default_factory=dict)  # the start values set, by element name
    _held: tuple | None = None  # a discard or error message not yet reported (status, text)
    handle_address: int = 0  # the instance and its doStep as addresses (orchestration.cosim.batch)
    step_address: int | None = None
    _initialized: bool = False
    _error: int = 0  # the worst status an FMI call returned (3 error, 4 fatal)

    def load(self) -> None:
        shown = self.shown or str(self.path)
        if not Path(self.path).is_file():
            raise CosimError(f"{shown}: no such FMU (component {self.name!r})")
        try:
            self.md = read_model_description(self.path, lenient=self.lenient, shown_as=shown)
        except UvmsError as exc:
            raise CosimError(str(exc)) from None
        self.version = self.md.fmiVersion
        reason = refusal(self.md)
        if reason is not None:
            raise CosimError(f"{shown}: {reason}")
        self.vars = variables(self.md)
        # removed by close(), whatever happens; named after the component as far as that is a safe file name
        self._unzipped = Path(tempfile.mkdtemp(prefix=f"uvms-{_file_name_part(self.name)}-"))
        safe_extract(self.path, self._unzipped)
        unzipped = str(self._unzipped)
        kwargs = dict(guid=self.md.guid, unzipDirectory=unzipped, instanceName=self.name,
                      modelIdentifier=self.md.coSimulation.modelIdentifier)
        logging_on = log.isEnabledFor(logging.INFO)  # -v: the FMU's own information messages too
        if self.version == "1.0":
            from fmpy.fmi1 import FMU1Slave
            self.fmu = self.call("load", 0.0, lambda: FMU1Slave(**kwargs))
            _statuses_checked(self.fmu)
            _LISTENERS[self.name] = self
            self.call("fmiInstantiateSlave", 0.0,
                      lambda: self.fmu.instantiate(functions=_callbacks("1.0"), loggingOn=logging_on))
        elif self.version == "2.0":
            from fmpy.fmi2 import FMU2Slave
            self.fmu = self.call("load", 0.0, lambda: FMU2Slave(**kwargs))
            _statuses_checked(self.fmu)
            _LISTENERS[self.name] = self
            self.call("fmi2Instantiate", 0.0,
                      lambda: self.fmu.instantiate(callbacks=_callbacks("2.0"), loggingOn=logging_on))
        else:
            from fmpy.fmi3 import FMU3Slave
            kwargs["guid"] = self.md.guid or getattr(self.md, "instantiationToken", None)
            self.fmu = self.call("load", 0.0, lambda: FMU3Slave(**kwargs))
            _statuses_checked(self.fmu)
            self.call("fmi3InstantiateCoSimulation", 0.0,
                      lambda: self.fmu.instantiate(loggingOn=logging_on, logMessage=self._log_fmi3))
        if not getattr(self.fmu, "component", None):
            raise CosimError(f"{self.name}: the FMU refused to instantiate ({self._detail('no message')})")
        self._component = self.fmu.component
        # the hot path's arguments, made once: ctypes objects passed as they are (no conversion per call)
        self._handle = ctypes.c_void_p(self._component)
        self._t, self._h = ctypes.c_double(), ctypes.c_double()
        self._do_step_name = {"1.0": "fmiDoStep", "2.0": "fmi2DoStep", "3.0": "fmi3DoStep"}[self.version]
        self._do_step = self._raw({"1.0": "fmi1DoStep", "2.0": "fmi2DoStep", "3.0": "fmi3DoStep"}[self.version])
        self.step = self._prepared_step()
        self.handle_address, self.step_address = self._component or 0, _address(self._do_step) or None

    # -- the FMU's log messages go to logging (warnings and above shown by default, the rest with -v);
    #    the last warning or error also goes into the error messages
    def _log_fmi3(self, environment, status, category, message) -> None:
        self._note(status, message)

    def _note(self, status: int, message: bytes) -> None:
        """Information (with -v) and warnings are logged as they come. A message of a discard or an
        error is held: the call it belongs to fails and the master's one-line error carries it; one
        that no failure took is logged when the next comes, or when the instance is closed."""
        text = " ".join((message or b"").decode("utf-8", "replace").split())
        if status >= 1:
            self.last_message = text
        if status < 2:
            log.log(logging.INFO if status == 0 else logging.WARNING, "%s: %s", self.name, text)
            return
        self._release()
        self._held = (status, text)

    def _release(self) -> None:
        """Log the held discard or error message, which no failure has reported."""
        held, self._held = getattr(self, "_held", None), None
        if held is not None:
            log.log(logging.WARNING if held[0] == DISCARD else logging.ERROR, "%s: %s", self.name, held[1])

    def _detail(self, fallback: str) -> str:
        """The FMU's last message for the error being raised (it reports the held one)."""
        self._held = None
        return self.last_message or fallback

    def call(self, what: str, t: float, fn: Callable):
        """A call through fmpy (life cycle), fmpy's status check turned into a one-line error."""
        HERE.site = CallSite(self.name, what, lambda: t)
        try:
            return fn()
        except FMICallException as exc:
            invalid = invalid_status(exc.status, self.version)
            self._error = max(self._error, FATAL if invalid else exc.status)
            detail = invalid or self._detail(one_line(exc))
            raise CosimError(f"{self.name}: {what} failed at t = {t:g} s ({detail})") from None
        except Exception as exc:  # fmpy raises plain Exceptions too (no binary for this platform, ...)
            detail = self._detail(one_line(exc))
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
        """One doStep from t over h (replaced by the prepared call of ``_prepared_step`` once loaded)."""
        raise CosimError(f"{self.name}: not loaded")

    def _prepared_step(self) -> Callable[[float, float], None]:
        """doStep from t over h, its arguments made once. A discarded step is an error, unless the FMU
        says it has terminated: a fixed-step master cannot redo a step. An FMU that ends the
        simulation at the step's end -- FMI 3.0's terminateSimulation, FMI 2.0's fmi2Terminated with
        fmi2LastSuccessfulTime = t + h (fmpy's reading) -- sets ``terminate_at`` (the master records
        that point and ends); one that stops within the step ends the run at t (``Terminated``)."""
        tc, hc, failed = self._t, self._h, self._step_failed
        here, site = HERE, CallSite(self.name, self._do_step_name, lambda: tc.value)
        if self.version != "3.0":
            flag = ctypes.c_char(b"\x01") if self.version == "1.0" else ctypes.c_int(1)  # newStep / noSetFMUStatePrior
            do_step = partial(self._do_step, self._handle, tc, hc, flag)

            def step(t: float, h: float) -> None:
                tc.value, hc.value = t, h
                here.site = site
                status = do_step()
                if status > 1:
                    failed(t, h, status)
            return step
        event, terminate, early, last = ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double()
        do_step = partial(self._do_step, self._handle, tc, hc, ctypes.c_bool(True), ctypes.byref(event),
                          ctypes.byref(terminate), ctypes.byref(early), ctypes.byref(last))

        def step(t: float, h: float) -> None:
            tc.value, hc.value = t, h
            here.site = site
            status = do_step()
            if status > 1:
                failed(t, h, status)
            if terminate.value:
                if last.value < t + h - 1e-9 * max(1.0, abs(t + h)):  # it stopped within the step
                    raise Terminated(self.name, t)
                self.terminate_at = t + h
        return step

    def _step_failed(self, t: float, h: float, status: int) -> None:
        invalid = invalid_status(status, self.version)
        if invalid:
            self._error = FATAL
            raise CosimError(f"{self.name}: doStep failed at t = {t:g} s ({invalid})")
        self._error = max(self._error, status)
        if status == DISCARD and self._terminated():
            self._release()
            last = self._last_successful_time()
            if last is not None and last >= t + h - 1e-9 * max(1.0, abs(t + h)):
                self.terminate_at = t + h  # it reached the step's end: its values there are the last row
                return
            raise Terminated(self.name, t)  # it stopped within the step: the run ends at t
        detail = self._detail(f"status {status}")
        if status == DISCARD:
            raise CosimError(f"{self.name}: discarded the step from t = {t:g} s over {h:g} s ({detail}); "
                             f"a fixed-step master cannot redo it (try a smaller --step)")
        raise CosimError(f"{self.name}: doStep failed at t = {t:g} s ({detail})")

    def _raw(self, name: str):
        """The FMI function ``name`` (fmpy's name: fmi1DoStep, fmi2GetReal, ...) of the FMU's library,
        called directly with ctypes objects and its status checked by the caller (the hot path: no
        Python wrapper, no argument conversion per call); fmpy's wrapper if it cannot be had so."""
        c_name = f"{self.md.coSimulation.modelIdentifier}_fmi{name[4:]}" if self.version == "1.0" else name
        try:
            fn = self.fmu.dll[c_name]  # a new function object: fmpy's declared argument types are not on it
            fn.restype = ctypes.c_uint  # unsigned: a status outside the enumeration (-1) fails ``status > 1``
            return fn
        except (AttributeError, TypeError):
            pass
        wrapper = getattr(self.fmu, name)

        def checked(*args):
            try:
                wrapper(*args)
                return 0
            except FMICallException as exc:
                return exc.status & 0xFFFFFFFF
        return checked

    def _failed(self, what: str, status: int) -> None:
        invalid = invalid_status(status, self.version)
        self._error = max(self._error, FATAL if invalid else status)
        detail = invalid or self._detail(f"status {status}")
        raise CosimError(f"{self.name}: {what} failed at t = {self.time:g} s ({detail})")

    def _now(self) -> float:
        """The communication point of the get or set in progress (for guard.CallSite)."""
        return self.time

    def _last_successful_time(self) -> float | None:
        """FMI 2.0's fmi2GetRealStatus(fmi2LastSuccessfulTime): how far a discarded step got (None:
        the FMU does not say)."""
        try:
            return float(self.fmu.getRealStatus(2))  # fmi2LastSuccessfulTime = 2
        except Exception:
            return None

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
        self._release()
        if self.fmu is not None and getattr(self.fmu, "component", None):
            # fmiTerminate only in a state that allows it; no call at all after fmiFatal (FMI 2.0, 4.2.4)
            calls = ([self.fmu.terminate] if self._initialized and self._error < 3 else []) + \
                    ([self.fmu.freeInstance] if self._error < 4 else [])
            for fn in calls:
                HERE.site = CallSite(self.name, _LIFE_CYCLE_NAMES[self.version][fn.__name__], lambda: self.time)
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
        """A batched get/set of the elements ``names``: one block per FMI type, in the order the
        types first appear."""
        groups: dict[str, list[str]] = {}
        for n in names:
            v = self.vars[n]
            if v.kind is None:
                raise CosimError(f"{self.name}.{n}: type {v.type}: not a value this master can get or set "
                                 f"(clocks belong to scheduled execution)")
            groups.setdefault(v.type, []).append(n)
        blocks = [self._block(t, members) for t, members in groups.items()]
        where = {n: (b, i) for b, block in enumerate(blocks) for i, n in enumerate(block.names)}
        if len(blocks) < 2:  # one call, or none
            return Port(list(names), blocks, where, *((blocks[0].read, blocks[0].write) if blocks else (_nothing,) * 2))

        def read():
            for block in blocks:
                block.read()

        def write():
            for block in blocks:
                block.write()
        return Port(list(names), blocks, where, read, write)

    def _block(self, fmi_type: str, names: list[str]) -> Block:
        kind = self.vars[names[0]].kind
        if self.version == "3.0":
            return self._block3(fmi_type, kind, names)
        prefix = "fmi1" if self.version == "1.0" else "fmi2"
        if fmi_type == "Boolean":
            suffix, ctype = "Boolean", ctypes.c_char if self.version == "1.0" else ctypes.c_int
        else:
            suffix, ctype = _C12[fmi_type]
        n = len(names)
        vr = (ctypes.c_uint * n)(*[self.vars[k].vr for k in names])
        buffer = (ctype * n)()
        get, put = self._raw(f"{prefix}Get{suffix}"), self._raw(f"{prefix}Set{suffix}")
        component, what = self._handle, (f"{prefix}Get{suffix}", f"{prefix}Set{suffix}")
        here, sites = HERE, (CallSite(self.name, what[0], self._now), CallSite(self.name, what[1], self._now))
        get_site, set_site = sites
        count = ctypes.c_size_t(n)
        if ctype is ctypes.c_char_p:  # strings: decoded on reading, encoded on writing (the FMU copies them)
            values = [None] * n

            def read():
                here.site = get_site
                status = get(component, vr, count, buffer)
                if status > 1:
                    self._failed(what[0], status)
                values[:] = _decoded(self.name, names, list(buffer), self._now)

            def write():
                buffer[:] = [(s or "").encode("utf-8") for s in values]
                here.site = set_site
                status = put(component, vr, count, buffer)
                if status > 1:
                    self._failed(what[1], status)
            return Block(names, kind, values, read, write, sites=sites)
        values = _view(buffer, ctype)
        get_call, put_call = partial(get, component, vr, count, buffer), partial(put, component, vr, count, buffer)
        c_call = (_address(get), _address(put), ctypes.addressof(vr), n, ctypes.addressof(buffer)) \
            if ctype is ctypes.c_double and _address(get) and _address(put) else None

        def read():
            here.site = get_site
            status = get_call()
            if status > 1:
                self._failed(what[0], status)

        def write():
            here.site = set_site
            status = put_call()
            if status > 1:
                self._failed(what[1], status)
        return Block(names, kind, values, read, write, buffer if ctype is ctypes.c_double else None,
                     get_call, put_call, what, c_call, sites)

    def _block3(self, fmi_type: str, kind: Kind, names: list[str]) -> Block:
        """FMI 3.0: whole arrays are got and set; the elements not named keep their start values."""
        refs = list(dict.fromkeys(self.vars[k].vr for k in names))
        sizes = {self.vars[k].vr: self.vars[k].size for k in names}
        first = dict(zip(refs, np.cumsum([0] + [sizes[r] for r in refs])[:-1].tolist()))
        total = int(sum(sizes.values()))
        index = [first[self.vars[k].vr] + self.vars[k].offset for k in names]
        identity = index == list(range(total))  # scalars only, each once: the buffer is the values
        vr = (ctypes.c_uint * len(refs))(*refs)
        nvr, total_ = ctypes.c_size_t(len(refs)), ctypes.c_size_t(total)
        component = self._handle
        get_name, set_name = f"fmi3Get{'Int64' if fmi_type == 'Enumeration' else fmi_type}", \
            f"fmi3Set{'Int64' if fmi_type == 'Enumeration' else fmi_type}"
        get, put = self._raw(get_name), self._raw(set_name)
        starts = [None] * total
        for v in self.vars.values():
            if v.vr in first:
                value = self._bound.get(v.name, v.start)
                if value is not None:
                    starts[first[v.vr] + v.offset] = value

        here, sites = HERE, (CallSite(self.name, get_name, self._now), CallSite(self.name, set_name, self._now))
        get_site, set_site = sites

        def check(status, what):
            if status > 1:
                self._failed(what, status)

        if fmi_type in ("String", "Binary"):
            values = [None] * len(names)
            whole = [s if s is not None else (b"" if fmi_type == "Binary" else "") for s in starts]
            if fmi_type == "String":
                buffer = (ctypes.c_char_p * total)()

                def read():
                    here.site = get_site
                    check(get(component, vr, nvr, buffer, total_), get_name)
                    values[:] = _decoded(self.name, names, [buffer[i] for i in index], self._now)

                def write():
                    for k, i in enumerate(index):
                        whole[i] = values[k] if values[k] is not None else ""
                    buffer[:] = [s.encode("utf-8") for s in whole]
                    here.site = set_site
                    check(put(component, vr, nvr, buffer, total_), set_name)
            else:
                pointer = ctypes.POINTER(ctypes.c_uint8)
                data, lengths = (pointer * total)(), (ctypes.c_size_t * total)()
                kept: list = []  # the buffers set, alive until the call returned

                def read():
                    here.site = get_site
                    check(get(component, vr, nvr, lengths, data, total_), get_name)
                    values[:] = [ctypes.string_at(data[i], lengths[i]) if data[i] else b"" for i in index]

                def write():
                    for k, i in enumerate(index):
                        whole[i] = values[k] if values[k] is not None else b""
                    kept[:] = [ctypes.create_string_buffer(b, max(1, len(b))) for b in whole]
                    for i, b in enumerate(kept):
                        data[i] = ctypes.cast(b, pointer)
                        lengths[i] = len(whole[i])
                    here.site = set_site
                    check(put(component, vr, nvr, lengths, data, total_), set_name)
            return Block(names, kind, values, read, write, sites=sites)

        ctype = _C3[fmi_type]
        buffer = (ctype * total)()
        whole = _view(buffer, ctype)
        for i, s in enumerate(starts):
            if s is not None:
                whole[i] = s
        if identity:
            def read():
                here.site = get_site
                check(get(component, vr, nvr, buffer, total_), get_name)

            def write():
                here.site = set_site
                check(put(component, vr, nvr, buffer, total_), set_name)
            return Block(names, kind, whole, read, write, buffer if ctype is ctypes.c_double else None,
                         partial(get, component, vr, nvr, buffer, total_), partial(put, component, vr, nvr, buffer, total_),
                         (get_name, set_name), sites=sites)
        where = np.array(index, dtype=int)
        values = np.zeros(len(names), dtype=whole.dtype)

        def read():
            here.site = get_site
            check(get(component, vr, nvr, buffer, total_), get_name)
            values[:] = whole[where]

        def write():
            whole[where] = values
            here.site = set_site
            check(put(component, vr, nvr, buffer, total_), set_name)
        return Block(names, kind, values, read, write, sites=sites)

    def set_start_values(self, values: dict[str, object]) -> None:
        """Start values (parameter bindings, initial values) of any type, each converted to its
        variable's type; a value that does not fit names the variable and why."""
        unknown = [n for n in values if n not in self.vars]
        if unknown:
            name = unknown[0]
            elements = [n for n in self.vars if n.startswith(f"{name}[") and self.vars[n].size > 1]
            if elements:  # an FMI 3.0 array is bound element by element
                raise CosimError(f"{self.name}: start value for {name!r}: an array of {len(elements)} elements; bind "
                                 f"each element ({elements[0]}, ..., {elements[-1]})")
            raise CosimError(f"{self.name}: start value for {name!r}: no such variable")
        converted = {}
        for name, value in values.items():
            v = self.vars[name]
            if v.kind is None:
                raise CosimError(f"{self.name}: start value for {name!r}: a {v.type} variable takes no start value")
            try:
                converted[name] = coerce(value, v.kind, v.items)
            except ValueError as exc:
                raise CosimError(f"{self.name}: start value for {name!r} ({v.type}): {exc}") from None
        self._bound.update(converted)  # FMI 3.0 arrays set whole later keep these
        port = self.port(list(converted))
        for name, value in converted.items():
            b, i = port.where[name]
            port.blocks[b].values[i] = value
        port.write()


def _nothing() -> None:
    return None


def _address(function) -> int:
    """The address of a ctypes function (0 for a Python wrapper)."""
    try:
        return ctypes.cast(function, ctypes.c_void_p).value or 0
    except (TypeError, ctypes.ArgumentError):
        return 0


class _StatusChecked:
    """An FMI function as fmpy calls it (``_call`` checks ``status > Warning`` when ``restype`` is
    c_int), whose negative statuses, outside the enumeration, are passed on as large unsigned
    values: fmpy then raises FMICallException for them too."""

    def __init__(self, fn):
        self.fn, self.argnames, self.argtypes, self.restype = fn, getattr(fn, "argnames", []), fn.argtypes, fn.restype

    def __call__(self, *args):
        status = self.fn(*args)
        return status if status >= 0 else status & 0xFFFFFFFF


def _statuses_checked(fmu) -> None:
    """Every status fmpy checks (the life cycle: instantiate aside, each FMI function returns one)
    is checked against the whole enumeration. And fmpy 0.3 declares some FMI 1.0 functions
    (fmiInitializeSlave, fmiDoStep, ...) as returning a string, so a non-OK status is read as a
    pointer and crashes the process; every FMI 1.0 function but the version queries returns
    fmiStatus: declared so, fmpy checks it (FMICallException)."""
    functions = getattr(fmu, "_functions", {})
    for name, fn in list(functions.items()):
        if fn.restype is ctypes.c_char_p and name.startswith("fmi1") and \
                name not in ("fmi1GetVersion", "fmi1GetTypesPlatform"):
            fn.restype = ctypes.c_int
        if fn.restype is ctypes.c_int:
            functions[name] = _StatusChecked(fn)


_LIFE_CYCLE_NAMES = {"1.0": {"terminate": "fmiTerminateSlave", "freeInstance": "fmiFreeSlaveInstance"},
                     "2.0": {"terminate": "fmi2Terminate", "freeInstance": "fmi2FreeInstance"},
                     "3.0": {"terminate": "fmi3Terminate", "freeInstance": "fmi3FreeInstance"}}


def _file_name_part(name: str, limit: int = 40) -> str:
    """``name`` as a safe part of a file name: letters, digits, ``_.-`` only, at most ``limit``
    characters (a component's name may hold a ``/``, control characters or 10 000 characters)."""
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name)[:limit].lstrip(".") or "component"


_LISTENERS: dict[str, Component] = {}  # instance name -> the component its FMI 1.0/2.0 messages are for
_CALLBACKS: dict[str, object] = {}


def _fmi12_logger(component, instance_name: bytes, status: int, category: bytes, message: bytes) -> None:
    name = (instance_name or b"").decode("utf-8", "replace")
    listener = _LISTENERS.get(name)
    if listener is not None:
        listener._note(status, message)
    else:
        log.log(logging.WARNING if status >= 1 else logging.INFO, "%s: %s", name,
                (message or b"").decode("utf-8", "replace"))


def _callbacks(version: str):
    """The FMI 1.0 / 2.0 callback structures, made once per process and kept alive: fmpy's native
    logger proxy (which formats the variadic message) holds on to the Python logger it was given,
    so a per-instance logger freed with its instance would be called after it is gone.

    That proxy keeps one logger for the whole process (a static in fmpy's logging library): whatever
    else in the process instantiated an FMU through fmpy since (fmpy's own defaults, a build's check,
    a user's script) took it over, and every message of the master's FMUs would go there. So each
    instantiation points the proxy back at the master's logger, which hands messages to their
    component by instance name (``_LISTENERS``)."""
    from fmpy.logging import addLoggerProxy
    if version not in _CALLBACKS:
        if version == "1.0":
            from fmpy.fmi1 import defaultCallbacks as d, fmi1CallbackFunctions as Functions
            from fmpy.fmi1 import fmi1CallbackLoggerTYPE as Logger
        else:
            from fmpy.fmi2 import defaultCallbacks as d, fmi2CallbackFunctions as Functions
            from fmpy.fmi2 import fmi2CallbackLoggerTYPE as Logger
        callbacks = Functions()
        callbacks.allocateMemory, callbacks.freeMemory = d.allocateMemory, d.freeMemory
        _CALLBACKS[version] = (callbacks, Logger(_fmi12_logger))
    callbacks, logger = _CALLBACKS[version]
    callbacks.logger = logger  # the Python logger again (the proxy replaced it), then the proxy in front of it
    addLoggerProxy(ctypes.byref(callbacks))
    return callbacks
