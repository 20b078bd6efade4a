"""Plausibility of a loaded vehicle: values that are valid numbers but describe no real body.

The schema and ``vehicle._build`` check that a file is well formed (types, positive masses, positive
definite inertias, a tree). These checks compare its numbers with each other and with what bodies
in water or space are: link densities against water and materials, displaced volumes against the
link's geometry, centres against the link's extent, joint ranges and angles against radians, the
environment against planets and liquids. A file that fails them would load and then diverge or
run with no effect (a 1e-30 kg link, a CG a kilometre off): it is refused with one line naming the
field and the plausible range; values a user might mean (a fluid that is not water) log a warning.
The ranges are in docs/vehicle-format.md.
"""

from __future__ import annotations

import logging

import numpy as np

from .errors import VehicleError

log = logging.getLogger(__name__)

DENSITY = (1.0, 25_000.0)  # kg/m^3 of a link: lighter than air at sea level (1.2), denser than osmium (22 590)
MASS = (1e-6, 1e8)  # kg of a link: a milligram to a large ship
VOLUME_OVER_GEOMETRY = (1.1, 2.0)  # displaced volume / the geometry's: warn above the first, refuse above the second
MIN_EXTENT = 1.0  # m: how far a centre may lie outside its link when the vehicle's links are smaller than this
MIN_JOINT_RANGE = 1e-3  # rad (0.06 deg): a joint with less range cannot move; it is part of its link
MAX_ANGLE = 2 * np.pi  # rad, of rpy angles: larger ones are degrees, or meaningless
GRAVITY = (30.0, 1000.0)  # m/s^2: warn above (Jupiter 24.8), refuse above (the Sun's surface 274)
FLUID_DENSITY = (900.0, 1100.0, 15_000.0)  # kg/m^3: warn outside water's range; refuse above (mercury 13 546)


def check_plausible(vehicle, src: str) -> None:
    """Refuse (VehicleError) or warn about the values of ``vehicle`` no real body has."""
    _environment(vehicle, src)
    on = [{"joints": [], "points": []} for _ in vehicle.links]  # what each link carries, in one pass
    for j in vehicle.joints:
        on[j.parent]["joints"].append(j.origin)
    for t in vehicle.thrusters:
        on[t.link]["points"].append((f"thrusters[{t.name}].position", t.position))
    for f in vehicle.frames.values():
        on[f.link]["points"].append((f"links[{vehicle.links[f.link].name}].frames[{f.name}].position", f.position))
    boxes = [_extent(lk, c["joints"]) for lk, c in zip(vehicle.links, on)]
    scale = max([MIN_EXTENT] + [float(np.linalg.norm(hi - lo)) for lo, hi in boxes])
    for lk, box, carried in zip(vehicle.links, boxes, on):
        _mass_and_volume(lk, src)
        _centres(lk, box, carried["points"], scale, src)
    for j in vehicle.joints:
        fld = f"joints[{j.name}]"
        lo, hi = j.limits
        if hi - lo < MIN_JOINT_RANGE:
            raise VehicleError(src, f"{fld}.limits", f"a range of {hi - lo:.3g} rad: a joint needs at least "
                               f"{MIN_JOINT_RANGE:g} rad to move (one that cannot is part of its link)")


def _environment(vehicle, src: str) -> None:
    g, rho = vehicle.gravity, vehicle.fluid_density
    if g > GRAVITY[1]:
        raise VehicleError(src, "environment.gravity", f"{g:g} m/s^2 is more than any body's surface gravity "
                           f"(at most {GRAVITY[1]:g}: Earth 9.81, Jupiter 24.8, the Sun 274)")
    if g > GRAVITY[0]:
        log.warning("%s: environment.gravity: %g m/s^2 is more than any planet's (Jupiter 24.8)", src, g)
    if rho > FLUID_DENSITY[2]:
        raise VehicleError(src, "environment.fluid_density", f"{rho:g} kg/m^3 is denser than any liquid (at most "
                           f"{FLUID_DENSITY[2]:g}: water 1000-1030, mercury 13 546; 0 for space)")
    if rho > 0 and not FLUID_DENSITY[0] <= rho <= FLUID_DENSITY[1]:
        log.warning("%s: environment.fluid_density: %g kg/m^3 is not water's (1000-1030)", src, rho)


