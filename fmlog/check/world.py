"""Collision geometry of one scene: fcl shapes plus a vectorized numpy broad phase.

The only module of fmlog that imports python-fcl. The robot's capsules (DH link frames) become
`fcl.Capsule`s, obstacles `fcl.Box` / `fcl.Cylinder` / `fcl.Sphere`. fcl is called only on
(configuration, capsule, obstacle) triples - and (configuration, capsule, capsule) self pairs -
that a conservative numpy bound cannot rule out:
- obstacles: each capsule is covered by a chain of spheres (`fmlog.robot.spheres.fit_capsule`, capsule
  inside their union), and a sphere whose exact distance to an obstacle primitive exceeds its radius
  cannot touch it (a link's bounding sphere first, then its cover spheres);
- self pairs: the exact distance between the two capsules' axes (Ericson's closest points), which
  rules out every pair more than the sum of their radii apart. It calls fcl about a quarter as often as
  the sphere-pair cull it replaced, for the same verdicts (`benchmarks/bench_check.py`).
Trajectories are judged in chunks of 64 configurations. Chunks of 128 made a fresh process's checks
~1.75x slower (10.9 against 6.2 ms per check, `benchmarks/bench_check.py`), and raising glibc's
MALLOC_MMAP_THRESHOLD_ / MALLOC_TRIM_THRESHOLD_ undid that: the time went to allocating the larger
temporaries, not to arithmetic.
"""

from __future__ import annotations

import functools

from collections.abc import Sequence
from dataclasses import dataclass

import fcl
import numpy as np

from fmlog.robot import load_ur5e
from fmlog.robot.spheres import fit_capsule
from fmlog.scene.types import Obstacle

_COVER_OVERSHOOT_M = 0.01  # sphere cover used only for culling (tighter than the optimizer's)
_EPS_M = 1e-6
_KIND_CODE = {"box": 0, "cylinder": 1, "sphere": 2}


@dataclass(frozen=True)
class Hit:
    """First contact found: configuration index in the batch, capsule index, other party."""

    config: int
    capsule: int
    obstacle: int  # index into obstacles, or -1 for self-collision
    other_capsule: int = -1


