"""The workspace reachable with the CG held, against the same arm on a fixed base (Section 5).

Definitions (positions of a frame, by default the end-effector, over the joint configurations within
the limits; kinematics only: no collisions between links, no torque limits):

- Fixed-base workspace W_fixed: the frame's positions relative to the base link's origin, in base
  axes, with the base held. (A volume does not depend on where the base is held.)
- The CG-relative set W_cg: the frame's positions relative to the system's CG, in base axes. They are
  the end points of Vafa and Dubowsky's virtual manipulator: a chain with the same joints whose
  ground is the CG and whose link k is the constant vector V_k = M_{<=k} d_{k+1} - mu_k g_k (link k's
  axes; mu_k its share of the total mass, M_{<=k} that of links 0..k, d_{k+1} the next joint's origin,
  g_k link k's CG; for the last link e - mu_n g_n, e the frame's offset): r_c = sum_k R_k V_k.
  With the CG held, the frame is at p_cg + R_b r_c(theta), for whatever base attitude R_b the motion
  has led to; with momentum conserved that attitude depends on the path taken.
- Path-independent workspace (PIW, Vafa and Dubowsky): the positions relative to the CG reachable
  whatever the base attitude, the intersection over R in SO(3) of R W_cg. It is invariant under
  rotations, a union of spheres about the CG: the sphere of radius rho belongs to it exactly when the
  whole sphere lies in W_cg. (The union over R, the workspace with the attitude free, is the shell
  between the least and the largest |r_c|.)

Estimation, on voxels of edge ``resolution`` (h): both sets are built joint by joint from the tip, as
unions over each joint's range of the rotated set of the links beyond it (W_{k-1} = offset + union
over theta in limits of E_k Rot(a_k, theta) W_k), so that no region is missed for want of samples.
A rotation about the joint's axis only adds to the cylindrical angle: the set's points are binned in
rings (radius and height h/2 wide) and angle bins about h/2 long, each ring's angles widened by the
joint's range, and each widened bin given the ring cell's extreme points (least and largest radius
and height; points of the set, so no boundary is pulled in). Each union is thinned to one point per
voxel and closed morphologically by one voxel (gaps from binning). A volume is the voxel count
times h^3 with the boundary voxels (a face on an empty voxel) counted half. The PIW's radii are
tested in shells of h/2: a shell counts when points of its middle sphere, about h/2 apart, all lie
in W_cg's voxels or within h/2 of one (a voxel at a set's edge that no swept point fell in would
otherwise cut the radii short by a voxel). On a three-joint arm whose workspaces are spherical
shells in closed form (tests/test_workspace.py) both volumes come within a few per cent at the
default resolution (the chain's length / 40). Vehicles must be chains from the base to the frame's
link.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from uvms.common.limits import within_memory

from . import Model, cg_position, frame_of, link_poses
from .errors import UvmsError
from .spatial import rot_axis

log = logging.getLogger(__name__)

@dataclass(frozen=True)
class VoxelSet:
    """A point set on a regular grid: voxel (i, j, k) spans origin + h [i, j, k] to origin + h [i+1, j+1, k+1]."""

    origin: np.ndarray
    h: float
    occupied: np.ndarray  # bool, 3-D

    @property
    def volume(self) -> float:
        """Voxel count times h^3, the boundary voxels (a face on an empty one) counted half: the
        surface cuts them about in half on average."""
        boundary = self.occupied & ~ndimage.binary_erosion(self.occupied, border_value=0)
        return (float(self.occupied.sum()) - 0.5 * float(boundary.sum())) * self.h**3

    def centres(self) -> np.ndarray:
        return self.origin + (np.argwhere(self.occupied) + 0.5) * self.h

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Whether each point (rows of ``points``) lies in an occupied voxel."""
        idx = np.floor((np.atleast_2d(points) - self.origin) / self.h).astype(np.int64)
        inside = np.all((idx >= 0) & (idx < np.array(self.occupied.shape)), axis=1)
        out = np.zeros(len(idx), bool)
        out[inside] = self.occupied[tuple(idx[inside].T)]
        return out

    def near(self, points: np.ndarray, tolerance: float) -> np.ndarray:
        """Whether each point is in an occupied voxel or ``tolerance`` from one along an axis."""
        out = self.contains(points)
        for axis in range(3):
            for sign in (1.0, -1.0):
                out |= self.contains(points + sign * tolerance * np.eye(3)[axis])
        return out

    def section(self, axis: int, value: float) -> tuple[np.ndarray, tuple[float, float, float, float]]:
        """The slice through ``value`` along ``axis`` (0 x, 1 y, 2 z): occupancy over the two other axes
        (rows along the first of them) and its extent (lo0, hi0, lo1, hi1)."""
        others = [a for a in range(3) if a != axis]
        k = int(math.floor((value - self.origin[axis]) / self.h))
        if 0 <= k < self.occupied.shape[axis]:
            sl = np.take(self.occupied, k, axis=axis)
        else:
            sl = np.zeros([self.occupied.shape[a] for a in others], bool)
        lo = self.origin[others]
        hi = lo + self.h * np.array([self.occupied.shape[a] for a in others])
        return sl, (lo[0], hi[0], lo[1], hi[1])