def geometry_volume(geom: dict | None) -> float | None:
    """The volume of a link's geometry (m^3), or None without one."""
    if geom is None:
        return None
    if geom["shape"] == "cylinder":
        return float(np.pi * geom["radius"] ** 2 * geom["length"])
    return float(np.prod(geom["size"]))


def _mass_and_volume(lk, src: str) -> None:
    fld = f"links[{lk.name}]"
    if lk.geometry is not None and lk.geometry["shape"] == "box" and min(lk.geometry["size"]) <= 0:
        raise VehicleError(src, f"{fld}.geometry.size", f"must be positive (got {_vec(lk.geometry['size'])})")
    body = geometry_volume(lk.geometry)
    if body or lk.volume > 0:  # the link's density: its mass over its body (the geometry, else what it displaces)
        over = f"its geometry's {body:.4g} m^3" if body else f"its displaced volume {lk.volume:.4g} m^3"
        density = lk.mass / (body or lk.volume)
        if not DENSITY[0] <= density <= DENSITY[1]:
            field = "mass" if body or lk.mass < 1.0 else "volume"
            raise VehicleError(src, f"{fld}.{field}", f"{lk.mass:.3g} kg over {over} is {density:.3g} kg/m^3: a "
                               f"link's density is {DENSITY[0]:g} to {DENSITY[1]:g} kg/m^3 (water 1025, steel 7850)")
    if not MASS[0] <= lk.mass <= MASS[1]:
        raise VehicleError(src, f"{fld}.mass", f"{lk.mass:.3g} kg is not a link's mass (plausible: {MASS[0]:g} to "
                           f"{MASS[1]:g} kg)")
    if body and lk.volume > VOLUME_OVER_GEOMETRY[0] * body:
        reason = (f"{lk.volume:.4g} m^3 displaced by a link whose geometry has {body:.4g} m^3 "
                  f"({lk.volume / body:.3g} times as much)")
        if lk.volume > VOLUME_OVER_GEOMETRY[1] * body:
            raise VehicleError(src, f"{fld}.volume", f"{reason}: a body displaces at most about its own volume "
                               f"(at most {VOLUME_OVER_GEOMETRY[1]:g} times its geometry's)")
        log.warning("%s: %s.volume: %s", src, fld, reason)


