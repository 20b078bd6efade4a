"""The memory a command may take, derived from the machine's: a request beyond it (the frames of
an animation, the voxels of a workspace) is refused before anything is allocated, in one line that
names the limit (issue #24)."""

from __future__ import annotations

import os

from .errors import UvmsError

MEMORY_SHARE = 4  # a command may take at most 1/MEMORY_SHARE of the machine's memory


def memory_budget() -> int:
    """The bytes a command may allocate: a share of the machine's physical memory."""
    try:
        total = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError):
        total = 8 * 2**30
    return total // MEMORY_SHARE


def within_memory(count: float, unit_bytes: int, what: str, option: str) -> None:
    """Refuse, before anything is allocated, ``count`` items of ``unit_bytes`` each beyond the budget;
    the message names the limit (``count`` is a float: an absurd request does not overflow)."""
    budget = memory_budget()
    limit = budget // unit_bytes
    if not count <= limit:  # also nan
        raise UvmsError(f"{option}: {count:.3g} {what}, more than the {limit:,} this machine's memory allows "
                        f"(1/{MEMORY_SHARE} of {budget * MEMORY_SHARE / 2**30:.0f} GiB at {unit_bytes:,} bytes each)")
