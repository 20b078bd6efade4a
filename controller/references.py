"""Reference trajectories x_d(t), x_d_dot(t), x_d_ddot(t) for every task (Section 3.1).

Vector trajectories: ``MinJerk`` (rest-to-rest quintic segments between waypoints, Flash and Hogan
1985), ``Quintic`` (piecewise quintic through waypoints, C2, with central-difference velocities at
interior waypoints), ``Periodic`` (sinusoids ramped in by a min-jerk envelope), ``Hold``.
Orientation: ``OrientationMinJerk`` (slerp with a min-jerk profile between keyframes), whose
velocity and acceleration are world-frame angular velocity and acceleration.

How they are evaluated, and why: the closed loop samples every task's reference once per control
step (issue 13: the paper scenario's three tasks cost about 41 us per step when each sample was a
chain of numpy calls on scalars and 2- to 7-element arrays, where numpy's per-call overhead of about
0.3-1 us dwarfs the arithmetic). A trajectory is a handful of scalar polynomials and sinusoids, so
each one is evaluated here in plain Python floats: the segment found by ``bisect`` on a tuple of
times, the per-segment constants (start, duration, its square, waypoints, differences, Hermite
velocities, the keyframes' rotation vectors) computed once in ``__post_init__``, and one numpy
array built per returned vector. That is cheaper than a numba sampler (whose call and array boxing
cost about as much as the arithmetic) and keeps the operations, in their order, those of the
equations: ``MinJerk``, ``Hold``, ``Periodic`` and ``Sum`` give the same numbers to the last bit as
the earlier numpy code (same IEEE operations, libm's pow, sin and cos); ``Quintic`` and
``OrientationMinJerk`` used BLAS (matrix products, a BLAS norm) whose summation order and fused
multiply-adds depend on the machine, and agree with it to a few units in the last place
(tests/test_references_fast.py).
"""

from __future__ import annotations

from bisect import bisect_right
from math import cos, isfinite, nan, sin, sqrt
from dataclasses import dataclass

import numpy as np

from .control_law import TaskReference
from .rotations import quat_conj, quat_log, quat_mul


def min_jerk_profile(tau: float) -> tuple[float, float, float]:
    """s, s', s'' of 10 tau^3 - 15 tau^4 + 6 tau^5 on [0, 1] (clamped outside)."""
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    t2, t3, t4, t5 = tau**2, tau**3, tau**4, tau**5  # libm's pow, once per power
    return 10 * t3 - 15 * t4 + 6 * t5, 30 * t2 - 60 * t3 + 30 * t4, 60 * tau - 180 * t2 + 120 * t3


def _segment(times: tuple[float, ...], t: float) -> int:
    """Index k of the segment [t_k, t_k+1) holding t, clamped to the first and last segments."""
    k = bisect_right(times, t) - 1
    return 0 if k < 0 else k if k < len(times) - 2 else len(times) - 2


def _floats_of(trajectory):
    """The trajectory's sampler returning sequences of floats (``sample`` for foreign objects)."""
    return getattr(trajectory, "_floats", None) or trajectory.sample


class _Vector:
    """A vector trajectory: ``_floats(t)`` gives x, xd, xdd as sequences of floats."""

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """x_d(t), x_d_dot(t), x_d_ddot(t) as new arrays."""
        x, xd, xdd = self._floats(t)
        return np.array(x, float), np.array(xd, float), np.array(xdd, float)


def _set(obj, **values) -> None:
    for key, value in values.items():
        object.__setattr__(obj, key, value)


@dataclass(frozen=True)
class Hold(_Vector):
    value: np.ndarray

    def __post_init__(self):
        _set(self, _x=tuple(np.asarray(self.value, float).tolist()), _z=(0.0,) * np.size(self.value))

    def sample(self, t: float):
        z = np.zeros(np.shape(self.value), np.asarray(self.value).dtype)
        return np.array(self.value), z, z.copy()

    def _floats(self, t: float):
        return self._x, self._z, self._z


class _Waypoints(_Vector):
    """Times and points of a piecewise trajectory: the ends as constants, the times as a tuple."""

    def _prepare(self) -> list[tuple[float, float, float, list[float]]]:
        t = tuple(float(s) for s in np.asarray(self.times, float))
        P = np.asarray(self.points, float)
        z = (0.0,) * P.shape[1]
        _set(self, _t=t, _first=(tuple(P[0].tolist()), z, z), _last=(tuple(P[-1].tolist()), z, z))
        return [(t[k], t[k + 1] - t[k], (t[k + 1] - t[k])**2) for k in range(len(t) - 1)]


