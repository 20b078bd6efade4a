"""The multibody model: a loaded ``Vehicle`` turned into the arrays the compiled kernels take."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from .hydrodynamics import rigid_inertia
from .rbda import ModelArrays, pack

if TYPE_CHECKING:  # (a type only: the vehicle loader builds models to check Assumption 1)
    from .vehicle import Vehicle


@dataclass(frozen=True)
class Model:
    """A vehicle's dynamic model. ``arrays`` feed ``uvms.plant.rbda``; the rest is for people.

    Options: ``added_mass``, ``damping`` and ``restoring`` switch those effects off (the tests of
    energy and momentum conservation, and Assumption 4's rigid controller model, use this).
    """

    vehicle: Vehicle
    arrays: ModelArrays
    added_mass: bool
    damping: bool
    restoring: bool

    @cached_property
    def packed(self) -> tuple:
        """``arrays`` as six arrays (``rbda.pack``): what the compiled entry points take."""
        return pack(self.arrays)

    @property
    def n(self) -> int:
        return self.vehicle.n

    @property
    def m(self) -> int:
        return self.vehicle.m

    @property
    def dof(self) -> int:
        """6 + n: the size of zeta = [nu; theta_dot]."""
        return 6 + self.vehicle.n

    @property
    def total_mass(self) -> float:
        return self.vehicle.total_mass


def build_model(vehicle: Vehicle, added_mass: bool = True, damping: bool = True,
                restoring: bool = True) -> Model:
    """Build the model arrays of a vehicle (link order = vehicle order, base first)."""
    links, joints, thr = vehicle.links, vehicle.joints, vehicle.thrusters
    nb = len(links)
    parent = np.full(nb, -1, dtype=np.int64)
    E_tree = np.tile(np.eye(3), (nb, 1, 1))
    r_tree = np.zeros((nb, 3))
    axis = np.zeros((nb, 3))
    for j in joints:
        parent[j.child] = j.parent
        E_tree[j.child] = j.rotation.T  # parent axes -> joint axes
        r_tree[j.child] = j.origin
        axis[j.child] = j.axis
    I_rb = np.array([rigid_inertia(lk.mass, lk.cg, lk.inertia_cg) for lk in links])
    I = I_rb + np.array([lk.added_mass if added_mass else np.zeros((6, 6)) for lk in links])
    d_scale = 1.0 if damping else 0.0
    arrays = ModelArrays(
        parent=parent, E_tree=np.ascontiguousarray(E_tree), r_tree=r_tree, axis=axis,
        I=np.ascontiguousarray(I),
        mass=np.array([lk.mass for lk in links]), cg=np.array([lk.cg for lk in links]),
        volume=np.array([lk.volume for lk in links]), cb=np.array([lk.cb for lk in links]),
        D_lin=np.array([lk.damping_linear for lk in links]) * d_scale,
        D_quad=np.array([lk.damping_quadratic for lk in links]) * d_scale,
        r_d=np.array([lk.damping_point for lk in links]),
        thr_link=np.array([t.link for t in thr], dtype=np.int64),
        thr_pos=np.array([t.position for t in thr]).reshape(-1, 3),
        thr_dir=np.array([t.direction for t in thr]).reshape(-1, 3),
        env=np.array([vehicle.gravity if restoring else 0.0, vehicle.fluid_density]),
        I_rb=np.ascontiguousarray(I_rb),
    )
    return Model(vehicle, arrays, added_mass, damping, restoring)
