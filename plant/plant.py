"""The plant: a vehicle's state advanced over an interval under held (zero-order-hold) inputs.

This is the object the plant FMU (#4) and the in-process simulation (#3) step. Integration is
classical RK4 with substeps no longer than ``max_step``, so the accuracy does not depend on the
interval the caller asks for; the quaternion is renormalised after every substep. The state is
integrated relative to the water (``uvms_plant_advance`` of the compiled core), in a current that is constant
or a ``CurrentProfile`` of time (substeps then also end where its acceleration changes). Assigning
``plant.current`` between intervals changes the current as a step: the vehicle keeps its velocity
over the ground (no impulse), which is how an importer's piecewise-constant input is taken.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from .ccore import address
from .currents import CurrentProfile, constant_current
from .dynamics import water
from .errors import StateError
from .model import Model

log = logging.getLogger(__name__)
_F64 = np.dtype(np.float64)


class Plant:
    """State ``x = [p; q; theta; nu; theta_dot]`` of a model, and ``advance(dt, tau_thr, tau_joint)``."""

    DEFAULT_MAX_STEP = 0.004  # s: halving it changes a 10 s aiauv trajectory by < 1e-6 (tests)

    def __init__(self, model: Model, max_step: float = DEFAULT_MAX_STEP, current=(0.0, 0.0, 0.0)):
        if not (math.isfinite(max_step) and max_step > 0):
            raise StateError(f"max_step: must be a positive finite number of seconds (got {max_step!r})")
        self.model = model
        self._core = model.core
        self._water_array = np.zeros(6)
        self._water_address = address(self._water_array)
        self.max_step = float(max_step)
        self.current = current
        self.time = 0.0
        n = model.n
        # the state and the next one, in turn: an interval writes the other buffer, so that a failed one
        # leaves the state as it was; each direction's call to the core is prepared once
        self._states = np.zeros((2, 13 + 2 * n))
        self._states[:, 3] = 1.0
        self._k, self._x = 0, self._states[0]
        self._step = np.zeros(2)  # [dt, substeps] the core reads
        self._step_key: tuple | None = None
        self._calls: dict = {}

    @property
    def current(self) -> np.ndarray | CurrentProfile:
        """The water current: a constant 3-vector (m/s, world frame) or a ``CurrentProfile``."""
        return self._current

    @current.setter
    def current(self, value) -> None:
        if isinstance(value, CurrentProfile):
            self._current, self._water = value, None
        else:
            self._current = constant_current(value)
            self._water = self._set_water(water(self._current)) if self._current.any() else None

    def _set_water(self, w: np.ndarray) -> int:
        """The address of this plant's copy of the water [V_c; a_c] (2 x 3) the core reads."""
        self._water_array[:] = np.asarray(w, float).reshape(6)
        return self._water_address

    def current_velocity(self, t: float | None = None) -> np.ndarray:
        """V_c at time t (the plant's time by default), m/s, world frame."""
        if isinstance(self._current, CurrentProfile):
            return self._current.velocity(self.time if t is None else t)
        return self._current.copy()

    # -- state -----------------------------------------------------------------------------
    @property
    def x(self) -> np.ndarray:
        """A copy of the full state [xi; zeta]."""
        return self._x.copy()

    @property
    def xi(self) -> np.ndarray:
        return self._x[: 7 + self.model.n].copy()

    @property
    def zeta(self) -> np.ndarray:
        return self._x[7 + self.model.n:].copy()

    def set_state(self, p=None, q=None, theta=None, nu=None, theta_dot=None, time: float | None = None) -> None:
        """Set any part of the state; the others keep their values. Validated before anything changes."""
        n = self.model.n
        x = self._x.copy()
        for name, value, sl, size in (("p", p, slice(0, 3), 3), ("q", q, slice(3, 7), 4),
                                      ("theta", theta, slice(7, 7 + n), n),
                                      ("nu", nu, slice(7 + n, 13 + n), 6),
                                      ("theta_dot", theta_dot, slice(13 + n, 13 + 2 * n), n)):
            if value is not None:
                x[sl] = self._vector(name, value, size)
        norm = np.linalg.norm(x[3:7])
        if norm < 1e-9:
            raise StateError("q: the attitude quaternion must be non-zero")
        x[3:7] /= norm
        if time is not None and not math.isfinite(time):
            raise StateError(f"time: must be finite (got {time!r})")
        self._x[...] = x
        if time is not None:
            self.time = float(time)

    def set_x(self, x) -> None:
        """Set the full state vector [xi; zeta] at once."""
        n = self.model.n
        x = self._vector("x", x, 13 + 2 * n)
        self.set_state(x[0:3], x[3:7], x[7:7 + n], x[7 + n:13 + n], x[13 + n:])

    def restore(self, x, time: float) -> None:
        """Put back a state saved from ``x`` exactly (bit for bit: no renormalisation)."""
        x = self._vector("x", x, 13 + 2 * self.model.n)
        if not math.isfinite(time):
            raise StateError(f"time: must be finite (got {time!r})")
        self._x[...] = x
        self.time = float(time)

    # -- stepping --------------------------------------------------------------------------
    def advance(self, dt: float, tau_thr, tau_joint, checked: bool = False) -> np.ndarray:
        """Advance by ``dt`` seconds with thruster forces and joint torques held; returns the new state.

        Bad input (wrong size, NaN/inf, dt <= 0) raises StateError and leaves the state untouched.
        ``checked=True`` says the inputs are already float64 arrays of the right sizes with finite
        values (the plant FMU checks them as they are set) and skips that check.
        """
        if not (isinstance(dt, (int, float, np.floating)) and math.isfinite(dt) and dt > 0):
            raise StateError(f"dt: the interval must be a positive finite number of seconds (got {dt!r})")
        if not checked:
            tau_thr = self._vector("tau_thr", tau_thr, self.model.m)
            tau_joint = self._vector("tau_joint", tau_joint, self.model.n)
        core = self._core
        core.set_inputs(tau_thr, tau_joint)
        after = self._states[1 - self._k]
        if self._water is not None or not isinstance(self._current, CurrentProfile):
            if self._step_key != (dt, self.max_step):
                self._step[:] = dt, max(1, math.ceil(dt / self.max_step - 1e-9))
                self._step_key = (dt, self.max_step)
            call = self._calls.get((self._k, self._water))
            if call is None:
                call = self._calls[self._k, self._water] = core.prepare_advance(self._x, self._water, after,
                                                                                self._step)
            status = core.call(call)
        else:  # a current profile: one call per piece of constant acceleration, then the result copied over
            status = 0
            for k, (_, length, w) in enumerate(self._current.pieces(self.time, self.time + float(dt))):
                status = status or core.advance_state(self._x if k == 0 else None, self._set_water(w), length,
                                                      max(1, math.ceil(length / self.max_step - 1e-9)))
            if status == 0:
                after[...] = core.state_out()
        if status == 1:
            raise StateError(f"t = {self.time:.6g} s: an articulated-body inertia became singular; "
                             f"state left unchanged")
        if status != 0:
            raise StateError(f"t = {self.time:.6g} s: the integration diverged (non-finite state); "
                             f"state left unchanged")
        self._k = 1 - self._k
        self._x = after
        self.time += float(dt)
        return after.copy()

    @staticmethod
    def _vector(name: str, value, size: int) -> np.ndarray:
        if value.__class__ is np.ndarray and value.dtype is _F64 and value.shape == (size,) and \
                value.flags.c_contiguous and _all_finite(value):
            return value  # the common case, checked in compiled code
        try:
            v = np.asarray(value, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise StateError(f"{name}: not a vector of numbers ({value!r})") from None
        if v.size != size:
            raise StateError(f"{name}: expected {size} values, got {v.size}")
        bad = np.flatnonzero(~np.isfinite(v))
        if bad.size:
            raise StateError(f"{name}[{bad[0]}]: must be finite (got {v[bad[0]]})")
        return np.ascontiguousarray(v)



def _all_finite(x: np.ndarray) -> bool:
    """Whether every value of the float64 vector x is finite. A finite sum (of Python floats: no numpy
    warnings) says so at a third of the cost of np.isfinite; an infinite or NaN sum (a value that is not
    finite, or finite values whose sum overflows) is settled by np.isfinite."""
    return math.isfinite(sum(x.tolist())) or bool(np.isfinite(x).all())
