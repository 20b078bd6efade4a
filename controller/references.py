"""Reference trajectories x_d(t), x_d_dot(t), x_d_ddot(t) for every task (Section 3.1).

Vector trajectories: ``MinJerk`` (rest-to-rest quintic segments between waypoints, Flash and Hogan
1985), ``Quintic`` (piecewise quintic through waypoints, C2, with central-difference velocities at
interior waypoints), ``Periodic`` (sinusoids ramped in by a min-jerk envelope), ``Hold``.
Orientation: ``OrientationMinJerk`` (slerp with a min-jerk profile between keyframes), whose
velocity and acceleration are world-frame angular velocity and acceleration.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .control_law import TaskReference
from .rotations import quat_exp, quat_log, quat_mul, quat_conj
from uvms.plant.spatial import quat_to_rot


def min_jerk_profile(tau: float) -> tuple[float, float, float]:
    """s, s', s'' of 10 tau^3 - 15 tau^4 + 6 tau^5 on [0, 1] (clamped outside)."""
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    return (10 * tau**3 - 15 * tau**4 + 6 * tau**5, 30 * tau**2 - 60 * tau**3 + 30 * tau**4,
            60 * tau - 180 * tau**2 + 120 * tau**3)


def _segment(times: np.ndarray, t: float) -> int:
    return int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2))


@dataclass(frozen=True)
class Hold:
    value: np.ndarray

    def sample(self, t: float):
        z = np.zeros_like(self.value)
        return self.value.copy(), z, z.copy()


@dataclass(frozen=True)
class MinJerk:
    times: np.ndarray  # increasing, first = start
    points: np.ndarray  # (k, d)

    def sample(self, t: float):
        if t <= self.times[0]:
            return Hold(self.points[0]).sample(t)
        if t >= self.times[-1]:
            return Hold(self.points[-1]).sample(t)
        k = _segment(self.times, t)
        T = self.times[k + 1] - self.times[k]
        s, sd, sdd = min_jerk_profile((t - self.times[k]) / T)
        d = self.points[k + 1] - self.points[k]
        return self.points[k] + s * d, sd / T * d, sdd / T**2 * d


@dataclass(frozen=True)
class Quintic:
    """Piecewise quintic Hermite through waypoints: zero velocity at the ends, zero acceleration at
    every waypoint, central-difference velocity at interior waypoints (C2 overall)."""

    times: np.ndarray
    points: np.ndarray

    def __post_init__(self):
        v = np.zeros_like(self.points)
        v[1:-1] = (self.points[2:] - self.points[:-2]) / (self.times[2:] - self.times[:-2])[:, None]
        object.__setattr__(self, "_v", v)

    def sample(self, t: float):
        if t <= self.times[0]:
            return Hold(self.points[0]).sample(t)
        if t >= self.times[-1]:
            return Hold(self.points[-1]).sample(t)
        k = _segment(self.times, t)
        T = self.times[k + 1] - self.times[k]
        u = (t - self.times[k]) / T
        p0, p1, v0, v1 = self.points[k], self.points[k + 1], self._v[k] * T, self._v[k + 1] * T
        # quintic Hermite basis with zero end accelerations
        h = np.array([1 - 10 * u**3 + 15 * u**4 - 6 * u**5, u - 6 * u**3 + 8 * u**4 - 3 * u**5,
                      -4 * u**3 + 7 * u**4 - 3 * u**5, 10 * u**3 - 15 * u**4 + 6 * u**5])
        hd = np.array([-30 * u**2 + 60 * u**3 - 30 * u**4, 1 - 18 * u**2 + 32 * u**3 - 15 * u**4,
                       -12 * u**2 + 28 * u**3 - 15 * u**4, 30 * u**2 - 60 * u**3 + 30 * u**4])
        hdd = np.array([-60 * u + 180 * u**2 - 120 * u**3, -36 * u + 96 * u**2 - 60 * u**3,
                        -24 * u + 84 * u**2 - 60 * u**3, 60 * u - 180 * u**2 + 120 * u**3])
        P = np.vstack([p0, v0, v1, p1])
        return h @ P, hd @ P / T, hdd @ P / T**2


