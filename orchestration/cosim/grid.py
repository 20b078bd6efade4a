"""The time grid of a co-simulation in integer ticks of one nanosecond, as libcosim counts it.

libcosim keeps time as a count of nanoseconds (``cosim::duration``, a 64-bit integer) and converts
a point to seconds only for the FMI call: t_k = (k h_ns) / 1e9, and a step of r base steps from
t_k is dt = t_{k+r} - t_k. With the base step and each component's step whole numbers of ticks,
k h never accumulates rounding (0.1 + 0.1 + 0.1 is 0.30000000000000004, 3e8 ns / 1e9 is 0.3), and
the master calls doStep with the arguments libcosim would: 0.2 -> 0.24 is a step of
0.03999999999999998. docs/systems.md, "The time grid".
"""

from __future__ import annotations

from dataclasses import dataclass

from .fmi import CosimError

__all__ = ["TICKS_PER_SECOND", "TimeGrid", "ticks"]

TICKS_PER_SECOND = 1_000_000_000  # libcosim's resolution: one tick is a nanosecond


def ticks(seconds: float, what: str) -> int:
    """``seconds`` as a whole number of ticks; refused, naming ``what``, when it is not one (to a
    thousandth of a tick) or not positive."""
    exact = seconds * TICKS_PER_SECOND
    whole = round(exact) if exact == exact and abs(exact) < 2 ** 62 else 0
    if not whole >= 1 or abs(exact - whole) > 1e-3 + 1e-12 * abs(exact):
        raise CosimError(f"{what} {seconds:g} s: not a positive whole number of nanoseconds (the time grid "
                         f"counts integer nanoseconds, as libcosim does)")
    return int(whole)


@dataclass(frozen=True)
class TimeGrid:
    """``steps`` base steps of ``step_ticks`` ticks from time 0; ``t(k)`` is the k-th communication
    point in seconds, exactly as libcosim converts it."""

    step_ticks: int
    steps: int

    @classmethod
    def of(cls, step: float, stop: float) -> "TimeGrid":
        """The grid of a base step up to the stop time (the nearest whole number of base steps)."""
        h = ticks(step, "--step")
        return cls(h, int(round(stop * TICKS_PER_SECOND / h)))

    def t(self, k: int) -> float:
        """The communication point k in seconds: the integer tick count divided once (no sum)."""
        return k * self.step_ticks / TICKS_PER_SECOND

    def rate(self, step: float, what: str) -> int:
        """A component's step as a whole number of base steps (multi-rate), refused otherwise."""
        r, rem = divmod(ticks(step, f"{what}: its step"), self.step_ticks)
        if r < 1 or rem:
            raise CosimError(f"{what}: its step {step:g} s is not a whole multiple of the base step "
                             f"{self.step_ticks / TICKS_PER_SECOND:g} s")
        return r
