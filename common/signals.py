"""The signals that stop a command (SIGINT, SIGTERM, SIGHUP; SIGHUP is handled as SIGTERM is), the one
line that says so, the process's handler of them (``HANDLER``, see orchestration.entry), and their
deferral to the end of a step: one definition for the entry point, the CLI, the master's loop, the
in-process loop and the guard. Standard library only (the entry point imports it
before anything heavy)."""

from __future__ import annotations

import os
import select
import signal
import threading
from contextlib import contextmanager
from typing import Iterator

from . import phases
from .errors import UvmsError

SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)  # each stops a run between steps


def interruption(signum: int, where: str) -> str:
    """The one line of a command stopped by ``signum``; ``where``: the phase or time it came at
    ("at t = 3 s", "while the FMUs were being built")."""
    return f"interrupted (signal {signal.Signals(signum).name} {where})"


class Interrupted(UvmsError):
    """A run stopped by SIGINT, SIGTERM or SIGHUP (taken between steps); ``signal`` is its number."""

    def __init__(self, message: str, signum: int):
        super().__init__(message)
        self.signal = signum

    @classmethod
    def at(cls, signum: int, where: str) -> "Interrupted":
        return cls(interruption(signum, where), signum)


class Pending(list):
    """The signals noted while deferred, first first; ``sleep`` waits until a time or a signal,
    whichever comes first (a byte written to a pipe by the handler: no lock a handler could
    deadlock on)."""

    def __init__(self):
        super().__init__()
        self._read, self._write = os.pipe()
        os.set_blocking(self._write, False)

    def note(self, signum: int, frame=None) -> None:
        self.append(signum)
        try:
            os.write(self._write, b"!")
        except OSError:  # the pipe is full: a signal is noted already
            pass

    def sleep(self, seconds: float) -> None:
        if not self and seconds > 0:
            select.select([self._read], [], [], seconds)

    def close(self) -> None:
        os.close(self._read)
        os.close(self._write)


@contextmanager
def deferred_signals() -> Iterator[Pending]:
    """SIGINT, SIGTERM and SIGHUP noted, not raised where they land: a KeyboardInterrupt raised inside
    an FMU's own Python code (pythonfmu) would crash the process. The loop checks ``pending``
    between steps. Signals the handler replaced here had noted but nobody acted on (its
    ``received``: a KeyboardInterrupt some code swallowed) are pending from the start."""
    pending = Pending()
    if threading.current_thread() is not threading.main_thread():
        try:
            yield pending
        finally:
            pending.close()
        return
    previous = {sig: signal.signal(sig, pending.note) for sig in SIGNALS}
    for signum in getattr(previous[signal.SIGTERM], "received", ())[:1]:
        pending.note(signum)
    try:
        yield pending
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        pending.close()


class Handler:
    """The process's handler of SIGNALS; ``received``: the signals that came, the first first."""

    def __init__(self):
        self.received: list[int] = []
        self.mode = "starting"
        self.phase: str | None = None  # what the command was doing when the first signal came (phases)

    def __call__(self, signum: int, frame) -> None:
        self.received.append(signum)
        if len(self.received) == 1:
            self.phase = phases.current(None)
        if self.mode == "starting":
            say(f"error: {interruption(signum, 'while the command was starting')}")
            os._exit(128 + signum)
        if self.mode == "raising" and len(self.received) == 1:
            raise KeyboardInterrupt(signal.Signals(signum).name)

    def line(self, when: str) -> tuple[int, str] | None:
        """(exit status, one line) of the first signal received, if any: "while" the phase the command
        was in then, or ``when`` outside any phase."""
        if not self.received:
            return None
        signum = self.received[0]
        return 128 + signum, f"error: {interruption(signum, f'while {self.phase}' if self.phase else when)}"


HANDLER = Handler()


def install() -> dict:
    """Make HANDLER the handler of SIGNALS; returns the handlers it replaced."""
    return {sig: signal.signal(sig, HANDLER) for sig in SIGNALS}


def restore(previous: dict) -> None:
    for sig, handler in previous.items():
        signal.signal(sig, handler)


def exit_status(status: int) -> int:
    """The process's exit status: ``status``, or 128 + a signal that came after the command (its
    line said here)."""
    signalled = HANDLER.line("after the command ended")
    if signalled is None or status == signalled[0]:
        return status
    say(signalled[1])
    return signalled[0]


def say(line: str) -> None:
    """One line on stderr, whatever state the process is in."""
    try:
        os.write(2, (line + "\n").encode("utf-8", "replace"))
    except OSError:
        pass
