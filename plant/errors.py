"""Error types. A user error carries a one-line message naming the file, field or time and the reason;
the CLI prints it without a traceback and exits non-zero."""


from uvms.common.errors import UvmsError


class VehicleError(UvmsError, ValueError):
    """A vehicle description is invalid: ``"<file>: <field>: <reason>"``."""

    def __init__(self, source: str, field: str, reason: str):
        self.source, self.field, self.reason = source, field, reason
        super().__init__(f"{source}: {field}: {reason}")


class StateError(UvmsError, ValueError):
    """A state, input or interval given to the plant is invalid (wrong size, NaN, non-positive step)."""
