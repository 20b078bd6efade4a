"""Vehicle descriptions: the versioned TOML file format, its loader and its checks.

A vehicle is data (docs/vehicle-format.md): a tree of rigid links joined by revolute joints, with
added mass, damping, buoyancy and thrusters. ``load_vehicle`` reads a shipped name or a file,
validates it against ``schema/vehicle-1.schema.json`` and the physical checks below, and returns a
plain, immutable ``Vehicle``. Every violation is a ``VehicleError`` naming the file, the field and
the reason.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .actuation import check_actuation, thrust_matrix  # noqa: F401  (thrust_matrix: importers)
from .documents import SHIPPED_NAME, check_document, names_a_file, read_toml, shown_name
from .errors import VehicleError
from .plausibility import check_angles, check_plausible
from .hydrodynamics import shift_inertia, strip_theory_added_mass, strip_theory_damping

log = logging.getLogger(__name__)

FORMAT_VERSION = 1
_UNIT_TOL = 1e-6


@dataclass(frozen=True)
class Frame:
    """A named frame fixed to a link (end-effector, sensor...): pose in link coordinates."""

    name: str
    link: int
    position: np.ndarray
    rotation: np.ndarray  # link axes -> frame axes as columns (link_R_frame)


@dataclass(frozen=True)
class Link:
    name: str
    mass: float
    cg: np.ndarray
    inertia_cg: np.ndarray  # 3x3 rotational inertia about the CG, link axes
    volume: float
    cb: np.ndarray
    added_mass: np.ndarray  # 6x6 at the link origin, link axes
    damping_linear: np.ndarray  # 6x6 at damping_point
    damping_quadratic: np.ndarray  # (6,) at damping_point
    damping_point: np.ndarray
    geometry: dict[str, Any] | None = None


@dataclass(frozen=True)
class Joint:
    name: str
    parent: int  # link index
    child: int  # link index; joint k moves link k + 1
    axis: np.ndarray  # unit, child coordinates
    origin: np.ndarray  # joint origin in parent coordinates
    rotation: np.ndarray  # parent_R_joint at theta = 0 (from rpy)
    torque_limit: float
    limits: tuple[float, float]


@dataclass(frozen=True)
class Thruster:
    name: str
    link: int
    position: np.ndarray
    direction: np.ndarray
    thrust_min: float
    thrust_max: float


@dataclass(frozen=True)
class Vehicle:
    """An articulated vehicle: links in tree order (base first), joints ordered by child link."""

    name: str
    description: str
    source: str
    gravity: float
    fluid_density: float
    links: tuple[Link, ...]
    joints: tuple[Joint, ...]
    thrusters: tuple[Thruster, ...]
    frames: dict[str, Frame] = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of revolute joints."""
        return len(self.joints)

    @property
    def m(self) -> int:
        """Number of thrusters."""
        return len(self.thrusters)

    @property
    def total_mass(self) -> float:
        return float(sum(link.mass for link in self.links))

    def link_index(self, name: str) -> int:
        for i, link in enumerate(self.links):
            if link.name == name:
                return i
        raise KeyError(f"{self.source}: no link named {name!r}")


# ----------------------------------------------------------------------------------------------
# Loading


def shipped_files(package: str, folder: str) -> list[str]:
    """Names (without .toml) of the files a package ships in one of its folders."""
    where = resources.files(package) / folder
    return sorted(p.name[:-5] for p in where.iterdir() if p.name.endswith(".toml"))


def resolve_file(name_or_path: str | Path, package: str, folder: str) -> Path | None:
    """A file (``names_a_file``: a Path, or text with a ``/`` or ending in ``.toml``) as given, else the
    shipped file of that name, else None. A file in the working directory never shadows a shipped name."""
    if names_a_file(name_or_path):
        return Path(name_or_path)
    name = str(name_or_path)
    if not SHIPPED_NAME.fullmatch(name):
        return None
    shipped = Path(str(resources.files(package) / folder / f"{name}.toml"))
    return shipped if shipped.is_file() else None


