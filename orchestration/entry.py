"""The ``uvms-cosim`` entry point, light enough to take SIGINT, SIGTERM and SIGHUP before anything
heavy is imported (click, numpy, numba, the plant: about 2 s on a loaded machine), so that a signal
at any moment of the process's life ends it with one line on stderr and exit status 128 + the
signal (SIGHUP is handled as SIGTERM is):

- while the CLI is imported (``starting``: nothing is written yet), the process ends at once;
- while a command runs (``raising``), the first signal raises KeyboardInterrupt where it lands, so
  that the command's cleanup runs and a run marks its results incomplete; a run's loop defers
  signals to the end of a step (orchestration.cosim.master.deferred_signals), and takes over a
  signal noted here that some code swallowed (``received``); the CLI's ``main`` turns a signal
  that came while anything else went wrong into the signal's line and status;
- after the command (``noting``), a signal is noted and becomes the exit status.

``python -m uvms.orchestration.cli`` gets the same: the CLI's module imports this one first, which
installs the handler at once when that module is the program (``__main__``).
"""

from __future__ import annotations

import os
import signal
import sys

SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class Handler:
    """The process's handler of SIGNALS; ``received``: the signals that came, the first first."""

    def __init__(self):
        self.received: list[int] = []
        self.mode = "starting"

    def __call__(self, signum: int, frame) -> None:
        self.received.append(signum)
        if self.mode == "starting":
            say(f"error: interrupted (signal {signal.Signals(signum).name} while the command was starting)")
            os._exit(128 + signum)
        if self.mode == "raising" and len(self.received) == 1:
            raise KeyboardInterrupt(signal.Signals(signum).name)

    def line(self, when: str) -> tuple[int, str] | None:
        """(exit status, one line) of the first signal received, if any."""
        if not self.received:
            return None
        signum = self.received[0]
        return 128 + signum, f"error: interrupted (signal {signal.Signals(signum).name} {when})"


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


def _cli_is_the_program() -> bool:
    spec = getattr(sys.modules.get("__main__"), "__spec__", None)
    return spec is not None and spec.name == "uvms.orchestration.cli"


if _cli_is_the_program():  # python -m uvms.orchestration.cli: before the CLI's heavy imports
    install()


def main() -> None:
    """Console-script entry point: the handlers first, then the CLI."""
    install()
    from uvms.orchestration.cli import entry_point

    entry_point()


if __name__ == "__main__":
    sys.exit("run uvms-cosim, or python -m uvms.orchestration.cli")
