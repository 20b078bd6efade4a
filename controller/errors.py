"""Controller and scenario errors: one line naming the file, field, task or time and the reason."""

from uvms.plant.errors import UvmsError


class ControllerError(UvmsError, ValueError):
    """A task stack, gain set or reference is invalid."""


class ScenarioError(UvmsError, ValueError):
    """A scenario file is invalid: ``"<file>: <field>: <reason>"``."""


class InfeasibleError(UvmsError, ValueError):
    """References violate Assumption 3 (a singularity along the way)."""


class SaturationError(UvmsError, RuntimeError):
    """An actuator saturated in a run that asked to stop on saturation."""
