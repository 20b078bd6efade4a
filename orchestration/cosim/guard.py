"""What a run does about the FMU calls no exception can report: a call that does not return, and
an FMU that ends the process from inside a call.

Both need to know which call the process is in. ``HERE`` is that record: before every FMI call
the component (orchestration.cosim.fmi, wiring) stores the call's ``CallSite`` in ``HERE.site``
(one attribute store; the compiled Jacobi step writes the index of the call it is making into an
array, orchestration.cosim.batch), and the master's loop marks each step (``HERE.step``,
``HERE.t``) and clears the site while it is between calls (once per step).

- ``Watchdog``: a daemon thread, for the time of a run. With ``--step-timeout S`` it ends the
  process when one call has not returned for S seconds. A call into an FMU's binary cannot be
  interrupted from Python (no exception reaches C code, and killing a thread is not possible), so
  the process ends where it is: the results are marked incomplete (the callback ``end``), then
  ``os._exit``. It also ends the process when a signal (SIGINT, SIGTERM, SIGHUP) has been waiting
  for ``SIGNAL_GRACE`` seconds while one call does not return: Python runs signal handlers in the
  main thread only, between bytecodes, so a hung call would otherwise swallow Ctrl-C. It learns of
  signals from the wake-up fd of the ``signal`` module, which the C-level handler writes.
- ``ExitHook``: an FMU that calls ``exit()`` (C's) inside a call would end the process with the
  status it chose, 0 even, the results half written and nothing said. C's ``exit`` runs the
  handlers registered with ``atexit``/``__cxa_atexit`` before the process ends; a handler is
  registered there through ctypes for the time of the run (glibc's ``__cxa_atexit`` under a handle
  of its own, so that ``__cxa_finalize`` of that handle removes it when the run ends: a handler
  left behind would call into Python after the interpreter is gone). Called while a run is on, it
  marks the results with where the process ended (component, call, time) and ends the process
  with status 2 instead. ``_exit()`` (the system call) and signals (segfault, abort) run no
  handler: those leave summary.json saying ``"running"`` and the rows flushed so far.
"""

from __future__ import annotations

import ctypes
import errno
import logging
import os
import select
import signal
import threading
import time
from dataclasses import dataclass
from typing import Callable

from uvms.common.errors import UvmsError
from uvms.common.signals import interruption

log = logging.getLogger(__name__)

SIGNAL_GRACE = 2.0  # s: a signal the loop has not taken by then, while one call does not return, ends the process
UNTIMED = ("load", "fmi1InstantiateSlave", "fmi2Instantiate", "fmi3InstantiateCoSimulation")  # may compile code


class ProcessEnds(UvmsError):
    """The run cannot go on and the process ends now, where it is, with exit status ``status``."""

    status = 2


class CallHung(ProcessEnds):
    """An FMI call did not return within the step timeout."""


class ProcessExited(ProcessEnds):
    """An FMU ended the process (C's ``exit``) from inside a call."""


class SignalDuringCall(ProcessEnds):
    """A signal could not be taken because one call does not return; ``signal`` is its number."""

    def __init__(self, message: str, signum: int):
        super().__init__(message)
        self.signal, self.status = signum, 128 + signum


@dataclass(frozen=True, eq=False)
class CallSite:
    """One FMI call of one component; ``time()`` the communication point it is made at."""

    component: str
    function: str
    time: Callable[[], float]

    def locate(self) -> tuple[str, str, float]:
        """(component, FMI function, communication point)."""
        return self.component, self.function, self.time()

    def position(self) -> int:
        """Where in a compiled sequence of calls the process is (0: a single call)."""
        return 0


class InCall:
    """Which call the process is in: the last site entered (None between calls), and the step."""

    __slots__ = ("site", "step", "t")

    def __init__(self):
        self.site, self.step, self.t = None, 0, 0.0

    def key(self) -> tuple:
        """Equal keys at two moments: still in the same call (sites are entered once per step)."""
        site = self.site
        return site, self.step, site.position() if site is not None else 0

    def describe(self) -> tuple[str, str, float] | None:
        site = self.site
        return site.locate() if site is not None else None


HERE = InCall()


def end_process(exc: ProcessEnds, end: Callable[[ProcessEnds], None] | None) -> None:
    """Mark the results (``end``; without it, log the message) and end the process with exc.status,
    without the interpreter's teardown (another thread is inside an FMU that will not return, or
    C's exit is already running)."""
    try:
        if end is not None:
            end(exc)
        else:
            log.error("%s", exc)
    except BaseException:  # nothing must stop the process from ending now
        log.debug("while ending the process", exc_info=True)
    finally:
        logging.shutdown()
        os._exit(exc.status)


