"""The trajectory cost the optimizer minimizes, per seed, with its terms and a feasibility estimate.

Terms (all per seed, shape (S,)):
  goal            goal_weight * |q_{T-1} - goal|^2                                  [rad^2]
  smoothness      mean over time of |v / v_lim|^2, |a / a_lim|^2, |j / j_lim|^2 (finite differences at dt)
  collision       mean over motion segments (every collision_time_stride-th waypoint), sum over spheres of
                  phi(sdf(midpoint) - radius - half the segment, activation) (`swept_distances`)
  self_collision  mean over waypoints, sum over sphere pairs of phi(|c_a - c_b| - r_a - r_b, activation)
  limits          squared hinge beyond (limits - margin) for positions and (1 - margin) * derivative limits
phi is cuRobo's smooth activation: 0 beyond eta, (eta - d)^2 / (2 eta) on [0, eta), eta/2 - d inside.
"""

from __future__ import annotations

import numpy as np
import torch

from fmlog.optimize.config import OptimizeConfig
from fmlog.optimize.sphere_fk import SphereKinematics
from fmlog.robot.geometry import SPHERE_MAX_OVERSHOOT_M


def activation(d: torch.Tensor, eta: float) -> torch.Tensor:
    """cuRobo-style smooth hinge on a signed distance d [m]; C^1, linear inside obstacles."""
    quad = (eta - d).clamp_min(0.0) ** 2 / (2.0 * eta)
    return torch.where(d < 0.0, 0.5 * eta - d, quad)


def difference_matrix(T: int, dt_s: float) -> np.ndarray:
    """((T-1) + (T-2) + (T-3), T) finite differences for velocity, acceleration and jerk, divided by dt^n."""
    rows = []
    for order in (1, 2, 3):
        stencil = np.array([1.0])
        for _ in range(order):
            stencil = np.convolve(stencil, [-1.0, 1.0])
        M = np.zeros((T - order, T))
        for i in range(T - order):
            M[i, i : i + order + 1] = stencil
        rows.append(M / dt_s**order)
    return np.concatenate(rows)