@dataclass(frozen=True)
class Periodic:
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

    def _envelope(self, t: float) -> tuple[float, float, float]:
        if self.ramp <= 0:
            return 1.0, 0.0, 0.0
        a1, d1, dd1 = min_jerk_profile((t - self.start) / self.ramp)
        a2, d2, dd2 = min_jerk_profile((self.stop - t) / self.ramp) if np.isfinite(self.stop) else (1.0, 0.0, 0.0)
        d1, dd1, d2, dd2 = d1 / self.ramp, dd1 / self.ramp**2, -d2 / self.ramp, dd2 / self.ramp**2
        return a1 * a2, d1 * a2 + a1 * d2, dd1 * a2 + 2 * d1 * d2 + a1 * dd2

    def sample(self, t: float):
        tt = min(max(t, self.start), self.stop)  # frozen outside [start, stop]
        a, ad, add = self._envelope(tt)
        if tt != t:
            ad = add = 0.0
        w = 2 * np.pi * self.frequency
        arg = w * (tt - self.start) + self.phase
        sn, cs = np.sin(arg), np.cos(arg)
        wt = w if tt == t else np.zeros_like(w)
        A = self.amplitude
        return (self.center + a * A * sn, A * (ad * sn + a * wt * cs),
                A * (add * sn + 2 * ad * wt * cs - a * wt**2 * sn))


@dataclass(frozen=True)
class Sum:
    """The sum of several vector trajectories (e.g. a transfer with a periodic path on top)."""

    parts: tuple

    def sample(self, t: float):
        x, xd, xdd = self.parts[0].sample(t)
        for part in self.parts[1:]:
            a, b, c = part.sample(t)
            x, xd, xdd = x + a, xd + b, xdd + c
        return x, xd, xdd


@dataclass(frozen=True)
class OrientationMinJerk:
    """Keyframe quaternions q_k at times t_k; between them q(t) = q_k (x) exp(s(tau) phi_k) with
    phi_k = log(q_k^-1 q_{k+1}) (body-frame rotation vector) and s the min-jerk profile."""

    times: np.ndarray
    quats: np.ndarray  # (k, 4)

    def sample(self, t: float):
        if t <= self.times[0] or len(self.times) == 1:
            return self.quats[0].copy(), np.zeros(3), np.zeros(3)
        if t >= self.times[-1]:
            return self.quats[-1].copy(), np.zeros(3), np.zeros(3)
        k = _segment(self.times, t)
        T = self.times[k + 1] - self.times[k]
        s, sd, sdd = min_jerk_profile((t - self.times[k]) / T)
        phi = quat_log(quat_mul(quat_conj(self.quats[k]), self.quats[k + 1]))
        q = quat_mul(self.quats[k], quat_exp(s * phi))
        R = quat_to_rot(np.ascontiguousarray(q))
        return q, R @ (sd / T * phi), R @ (sdd / T**2 * phi)  # constant axis: omega_dot = R s'' phi


@dataclass(frozen=True)
class TaskTrajectory:
    """The reference of one task: a vector trajectory, and for pose tasks an orientation one.
    ``cg_momentum`` pads the derivatives with h_rot_d = 0 (Section 4)."""

    position: object
    orientation: object | None = None
    cg_momentum: bool = False

    def at(self, t: float) -> TaskReference:
        x, xd, xdd = self.position.sample(t)
        if self.orientation is not None:
            q, w, wd = self.orientation.sample(t)
            return TaskReference(np.concatenate([x, q]), np.concatenate([xd, w]), np.concatenate([xdd, wd]))
        if self.cg_momentum:
            return TaskReference(x, np.concatenate([xd, np.zeros(3)]), np.concatenate([xdd, np.zeros(3)]))
        return TaskReference(np.asarray(x, float), np.asarray(xd, float), np.asarray(xdd, float))
