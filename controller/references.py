"""Reference trajectories x_d(t), x_d_dot(t), x_d_ddot(t) for every task (Section 3.1).

Vector trajectories: ``MinJerk`` (rest-to-rest quintic segments between waypoints, Flash and Hogan
1985), ``Quintic`` (piecewise quintic through waypoints, C2, with central-difference velocities at
interior waypoints), ``Periodic`` (sinusoids ramped in by a min-jerk envelope), ``Hold``, ``Sum``.
Orientation: ``OrientationMinJerk`` (slerp with a min-jerk profile between keyframes), whose
velocity and acceleration are world-frame angular velocity and acceleration.

The classes hold and check the parameters; the evaluation is the compiled core's
(controller/core/references.c, one implementation for Python and every FMU, issue 19): the
parameters go into the flat ``ints``/``reals`` buffers of docs/core.md once, and ``References``
evaluates every task of a scenario in one call into one stacked array, as the controller takes it
(about 1.5 us per control step for the paper's three tasks, where a sample of each task in Python
cost 10-18 us). ``sample``/``at`` of one trajectory go through the same code. A user's own vector
trajectory (any object with ``sample(t) -> (x, xd, xdd)``) still works in a ``Sum`` or a
``TaskTrajectory``; those are then combined in Python.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from uvms.plant import ccore

from .control_law import TaskReference
from .errors import ControllerError
from .rotations import quat_conj, quat_log, quat_mul

# node kinds and record sizes of controller/core/references.h
HOLD, MIN_JERK, QUINTIC, PERIODIC, SUM, ORIENTATION = range(6)
HEADER_INTS, TASK_INTS = 3, 3
_SLOT = {ORIENTATION: lambda d: 4 + 2 * d}  # doubles of a node's output slot (others: 3 d)


def _set(obj, **values) -> None:
    for key, value in values.items():
        object.__setattr__(obj, key, value)


def _native(trajectory) -> bool:
    """Whether the core evaluates ``trajectory`` (this module's classes, sums of them)."""
    if isinstance(trajectory, Sum):
        return all(_native(p) for p in trajectory.parts)
    return isinstance(trajectory, (_Vector, OrientationMinJerk))


class _Buffers:
    """The ints and reals of a references model being written (docs/core.md, "references")."""

    def __init__(self):
        self.tasks: list[int] = []
        self.nodes: list[list[int]] = []
        self.children: list[int] = []
        self.reals: list[float] = []
        self.scratch = 0

    def node(self, kind: int, d: int, count: int, reals: Sequence[float]) -> int:
        """A new node with its parameters; its index."""
        slot = _SLOT.get(kind, lambda d: 3 * d)(d)
        self.nodes.append([kind, d, count, len(self.reals), len(self.children), self.scratch])
        self.reals += [float(r) for r in reals]
        self.scratch += slot
        return len(self.nodes) - 1

    def sum(self, parts: Sequence) -> int:
        """A sum node, then its parts (each later in the list than the sum, as the core requires)."""
        d = parts[0].dim
        index = self.node(SUM, d, len(parts), ())
        first = len(self.children)
        self.children += [-1] * len(parts)
        for k, part in enumerate(parts):
            self.children[first + k] = part._emit(self)
        return index

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        ints = [len(self.tasks) // TASK_INTS, len(self.nodes), self.scratch, *self.tasks,
                *(i for n in self.nodes for i in n), *self.children]
        return np.array(ints, np.int32), np.array(self.reals, np.float64)


_CORE = {}


def _core():
    """The core's references functions, declared once."""
    if not _CORE:
        p, i, d = ctypes.c_void_p, ctypes.c_int, ctypes.c_double
        _CORE.update(sizeof_model=ccore.declare("uvms_references_sizeof_model", [], ctypes.c_size_t),
                     sizeof_data=ccore.declare("uvms_references_sizeof_data", [], ctypes.c_size_t),
                     model_init=ccore.declare("uvms_references_model_init", [p, p, i, p, i]),
                     data_size=ccore.declare("uvms_references_data_size", [p], ctypes.c_size_t),
                     data_init=ccore.declare("uvms_references_data_init", [p, p, p], None),
                     eval=ccore.declare("uvms_references_eval", [p, p, d, p]))
    return _CORE


class References:
    """Every task's x_d, x_d_dot^aug and x_d_ddot^aug, evaluated by the core in one call.

    ``stacked(t)`` is [x_d; x_d_dot^aug; x_d_ddot^aug] of all tasks (``control_law.stack_references``)
    in one array that the next call overwrites; ``at(t)`` the tasks' ``TaskReference`` views into it."""

    def __init__(self, trajectories: Sequence["TaskTrajectory"]):
        self.trajectories = list(trajectories)
        buffers = _Buffers()
        for tr in self.trajectories:
            if not tr.native:
                raise ControllerError(f"references: {type(tr.position).__name__} is not a trajectory of "
                                      f"uvms.controller.references (use ReferenceSet)")
            buffers.tasks += [-1 if tr.position is None else tr.position._emit(buffers),
                              -1 if tr.orientation is None else tr.orientation._emit(buffers), int(tr.cg_momentum)]
        self._ints, self._reals = buffers.arrays()
        core = _core()
        self._model = np.zeros(core["sizeof_model"](), np.uint8)
        self._data = np.zeros(core["sizeof_data"](), np.uint8)
        status = core["model_init"](ccore.address(self._model), ccore.address(self._ints), self._ints.size,
                                    ccore.address(self._reals), self._reals.size)
        if status != 0:
            raise ControllerError(f"references: the core refused the trajectories' parameters (status {status}): "
                                  f"times must be finite and strictly increasing, values finite")
        self._scratch = np.zeros(max(1, core["data_size"](ccore.address(self._model))))
        core["data_init"](ccore.address(self._model), ccore.address(self._data), ccore.address(self._scratch))
        sizes = [(tr.value_size, tr.rate_size) for tr in self.trajectories]
        n_values, n_rates = sum(v for v, _ in sizes), sum(r for _, r in sizes)
        self.out = np.zeros(n_values + 2 * n_rates)
        x, xd, xdd = self.out[:n_values], self.out[n_values:n_values + n_rates], self.out[n_values + n_rates:]
        self._views, v0, r0 = [], 0, 0
        for nv, nr in sizes:
            self._views.append(TaskReference(x[v0:v0 + nv], xd[r0:r0 + nr], xdd[r0:r0 + nr]))
            v0, r0 = v0 + nv, r0 + nr
        self._call = (core["eval"], ccore.address(self._model), ccore.address(self._data), ccore.address(self.out))

    def stacked(self, t: float) -> np.ndarray:
        """[x_d; x_d_dot^aug; x_d_ddot^aug] of every task at t (the same array at every call)."""
        fn, m, d, out = self._call
        fn(m, d, t, out)
        return self.out

    def at(self, t: float) -> list[TaskReference]:
        """Every task's references at t, as views into ``stacked(t)`` (overwritten by the next call)."""
        fn, m, d, out = self._call
        fn(m, d, t, out)
        return self._views


class _PythonReferences:
    """``References`` for trajectories the core cannot evaluate (a user's own vector trajectory)."""

    def __init__(self, trajectories: Sequence["TaskTrajectory"]):
        self.trajectories = list(trajectories)

    def stacked(self, t: float) -> np.ndarray:
        refs = self.at(t)
        return np.concatenate([r.x for r in refs] + [r.xd for r in refs] + [r.xdd for r in refs])

    def at(self, t: float) -> list[TaskReference]:
        return [tr.at(t) for tr in self.trajectories]


def reference_set(trajectories: Sequence["TaskTrajectory"]) -> References | _PythonReferences:
    """Every task's references, in one core call when the core evaluates all of them."""
    trajectories = list(trajectories)
    return References(trajectories) if all(tr.native for tr in trajectories) else _PythonReferences(trajectories)


class _Vector:
    """A vector trajectory of ``dim`` coordinates, evaluated by the core."""

    @property
    def dim(self) -> int:
        raise NotImplementedError

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """x_d(t), x_d_dot(t), x_d_ddot(t) as new arrays."""
        core = self.__dict__.get("_one")
        if core is None:
            core = References([TaskTrajectory(self)])
            _set(self, _one=core)
        out, d = core.stacked(t), self.dim
        return out[:d].copy(), out[d:2 * d].copy(), out[2 * d:].copy()


def _points(times, points, what: str) -> tuple[np.ndarray, np.ndarray]:
    t, P = np.asarray(times, float).reshape(-1), np.asarray(points, float)
    if P.ndim != 2 or P.shape[0] != t.size or t.size == 0:
        raise ControllerError(f"{what}: {t.size} times for points of shape {P.shape}")
    return t, P


@dataclass(frozen=True)
class Hold(_Vector):
    value: np.ndarray

    @property
    def dim(self) -> int:
        return int(np.size(self.value))

    def sample(self, t: float):
        z = np.zeros(np.shape(self.value), np.asarray(self.value).dtype)
        return np.array(self.value), z, z.copy()

    def _emit(self, buffers: _Buffers) -> int:
        return buffers.node(HOLD, self.dim, 0, np.asarray(self.value, float).reshape(-1))


@dataclass(frozen=True)
class MinJerk(_Vector):
    times: np.ndarray  # increasing, first = start
    points: np.ndarray  # (k, d)

    @property
    def dim(self) -> int:
        return int(np.shape(self.points)[1])

    def _emit(self, buffers: _Buffers) -> int:
        t, P = _points(self.times, self.points, "MinJerk")
        return buffers.node(MIN_JERK, P.shape[1], t.size, [*t, *P.reshape(-1)])


@dataclass(frozen=True)
class Quintic(_Vector):
    """Piecewise quintic Hermite through waypoints: zero velocity at the ends, zero acceleration at
    every waypoint, central-difference velocity at interior waypoints (C2 overall)."""

    times: np.ndarray
    points: np.ndarray

    @property
    def dim(self) -> int:
        return int(np.shape(self.points)[1])

    def _emit(self, buffers: _Buffers) -> int:
        t, P = _points(self.times, self.points, "Quintic")
        return buffers.node(QUINTIC, P.shape[1], t.size, [*t, *P.reshape(-1)])


@dataclass(frozen=True)
class Periodic(_Vector):
    """center + a(t) amplitude sin(2 pi f (t - start) + phase) for start <= t <= stop, with the
    envelope a(t) ramping from 0 to 1 after ``start`` and back to 0 before ``stop`` by min-jerk
    profiles of ``ramp`` seconds (so the reference starts and ends at rest; no ramp: a = 1)."""

    center: np.ndarray
    amplitude: np.ndarray
    frequency: np.ndarray
    phase: np.ndarray
    start: float = 0.0
    stop: float = np.inf
    ramp: float = 0.0

    @property
    def dim(self) -> int:
        return int(np.size(self.center))

    def _emit(self, buffers: _Buffers) -> int:
        d = self.dim
        arrays = [np.asarray(a, float).reshape(-1) for a in (self.center, self.amplitude, self.frequency, self.phase)]
        if any(a.size != d for a in arrays):
            raise ControllerError(f"Periodic: center, amplitude, frequency and phase of {d} values each, got "
                                  f"{[a.size for a in arrays]}")
        center, amplitude, frequency, phase = arrays
        omega = 2 * np.pi * frequency
        return buffers.node(PERIODIC, d, 0, [*center, *amplitude, *omega, *phase, self.start, self.stop, self.ramp])


@dataclass(frozen=True)
class Sum(_Vector):
    """The sum of several vector trajectories (e.g. a transfer with a periodic path on top)."""

    parts: tuple

    @property
    def dim(self) -> int:
        first = self.parts[0]
        return first.dim if hasattr(first, "dim") else int(np.size(first.sample(0.0)[0]))

    def sample(self, t: float):
        if _native(self):
            return super().sample(t)
        x, xd, xdd = (np.array(a, float) for a in self.parts[0].sample(t))
        for part in self.parts[1:]:
            a, b, c = part.sample(t)
            x, xd, xdd = x + a, xd + b, xdd + c
        return x, xd, xdd

    def _emit(self, buffers: _Buffers) -> int:
        if not self.parts:
            raise ControllerError("Sum: no parts")
        return buffers.sum(self.parts)


@dataclass(frozen=True)
class OrientationMinJerk:
    """Keyframe quaternions q_k at times t_k; between them q(t) = q_k (x) exp(s(tau) phi_k) with
    phi_k = log(q_k^-1 q_{k+1}) (body-frame rotation vector) and s the min-jerk profile."""

    times: np.ndarray
    quats: np.ndarray  # (k, 4)

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q_d(t) and the world-frame omega_d(t), omega_d_dot(t) as new arrays."""
        core = self.__dict__.get("_one")
        if core is None:
            core = References([TaskTrajectory(None, self)])
            _set(self, _one=core)
        out = core.stacked(t)
        return out[:4].copy(), out[4:7].copy(), out[7:].copy()

    def _emit(self, buffers: _Buffers) -> int:
        t, Q = _points(self.times, self.quats, "OrientationMinJerk")
        if Q.shape[1] != 4:
            raise ControllerError(f"OrientationMinJerk: quaternions of 4 values, got {Q.shape[1]}")
        phi = [quat_log(quat_mul(quat_conj(Q[k]), Q[k + 1])) for k in range(t.size - 1)]
        return buffers.node(ORIENTATION, 3, t.size, [*t, *Q.reshape(-1), *np.reshape(phi, -1)])


@dataclass(frozen=True)
class TaskTrajectory:
    """The reference of one task: a vector trajectory, and for pose tasks an orientation one.
    ``cg_momentum`` pads the derivatives with h_rot_d = 0 (Section 4)."""

    position: object
    orientation: object | None = None
    cg_momentum: bool = False

    @property
    def native(self) -> bool:
        """Whether the core evaluates this task's references."""
        return (self.position is None or _native(self.position)) and \
            (self.orientation is None or isinstance(self.orientation, OrientationMinJerk))

    @property
    def value_size(self) -> int:
        return (0 if self.position is None else self.position.dim) + (4 if self.orientation is not None else 0)

    @property
    def rate_size(self) -> int:
        pos = 0 if self.position is None else self.position.dim
        return pos + (3 if self.orientation is not None or self.cg_momentum else 0)

    def at(self, t: float) -> TaskReference:
        """The task's x_d, x_d_dot, x_d_ddot at time t, as new arrays."""
        if self.native:
            core = self.__dict__.get("_one")
            if core is None:
                core = References([self])
                _set(self, _one=core)
            ref = core.at(t)[0]
            return TaskReference(ref.x.copy(), ref.xd.copy(), ref.xdd.copy())
        x, xd, xdd = self.position.sample(t)
        if self.orientation is not None:
            q, w, wd = self.orientation.sample(t)
            return TaskReference(np.concatenate([x, q]), np.concatenate([xd, w]), np.concatenate([xdd, wd]))
        if self.cg_momentum:
            return TaskReference(np.array(x, float), np.concatenate([xd, np.zeros(3)]),
                                 np.concatenate([xdd, np.zeros(3)]))
        return TaskReference(np.array(x, float), np.array(xd, float), np.array(xdd, float))