class TrajectoryCost:
    """Cost of trajectories q: (S, T, D) [rad] for one problem (start, goal, field) on one device/dtype."""

    def __init__(self, robot, field, start_rad: torch.Tensor, goal_rad: torch.Tensor, config: OptimizeConfig,
                 num_waypoints: int, device, dtype):
        self.config, self.field, self.robot = config, field, robot
        self.kin = SphereKinematics(robot)
        self.T, self.device, self.dtype = num_waypoints, device, dtype
        as_t = lambda a: torch.as_tensor(np.asarray(a), dtype=dtype, device=device)  # noqa: E731
        self.start, self.goal = start_rad.to(device, dtype), goal_rad.to(device, dtype)
        T = num_waypoints
        self.diff = as_t(difference_matrix(T, config.dt_s))  # (3T-6, T)
        self.splits = (T - 1, T - 2, T - 3)
        lims = [robot.velocity_limit, robot.acceleration_limit, robot.jerk_limit]
        self.inv_limit = torch.cat([as_t(l).expand(n, -1) for l, n in zip(lims, self.splits)]).reciprocal()  # (3T-6, D)
        self.row_weight = torch.cat([torch.full((n,), w / n, dtype=dtype, device=device) for w, n in zip(
            (config.velocity_weight, config.acceleration_weight, config.jerk_weight), self.splits)])  # (3T-6,)
        self.q_lo = as_t(robot.joint_limits[:, 0] + config.position_margin_rad)
        self.q_hi = as_t(robot.joint_limits[:, 1] - config.position_margin_rad)
        link = robot.sphere_link_index
        pairs = [(a, b) for a in range(len(link)) for b in range(len(link))
                 if (int(link[a]), int(link[b])) in set(robot.self_collision_pairs)]
        pair_a = torch.as_tensor([p[0] for p in pairs], device=device)
        pair_b = torch.as_tensor([p[1] for p in pairs], device=device)
        self.pair_a, self.pair_b = pair_a, pair_b
        r = self.kin.radii(device, dtype)
        # Self pairs use the capsule radii: the spheres' overshoot would make neighbouring links touch.
        r_caps = r - SPHERE_MAX_OVERSHOOT_M
        self.pair_radius = r_caps[pair_a] + r_caps[pair_b]
        # Shoulder (link 1) spheres that reach the table plane at every q (link 1 only turns about z)
        # are left out of obstacle collision, as the checker exempts link 1 against the table.
        z_low = robot.spheres(np.zeros(6))[:, 2] - robot.sphere_radius_m
        keep = np.flatnonzero(np.isin(link, robot.obstacle_links) & ~((link == 1) & (z_low < config.activation_distance_m)))
        contiguous = np.array_equal(keep, np.arange(keep[0], keep[-1] + 1))
        self.obstacle_sphere = slice(int(keep[0]), int(keep[-1]) + 1) if contiguous else torch.as_tensor(keep, device=device)
        self.radius = r[self.obstacle_sphere]
        self._index_cache: dict[tuple[int, int], torch.Tensor] = {}

    # -- pieces ---------------------------------------------------------------------------------
    def derivatives(self, q: torch.Tensor) -> torch.Tensor:
        """q: (S, T, D) -> velocity, acceleration, jerk rows divided by their limits, (S, 3T-6, D)."""
        return (self.diff @ q) * self.inv_limit

    def sphere_distances(self, q: torch.Tensor):
        """q: (S, T', D) -> obstacle distances (S, T', K') and self-collision distances (S, T', P) [m]."""
        c = self.kin.centres_xyz(q)  # (S, T', 3, K)
        co = c[..., self.obstacle_sphere]  # (S, T', 3, K')
        if hasattr(self.field, "query_xyz"):
            d_obs = self.field.query_xyz(co[..., 0, :], co[..., 1, :], co[..., 2, :])
        else:
            d_obs = self.field.query(co.transpose(-1, -2))
        return d_obs - self.radius, self._self_distances(c)

    def _self_distances(self, c: torch.Tensor) -> torch.Tensor:
        """Centres (S, T', 3, K) -> self-collision distances (S, T', P) [m] (capsule radii)."""
        gap = c[..., self.pair_a] - c[..., self.pair_b]  # (S, T', 3, P)
        return (gap * gap).sum(-2).clamp_min(1e-12).sqrt() - self.pair_radius

    def _time_index(self, T: int, stride: int) -> torch.Tensor:
        key = (T, stride)
        if key not in self._index_cache:
            idx = list(range(0, T, stride))
            if idx[-1] != T - 1:
                idx.append(T - 1)
            self._index_cache[key] = torch.as_tensor(idx, device=self.device)
        return self._index_cache[key]

    def swept_distances(self, q: torch.Tensor, time_stride: int = 1):
        """q: (S, T, D) -> obstacle distances of the motion (S, T'-1, K') and self distances (S, T', P) [m].

        The configurations are taken every `time_stride` waypoints (the last one always). Between two
        of them a sphere sweeps (to first order) the segment between its centres; the ball around the
        segment's midpoint with radius r + half its length covers it, so the obstacle distance of the
        motion is sdf(midpoint) - r - |c_{i+1} - c_i| / 2 (with `swept_collision` off: sdf(c_i) - r
        at the configurations themselves, (S, T', K')).
        """
        qs = q if time_stride == 1 else q.index_select(1, self._time_index(q.shape[1], time_stride))
        c = self.kin.centres_xyz(qs)  # (S, T', 3, K)
        co = c[..., self.obstacle_sphere]  # (S, T', 3, K')
        reach = self.radius
        if self.config.swept_collision and co.shape[1] > 1:
            step = co[:, 1:] - co[:, :-1]  # (S, T'-1, 3, K')
            co = co[:, :-1] + 0.5 * step
            reach = reach + 0.5 * (step * step).sum(-2).clamp_min(1e-12).sqrt()
        d_obs = self.field.query_xyz(co[..., 0, :], co[..., 1, :], co[..., 2, :]) if hasattr(self.field, "query_xyz") \
            else self.field.query(co.transpose(-1, -2))
        return d_obs - reach, self._self_distances(c)

    # -- the cost -------------------------------------------------------------------------------
    def terms(self, q: torch.Tensor, time_stride: int | None = None) -> dict[str, torch.Tensor]:
        """q: (S, T, D) [rad] -> dict of per-seed cost terms (S,).

        Collision on every time_stride-th waypoint (default `config.collision_time_stride`), swept between them.
        """
        time_stride = self.config.collision_time_stride if time_stride is None else time_stride
        cfg = self.config
        der = self.derivatives(q)  # (S, 3T-6, D)
        smooth = ((der * der).sum(-1) * self.row_weight).sum(-1)
        hinge_der = (der.abs() - (1.0 - cfg.limit_margin)).clamp_min(0.0)
        hinge_q = (q - self.q_hi).clamp_min(0.0) + (self.q_lo - q).clamp_min(0.0)
        limits = cfg.limit_weight * ((hinge_der * hinge_der).sum((-1, -2)) + (hinge_q * hinge_q).sum((-1, -2)))
        goal = cfg.goal_weight * ((q[:, -1] - self.goal) ** 2).sum(-1)
        d_obs, d_self = self.swept_distances(q, time_stride)
        coll = cfg.collision_weight / d_obs.shape[1] * activation(d_obs, cfg.activation_distance_m).sum((-1, -2))
        self_coll = cfg.self_collision_weight / d_self.shape[1] * activation(
            d_self, cfg.self_activation_distance_m).sum((-1, -2))
        return {"goal": goal, "smoothness": smooth, "collision": coll, "self_collision": self_coll, "limits": limits}

    def total(self, q: torch.Tensor, time_stride: int | None = None) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """q: (S, T, D) -> total cost (S,) and its terms."""
        t = self.terms(q, time_stride)
        return sum(t.values()), t

    @torch.no_grad()
    def feasibility(self, q: torch.Tensor) -> dict[str, torch.Tensor]:
        """The optimizer's own estimate on the sphere model, per seed (S,) bool, plus margins [m].

        Collision is judged on the motion between every pair of waypoints (`swept_distances`), with
        `feasibility_tolerance_m` of slack for the spheres' overshoot of the capsules.
        """
        d_obs, d_self = self.swept_distances(q, 1)
        der = self.derivatives(q)
        lo, hi = self.q_lo - self.config.position_margin_rad, self.q_hi + self.config.position_margin_rad
        out = {
            "collision_free": d_obs.amin((-1, -2)) >= -self.config.feasibility_tolerance_m,
            "self_collision_free": d_self.amin((-1, -2)) >= 0.0,
            "within_limits": ((q >= lo) & (q <= hi)).all(-1).all(-1) & (der.abs() <= 1.0).all(-1).all(-1),
            "goal_reached": (q[:, -1] - self.goal).abs().amax(-1) <= self.config.goal_tolerance_rad,
        }
        out["feasible"] = out["collision_free"] & out["self_collision_free"] & out["within_limits"] & out["goal_reached"]
        out["min_distance_m"] = d_obs.amin((-1, -2))
        out["min_self_distance_m"] = d_self.amin((-1, -2))
        return out