def _voxels(points: np.ndarray, h: float) -> tuple[VoxelSet, np.ndarray]:
    """The voxels of edge h holding a point, closed by one voxel, and one point per voxel (one of the
    points in it, or the centre of a voxel the closing added): the set's representatives."""
    origin = np.floor(points.min(axis=0) / h) * h - 2 * h
    idx = np.floor((points - origin) / h).astype(np.int64)
    shape = idx.max(axis=0) + 3
    if int(np.prod(shape)) > 200_000_000:
        raise UvmsError(f"resolution {h:g} m: a grid of {int(np.prod(shape)):.3g} voxels is too fine")
    flat = np.ravel_multi_index(tuple(idx.T), tuple(shape))
    owner = np.full(int(np.prod(shape)), -1, np.int64)
    owner[flat] = np.arange(len(points))  # one point per voxel (the last written), no sorting
    keys = np.flatnonzero(owner >= 0)
    grid = np.zeros(tuple(shape), bool)
    grid.flat[keys] = True
    closed = ndimage.binary_closing(grid, border_value=0)
    added = np.argwhere(closed & ~grid)
    reps = np.concatenate([points[owner[keys]], origin + (added + 0.5) * h])
    return VoxelSet(origin, h, closed), reps


@dataclass(frozen=True)
class ChainJoint:
    """One joint of the chain from the base to the frame: the child's rotation in the parent's axes is
    E Rot(axis, theta); ``origin`` is the joint's position in the parent's axes."""

    name: str
    E: np.ndarray
    axis: np.ndarray
    origin: np.ndarray
    limits: tuple[float, float]

    def rotation(self, theta: float) -> np.ndarray:
        return self.E @ rot_axis(self.axis, float(theta))


