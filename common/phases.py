"""What a command is doing now, its phase ("building the FMUs", "stepping"): told to whoever listens
(the CLI shows a line for each, so that no step is silent) and named by an interruption's line
("interrupted (signal SIGINT while building the FMUs)"). Standard library only."""

from __future__ import annotations

from contextlib import contextmanager
from typing import Callable, Iterator

_stack: list[str] = []
_listeners: list[Callable[[str], None]] = []


def current(default: str = "the command was starting") -> str:
    """The innermost phase entered and not yet left."""
    return _stack[-1] if _stack else default


@contextmanager
def phase(what: str) -> Iterator[None]:
    """Within the block, the command is ``what`` (a gerund phrase). A KeyboardInterrupt leaving the
    block carries the innermost phase it crossed (``exc.phase``)."""
    _stack.append(what)
    for listener in list(_listeners):
        listener(what)
    try:
        yield
    except KeyboardInterrupt as exc:
        if getattr(exc, "phase", None) is None:
            exc.phase = what
        raise
    finally:
        _stack.pop()


def announce(what: str) -> None:
    """Tell the listeners that ``what`` begins, a phase that lasts until the enclosing one ends."""
    for listener in list(_listeners):
        listener(what)


def listen(listener: Callable[[str], None]) -> Callable[[], None]:
    """Call ``listener(phase)`` whenever a phase begins; returns the function that stops it."""
    _listeners.append(listener)
    return lambda: _listeners.remove(listener) if listener in _listeners else None