@dataclass(frozen=True)
class MinJerk(_Waypoints):
    times: np.ndarray  # increasing, first = start
    points: np.ndarray  # (k, d)

    def __post_init__(self):
        P = np.asarray(self.points, float)
        # per segment: t_k, T, T^2, p_k, p_k+1 - p_k
        _set(self, _segs=[(t0, T, T2, list(zip(P[k].tolist(), (P[k + 1] - P[k]).tolist())))
                          for k, (t0, T, T2) in enumerate(self._prepare())])

    def _floats(self, t: float):
        if t <= self._t[0]:
            return self._first
        if t >= self._t[-1]:
            return self._last
        t0, T, T2, pd = self._segs[_segment(self._t, t)]
        s, sd, sdd = min_jerk_profile((t - t0) / T)
        a, b = sd / T, sdd / T2
        x, xd, xdd = [], [], []  # (loops with append: faster than comprehensions on 3.11)
        for p, d in pd:
            x.append(p + s * d)
            xd.append(a * d)
            xdd.append(b * d)
        return x, xd, xdd


@dataclass(frozen=True)
class Quintic(_Waypoints):
    """Piecewise quintic Hermite through waypoints: zero velocity at the ends, zero acceleration at
    every waypoint, central-difference velocity at interior waypoints (C2 overall)."""

    times: np.ndarray
    points: np.ndarray

    def __post_init__(self):
        times, P = np.asarray(self.times, float), np.asarray(self.points, float)
        v = np.zeros_like(P)
        v[1:-1] = (P[2:] - P[:-2]) / (times[2:] - times[:-2])[:, None]
        # per segment: t_k, T, T^2 and the columns (p_k, v_k T, v_k+1 T, p_k+1) of each coordinate
        _set(self, _v=v, _segs=[(t0, T, T2, list(zip(P[k].tolist(), (v[k] * T).tolist(),
                                                      (v[k + 1] * T).tolist(), P[k + 1].tolist())))
                                for k, (t0, T, T2) in enumerate(self._prepare())])

    def _floats(self, t: float):
        if t <= self._t[0]:
            return self._first
        if t >= self._t[-1]:
            return self._last
        t0, T, T2, cols = self._segs[_segment(self._t, t)]
        u = (t - t0) / T
        u2, u3, u4, u5 = u**2, u**3, u**4, u**5
        # quintic Hermite basis with zero end accelerations, and its first two derivatives
        h0, h1, h2, h3 = (1 - 10 * u3 + 15 * u4 - 6 * u5, u - 6 * u3 + 8 * u4 - 3 * u5,
                          -4 * u3 + 7 * u4 - 3 * u5, 10 * u3 - 15 * u4 + 6 * u5)
        d0, d1, d2, d3 = (-30 * u2 + 60 * u3 - 30 * u4, 1 - 18 * u2 + 32 * u3 - 15 * u4,
                          -12 * u2 + 28 * u3 - 15 * u4, 30 * u2 - 60 * u3 + 30 * u4)
        a0, a1, a2, a3 = (-60 * u + 180 * u2 - 120 * u3, -36 * u + 96 * u2 - 60 * u3,
                          -24 * u + 84 * u2 - 60 * u3, 60 * u - 180 * u2 + 120 * u3)
        return ([h0 * p0 + h1 * v0 + h2 * v1 + h3 * p1 for p0, v0, v1, p1 in cols],
                [(d0 * p0 + d1 * v0 + d2 * v1 + d3 * p1) / T for p0, v0, v1, p1 in cols],
                [(a0 * p0 + a1 * v0 + a2 * v1 + a3 * p1) / T2 for p0, v0, v1, p1 in cols])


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

    def __post_init__(self):
        w = (2 * np.pi * np.asarray(self.frequency, float)).tolist()
        # per coordinate: center, amplitude, omega, phase
        _set(self, _coords=list(zip(np.asarray(self.center, float).tolist(), np.asarray(self.amplitude, float).tolist(),
                                    w, np.asarray(self.phase, float).tolist())))

    def _envelope(self, t: float) -> tuple[float, float, float]:
        if self.ramp <= 0:
            return 1.0, 0.0, 0.0
        a1, d1, dd1 = min_jerk_profile((t - self.start) / self.ramp)
        a2, d2, dd2 = min_jerk_profile((self.stop - t) / self.ramp) if isfinite(self.stop) else (1.0, 0.0, 0.0)
        d1, dd1, d2, dd2 = d1 / self.ramp, dd1 / self.ramp**2, -d2 / self.ramp, dd2 / self.ramp**2
        return a1 * a2, d1 * a2 + a1 * d2, dd1 * a2 + 2 * d1 * d2 + a1 * dd2

    def _floats(self, t: float):
        tt = min(max(t, self.start), self.stop)  # frozen outside [start, stop]
        a, ad, add = self._envelope(tt)
        moving = tt == t
        if not moving:
            ad = add = 0.0
        dt, ad2 = tt - self.start, 2 * ad
        x, xd, xdd = [], [], []
        for c, A, w, ph in self._coords:
            arg = w * dt + ph
            try:
                sn, cs = sin(arg), cos(arg)
            except ValueError:  # t infinite (no stop): numpy's nan rather than an exception
                sn = cs = nan
            wt = w if moving else 0.0
            x.append(c + a * A * sn)
            xd.append(A * (ad * sn + a * wt * cs))
            xdd.append(A * (add * sn + ad2 * wt * cs - a * (wt * wt) * sn))
        return x, xd, xdd


