"""The multibody model: a loaded ``Vehicle`` turned into the arrays of the compiled core."""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from .binding import PlantCore
from .hydrodynamics import rigid_inertia

if TYPE_CHECKING:  # (a type only: the vehicle loader builds models to check Assumption 1)
    from .vehicle import Vehicle


class ModelArrays(NamedTuple):
    """The multibody model as plain arrays (what the compiled core's buffers are built from, docs/core.md)."""

    parent: np.ndarray  # (nb,) int64, parent[0] = -1
    E_tree: np.ndarray  # (nb, 3, 3) rotation parent axes -> joint axes at theta = 0
    r_tree: np.ndarray  # (nb, 3) joint origin in parent coordinates
    axis: np.ndarray  # (nb, 3) unit joint axis in child coordinates (row 0 unused)
    I: np.ndarray  # (nb, 6, 6) generalised inertia at link origin (rigid + added mass)
    mass: np.ndarray  # (nb,) rigid-body mass
    cg: np.ndarray  # (nb, 3) centre of gravity in link coordinates
    volume: np.ndarray  # (nb,) displaced volume
    cb: np.ndarray  # (nb, 3) centre of buoyancy in link coordinates
    D_lin: np.ndarray  # (nb, 6, 6) linear damping at r_d (link axes)
    D_quad: np.ndarray  # (nb, 6) quadratic damping coefficients at r_d (link axes)
    r_d: np.ndarray  # (nb, 3) point at which damping acts, link coordinates
    thr_link: np.ndarray  # (m,) int64 link index of each thruster
    thr_pos: np.ndarray  # (m, 3) thruster position, link coordinates
    thr_dir: np.ndarray  # (m, 3) unit thrust direction, link coordinates
    env: np.ndarray  # (2,) [gravity acceleration (NED, +z down), fluid density]
    I_rb: np.ndarray  # (nb, 6, 6) the rigid-body part of I (I - I_rb is the added mass)


_CORES: weakref.WeakValueDictionary = weakref.WeakValueDictionary()  # id(arrays) -> the PlantCore built on them


def core_of(arrays: ModelArrays, source: str = "<model arrays>", link_names: list[str] | None = None) -> PlantCore:
    """The compiled core's model of these arrays, built (and checked) once while a holder keeps it."""
    core = _CORES.get(id(arrays))
    if core is None or core.arrays is not arrays:
        core = PlantCore(arrays, source, link_names)
        core.arrays = arrays
        _CORES[id(arrays)] = core
    return core


@dataclass(frozen=True)
class Model:
    """A vehicle's dynamic model. ``arrays`` feed the compiled core (``core``); the rest is for people.

    Options: ``added_mass``, ``damping`` and ``restoring`` switch those effects off (the tests of
    energy and momentum conservation, and Assumption 4's rigid controller model, use this).
    """

    vehicle: Vehicle
    arrays: ModelArrays
    added_mass: bool
    damping: bool
    restoring: bool

    @cached_property
    def core(self) -> PlantCore:
        """The compiled core's model and data block of ``arrays`` (built and checked on first use)."""
        return core_of(self.arrays, self.vehicle.source, [lk.name for lk in self.vehicle.links])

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
    """Build the model arrays of a vehicle (link order = vehicle order, base first); data the compiled
    core could not take (a zero mass, an inertia not positive definite, an index out of range) is
    refused with the vehicle's file and the field named (``VehicleError``)."""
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
    model = Model(vehicle, arrays, added_mass, damping, restoring)
    model.core  # noqa: B018  (checked and built now: bad data is refused where the model is built)
    return model
