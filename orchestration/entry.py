"""The ``uvms-cosim`` entry point, light enough to take SIGINT, SIGTERM and SIGHUP before anything
heavy is imported (click, numpy, pyarrow, the plant: about 2 s on a loaded machine), so that a signal
at any moment of the process's life ends it with one line on stderr and exit status 128 + the
signal (SIGHUP is handled as SIGTERM is):

- while the CLI is imported (``starting``: nothing is written yet), the process ends at once;
- while a command runs (``raising``), the first signal raises KeyboardInterrupt where it lands, so
  that the command's cleanup runs and a run marks its results incomplete; a run's loop defers
  signals to the end of a step (uvms.common.signals.deferred_signals), and takes over a
  signal noted here that some code swallowed (``received``); the CLI's ``main`` turns a signal
  that came while anything else went wrong into the signal's line and status;
- after the command (``noting``), a signal is noted and becomes the exit status.

The handler is uvms.common.signals's ``HANDLER``. ``python -m uvms.orchestration.cli`` gets the same: the
CLI's package installs it first thing when it is the program.
"""

from __future__ import annotations

import sys

from uvms.common.signals import install


def main() -> None:
    """Console-script entry point: the handlers first, then the CLI."""
    install()
    from uvms.orchestration.cli import entry_point  # (the heavy imports, after the handlers)

    entry_point()


if __name__ == "__main__":
    sys.exit("run uvms-cosim, or python -m uvms.orchestration.cli")
