"""Output folders of ``run``, ``simulate``, ``build`` and ``sweep``: one command at a time per folder,
and one run per folder.

Two runs writing into one folder would interleave their rows (and NUL bytes, as each truncates the
other's file); so each command holds an exclusive lock on ``OUT/.lock`` (``flock``, released by the
kernel however the process ends) from before it checks its inputs until it ends, and a second
command on that folder is refused in one line naming the first. Nothing else in the folder is
touched until a run starts: a command refused while its inputs are checked leaves an earlier
result as it was, and a folder it had to create is removed again.

A run that starts in a folder holding an earlier run replaces all of it (``replace_earlier_run``):
the results, the summary, the FMUs, the extracted system, the figures of ``plot`` and the animation
of ``animate``, so that no file of the earlier run is left beside those of the new one. What a user
put there that no run writes is left alone, and the run says so (a warning the CLI prints).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import fnmatch
import functools
import logging
import os
import shutil
from pathlib import Path
from typing import Iterator

from uvms.common.errors import UvmsError
from uvms.common.text import shown_name

log = logging.getLogger(__name__)

LOCK = ".lock"
# what runs (and plot and animate, on a run's folder) write into it: an earlier run's, replaced by a new run
RUN_FILES = ("results.csv", "results.parquet", "summary.json", "fmus", "fig3_tasks.png", "fig4_actuators.png",
             "fig5_errors.png", "outputs_*.png", "body_sequence.png", "figures.md", "motion.mp4", "motion.gif", "viewer.html",
             "frame.png")
EXTRACTED = "system"  # an .ssp extracted by run --keep: a run's only when it carries the extraction mark


def _a_run_writes(path: Path) -> bool:
    from uvms.orchestration.cosim.ssp import EXTRACTED_MARK

    if path.name == EXTRACTED:
        return (path / EXTRACTED_MARK).is_file()
    return any(fnmatch.fnmatchcase(path.name, pattern) for pattern in RUN_FILES)


def replace_earlier_run(out_dir: str | Path, keep=()) -> list[str]:
    """Remove what an earlier run left in ``out_dir`` (``RUN_FILES``, and an extracted system), except
    the paths ``keep`` (FMUs or a system file given to this run, a staging folder) and hidden entries
    (the lock, staging); returns the names of the entries no run writes, which stay (and are logged)."""
    out = Path(out_dir)
    kept = {Path(k).resolve() for k in keep}
    if not out.is_dir():
        return []
    others = []
    for entry in sorted(out.iterdir()):
        if entry.name.startswith("."):
            continue
        if not _a_run_writes(entry):
            others.append(entry.name)
            continue
        try:
            _remove(entry, kept)
        except OSError as exc:
            raise UvmsError(f"{shown_name(entry)}: the earlier run's file cannot be removed ({exc.strerror})") from None
    if others:
        shown = ", ".join(shown_name(n) for n in others[:5]) + (f" and {len(others) - 5} more" if len(others) > 5 else "")
        log.warning("%s: left %d entr%s that no run writes: %s", shown_name(out), len(others),
                    "y" if len(others) == 1 else "ies", shown)
    return others


def _remove(path: Path, kept: set[Path]) -> None:
    """Remove ``path`` but for the kept paths in it (a folder holding one loses its other entries)."""
    here = path.resolve() if not path.is_symlink() else path.parent.resolve() / path.name
    if here in kept:
        return
    if path.is_dir() and not path.is_symlink():
        if any(here in k.parents for k in kept):
            for child in path.iterdir():
                if not child.name.startswith("."):
                    _remove(child, kept)
            return
        shutil.rmtree(path)
    else:
        path.unlink(missing_ok=True)


def name_problem(path: str | Path) -> str | None:
    """Why ``path`` cannot name a file on this system (a part longer than the file system allows,
    a path longer than PATH_MAX, a NUL or a control character), or None."""
    text = os.fspath(path)
    if not text:
        return "is empty"
    if any(ord(c) < 32 or c == "\x7f" for c in text):
        return "contains a control character"
    where = Path(text).parent if Path(text).parent.exists() else Path(".")
    try:
        name_max, path_max = os.pathconf(where, "PC_NAME_MAX"), os.pathconf(where, "PC_PATH_MAX")
    except (OSError, ValueError):
        name_max, path_max = 255, 4096
    longest = max((len(part.encode(errors="surrogateescape")) for part in Path(text).parts), default=0)
    if longest > name_max:
        return f"has a name of {longest} bytes, more than the {name_max} the file system allows"
    if len(os.fsencode(text)) >= path_max:
        return f"is {len(os.fsencode(text))} bytes long, more than the {path_max} a path may have"
    return None


@contextlib.contextmanager
def exclusive_folder(out_dir: str | Path, command: str, option: str = "--out") -> Iterator[Path]:
    """Hold ``out_dir`` for ``command`` (``run``, ``simulate``, ``build``, ``sweep``): made if needed,
    refused in one line if another command holds it; a folder made here and left empty is removed,
    and the lock file ``.lock`` with it in any case."""
    out = Path(out_dir)
    problem = name_problem(out)
    if problem is not None:
        raise UvmsError(f"{option} {shown_name(out)}: {problem}")
    created = [p for p in (out, *out.parents) if not p.exists()]  # deepest first: removed again if left empty
    try:
        out.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise UvmsError(f"{option} {out}: exists and is not a folder") from None
    except OSError as exc:
        raise UvmsError(f"{out}: the output folder cannot be written ({exc.strerror})") from None
    handle = _lock(out, command, option)
    try:
        yield out
    finally:
        try:  # the lock file goes while still held (see _lock), so that no .lock is left behind
            (out / LOCK).unlink(missing_ok=True)
            if created and not any(out.iterdir()):
                for folder in created:
                    folder.rmdir()
        except OSError:  # not empty: something else was put there meanwhile
            pass
        fcntl.flock(handle, fcntl.LOCK_UN)
        handle.close()


def _lock(out: Path, command: str, option: str):
    """The locked lock file. Its holder may delete it (above): a lock won on a file no longer in the
    folder is worthless, so it is taken again on the file that is there."""
    path = out / LOCK
    for _ in range(100):
        try:
            handle = open(path, "a+")
        except OSError as exc:
            raise UvmsError(f"{out}: the output folder cannot be written ({exc.strerror})") from None
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            if exc.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                handle.close()
                raise UvmsError(f"{out}: the output folder cannot be locked ({exc.strerror})") from None
            handle.seek(0)
            holder = " ".join(handle.read(200).split())
            handle.close()
            what, _, pid = holder.partition(" ")
            pid = f" (pid {pid})" if pid.isdigit() else ""
            raise UvmsError(f"{out}: another {what or command} is running in this folder{pid}: wait for it to end "
                            f"or use another {option}") from None
        try:
            same = os.stat(path).st_ino == os.fstat(handle.fileno()).st_ino
        except FileNotFoundError:
            same = False
        if same:
            handle.seek(0)
            handle.truncate()
            handle.write(f"{command} {os.getpid()}\n")
            handle.flush()
            return handle
        handle.close()
    raise UvmsError(f"{out}: the output folder's lock keeps changing: another command is starting there")


def holds_output_folder(command: str):
    """Decorator of a command taking ``out_dir``: its body runs in ``exclusive_folder(out_dir, command)``."""
    def decorate(body):
        @functools.wraps(body)
        def held(*args, **kwargs):
            with exclusive_folder(kwargs["out_dir"], command):
                return body(*args, **kwargs)
        return held
    return decorate