def not_shipped(name_or_path: str | Path, kind: str, shipped: list[str]) -> str:
    """The reason a bare name resolved to nothing, with the hint a user who meant a file needs."""
    name = str(name_or_path)
    hint = ""
    try:
        if Path(name).exists():
            hint = f"; for the file {name!r} here, write ./{name}"
    except OSError:
        pass
    return f"no shipped {kind} of that name (shipped: {', '.join(shipped)}; a file is given by a path with a '/' " \
           f"or ending in .toml){hint}"


def shipped_vehicles() -> list[str]:
    """Names of the vehicles shipped with the package."""
    return shipped_files("uvms.plant", "vehicles")


def vehicle_path(name_or_path: str | Path) -> Path:
    """Resolve a shipped vehicle name or a file path (``names_a_file``)."""
    found = resolve_file(name_or_path, "uvms.plant", "vehicles")
    if found is None:
        raise VehicleError(shown_name(name_or_path), "name", not_shipped(name_or_path, "vehicle", shipped_vehicles()))
    return found


@lru_cache(maxsize=1)
def _schema() -> dict:
    text = (resources.files("uvms.plant") / "schema" / "vehicle-1.schema.json").read_text()
    return json.loads(text)


def _read_toml(path: Path, chain: tuple[Path, ...] = ()) -> dict:
    src = path.name
    doc = read_toml(path, VehicleError)
    if "extends" in doc:
        if not isinstance(doc["extends"], str):
            raise VehicleError(src, "extends", f"must be a vehicle name or a .toml path (got {doc['extends']!r:.40})")
        base_path = (path.parent / doc["extends"]) if names_a_file(doc["extends"]) else vehicle_path(doc["extends"])
        if base_path.resolve() in chain:
            raise VehicleError(src, "extends", "the chain of 'extends' is cyclic")
        base = _read_toml(base_path, chain + (path.resolve(),))
        base.pop("extends", None)
        doc = _merge(base, {k: v for k, v in doc.items() if k != "extends"})
    return doc


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _check_derived_finite(vehicle: Vehicle, src: str) -> None:
    """Finite inputs can still give overflowing derived values (a CG at 1e200 m): refused by field."""
    for lk in vehicle.links:
        for name, value in (("inertia", lk.inertia_cg), ("added_mass", lk.added_mass), ("cg", lk.cg),
                            ("damping", lk.damping_linear), ("damping", lk.damping_quadratic)):
            if not np.all(np.isfinite(value)) or np.abs(value).max(initial=0.0) > 1e150:
                raise VehicleError(src, f"links[{lk.name}].{name}", "derived values overflow: the inputs are too large")


def load_vehicle(name_or_path: str | Path) -> Vehicle:
    """Load, validate and return a vehicle (shipped name such as ``aiauv``, or a TOML file)."""
    path = vehicle_path(name_or_path)
    doc = _read_toml(path)
    src = path.name
    check_document(doc, _schema(), src, VehicleError)
    with np.errstate(over="ignore", invalid="ignore"):
        vehicle = _build(doc, src)
    _check_derived_finite(vehicle, src)
    check_plausible(vehicle, src)
    check_actuation(vehicle)
    log.debug("loaded vehicle %s from %s: n=%d, m=%d", vehicle.name, path, vehicle.n, vehicle.m)
    return vehicle












# ----------------------------------------------------------------------------------------------
# Building and physical checks


def _rpy_matrix(rpy) -> np.ndarray:
    r, p, y = rpy
    Rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    Ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    Rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    return Rz @ Ry @ Rx  # URDF convention: fixed-axis roll, pitch, yaw


def _unit(v, src: str, fld: str) -> np.ndarray:
    v = np.asarray(v, float)
    norm = np.linalg.norm(v)
    if abs(norm - 1.0) > _UNIT_TOL:
        raise VehicleError(src, fld, f"must be a unit vector (its norm is {norm:.6g})")
    return v


