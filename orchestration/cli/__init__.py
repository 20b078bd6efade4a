"""The ``uvms-cosim`` command line, the one part of uvms that prints (the library logs): the group and
the commands of vehicles and runs (commands), of scenarios (scenarios), of studies (studies) and of
pictures (figures), and what is shown while they work (progress)."""

import sys

from uvms.common import signals as _signals

NAME = "uvms.orchestration.cli"


def _is_the_program() -> bool:
    """Whether this process is ``python -m uvms.orchestration.cli``: the package is imported while
    ``sys.argv[0]`` is still "-m", before its ``__main__`` runs."""
    argv = getattr(sys, "orig_argv", [])
    return sys.argv[:1] == ["-m"] and any(a == "-m" and b in (NAME, f"{NAME}.__main__") for a, b in zip(argv, argv[1:]))


if _is_the_program():  # first, before the heavy imports: it takes signals from here on (orchestration.entry)
    _signals.install()

from .commands import _end, cli, entry_point, main, pythonfmu_binaries_loaded  # noqa: E402,F401

__all__ = ["cli", "main", "entry_point", "pythonfmu_binaries_loaded"]
