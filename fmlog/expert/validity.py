"""A fast, conservative validity checker for the sampling-based expert: the sphere model vs the
true primitives, in numpy (one configuration per call, as OMPL asks).

The sphere model covers the capsules (overshoot <= 2 cm), so a configuration it accepts is free
for the ground-truth checker too, up to the margin; the expert's final trajectory is still judged
by `fmlog.check`. Self-collision uses sphere pairs between the robot's self-collision link pairs.
"""

from __future__ import annotations

import numpy as np

from fmlog.robot import load_ur5e
from fmlog.robot.geometry import SPHERE_MAX_OVERSHOOT_M
from fmlog.robot.kinematics import dh_frames_np
from fmlog.scene.types import Obstacle


class SphereValidity:
    """`is_valid(q (6,)) -> bool` for a fixed obstacle set; `margin_m` is added to every radius."""

    def __init__(self, obstacles: tuple[Obstacle, ...], margin_m: float = 0.0):
        robot = load_ur5e()
        self.limits = robot.joint_limits
        self.link = robot.sphere_link_index
        self.centre = robot.sphere_centre_link_m
        self.radius = robot.sphere_radius_m + margin_m
        # Self-collision with the capsule radii (the spheres' 2 cm overshoot would make the
        # forearm's wrist housing and wrist 3 touch at every q).
        self.self_radius = robot.sphere_radius_m - SPHERE_MAX_OVERSHOOT_M
        on_obstacle_links = np.isin(self.link, robot.obstacle_links)
        self.obstacle_spheres = np.flatnonzero(on_obstacle_links)
        pairs = [(a, b) for a in range(len(self.link)) for b in range(len(self.link))
                 if (int(self.link[a]), int(self.link[b])) in set(robot.self_collision_pairs)]
        self.pair_a = np.array([a for a, _ in pairs], dtype=np.int64)
        self.pair_b = np.array([b for _, b in pairs], dtype=np.int64)
        # The shoulder (link 1) sits on the table by construction: it is exempt from the "table"
        # obstacle, as in the ground-truth checker; the table still binds every other link.
        self.table_z_m = max((o.position_m[2] + o.size_m[2] / 2 for o in obstacles if o.name == "table"), default=None)
        self.above_table = np.flatnonzero(np.isin(self.link, [i for i in robot.obstacle_links if i != 1]))
        self._kinds = {}
        for kind in ("box", "cylinder", "sphere"):
            obs = [o for o in obstacles if o.kind == kind and o.name != "table"]
            if obs:
                T = np.stack([o.T_base_obstacle() for o in obs])
                self._kinds[kind] = (T[:, :3, :3], T[:, :3, 3], np.array([o.size_m for o in obs], dtype=float))

    def spheres(self, q: np.ndarray) -> np.ndarray:
        """(M, 6) -> (M, K, 3) sphere centres [m] in the base frame."""
        T = dh_frames_np(q)[:, self.link]  # (M, K, 4, 4)
        return (T[..., :3, :3] @ self.centre[:, :, None])[..., 0] + T[..., :3, 3]

    def clearance(self, centres: np.ndarray) -> np.ndarray:
        """(P, 3) -> (P,) smallest signed distance [m] from each centre to any obstacle."""
        d = np.full(len(centres), np.inf)
        for kind, (R, p, size) in self._kinds.items():
            local = (centres[None] - p[:, None, :]) @ R  # (O, P, 3): R^T (c - p) per obstacle
            if kind == "box":
                q = np.abs(local) - size[:, None, :] / 2
                dist = np.linalg.norm(np.maximum(q, 0.0), axis=-1) + np.minimum(q.max(-1), 0.0)
            elif kind == "cylinder":
                radial = np.linalg.norm(local[..., :2], axis=-1) - size[:, None, 0]
                axial = np.abs(local[..., 2]) - size[:, None, 1] / 2
                q = np.stack([radial, axial], -1)
                dist = np.linalg.norm(np.maximum(q, 0.0), axis=-1) + np.minimum(q.max(-1), 0.0)
            else:
                dist = np.linalg.norm(local, axis=-1) - size[:, None, 0]
            d = np.minimum(d, dist.min(axis=0))
        return d

    def valid(self, q: np.ndarray) -> np.ndarray:
        """(M, 6) [rad] -> (M,) bool: within limits, spheres clear of obstacles, table and self."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        ok = np.all((q >= self.limits[:, 0]) & (q <= self.limits[:, 1]), axis=1)
        c = self.spheres(q)  # (M, K, 3)
        idx = self.obstacle_spheres
        m = len(q)
        if self._kinds:
            clear = self.clearance(c[:, idx].reshape(-1, 3)).reshape(m, len(idx))
            ok &= np.all(clear >= self.radius[idx], axis=1)
        if self.table_z_m is not None:
            j = self.above_table
            ok &= np.all(c[:, j, 2] - self.radius[j] >= self.table_z_m, axis=1)
        r = self.self_radius
        gap = np.linalg.norm(c[:, self.pair_a] - c[:, self.pair_b], axis=-1) - r[self.pair_a] - r[self.pair_b]
        ok &= np.all(gap > 0.0, axis=1)
        return ok

    def obstacle_slack(self, q: np.ndarray) -> np.ndarray:
        """(M, 6) [rad] -> (M,) the largest extra margin [m] at which each configuration still clears the
        obstacles and the table (negative: it needs a smaller margin than the current one)."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        c = self.spheres(q)
        slack = np.full(len(q), np.inf)
        idx = self.obstacle_spheres
        if self._kinds:
            clear = self.clearance(c[:, idx].reshape(-1, 3)).reshape(len(q), len(idx))
            slack = np.minimum(slack, (clear - self.radius[idx]).min(axis=1))
        if self.table_z_m is not None:
            j = self.above_table
            slack = np.minimum(slack, (c[:, j, 2] - self.radius[j] - self.table_z_m).min(axis=1))
        return slack

    def __call__(self, q: np.ndarray) -> bool:
        return bool(self.valid(np.asarray(q, dtype=float)[None])[0])

    def motion_valid(self, q0: np.ndarray, q1: np.ndarray, step_rad: float) -> bool:
        """Every configuration on the segment q0 -> q1 at <= step_rad per joint is valid."""
        n = max(1, int(np.ceil(np.max(np.abs(q1 - q0)) / step_rad)))
        t = np.linspace(0.0, 1.0, n + 1)[1:, None]
        q = q0 + t * (q1 - q0)
        if n > 8:  # every 4th configuration first: a blocked edge is usually rejected at a quarter of the cost
            coarse = np.zeros(n, dtype=bool)
            coarse[3::4] = True
            return bool(np.all(self.valid(q[coarse]))) and bool(np.all(self.valid(q[~coarse])))
        return bool(np.all(self.valid(q)))