def _geometry_volume_cb(geom: dict | None, src: str, fld: str) -> tuple[float, np.ndarray]:
    if geom is None:
        raise VehicleError(src, fld, "'from-geometry' needs a geometry table")
    o = np.asarray(geom.get("origin", [0, 0, 0]), float)
    if geom["shape"] == "cylinder":
        r, L = _need(geom, ("radius", "length"), src, fld)
        return np.pi * r**2 * L, o + np.array([L / 2, 0, 0])
    lx, ly, lz = _need(geom, ("size",), src, fld)[0]
    return lx * ly * lz, o


def _need(d: dict, keys, src: str, fld: str):
    missing = [k for k in keys if k not in d]
    if missing:
        raise VehicleError(src, fld, f"missing {', '.join(missing)}")
    return [d[k] for k in keys]


def _inertia_from_geometry(geom: dict | None, mass: float, src: str, fld: str) -> np.ndarray:
    if geom is None:
        raise VehicleError(src, fld, "'from-geometry' needs a geometry table")
    if geom["shape"] == "cylinder":  # solid cylinder about its centre, axis along x
        r, L = _need(geom, ("radius", "length"), src, fld)
        return np.diag([0.5 * mass * r**2, mass * (3 * r**2 + L**2) / 12, mass * (3 * r**2 + L**2) / 12])
    lx, ly, lz = _need(geom, ("size",), src, fld)[0]
    return mass / 12 * np.diag([ly**2 + lz**2, lx**2 + lz**2, lx**2 + ly**2])


def _build_link(d: dict, src: str, rho: float, use_added_mass: bool, use_damping: bool) -> Link:
    name = d["name"]
    fld = f"links[{name}]"
    mass = float(d["mass"])
    if not mass > 0:
        raise VehicleError(src, f"{fld}.mass", f"must be positive (got {mass:g})")
    geom = d.get("geometry")
    cg = np.asarray(d["cg"], float)
    if d["inertia"] == "from-geometry":
        try:
            Ic = _inertia_from_geometry(geom, mass, src, f"{fld}.inertia")
        except OverflowError:
            raise VehicleError(src, f"{fld}.geometry", "derived values overflow: the inputs are too large") from None
    else:
        t = d["inertia"]
        ixy, ixz, iyz = t.get("ixy", 0.0), t.get("ixz", 0.0), t.get("iyz", 0.0)
        Ic = np.array([[t["ixx"], ixy, ixz], [ixy, t["iyy"], iyz], [ixz, iyz, t["izz"]]], float)
    eig = np.linalg.eigvalsh(Ic)
    if eig[0] <= 0:
        raise VehicleError(src, f"{fld}.inertia", f"must be positive definite (smallest eigenvalue {eig[0]:.3g})")
    if eig[2] > eig[0] + eig[1] + 1e-9 * eig[2]:
        raise VehicleError(src, f"{fld}.inertia", "violates the triangle inequality of principal moments "
                           f"({eig[2]:.4g} > {eig[0]:.4g} + {eig[1]:.4g}): not a physical body")
    if d.get("volume") == "from-geometry":
        volume, cb_geom = _geometry_volume_cb(geom, src, f"{fld}.volume")
    else:
        volume, cb_geom = float(d.get("volume", 0.0)), cg
    if volume < 0:
        raise VehicleError(src, f"{fld}.volume", f"must be non-negative (got {volume:g})")
    cb = np.asarray(d.get("cb", cb_geom), float)

    am = d.get("added_mass", {"method": "none"})
    MA = np.zeros((6, 6))
    if use_added_mass and am["method"] == "strip-theory":
        r, L, o = _cylinder(geom, src, f"{fld}.added_mass")
        MA = shift_inertia(strip_theory_added_mass(r, L, rho, mass, am.get("axial_fraction", 0.1)),
                           o + np.array([L / 2, 0, 0]))
    elif use_added_mass and am["method"] == "matrix":
        if ("matrix" in am) == ("diagonal" in am):
            raise VehicleError(src, f"{fld}.added_mass", "give exactly one of 'matrix' or 'diagonal'")
        A = np.asarray(am["matrix"], float) if "matrix" in am else np.diag(am["diagonal"]).astype(float)
        if not np.allclose(A, A.T, atol=1e-9 * max(1.0, np.abs(A).max())):
            raise VehicleError(src, f"{fld}.added_mass.matrix", "must be symmetric")
        MA = shift_inertia(A, np.asarray(am.get("at", [0, 0, 0]), float))
    if use_added_mass and np.linalg.eigvalsh(MA)[0] < -1e-9 * max(1.0, np.abs(MA).max()):
        raise VehicleError(src, f"{fld}.added_mass", "must be positive semi-definite "
                           f"(smallest eigenvalue {np.linalg.eigvalsh(MA)[0]:.3g})")

    dm = d.get("damping", {"method": "none"})
    Dl, Dq, rd = np.zeros((6, 6)), np.zeros(6), cb.copy()
    if use_damping and dm["method"] == "strip-theory":
        r, L, o = _cylinder(geom, src, f"{fld}.damping")
        Dl, Dq = strip_theory_damping(r, L, rho, dm.get("cd_normal", 1.1), dm.get("cd_axial", 0.2), dm.get("cf", 0.01))
        rd = o + np.array([L / 2, 0, 0])
    elif use_damping and dm["method"] == "coefficients":
        lin = np.asarray(dm.get("linear", [0.0] * 6), float)
        Dl = np.diag(lin) if lin.ndim == 1 else lin
        Dq = np.asarray(dm.get("quadratic", [0.0] * 6), float)
        rd = np.asarray(dm.get("at", cb), float)
        if np.linalg.eigvalsh(0.5 * (Dl + Dl.T))[0] < 0 or (Dq < 0).any():
            raise VehicleError(src, f"{fld}.damping", "must be dissipative (non-negative coefficients)")
    return Link(name, mass, cg, Ic, volume, cb, MA, Dl, Dq, rd, geom)


