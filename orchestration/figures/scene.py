"""The body of a vehicle at one configuration as drawable primitives in the world frame (NED).

One source for every picture (Fig. 2, Fig. 1's snapshots, the animation and the HTML viewer):
cylinders become capsules along their axis, boxes stay boxes, a link without geometry becomes thin
capsules from its origin to its joints and frames; joint axes (theta order), thrusters (file order),
the CG and the named frames.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from uvms.plant import Model, cg_position, link_poses

_BOX_EDGES = [(0, 1), (0, 2), (0, 4), (1, 3), (1, 5), (2, 3), (2, 6), (3, 7), (4, 5), (4, 6), (5, 7), (6, 7)]


@dataclass(frozen=True)
class Capsule:
    a: np.ndarray
    b: np.ndarray
    radius: float
    link: int


@dataclass(frozen=True)
class Box:
    corners: np.ndarray  # 8 x 3, corner k at centre + R (+-size/2) with the bits of k for x, y, z
    link: int

    def edges(self) -> list[tuple[np.ndarray, np.ndarray]]:
        return [(self.corners[i], self.corners[j]) for i, j in _BOX_EDGES]


@dataclass(frozen=True)
class Scene:
    capsules: list[Capsule]
    boxes: list[Box]
    joints: list[tuple[np.ndarray, np.ndarray]]  # (position, unit axis), world, in theta order
    thrusters: list[tuple[np.ndarray, np.ndarray]]  # (position, unit direction), world, file order
    cg: np.ndarray
    frames: dict[str, np.ndarray] = field(default_factory=dict)

    def points(self) -> np.ndarray:
        """Every point of the body (for bounds and views)."""
        pts = [c.a for c in self.capsules] + [c.b for c in self.capsules]
        pts += [p for b in self.boxes for p in b.corners] + [p for p, _ in self.thrusters] + [self.cg]
        return np.array(pts)

    def size(self) -> float:
        """The largest extent of the body, m (at least 0.1)."""
        pts = self.points()
        return max(float(np.ptp(pts, axis=0).max()), 0.1)

    def polylines(self) -> np.ndarray:
        """Capsule axes and box edges as one array of segments separated by NaN rows (3-D line plots)."""
        segs = [(c.a, c.b) for c in self.capsules] + [e for b in self.boxes for e in b.edges()]
        out = np.full((3 * len(segs), 3), np.nan)
        for k, (a, b) in enumerate(segs):
            out[3 * k], out[3 * k + 1] = a, b
        return out


def typical_radius(model: Model) -> float:
    """A link radius to draw links without geometry, and to size arrows, m."""
    radii = [g["radius"] for lk in model.vehicle.links if (g := lk.geometry) and g.get("shape") == "cylinder"]
    radii += [min(g["size"]) / 4 for lk in model.vehicle.links if (g := lk.geometry) and g.get("shape") == "box"]
    return float(np.median(radii)) if radii else 0.03


def body_scene(model: Model, xi: np.ndarray) -> Scene:
    """The body at configuration ``xi = [p; q; theta]`` in world coordinates."""
    v = model.vehicle
    R, o = link_poses(model, xi)
    thin = typical_radius(model) / 3
    capsules, boxes = [], []
    for i, lk in enumerate(v.links):
        g = lk.geometry
        if g is None:
            ends = [j.origin for j in v.joints if j.parent == i] + [f.position for f in v.frames.values() if f.link == i]
            capsules += [Capsule(o[i], o[i] + R[i] @ e, thin, i) for e in ends if np.linalg.norm(e) > 1e-9]
            continue
        origin = np.asarray(g.get("origin", [0.0, 0.0, 0.0]), float)
        if g["shape"] == "cylinder":
            a = origin
            b = origin + np.array([g["length"], 0.0, 0.0])
            capsules.append(Capsule(o[i] + R[i] @ a, o[i] + R[i] @ b, float(g["radius"]), i))
        else:
            half = np.asarray(g["size"], float) / 2
            signs = np.array([[(k >> 0) & 1, (k >> 1) & 1, (k >> 2) & 1] for k in range(8)]) * 2 - 1
            boxes.append(Box(o[i] + (origin + signs * half) @ R[i].T, i))
    joints = [(o[j.child], R[j.child] @ j.axis) for j in v.joints]
    thrusters = [(o[t.link] + R[t.link] @ t.position, R[t.link] @ t.direction) for t in v.thrusters]
    frames = {name: o[f.link] + R[f.link] @ f.position for name, f in v.frames.items()}
    return Scene(capsules, boxes, joints, thrusters, cg_position(model, xi, poses=(R, o)), frames)


def configuration(model: Model, theta=None, p=None, q=None) -> np.ndarray:
    """xi = [p; q; theta] with defaults: the origin, no rotation, all joints at zero."""
    xi = np.zeros(7 + model.n)
    xi[3] = 1.0
    if p is not None:
        xi[0:3] = p
    if q is not None:
        xi[3:7] = q
    if theta is not None:
        xi[7:] = theta
    return xi


def arrow_segments(p: np.ndarray, v: np.ndarray, head: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """Segments of an arrow from p along v: the shaft and four barbs at the tip (a head seen from any side)."""
    length = float(np.linalg.norm(v))
    if length < 1e-9:
        return []
    u = v / length
    a = np.cross(u, [0.0, 0.0, 1.0] if abs(u[2]) < 0.9 else [1.0, 0.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(u, a)
    h = min(head, 0.5 * length)
    tip = p + v
    return [(p, tip)] + [(tip, tip - h * u + 0.5 * h * w) for w in (a, -a, b, -b)]
