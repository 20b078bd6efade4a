"""The signals a plant publishes (docs/interface.md), as arrays an FMU adapter registers once: the
state outputs, set after every step, and the derived ones — the CG, the momentum about the CG
(eq. 16) and the link poses — computed only when read after a step (most importers read few of them)."""

from __future__ import annotations

import numpy as np

from .kinematics import cg_position, link_poses, momentum
from .model import Model
from .spatial import rots_to_quats

STATE = ("p", "q", "theta", "nu", "theta_dot")


class PlantSignals:
    """``out[name]`` for the state, ``p_cg`` and ``h``; ``links[link] = (p, q)`` for each link."""

    def __init__(self, model: Model):
        n = model.n
        self.model = model
        self.out = {k: np.zeros(s) for k, s in (("p", 3), ("q", 4), ("theta", n), ("nu", 6), ("theta_dot", n),
                                                   ("p_cg", 3), ("h", 6))}
        self.links = {lk.name: (np.zeros(3), np.zeros(4)) for lk in model.vehicle.links}
        self._xi = np.zeros(7 + n)
        self._zeta = np.zeros(6 + n)
        self._poses_stale = self._momentum_stale = True

    def publish(self, x: np.ndarray) -> None:
        """The state x = [p; q; theta; nu; theta_dot] after a step; the derived signals go stale."""
        n, o = self.model.n, self.out
        o["p"][:], o["q"][:], o["theta"][:] = x[0:3], x[3:7], x[7:7 + n]
        o["nu"][:], o["theta_dot"][:] = x[7 + n:13 + n], x[13 + n:]
        self._xi[:], self._zeta[:] = x[0:7 + n], x[7 + n:]
        self._poses_stale = self._momentum_stale = True

    def refresh_poses(self) -> None:
        """p_cg and the link poses, if stale."""
        if self._poses_stale:
            R, origins = link_poses(self.model, self._xi)
            self.out["p_cg"][:] = cg_position(self.model, self._xi, poses=(R, origins))
            quats = rots_to_quats(np.ascontiguousarray(R))
            for i, (p, q) in enumerate(self.links.values()):
                p[:], q[:] = origins[i], quats[i]
            self._poses_stale = False

    def refresh_momentum(self) -> None:
        """h, the total momentum about the CG (eq. 16), if stale."""
        if self._momentum_stale:
            self.out["h"][:] = momentum(self.model, self._xi, self._zeta)
            self._momentum_stale = False
