"""The signals a plant publishes (docs/interface.md), as arrays an FMU adapter registers once: the
state outputs, set after every step, and the derived ones — the CG, the two momenta about the CG
(eq. 16) and the link poses — computed only when read after a step (most importers read few of them).

The momenta: ``h_rigid`` is the rigid bodies' own momentum, what the controller's first task
(cg-momentum) drives; ``h_with_fluid`` adds the fluid's impulse (added mass, carried by the motion
relative to the water), the quantity Kirchhoff's equations conserve."""

from __future__ import annotations

import numpy as np

from .kinematics import momenta, pose_signals
from .model import Model

STATE = ("p", "q", "theta", "nu", "theta_dot")


class PlantSignals:
    """``out[name]`` for the state, ``p_cg``, ``h_rigid`` and ``h_with_fluid``; ``links[link] = (p, q)``
    for each link. ``plant``: the plant whose current the fluid's impulse is relative to (still water
    without one)."""

    def __init__(self, model: Model, plant=None):
        n = model.n
        self.model = model
        self.plant = plant
        self.out = {k: np.zeros(s) for k, s in (("p", 3), ("q", 4), ("theta", n), ("nu", 6), ("theta_dot", n),
                                                   ("p_cg", 3), ("h_rigid", 6), ("h_with_fluid", 6))}
        # the link poses as views of one block, [origin; quaternion] per row, filled by two assignments
        self._poses = np.zeros((len(model.vehicle.links), 7))
        self.links = {lk.name: (self._poses[i, :3], self._poses[i, 3:]) for i, lk in enumerate(model.vehicle.links)}
        self._xi = np.zeros(7 + n)
        self._zeta = np.zeros(6 + n)
        self._poses_stale = self._momentum_stale = True
        self._xi[3] = 1.0  # a unit quaternion until the first publish
        self.refresh_poses()  # load (or compile) the kernels of the derived signals now, not at the first read
        self.refresh_momentum()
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
            self._poses[:, :3], self._poses[:, 3:], self.out["p_cg"][:] = pose_signals(self.model, self._xi)
            self._poses_stale = False

    def refresh_momentum(self) -> None:
        """h_rigid and h_with_fluid, the momenta about the CG (eq. 16), if stale."""
        if self._momentum_stale:
            current = None if self.plant is None else self.plant.current_velocity()
            self.out["h_rigid"][:], self.out["h_with_fluid"][:] = momenta(self.model, self._xi, self._zeta, current)
            self._momentum_stale = False
