"""Water currents: uniform in space, constant or varying in time.

A uniform current is the water moving as one body in translation, with velocity V_c(t) in the world
frame (NED, m/s). The plant's damping and added mass act on the motion relative to it, and when it
accelerates, its acceleration a_c acts like an extra gravity on weight and buoyancy (the water's
frame is not inertial; the Froude-Krylov force of the pressure gradient that accelerates the water
acts on the displaced volume): see ``uvms.plant.dynamics``. A neutrally buoyant body whose centre of
gravity is its centre of buoyancy therefore drifts with an accelerating current, as a fluid particle
would.

``CurrentProfile`` is a table of times and velocities, linear in between (so the acceleration is
piecewise constant), constant before the first time and after the last: how tidal-current series and
measured profiles are usually given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import StateError


@dataclass(frozen=True)
class CurrentProfile:
    """V_c(t) through (times[k], velocities[k]), linear in between, constant outside."""

    times: np.ndarray  # (k,) s, strictly increasing
    velocities: np.ndarray  # (k, 3) m/s, world frame

    def __post_init__(self):
        t = np.asarray(self.times, float).reshape(-1)
        v = np.asarray(self.velocities, float)
        if t.size == 0 or v.shape != (t.size, 3):
            raise StateError(f"current: expected k times and k x 3 velocities (got {t.size} times, velocities of "
                             f"shape {v.shape})")
        bad = np.flatnonzero(~np.isfinite(t))
        if bad.size:
            raise StateError(f"current.times[{bad[0]}]: must be finite (got {t[bad[0]]})")
        if not np.isfinite(v).all():
            k = int(np.flatnonzero(~np.isfinite(v).all(axis=1))[0])
            raise StateError(f"current.velocities[{k}]: must be finite (got {v[k].tolist()})")
        steps = np.flatnonzero(np.diff(t) <= 0)
        if steps.size:
            k = int(steps[0]) + 1
            raise StateError(f"current.times[{k}]: must be after times[{k - 1}] ({t[k]:g} <= {t[k - 1]:g} s)")
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "velocities", np.ascontiguousarray(v))

    def velocity(self, t: float) -> np.ndarray:
        """V_c(t), m/s, world frame."""
        return np.array([np.interp(t, self.times, self.velocities[:, k]) for k in range(3)])

    def pieces(self, t0: float, t1: float) -> list[tuple[float, float, np.ndarray]]:
        """[(start, length, water)] covering [t0, t1], split where the acceleration changes; water is
        the 2 x 3 array [V_c(start); a_c] the integrator takes (uvms.plant.dynamics)."""
        inner = self.times[(self.times > t0) & (self.times < t1)]
        edges = [t0, *inner.tolist(), t1]
        out = []
        for a, b in zip(edges[:-1], edges[1:]):
            w = np.empty((2, 3))
            w[0] = self.velocity(a)
            w[1] = self._acceleration(0.5 * (a + b))
            out.append((a, b - a, w))
        return out

    def _acceleration(self, t: float) -> np.ndarray:
        k = int(np.searchsorted(self.times, t, side="right"))
        if k == 0 or k == self.times.size:
            return np.zeros(3)
        return (self.velocities[k] - self.velocities[k - 1]) / (self.times[k] - self.times[k - 1])


def constant_current(value) -> np.ndarray:
    """A constant current as a checked 3-vector (m/s, world frame)."""
    try:
        v = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise StateError(f"current: not a vector of numbers ({value!r})") from None
    if v.size != 3:
        raise StateError(f"current: expected 3 values, got {v.size}")
    bad = [k for k in range(3) if not math.isfinite(v[k])]
    if bad:
        raise StateError(f"current[{bad[0]}]: must be finite (got {v[bad[0]]})")
    return np.ascontiguousarray(v)