def _extent(lk, child_joints: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The box (link coordinates) of a link's structure: its origin (the parent joint), its geometry
    and the origins of the joints to its children."""
    points = [np.zeros(3)] + child_joints
    geom = lk.geometry
    if geom is not None:
        o = np.asarray(geom.get("origin", [0.0, 0.0, 0.0]), float)
        if geom["shape"] == "cylinder":
            r, L = geom["radius"], geom["length"]
            points += [o + [0.0, -r, -r], o + [L, r, r]]
        else:
            half = np.abs(np.asarray(geom["size"], float)) / 2
            points += [o - half, o + half]
    pts = np.array(points)
    return pts.min(axis=0), pts.max(axis=0)


def _centres(lk, box, carried: list, scale: float, src: str) -> None:
    """The CG, centre of buoyancy and damping point of a link, and the points it carries (thrusters,
    frames), lie within ``scale`` (the size of the vehicle's largest link, at least MIN_EXTENT) of its extent."""
    fld = f"links[{lk.name}]"
    points = [(f"{fld}.cg", lk.cg), (f"{fld}.cb", lk.cb), (f"{fld}.damping.at", lk.damping_point), *carried]
    lo, hi = box
    for name, p in points:
        outside = float(np.linalg.norm(np.maximum(0.0, np.maximum(lo - p, p - hi))))
        if outside > scale:
            span = " x ".join(f"[{a:.3g}, {b:.3g}]" for a, b in zip(lo, hi))
            raise VehicleError(src, name, f"{_vec(p)} m lies "
                               f"{outside:.4g} m outside the link ({span} m: its geometry and joints); a point of a "
                               f"link lies within {scale:.3g} m of it (the size of the largest link)")


def check_angles(rpy, src: str, fld: str) -> None:
    """Roll, pitch and yaw (a joint's or a frame's ``rpy``) in radians, within +-2 pi."""
    if rpy is not None and np.abs(np.asarray(rpy, float)).max(initial=0.0) > MAX_ANGLE:
        raise VehicleError(src, fld, f"{_vec(rpy)} is beyond "
                           "+-2 pi: angles are in radians (degrees given?)")


def _vec(values) -> str:
    return "[" + ", ".join(f"{float(x):.4g}" for x in values) + "]"


NET_BUOYANCY_SHARE = 0.05  # |buoyancy - weight| / weight above which `vehicle check` warns (in water)


def net_buoyancy(vehicle) -> tuple[float, float]:
    """(net buoyancy B - W in N, weight W in N) of the whole vehicle: rho g sum(V) - g sum(m), the
    restoring force's vertical part (eq. (1b)'s g(xi) at any attitude; positive: it rises)."""
    g, rho = vehicle.gravity, vehicle.fluid_density
    weight = g * sum(lk.mass for lk in vehicle.links)
    return rho * g * sum(lk.volume for lk in vehicle.links) - weight, weight


def buoyancy_warning(vehicle) -> str | None:
    """A warning when the net buoyancy exceeds NET_BUOYANCY_SHARE of the weight (None otherwise):
    the thrusters then hold it all the time, and a controller whose model differs sees it as a
    disturbance."""
    net, weight = net_buoyancy(vehicle)
    if not FLUID_DENSITY[0] <= vehicle.fluid_density <= FLUID_DENSITY[1]:
        return None  # no fluid (space), or one that is not water: the environment's own warning speaks
    if weight <= 0 or abs(net) <= NET_BUOYANCY_SHARE * weight:
        return None
    mass = sum(lk.mass for lk in vehicle.links)
    return (f"net buoyancy {net:+.0f} N ({100 * abs(net) / weight:.0f} % of the weight {weight:.0f} N, "
            f"{'rises' if net > 0 else 'sinks'}): the thrusters must hold it; neutral would be a mass of "
            f"{mass + net / vehicle.gravity:.4g} kg for the {mass:.4g} kg given, or that displaced volume")


def model_mismatch(plant, model) -> str | None:
    """One line when the controller's model ``model`` differs from the plant vehicle ``plant`` in
    mass or net buoyancy (what it must hold and accelerate), naming both and the largest difference;
    None when they agree (to 0.1 % and 1 N), as a model without added mass does (Assumption 4)."""
    mass = [sum(lk.mass for lk in v.links) for v in (plant, model)]
    net = [net_buoyancy(v)[0] for v in (plant, model)]
    g = max(plant.gravity, model.gravity, 1e-9)
    d_mass, d_net = abs(mass[0] - mass[1]), abs(net[0] - net[1])
    if d_mass <= 1e-3 * max(mass) and d_net <= max(1.0, 1e-3 * g * max(mass)):
        return None
    largest = (f"net buoyancy {net[0]:+.0f} N against {net[1]:+.0f} N" if d_net >= g * d_mass else
               f"mass {mass[0]:.4g} kg against {mass[1]:.4g} kg")
    return (f"the plant {plant.name} differs from the controller's model {model.name}: {largest} "
            f"(mass {mass[0]:.4g} / {mass[1]:.4g} kg, net buoyancy {net[0]:+.0f} / {net[1]:+.0f} N)")


def divergence_hint(plant, model, saturated: float = 0.0) -> str:
    """The likely cause of a run that diverged, from what can be seen: a model mismatch, actuators
    saturated (``saturated``: the share of recent commands outside the limits), else a singular
    configuration."""
    causes = []
    mismatch = model_mismatch(plant, model)
    if mismatch:
        causes.append(f"{mismatch}: the controller does not hold the difference (use a controller_model "
                      f"that matches, or a neutral plant)")
    if saturated > 0:
        causes.append(f"{100 * saturated:.0f} % of the last commands were outside the actuator limits")
    if not causes:
        causes.append("no model mismatch or saturation seen: likely a singular configuration the references "
                      "pass near (check the feasibility margin, min_singular_value)")
    return "likely cause: " + "; ".join(causes)