@dataclass(frozen=True)
class Chain:
    """The serial chain from the base to a frame, and its virtual manipulator (module docstring)."""

    joints: tuple[ChainJoint, ...]
    tip: np.ndarray  # the frame's offset in its link's axes
    virtual: tuple[np.ndarray, ...]  # V_0 .. V_n, each in its link's axes

    def positions(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The frame relative to the base origin and relative to the CG, base axes (for checks)."""
        R = np.eye(3)
        p, r = np.zeros(3), self.virtual[0].copy()
        for j, V, th in zip(self.joints, self.virtual[1:], theta):
            p = p + R @ j.origin
            R = R @ j.rotation(th)
            r = r + R @ V
        return p + R @ self.tip, r


def chain_of(model: Model, frame: str = "end_effector") -> Chain:
    """The chain from the base to ``frame`` with its virtual link vectors (a VehicleError-like
    UvmsError if the vehicle branches)."""
    v = model.vehicle
    try:
        link, offset, _ = frame_of(model, frame)
    except KeyError as exc:
        raise UvmsError(f"{v.source}: {exc.args[0]}") from None
    by_child = {j.child: j for j in v.joints}
    path = [link]
    while path[-1] != 0:
        path.append(by_child[path[-1]].parent)
    path.reverse()
    if len(path) != len(v.links):
        off = [lk.name for i, lk in enumerate(v.links) if i not in path]
        raise UvmsError(f"{v.source}: the workspace needs a chain from the base to the frame {frame!r}; "
                        f"link(s) {', '.join(off)} are off that path")
    M = v.total_mass
    mu = [lk.mass / M for lk in v.links]
    joints = tuple(ChainJoint(by_child[c].name, by_child[c].rotation, by_child[c].axis, by_child[c].origin,
                              by_child[c].limits) for c in path[1:])
    virtual, before = [], 0.0
    for k, lk in enumerate(path):
        before += mu[lk]
        nxt = joints[k].origin if k < len(joints) else offset
        virtual.append((before if k < len(joints) else 1.0) * nxt - mu[lk] * v.links[lk].cg)
    chain = Chain(joints, np.asarray(offset, float), tuple(virtual))
    _check_against_plant(model, chain, frame, [by_child[c] for c in path[1:]])
    return chain


def _check_against_plant(model: Model, chain: Chain, frame: str, joints) -> None:
    """The chain must give the plant's own kinematics (link_poses, cg_position) to rounding error."""
    rng = np.random.default_rng(0)
    for _ in range(4):
        theta = np.array([rng.uniform(*j.limits) for j in joints])
        r_b, r_c = frame_positions(model, theta[None, :], frame)
        b, c = chain.positions(theta)
        err = max(np.abs(b - r_b[0]).max(), np.abs(c - r_c[0]).max())
        if err > 1e-9 * (1 + np.abs(r_b).max()):
            raise RuntimeError(f"workspace chain of {model.vehicle.name} disagrees with the plant's kinematics by {err:.3g} m")


def frame_positions(model: Model, thetas: np.ndarray, frame: str = "end_effector") -> tuple[np.ndarray, np.ndarray]:
    """From the plant's kinematics, for each configuration: the frame's position relative to the base
    origin and relative to the CG, both in base axes."""
    try:
        link, offset, _ = frame_of(model, frame)
    except KeyError as exc:
        raise UvmsError(f"{model.vehicle.source}: {exc.args[0]}") from None
    xi = np.zeros(7 + model.n)
    xi[3] = 1.0
    r_base, r_cg = np.empty((len(thetas), 3)), np.empty((len(thetas), 3))
    for k, theta in enumerate(thetas):
        xi[7:] = theta
        R, o = poses = link_poses(model, xi)
        r_base[k] = o[link] + R[link] @ offset
        r_cg[k] = r_base[k] - cg_position(model, xi, poses=poses)
    return r_base, r_cg


def _sweep(points: np.ndarray, joint: ChainJoint, offset: np.ndarray, h: float) -> np.ndarray:
    """Points covering offset + the union over the joint's range of joint.rotation(theta) ``points``,
    about h/2 apart.

    In cylindrical coordinates about the joint's axis, a rotation only adds to the angle: the points
    are binned in rings (radius and height, h/2 wide) and angle bins about h/2 long, each ring's
    occupied angles are widened by the joint's range, and every occupied bin gives one point, at the
    bin's angle, for each of the ring cell's extreme points (least and largest radius and height):
    points of the set itself, so that no boundary is pulled in.
    """
    lo, hi = joint.limits
    a = joint.E @ joint.axis  # the axis in the parent's axes: E Rot(axis, theta) p = Rot(E axis, theta) E p
    b1 = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
    b1 /= np.linalg.norm(b1)
    b2 = np.cross(a, b1)
    pe = points @ joint.E.T
    z, x1, x2 = pe @ a, pe @ b1, pe @ b2
    rho, phi = np.hypot(x1, x2), np.arctan2(x2, x1)
    d = h / 2
    ring = np.floor(rho / d).astype(np.int64)
    zc = np.floor((z - z.min()) / d).astype(np.int64)
    out = []
    for i in np.unique(ring):
        sel = np.flatnonzero(ring == i)
        bins = max(8, int(math.ceil(2 * math.pi * (i + 1))))  # bins of the ring's outer circumference / d
        width = 2 * math.pi / bins
        cells, inv = np.unique(zc[sel], return_inverse=True)
        occ = np.zeros((len(cells), bins), bool)
        k = np.floor((phi[sel] + math.pi) / width).astype(np.int64) % bins
        occ[inv, k] = True
        reps = _extremes(inv, len(cells), rho[sel], z[sel])  # cells x 4 indices into sel
        span = int(math.ceil((hi - lo) / width)) + 1
        if span >= bins:
            occ[:] = occ.any(axis=1, keepdims=True)
        else:  # target bin t is occupied when a source bin in [t - shift_hi, t - shift_lo] is
            shifted = np.roll(occ, int(math.floor(lo / width)), axis=1)
            csum = np.concatenate([np.zeros((len(cells), 1), np.int64),
                                   np.cumsum(np.concatenate([shifted[:, bins - span + 1:], shifted], axis=1), axis=1)],
                                  axis=1)
            occ = (csum[:, span:] - csum[:, :-span]) > 0
        reps.sort(axis=1)
        keep = np.ones(reps.shape, bool)
        keep[:, 1:] = reps[:, 1:] != reps[:, :-1]  # each extreme point once
        c, t = np.nonzero(occ)
        counts = keep[c].sum(axis=1)
        which = sel[reps[c][keep[c]]]
        ang = np.repeat(-math.pi + (t + 0.5) * width, counts)
        r_ = rho[which]
        out.append(np.column_stack([r_ * np.cos(ang), r_ * np.sin(ang), z[which]]) @ np.array([b1, b2, a]))
    return np.concatenate(out) + offset


def _extremes(group: np.ndarray, groups: int, rho: np.ndarray, z: np.ndarray) -> np.ndarray:
    """For each group, the indices of its points of least and largest rho and z (groups x 4)."""
    out = np.empty((groups, 4), np.int64)
    for col, key in enumerate((rho, z)):
        order = np.lexsort((key, group))
        starts = np.searchsorted(group[order], np.arange(groups))
        ends = np.append(starts[1:], len(order)) - 1
        out[:, 2 * col], out[:, 2 * col + 1] = order[starts], order[ends]
    return out


def reachable_sets(chain: Chain, h: float, progress=None) -> tuple[VoxelSet, VoxelSet]:
    """W_fixed and W_cg on voxels of edge h (module docstring)."""
    n = len(chain.joints)
    fixed_pts, cg_pts = chain.tip[None, :], chain.virtual[n][None, :]
    fixed = cg = None
    for step, k in enumerate(range(n - 1, -1, -1)):  # joint k moves link k + 1 of the chain
        j = chain.joints[k]
        fixed, fixed_pts = _voxels(_sweep(fixed_pts, j, j.origin, h), h)
        cg, cg_pts = _voxels(_sweep(cg_pts, j, chain.virtual[k], h), h)
        if progress is not None:
            progress(step + 1, n)
    return fixed, cg


def sphere_points(radius: float, spacing: float) -> np.ndarray:
    """Points on a sphere about the origin, about ``spacing`` apart (a Fibonacci lattice)."""
    count = max(12, int(math.ceil(4 * math.pi * radius**2 / spacing**2)))
    k = np.arange(count) + 0.5
    z = 1 - 2 * k / count
    phi = k * math.pi * (3 - math.sqrt(5))
    s = np.sqrt(1 - z**2)
    return radius * np.column_stack([s * np.cos(phi), s * np.sin(phi), z])


@dataclass(frozen=True)
class Workspace:
    """The two workspaces of a vehicle's frame and their volumes (see the module's definitions)."""

    vehicle: str
    frame: str
    resolution: float
    fixed: VoxelSet  # W_fixed: relative to the base origin, base axes
    cg_relative: VoxelSet  # W_cg: relative to the CG, base axes
    shell_edges: np.ndarray  # radii of the shells tested, m (one more than shells)
    piw_shells: np.ndarray  # bool: shell k lies in the path-independent workspace
    reach: tuple[float, float]  # least and largest distance of the frame from the CG, m

    @property
    def volume_fixed(self) -> float:
        return self.fixed.volume

    @property
    def volume_piw(self) -> float:
        e = self.shell_edges
        return float(np.sum(self.piw_shells * 4 / 3 * np.pi * (e[1:]**3 - e[:-1]**3)))

    @property
    def volume_attitude_free(self) -> float:
        """The union over base attitudes: the shell between the least and the largest reach from the CG."""
        return 4 / 3 * np.pi * (self.reach[1]**3 - self.reach[0]**3)

    @property
    def ratio(self) -> float:
        """V_PIW / V_fixed."""
        return self.volume_piw / self.volume_fixed

    @property
    def piw_intervals(self) -> list[tuple[float, float]]:
        """The PIW as radial intervals [rho_a, rho_b] about the CG."""
        out, start, e = [], None, self.shell_edges
        for k, inside in enumerate(list(self.piw_shells) + [False]):
            if inside and start is None:
                start = e[k]
            elif not inside and start is not None:
                out.append((float(start), float(e[k])))
                start = None
        return out

    def in_piw(self, r: np.ndarray) -> np.ndarray:
        """Whether positions relative to the CG (rows) lie in the path-independent workspace."""
        rho = np.linalg.norm(np.atleast_2d(r), axis=1)
        k = np.searchsorted(self.shell_edges, rho, side="right") - 1
        ok = (k >= 0) & (k < len(self.piw_shells))
        out = np.zeros(len(rho), bool)
        out[ok] = self.piw_shells[k[ok]]
        return out

    def summary(self) -> dict:
        return {"vehicle": self.vehicle, "frame": self.frame, "resolution_m": self.resolution,
                "volume_fixed_base_m3": self.volume_fixed, "volume_cg_held_piw_m3": self.volume_piw,
                "ratio_piw_to_fixed": self.ratio, "piw_radii_m": self.piw_intervals,
                "reach_from_cg_m": list(self.reach), "volume_cg_held_attitude_free_m3": self.volume_attitude_free,
                "volume_cg_relative_base_attitude_kept_m3": self.cg_relative.volume}


VOXEL_BYTES = 64  # what a voxel of the grid costs at most: its flags, its centre's coordinates, the sweeps' copies


def compute_workspace(model: Model, resolution: float | None = None, frame: str = "end_effector",
                      progress=None) -> Workspace:
    """Both workspaces of ``frame`` and their volumes. ``resolution``: the voxel edge in m (default:
    the chain's length / 40); ``progress(done, total)`` is called after each joint."""
    if model.n == 0:
        raise UvmsError(f"{model.vehicle.name}: no joints, no workspace")
    chain = chain_of(model, frame)
    length = sum(float(np.linalg.norm(j.origin)) for j in chain.joints[1:]) + float(np.linalg.norm(chain.tip))
    h = length / 40 if resolution is None else float(resolution)
    if not (math.isfinite(h) and h > 0):
        raise UvmsError(f"--resolution: must be a positive number of metres (got {resolution})")
    if h > length / 4:  # fewer than a few voxels across the reach: the volumes and their ratio mean nothing
        raise UvmsError(f"--resolution {h:g}: at most the chain's length / 4 ({length / 4:.3g} m), so that the reach "
                        f"spans voxels")
    across = 2 * length / h + 3  # the grid about the base, each way up to the reach
    within_memory(across**3 if across < 1e100 else math.inf, VOXEL_BYTES, "voxels", f"--resolution {h:g}")
    fixed, cg = reachable_sets(chain, h, progress)
    rho = np.linalg.norm(cg.centres(), axis=1)
    edges = np.arange(0.0, rho.max() + h, h / 2)
    shells = np.array([bool(cg.near(sphere_points(0.5 * (a + b), h / 2), h / 2).all())
                       for a, b in zip(edges[:-1], edges[1:])])
    # the reach from the CG on the exact chain (the voxels' extremes are within h of it)
    ws = Workspace(model.vehicle.name, frame, h, fixed, cg, edges, shells,
                   (max(float(rho.min()) - h / 2, 0.0), float(rho.max()) + h / 2))
    log.info("workspace of %s: fixed base %.4g m3, CG held (PIW) %.4g m3, ratio %.3g, voxel %.3g m", ws.vehicle,
             ws.volume_fixed, ws.volume_piw, ws.ratio, h)
    return ws


def cross_check(model: Model, ws: Workspace, samples: int = 2000, seed: int = 0) -> dict:
    """Sample joint configurations (scrambled Halton, deterministic for a seed) within the limits and
    count those whose frame position, from the plant's own kinematics, lies within one voxel of
    W_fixed and of W_cg: a check of the sweep against plain sampling."""
    from scipy.stats import qmc

    if samples < 1:
        raise UvmsError(f"--samples: at least 1 (got {samples})")
    lo = np.array([j.limits[0] for j in model.vehicle.joints])
    hi = np.array([j.limits[1] for j in model.vehicle.joints])
    thetas = lo + qmc.Halton(d=model.n, scramble=True, seed=seed).random(samples) * (hi - lo)
    r_b, r_c = frame_positions(model, thetas, ws.frame)
    near = lambda s: VoxelSet(s.origin, s.h, ndimage.binary_dilation(s.occupied))  # noqa: E731
    return {"samples": samples, "seed": seed, "inside_fixed": int(near(ws.fixed).contains(r_b).sum()),
            "inside_cg": int(near(ws.cg_relative).contains(r_c).sum())}
