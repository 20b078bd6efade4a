"""UVMS plant model: vehicle descriptions and the dynamics of eq. (1a)-(1b) of the paper.

Stable public API::

    from uvms.plant import load_vehicle, build_model, Plant
    vehicle = load_vehicle("aiauv")            # or a path to a .toml file
    model = build_model(vehicle)               # added_mass=, damping=, restoring= switches
    M = mass_matrix(model, theta); h = bias_forces(model, xi, zeta); B = input_matrix(model, theta)
    plant = Plant(model, current=(0.5, 0, 0)); plant.advance(0.01, tau_thr, tau_joint)
"""

from .currents import CurrentProfile
from .dynamics import (T_matrix, bias_forces, coriolis_forces, coriolis_matrix, damping_forces, damping_matrix,
                       forward_dynamics, input_matrix, inverse_dynamics, mass_matrix, restoring_forces)
from .errors import StateError, UvmsError, VehicleError
from .kinematics import (cg_position, frame_jacobian, frame_of, frame_pose, link_jacobians, link_poses,
                         momentum, rigid_body_momentum)
from .model import Model, build_model
from .plant import Plant
from .urdf import to_urdf
from .vehicle import Vehicle, load_vehicle, shipped_vehicles

__all__ = [
    "T_matrix", "bias_forces", "coriolis_forces", "coriolis_matrix", "damping_forces", "damping_matrix", "forward_dynamics",
    "input_matrix", "inverse_dynamics", "mass_matrix", "restoring_forces", "StateError", "UvmsError",
    "VehicleError", "cg_position", "frame_jacobian", "frame_of", "frame_pose", "link_jacobians", "link_poses",
    "momentum", "rigid_body_momentum", "CurrentProfile", "Model", "build_model", "Plant", "to_urdf", "Vehicle",
    "load_vehicle", "shipped_vehicles",
]
