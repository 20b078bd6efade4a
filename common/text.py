"""Text helpers of one-line messages: a name as a message shows it, a message kept on one line,
and why a path is not a document that can be read."""

from __future__ import annotations

import errno
import stat
from pathlib import Path

MAX_DOCUMENT_BYTES = 16 * 2**20  # vehicle, scenario, sweep and system files: far beyond any real one


def shown_name(name) -> str:
    """A name as an error message shows it: a long one shortened (the message stays one readable line)."""
    text = str(name)
    if any(ord(c) < 32 or c == "\x7f" for c in text):
        text = repr(text)[1:-1]  # a newline would break the line
    return text if len(text) <= 80 else f"{text[:60]}... ({len(text)} characters)"


def regular_file_problem(path: Path, limit: int = MAX_DOCUMENT_BYTES) -> str | None:
    """Why ``path`` is not a readable document (missing, not a regular file, too large), or None:
    a device (/dev/zero) or a FIFO would otherwise be read without end."""
    try:
        st = path.stat()
    except FileNotFoundError:
        return "does not exist"
    except OSError as exc:
        if exc.errno == errno.ENAMETOOLONG:
            return "is not a possible file name (too long for the file system)"
        return f"cannot be read ({exc.strerror})"
    if not stat.S_ISREG(st.st_mode):
        return "is not a regular file"
    if st.st_size > limit:
        return f"is {st.st_size / 2**20:.0f} MiB, more than the {limit / 2**20:.0f} MiB a document may have"
    return None


def one_line(exc_or_text) -> str:
    """An exception's (or a text's) message on one line, whole: never cut mid-sentence."""
    return " ".join(str(exc_or_text).split())


def whole_sentences(exc_or_text, limit: int) -> str:
    """The message on one line, shortened to the sentences that fit in about ``limit`` characters
    (at least the first, whole), never cut mid-sentence."""
    text = one_line(exc_or_text)
    if len(text) <= limit:
        return text
    ends = [i + 1 for i, ch in enumerate(text) if ch in ".;" and (i + 1 == len(text) or text[i + 1] == " ")]
    fitting = [i for i in ends if i <= limit]
    end = fitting[-1] if fitting else (ends[0] if ends else len(text))
    return text[:end] + (" ..." if end < len(text) else "")