def _cylinder(geom, src: str, fld: str):
    if geom is None or geom.get("shape") != "cylinder":
        raise VehicleError(src, fld, "'strip-theory' needs a cylinder geometry")
    r, L = _need(geom, ("radius", "length"), src, fld)
    return r, L, np.asarray(geom.get("origin", [0, 0, 0]), float)


def _duplicates(names: list[str]) -> list[str]:
    seen, dup = set(), set()
    for x in names:
        (dup if x in seen else seen).add(x)
    return sorted(dup)


def _build(doc: dict, src: str) -> Vehicle:
    env = doc.get("environment", {})
    g, rho = float(env.get("gravity", 9.81)), float(env.get("fluid_density", 1025.0))
    hydro = doc.get("hydrodynamics", {})
    use_am, use_damp = hydro.get("added_mass", True), hydro.get("damping", True)

    raw_links = doc["links"]
    names = [lk["name"] for lk in raw_links]
    dup = _duplicates(names)
    if dup:
        raise VehicleError(src, "links", f"duplicate link name(s) {', '.join(dup)}")
    base = doc.get("base", names[0])
    if base not in names:
        raise VehicleError(src, "base", f"no link named {base!r}")

    # The tree: every link but the base has exactly one parent joint; all reachable from the base.
    raw_joints = doc.get("joints", [])
    dup = _duplicates([j["name"] for j in raw_joints])
    if dup:
        raise VehicleError(src, "joints", f"duplicate joint name(s) {', '.join(dup)}")
    parent_joint: dict[str, dict] = {}
    known = set(names)
    for j in raw_joints:
        fld = f"joints[{j['name']}]"
        for end in ("parent", "child"):
            if j[end] not in known:
                raise VehicleError(src, f"{fld}.{end}", f"no link named {j[end]!r}")
        if j["child"] == base:
            raise VehicleError(src, f"{fld}.child", f"the base link {base!r} cannot be a joint's child")
        if j["child"] in parent_joint:
            raise VehicleError(src, f"{fld}.child", f"link {j['child']!r} has two parent joints "
                               f"({parent_joint[j['child']]['name']!r} and {j['name']!r}): not a tree")
        parent_joint[j["child"]] = j
    children: dict[str, list[str]] = {}
    for j in raw_joints:
        children.setdefault(j["parent"], []).append(j["child"])
    order, placed = [base], {base}  # breadth-first from the base: parent index < child index
    for name in order:
        for child in children.get(name, ()):
            if child not in placed:
                placed.add(child)
                order.append(child)
    unreached = [x for x in names if x not in placed]
    if unreached:
        raise VehicleError(src, "joints", f"link(s) {', '.join(unreached)} not connected to the base "
                           f"{base!r} (disconnected or cyclic tree)")

    by_name = {lk["name"]: lk for lk in raw_links}
    links = tuple(_build_link(by_name[x], src, rho, use_am, use_damp) for x in order)
    index = {x: i for i, x in enumerate(order)}
    joints = []
    for child in order[1:]:
        j = parent_joint[child]
        fld = f"joints[{j['name']}]"
        lim = tuple(float(x) for x in j.get("limits", (-np.pi, np.pi)))
        if not lim[0] < lim[1]:
            raise VehicleError(src, f"{fld}.limits", f"lower limit must be below the upper ({lim[0]:g} >= {lim[1]:g})")
        if max(abs(lim[0]), abs(lim[1])) > 2 * np.pi:
            raise VehicleError(src, f"{fld}.limits", f"[{lim[0]:g}, {lim[1]:g}] is beyond +-2 pi: limits are in "
                                                     f"radians (degrees given?)")
        tl = float(j.get("torque_limit", np.inf))
        check_angles(j.get("rpy"), src, f"{fld}.rpy")
        joints.append(Joint(j["name"], index[j["parent"]], index[child], _unit(j["axis"], src, f"{fld}.axis"),
                            np.asarray(j["origin"], float), _rpy_matrix(j.get("rpy", (0, 0, 0))), tl, lim))

    thrusters = []
    tnames = set()
    for t in doc.get("thrusters", []):
        fld = f"thrusters[{t['name']}]"
        if t["name"] in tnames:
            raise VehicleError(src, f"{fld}.name", "duplicate thruster name")
        tnames.add(t["name"])
        if t["link"] not in index:
            raise VehicleError(src, f"{fld}.link", f"no link named {t['link']!r}")
        lo, hi = float(t.get("thrust_min", -np.inf)), float(t.get("thrust_max", np.inf))
        if not lo < hi:
            raise VehicleError(src, f"{fld}.thrust_max", f"must exceed thrust_min ({hi:g} <= {lo:g})")
        thrusters.append(Thruster(t["name"], index[t["link"]], np.asarray(t["position"], float),
                                  _unit(t["direction"], src, f"{fld}.direction"), lo, hi))

    frames: dict[str, Frame] = {}
    for lk in raw_links:
        for f in lk.get("frames", []):
            if f["name"] in frames or f["name"] in index:
                raise VehicleError(src, f"links[{lk['name']}].frames[{f['name']}]", "duplicate frame name")
            check_angles(f.get("rpy"), src, f"links[{lk['name']}].frames[{f['name']}].rpy")
            frames[f["name"]] = Frame(f["name"], index[lk["name"]], np.asarray(f["position"], float),
                                      _rpy_matrix(f.get("rpy", (0, 0, 0))))
    return Vehicle(doc["name"], doc.get("description", ""), src, g, rho, links, tuple(joints),
                   tuple(thrusters), frames)
