"""Writing figures: one place that turns an unwritable path into a one-line error."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt

from uvms.plant.errors import UvmsError


def save(fig, path: Path, dpi: int = 110) -> Path:
    """Save and close ``fig`` (the folder is created)."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=dpi)
    except OSError as exc:
        raise UvmsError(f"{path}: cannot be written ({exc.strerror})") from None
    finally:
        plt.close(fig)
    return path