def _capsule_frame(p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """T_link_capsule (4, 4): fcl capsule frame (axis z, centred) in the DH link frame."""
    axis = p1 - p0
    z = axis / np.linalg.norm(axis)
    x = np.cross(z, [1.0, 0, 0]) if abs(z[0]) < 0.9 else np.cross(z, [0, 1.0, 0])
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[:3, 3] = (p0 + p1) / 2
    return T


class RobotGeometry:
    """Robot-side collision data, built once: capsules, their sphere cover, self pairs."""

    def __init__(self):
        robot = load_ur5e()
        self.robot = robot
        caps = robot.capsules
        self.capsule_link = np.array([c.link for c in caps])
        self.T_link_capsule = np.stack([_capsule_frame(np.asarray(c.p0_m), np.asarray(c.p1_m)) for c in caps])
        self.fcl_objects = [
            fcl.CollisionObject(fcl.Capsule(c.radius_m, float(np.linalg.norm(np.subtract(c.p1_m, c.p0_m)))))
            for c in caps
        ]
        s_cap, s_centre, s_rad = [], [], []
        for ci, c in enumerate(caps):
            centres, r = fit_capsule(c, _COVER_OVERSHOOT_M)
            s_cap += [ci] * len(centres)
            s_centre.append(centres)
            s_rad += [r] * len(centres)
        self.sphere_capsule = np.array(s_cap)  # (K,)
        self.sphere_link = self.capsule_link[self.sphere_capsule]
        self.sphere_centre_link = np.concatenate(s_centre)  # (K, 3)
        self.sphere_radius = np.array(s_rad)  # (K,)
        # Per obstacle link: a bounding sphere of its cover (link frame) and its cover spheres (padded).
        self.obstacle_link_ids = np.array(sorted(robot.obstacle_links))
        kmax = max(int(np.sum(self.sphere_link == li)) for li in self.obstacle_link_ids)
        self.link_centre = np.zeros((len(self.obstacle_link_ids), 3))
        self.link_radius = np.zeros(len(self.obstacle_link_ids))
        self.link_spheres = np.full((len(self.obstacle_link_ids), kmax), -1)
        for j, li in enumerate(self.obstacle_link_ids):
            ks = np.flatnonzero(self.sphere_link == li)
            c = self.sphere_centre_link[ks]
            centre = (c.min(0) + c.max(0)) / 2
            self.link_centre[j] = centre
            self.link_radius[j] = np.max(np.linalg.norm(c - centre, axis=1) + self.sphere_radius[ks])
            self.link_spheres[j, : len(ks)] = ks
        pairs = set(tuple(sorted(p)) for p in robot.self_collision_pairs)
        # Self-collision is culled per capsule pair, by the exact distance of their axes: the capsule pairs of
        # the checked link pairs (each lower link first), their axes' ends and their radii summed.
        self.capsule_p0 = np.array([c.p0_m for c in caps], float)  # (C, 3) in the link frames
        self.capsule_p1 = np.array([c.p1_m for c in caps], float)
        cap_pairs = [(a, b) for a in range(len(caps)) for b in range(a + 1, len(caps))
                     if tuple(sorted((caps[a].link, caps[b].link))) in pairs]
        self.self_cap_a = np.array([a for a, _ in cap_pairs], dtype=int)  # (P,)
        self.self_cap_b = np.array([b for _, b in cap_pairs], dtype=int)
        self.self_cap_radius = np.array([caps[a].radius_m + caps[b].radius_m for a, b in cap_pairs])

    def link_poses(self, q: np.ndarray) -> np.ndarray:
        """q: (M, 6) [rad] -> T_base_link (M, 7, 4, 4)."""
        return self.robot.link_poses(q)

    def sphere_centres(self, T_base_link: np.ndarray) -> np.ndarray:
        """(M, 7, 4, 4) -> cover sphere centres (M, K, 3) [m] in the base frame."""
        T = T_base_link[:, self.sphere_link]  # (M, K, 4, 4)
        return np.matmul(T[..., :3, :3], self.sphere_centre_link[:, :, None])[..., 0] + T[..., :3, 3]

    def capsule_transform(self, T_base_link: np.ndarray, m: int, capsule: int) -> fcl.Transform:
        T = T_base_link[m, self.capsule_link[capsule]] @ self.T_link_capsule[capsule]
        return fcl.Transform(T[:3, :3], T[:3, 3])


def segment_distance(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """Distance (...) [m] between the segments p0-p1 and q0-q1 (..., 3): the closest points of Ericson's
    Real-Time Collision Detection, 5.1.9 (s from the unclamped solution, t from s, s again where t was clamped)."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, f = (d1 * d1).sum(-1), (d2 * d2).sum(-1), (d2 * r).sum(-1)
    b, c = (d1 * d2).sum(-1), (d1 * r).sum(-1)
    a_, e_ = np.maximum(a, 1e-18), np.maximum(e, 1e-18)
    den = a * e - b * b
    s = np.where(den > 1e-18 * a_ * e_, (b * f - c * e) / np.maximum(den, 1e-30), 0.0).clip(0.0, 1.0)
    t_free = (b * s + f) / e_
    t = t_free.clip(0.0, 1.0)
    s = np.where(t_free == t, s, ((b * t - c) / a_).clip(0.0, 1.0))
    return np.linalg.norm(p0 + s[..., None] * d1 - q0 - t[..., None] * d2, axis=-1)


def _unique_rows(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The distinct rows (a, b, c) of non-negative ints, sorted lexicographically: `np.unique(..., axis=0)`'s
    answer through one int64 key (np.unique on rows sorts a structured view, several times slower)."""
    nb, nc = int(b.max()) + 1, int(c.max()) + 1
    key = np.unique((a.astype(np.int64) * nb + b) * nc + c)
    return np.stack([key // (nb * nc), key // nc % nb, key % nc], 1)


@functools.cache
def robot_geometry() -> RobotGeometry:
    """The checker's robot geometry (cached; immutable)."""
    return RobotGeometry()


def _fcl_shape(o: Obstacle):
    sx, sy, sz = (float(v) for v in o.size_m)
    if o.kind == "box":
        return fcl.Box(sx, sy, sz)
    if o.kind == "cylinder":
        return fcl.Cylinder(sx, sy)
    return fcl.Sphere(sx)


class CollisionWorld:
    """Obstacles of one scene with the robot: broad phase in numpy, narrow phase in fcl."""

    def __init__(self, obstacles: Sequence[Obstacle]):
        self.obstacles = tuple(obstacles)
        self.geo = robot_geometry()
        self.request = fcl.CollisionRequest()
        self.fcl_objects = []
        n = len(self.obstacles)
        self.R = np.zeros((n, 3, 3))
        self.t = np.zeros((n, 3))
        self.kind = np.zeros(n, dtype=int)
        self.half = np.zeros((n, 3))  # box: half extents; cylinder: (r, h/2, -); sphere: (r, -, -)
        for i, o in enumerate(self.obstacles):
            T = o.T_base_obstacle()
            self.R[i], self.t[i] = T[:3, :3], T[:3, 3]
            self.kind[i] = _KIND_CODE[o.kind]
            s = np.asarray(o.size_m, float)
            self.half[i] = s / 2 if o.kind == "box" else (s[0], s[1] / 2, 0.0) if o.kind == "cylinder" else (s[0], 0, 0)
            self.fcl_objects.append(fcl.CollisionObject(_fcl_shape(o), fcl.Transform(T[:3, :3], T[:3, 3])))
        self.num_fcl_calls = 0
        geo = self.geo
        self.kind_index = {c: np.flatnonzero(self.kind == c) for c in range(3) if np.any(self.kind == c)}
        self.Rt_t = np.einsum("oji,oj->oi", self.R, self.t)  # (O, 3): R_o^T t_o

    # ---- broad phase -------------------------------------------------------------------------
    @staticmethod
    def _kind_distance(code: int, local: np.ndarray, half: np.ndarray) -> np.ndarray:
        """Exact distance [m] (0 inside) of points in an obstacle's frame; local, half (..., 3)."""
        if code == 0:
            return np.sqrt(np.square(np.maximum(np.abs(local) - half, 0.0)).sum(-1))
        if code == 1:
            radial = np.maximum(np.sqrt(np.square(local[..., :2]).sum(-1)) - half[..., 0], 0.0)
            return np.hypot(radial, np.maximum(np.abs(local[..., 2]) - half[..., 1], 0.0))
        return np.maximum(np.sqrt(np.square(local).sum(-1)) - half[..., 0], 0.0)

    def _distance_all(self, local: np.ndarray) -> np.ndarray:
        """local (..., O, 3) -> (..., O): each point against every obstacle (in that obstacle's frame)."""
        out = np.empty(local.shape[:-1])
        for code, idx in self.kind_index.items():
            out[..., idx] = self._kind_distance(code, local[..., idx, :], self.half[idx])
        return out

    def _distance_rows(self, local: np.ndarray, o: np.ndarray) -> np.ndarray:
        """local (N, k, 3) against obstacle o[n] per row -> (N, k)."""
        out = np.empty(local.shape[:-1])
        kind = self.kind[o]
        for code in self.kind_index:
            rows = np.flatnonzero(kind == code)
            if rows.size:
                out[rows] = self._kind_distance(code, local[rows], self.half[o[rows]][:, None])
        return out

    def _obstacle_candidates(self, T: np.ndarray, centres: np.ndarray) -> np.ndarray:
        """T (M, 7, 4, 4), cover centres (M, K, 3) -> unique (m, capsule, obstacle) rows that may touch."""
        geo = self.geo
        M, O = len(T), len(self.obstacles)
        Tl = T[:, geo.obstacle_link_ids]  # (M, L, 4, 4)
        lc = np.matmul(Tl[..., :3, :3], geo.link_centre[:, :, None])[..., 0] + Tl[..., :3, 3]  # (M, L, 3)
        # local_o = R_o^T (p - t_o), all obstacles at once with one matmul
        Rflat = self.R.transpose(1, 0, 2).reshape(3, 3 * O)  # columns: obstacle o, axis i
        local = (lc.reshape(-1, 3) @ Rflat).reshape(M, -1, O, 3) - self.Rt_t
        near = self._distance_all(local) <= geo.link_radius[None, :, None] + _EPS_M  # (M, L, O)
        m, j, o = np.nonzero(near)
        if m.size == 0:
            return np.zeros((0, 3), dtype=int)
        ks = geo.link_spheres[j]  # (N, kmax), -1 padded
        valid = ks >= 0
        ks = np.where(valid, ks, 0)
        p = centres[m[:, None], ks]  # (N, kmax, 3)
        loc = np.matmul(p - self.t[o][:, None], self.R[o])  # rows: (R_o^T (p - t_o))^T
        d = self._distance_rows(loc, o)
        hit = valid & (d <= geo.sphere_radius[ks] + _EPS_M)
        n, k = np.nonzero(hit)
        if n.size == 0:
            return np.zeros((0, 3), dtype=int)
        return _unique_rows(m[n], geo.sphere_capsule[ks[n, k]], o[n])

    def _candidates(self, T: np.ndarray, centres: np.ndarray, self_collision: bool) -> list[tuple[int, int, int, int]]:
        """Candidate triples (m, capsule, obstacle or -1, other capsule or -1), sorted by m."""
        geo = self.geo
        out = []
        if self.obstacles:
            trip = self._obstacle_candidates(T, centres)
            out += [(int(a), int(b), int(c), -1) for a, b, c in trip]
        if self_collision and geo.self_cap_a.size:
            Tc = T[:, geo.capsule_link]  # (M, C, 4, 4)
            p0 = np.matmul(Tc[..., :3, :3], geo.capsule_p0[:, :, None])[..., 0] + Tc[..., :3, 3]  # (M, C, 3)
            p1 = np.matmul(Tc[..., :3, :3], geo.capsule_p1[:, :, None])[..., 0] + Tc[..., :3, 3]
            a, b = geo.self_cap_a, geo.self_cap_b
            gap = segment_distance(p0[:, a], p1[:, a], p0[:, b], p1[:, b])  # (M, P) between the axes
            m, p = np.nonzero(gap <= geo.self_cap_radius + _EPS_M)  # m-major, pairs in (a, b) order
            out += [(int(x), int(y), -1, int(z)) for x, y, z in zip(m, a[p], b[p])]
        out.sort()
        return out

    # ---- narrow phase ------------------------------------------------------------------------
    def _collides(self, T: np.ndarray, m: int, cap: int, obs: int, other: int) -> bool:
        geo = self.geo
        a = geo.fcl_objects[cap]
        a.setTransform(geo.capsule_transform(T, m, cap))
        if obs >= 0:
            b = self.fcl_objects[obs]
        else:
            b = geo.fcl_objects[other]
            b.setTransform(geo.capsule_transform(T, m, other))
        self.num_fcl_calls += 1
        return fcl.collide(a, b, self.request, fcl.CollisionResult()) > 0

    def first_hit(self, q: np.ndarray, self_collision: bool = True, chunk: int = 64) -> Hit | None:
        """q: (M, 6) [rad], in motion order -> the earliest colliding configuration, or None."""
        q = np.asarray(q, float).reshape(-1, 6)
        for lo in range(0, len(q), chunk):
            T = self.geo.link_poses(q[lo : lo + chunk])
            centres = self.geo.sphere_centres(T)
            for m, cap, obs, other in self._candidates(T, centres, self_collision):
                if self._collides(T, m, cap, obs, other):
                    return Hit(lo + m, cap, obs, other)
        return None

    def in_collision(self, q: np.ndarray, self_collision: bool = True) -> np.ndarray:
        """q: (M, 6) [rad] -> (M,) bool, every configuration judged (no early exit across configs)."""
        q = np.asarray(q, float).reshape(-1, 6)
        bad = np.zeros(len(q), dtype=bool)
        if len(q) == 0:
            return bad
        T = self.geo.link_poses(q)
        for m, cap, obs, other in self._candidates(T, self.geo.sphere_centres(T), self_collision):
            if not bad[m] and self._collides(T, m, cap, obs, other):
                bad[m] = True
        return bad
