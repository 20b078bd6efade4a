"""The compiled kernels (numba): their disk cache, and the notice when a run must compile them.

numba compiles a kernel the first time it is called with given argument types and keeps the machine
code in ``__pycache__`` next to the sources, so only the first run after installing compiles (about
half a minute for the plant and the controller together); ``make setup`` does it once
(``uvms.orchestration.run.simulate.warm_up``). Two things here:

* numba checks a cached kernel against its own source file only, not against the kernels it calls
  from other files, which it has compiled into it: after an edit of ``rbda.py`` the cached
  ``dynamics`` kernels would still run the old recursions. So the caches of the plant's and the
  controller's kernels are kept only while all their sources are unchanged (a digest of them is
  stamped beside the caches; a change clears them).
* A run that must compile says so, once, before it starts (logger ``uvms.plant.compiled``, which the
  CLI prints), and ``compile_seconds()`` tells how long compiling took, so that a run's real-time
  factor can count its stepping loop alone.
"""

from __future__ import annotations

import hashlib
import importlib.util
import logging
import time
from pathlib import Path

from numba import config
from numba.core import event

log = logging.getLogger(__name__)

NOTICE = "compiling the dynamics kernels, once, about half a minute (numba; cached for later runs)"
_KERNEL_PACKAGES = ("uvms.plant", "uvms.controller")  # kernels of the one call kernels of the other
_STAMP = "uvms-kernels.sha256"


def _kernel_folders() -> list[Path]:
    folders = [Path(__file__).resolve().parent]
    spec = importlib.util.find_spec("uvms.controller")
    if spec is not None and spec.submodule_search_locations:
        folders.append(Path(list(spec.submodule_search_locations)[0]).resolve())
    return folders


def _digest(folders: list[Path]) -> str:
    h = hashlib.sha256()
    for folder in folders:
        for path in sorted(folder.glob("*.py")):
            h.update(path.name.encode())
            h.update(path.read_bytes())
    return h.hexdigest()


def clear_stale_caches() -> bool:
    """Clear the kernels' numba caches if any source of the plant or the controller changed since they
    were written; True if they were cleared. Nothing is done when NUMBA_CACHE_DIR chooses another place."""
    if config.CACHE_DIR:
        return False
    folders = _kernel_folders()
    digest = _digest(folders)
    stamp = folders[0] / "__pycache__" / _STAMP
    try:
        if stamp.read_text() == digest:
            return False
    except OSError:
        pass
    for folder in folders:
        for pattern in ("*.nbi", "*.nbc"):
            for path in (folder / "__pycache__").glob(pattern):
                try:
                    path.unlink()
                except OSError:
                    pass
    try:
        stamp.parent.mkdir(exist_ok=True)
        stamp.write_text(digest)
    except OSError:  # a read-only installation: numba then caches elsewhere or not at all
        log.debug("cannot write %s", stamp)
    return True


class _CompileWatch(event.Listener):
    """Times numba's compilations (cache loads are not compilations) and announces the first one."""

    def __init__(self):
        self.depth, self.started, self.seconds, self.announced = 0, 0.0, 0.0, False

    def on_start(self, ev) -> None:
        if self.depth == 0:
            self.started = time.perf_counter()
            if not self.announced:
                self.announced = True
                log.info(NOTICE)
        self.depth += 1

    def on_end(self, ev) -> None:
        self.depth -= 1
        if self.depth == 0:
            self.seconds += time.perf_counter() - self.started


_watch = _CompileWatch()
event.register("numba:compile", _watch)


def compile_seconds() -> float:
    """Wall time numba has spent compiling in this process so far."""
    return _watch.seconds + (time.perf_counter() - _watch.started if _watch.depth else 0.0)


clear_stale_caches()