class Watchdog:
    """The thread that watches the call in progress (``timeout``: None for no step timeout) and the
    signals the loop has not taken (on the main thread only: the wake-up fd is the main thread's)."""

    def __init__(self, timeout: float | None, end: Callable[[ProcessEnds], None] | None):
        self.timeout, self.end = timeout, end
        self._stopped = threading.Event()
        self._wake_r, self._wake_w = os.pipe()
        for fd in (self._wake_r, self._wake_w):
            os.set_blocking(fd, False)
        self._previous_fd = None
        self._thread = threading.Thread(target=self._watch, name="uvms-watchdog", daemon=True)

    def __enter__(self) -> "Watchdog":
        if threading.current_thread() is threading.main_thread():
            self._previous_fd = signal.set_wakeup_fd(self._wake_w, warn_on_full_buffer=False)
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stopped.set()
        try:
            os.write(self._wake_w, b"\0")  # 0 is no signal: the thread wakes and sees it is stopped
        except OSError:
            pass
        self._thread.join(timeout=5)
        if self._previous_fd is not None:
            signal.set_wakeup_fd(self._previous_fd)
        for fd in (self._wake_r, self._wake_w):
            os.close(fd)

    def _watch(self) -> None:
        """Sample the call in progress every ``poll`` seconds (only once a signal came, without a
        timeout): the same key for ``timeout`` seconds is a call that has not returned."""
        poll = min(0.1, self.timeout / 10) if self.timeout else None
        last, since = None, time.monotonic()  # the call in progress, and since when
        signalled, signalled_at = 0, 0.0  # the first signal noted, and when
        while not self._stopped.is_set():
            for signum in self._signals(poll or (0.1 if signalled else None)):
                if not signalled:
                    signalled, signalled_at = signum, time.monotonic()
            if self._stopped.is_set():
                return
            now, key = time.monotonic(), HERE.key()
            if key != last:
                last, since = key, now
            site, lasted = key[0], now - since
            if site is None:
                continue
            if signalled and now - signalled_at >= SIGNAL_GRACE and lasted >= SIGNAL_GRACE:
                component, function, t = site.locate()
                end_process(SignalDuringCall(
                    interruption(signalled, f"at t = {t:g} s; {component}'s {function} had not returned "
                                 f"{now - signalled_at:.0f} s later: the process ends without it"), signalled),
                    self.end)
                return
            if self.timeout and site.function not in UNTIMED and lasted >= self.timeout:
                component, function, t = site.locate()
                end_process(CallHung(f"{component}: {function} has not returned after {self.timeout:g} s "
                                     f"(--step-timeout), called at t = {t:g} s; the process ends without it"), self.end)
                return

    def _signals(self, wait: float | None) -> list[int]:
        """The signals written to the wake-up fd within ``wait`` seconds (None: until one comes)."""
        try:
            ready, _, _ = select.select([self._wake_r], [], [], wait)
        except OSError as exc:
            if exc.errno != errno.EINTR:
                time.sleep(0.1)
            return []
        if not ready:
            return []
        try:
            return [b for b in os.read(self._wake_r, 64) if b]  # 0: the stop byte
        except BlockingIOError:
            return []


class ExitHook:
    """The C-level exit handler of a run (see the module's docstring); ``disarm`` removes it."""

    _HANDLER = ctypes.CFUNCTYPE(None, ctypes.c_void_p)

    def __init__(self, end: Callable[[ProcessEnds], None] | None):
        self.end, self.armed = end, False
        try:
            libc = ctypes.CDLL(None)
            self._register, self._finalize = getattr(libc, "__cxa_atexit"), getattr(libc, "__cxa_finalize")
        except (OSError, AttributeError):  # not glibc-like: no hook (an FMU's exit then ends the process as it says)
            log.debug("no __cxa_atexit: an FMU that calls exit() is not reported")
            self._register = None
            return
        self._register.argtypes = [self._HANDLER, ctypes.c_void_p, ctypes.c_void_p]
        self._finalize.argtypes = [ctypes.c_void_p]
        self._handle = ctypes.create_string_buffer(1)  # the "DSO handle" this handler is registered under
        self._handler = self._HANDLER(self._exiting)

    def __enter__(self) -> "ExitHook":
        if self._register is not None:
            self.armed = True
            self._register(self._handler, None, ctypes.addressof(self._handle))
        return self

    def __exit__(self, *exc) -> None:
        self.disarm()

    def disarm(self) -> None:
        """Remove the handler (``__cxa_finalize`` calls it once, unarmed, and forgets it)."""
        if self._register is not None and self.armed:
            self.armed = False
            self._finalize(ctypes.addressof(self._handle))

    def _exiting(self, _arg) -> None:
        if not self.armed:
            return
        self.armed = False
        where = HERE.describe()
        if where is None:
            message = f"the process was ended (exit) at t = {HERE.t:g} s, outside the FMI calls of this master"
        else:
            component, function, t = where
            message = f"{component}: the FMU ended the process (exit) inside {function} at t = {t:g} s"
        end_process(ProcessExited(message), self.end)
