"""The user-error type of every package. A user error carries a one-line message naming the file,
field or time and the reason; the CLI prints it without a traceback and exits non-zero."""


class UvmsError(Exception):
    """Base class of every error caused by user input (files, arguments, states)."""
