"""Writing figures: one place that turns an unwritable path into a one-line error, writes each file
beside its final name (``NAME.partial``) and renames it at the end, so that an interrupted command
never leaves a partial file under the final name; (the memory a figure command may take: uvms.common.limits)."""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import Iterator

import matplotlib.pyplot as plt

from uvms.common.limits import within_memory  # noqa: F401 (the figures' import of it)
from uvms.plant.errors import UvmsError


@contextlib.contextmanager
def partial(path: Path) -> Iterator[Path]:
    """Where to write ``path``: ``path.partial`` beside it, renamed to ``path`` when the block ends
    normally, removed otherwise (an error, Ctrl-C, SIGTERM)."""
    temporary = path.with_name(path.name + ".partial")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        yield temporary
        os.replace(temporary, path)
    except OSError as exc:
        raise UvmsError(f"{path}: cannot be written ({exc.strerror or exc})") from None
    finally:
        with contextlib.suppress(OSError):
            temporary.unlink()


def save(fig, path: Path, dpi: int = 110) -> Path:
    """Save and close ``fig`` (the folder is created; written beside, then renamed)."""
    try:
        with partial(path) as temporary:
            fig.savefig(temporary, dpi=dpi, format=path.suffix.lstrip(".") or "png")
    finally:
        plt.close(fig)
    return path