@dataclass(frozen=True)
class Sum(_Vector):
    """The sum of several vector trajectories (e.g. a transfer with a periodic path on top)."""

    parts: tuple

    def __post_init__(self):
        _set(self, _samplers=tuple(_floats_of(p) for p in self.parts))

    def _floats(self, t: float):
        first, *rest = self._samplers
        x, xd, xdd = first(t)
        for sampler in rest:
            a, b, c = sampler(t)
            sx, sxd, sxdd = [], [], []
            for u, ua, v, va, w, wa in zip(x, a, xd, b, xdd, c):
                sx.append(u + ua)
                sxd.append(v + va)
                sxdd.append(w + wa)
            x, xd, xdd = sx, sxd, sxdd
        return x, xd, xdd


@dataclass(frozen=True)
class OrientationMinJerk:
    """Keyframe quaternions q_k at times t_k; between them q(t) = q_k (x) exp(s(tau) phi_k) with
    phi_k = log(q_k^-1 q_{k+1}) (body-frame rotation vector) and s the min-jerk profile."""

    times: np.ndarray
    quats: np.ndarray  # (k, 4)

    def __post_init__(self):
        t = tuple(float(s) for s in np.asarray(self.times, float))
        Q = np.asarray(self.quats, float)
        z = (0.0, 0.0, 0.0)
        segs = []
        for k in range(len(t) - 1):
            phi = quat_log(quat_mul(quat_conj(Q[k]), Q[k + 1]))
            segs.append((t[k], t[k + 1] - t[k], (t[k + 1] - t[k])**2, tuple(Q[k].tolist()), tuple(phi.tolist())))
        _set(self, _t=t, _segs=segs, _first=(tuple(Q[0].tolist()), z, z), _last=(tuple(Q[-1].tolist()), z, z))

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q_d(t) and the world-frame omega_d(t), omega_d_dot(t) as new arrays."""
        q, w, wd = self._floats(t)
        return np.array(q, float), np.array(w, float), np.array(wd, float)

    def _floats(self, t: float):
        if t <= self._t[0] or len(self._t) == 1:
            return self._first
        if t >= self._t[-1]:
            return self._last
        t0, T, T2, (qw, qx, qy, qz), (p0, p1, p2) = self._segs[_segment(self._t, t)]
        s, sd, sdd = min_jerk_profile((t - t0) / T)
        v0, v1, v2 = s * p0, s * p1, s * p2
        ang = sqrt(v0 * v0 + v1 * v1 + v2 * v2)  # quat_exp(s phi)
        if ang < 1e-12:
            n = sqrt(1 + 0.25 * ang * ang)
            ew, ex, ey, ez = 1.0 / n, 0.5 * v0 / n, 0.5 * v1 / n, 0.5 * v2 / n
        else:
            sa = sin(ang / 2)
            ew, ex, ey, ez = cos(ang / 2), sa * v0 / ang, sa * v1 / ang, sa * v2 / ang
        w = qw * ew - qx * ex - qy * ey - qz * ez  # q = q_k (x) exp(s phi)
        x = qw * ex + qx * ew + qy * ez - qz * ey
        y = qw * ey - qx * ez + qy * ew + qz * ex
        z = qw * ez + qx * ey - qy * ex + qz * ew
        R = ((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),  # quat_to_rot(q)
             (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
             (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))
        a, b = sd / T, sdd / T2
        r0, r1, r2 = a * p0, a * p1, a * p2
        c0, c1, c2 = b * p0, b * p1, b * p2
        # constant axis: omega = R s' phi / T, omega_dot = R s'' phi / T^2
        return ((w, x, y, z), [Ri[0] * r0 + Ri[1] * r1 + Ri[2] * r2 for Ri in R],
                [Ri[0] * c0 + Ri[1] * c1 + Ri[2] * c2 for Ri in R])


@dataclass(frozen=True)
class TaskTrajectory:
    """The reference of one task: a vector trajectory, and for pose tasks an orientation one.
    ``cg_momentum`` pads the derivatives with h_rot_d = 0 (Section 4)."""

    position: object
    orientation: object | None = None
    cg_momentum: bool = False

    def __post_init__(self):
        _set(self, _position=_floats_of(self.position),
             _orientation=None if self.orientation is None else _floats_of(self.orientation), _held=None)
        if isinstance(self.position, Hold) and self.orientation is None:  # constant: copies of one reference
            _set(self, _held=self.at(0.0))

    def at(self, t: float) -> TaskReference:
        """The task's x_d, x_d_dot, x_d_ddot at time t, as new arrays."""
        if self._held is not None:
            return TaskReference(self._held.x.copy(), self._held.xd.copy(), self._held.xdd.copy())
        x, xd, xdd = self._position(t)
        if self._orientation is not None:
            q, w, wd = self._orientation(t)
            return TaskReference(np.array([*x, *q], float), np.array([*xd, *w], float), np.array([*xdd, *wd], float))
        if self.cg_momentum:
            return TaskReference(np.array(x, float), np.array([*xd, 0.0, 0.0, 0.0], float),
                                 np.array([*xdd, 0.0, 0.0, 0.0], float))
        return TaskReference(np.array(x, float), np.array(xd, float), np.array(xdd, float))
