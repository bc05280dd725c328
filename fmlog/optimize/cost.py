"""The trajectory cost the optimizer minimizes, per seed, with its terms, its gradient and a feasibility estimate.

Terms (all per seed, shape (S,)):
  goal            goal_weight * |q_{T-1} - goal|^2                                  [rad^2]
  smoothness      mean over time of |v / v_lim|^2, |a / a_lim|^2, |j / j_lim|^2 (finite differences at dt)
  collision       mean over motion segments (every collision_time_stride-th waypoint), sum over spheres of
                  phi(sdf(midpoint) - radius - half the segment, activation) (`swept_distances`)
  self_collision  mean over every self_collision_every-th collision configuration, sum over sphere pairs
                  of phi(|c_a - c_b| - r_a - r_b, activation)
  limits          squared hinge beyond (limits - margin) for positions and (1 - margin) * derivative limits
  unknown         (only with a field's `unknown_space` and a weight) as collision, on the distances to the
                  never-seen space (unknown_weight) and to the part the robot hid (hidden_weight)
phi is cuRobo's smooth activation: 0 beyond eta, (eta - d)^2 / (2 eta) on [0, eta), eta/2 - d inside.

`evaluate(q, with_grad=True)` computes the cost and its gradient in q in one pass with hand-derived
backward formulas (no autograd graph: on CPU the graph's bookkeeping cost more than the arithmetic).
`total(q)` is the same cost as a differentiable torch function, for autograd users and gradcheck.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from fmlog.optimize import compiled
from fmlog.optimize.basis import along_time
from fmlog.optimize.config import OptimizeConfig
from fmlog.optimize.feasibility import CapsuleGeometry, capsule_geometry, motion_clearance, segment_bounds
from fmlog.optimize.sphere_fk import SphereKinematics
from fmlog.robot.geometry import SPHERE_MAX_OVERSHOOT_M

def activation_and_slope(d: torch.Tensor, eta: float, with_slope: bool = True):
    """cuRobo-style smooth hinge phi on a signed distance d [m] (C^1, linear inside obstacles) and, if
    asked, its derivative: -1 inside, -(eta - d) / eta on [0, eta), 0 beyond."""
    neg_gap = (d - eta).clamp_max(0.0)  # -(eta - d)+
    inside = d < 0.0
    value = torch.where(inside, 0.5 * eta - d, neg_gap * neg_gap * (0.5 / eta))
    return value, (torch.where(inside, -1.0, neg_gap * (1.0 / eta)) if with_slope else None)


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


@dataclass
class CostEval:
    """One evaluation: total (S,), terms name -> (S,), gradient of total in q (S, T, D) or None."""

    total: torch.Tensor
    terms: dict[str, torch.Tensor]
    grad_q: torch.Tensor | None = None


def _field_value_and_gradient(field, points_3_m, with_grad: bool):
    """A field's distance (...) [m] at points (3, ...) and, if asked, its gradient (3, ...); autograd for fields without their own."""
    if hasattr(field, "value_and_gradient"):
        return field.value_and_gradient(points_3_m)
    with torch.inference_mode(False), torch.enable_grad() if with_grad else torch.no_grad():
        pts = points_3_m.movedim(0, -1).clone().requires_grad_(with_grad)  # a normal tensor, also under `optimize`'s inference mode
        d = field.query(pts)
        if not with_grad:
            return d.detach(), None
        (g,) = torch.autograd.grad(d.sum(), pts)
    return d.detach(), g.movedim(-1, 0)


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
        self.diff_t = self.diff.t().contiguous()  # (T, 3T-6)
        self.splits = (T - 1, T - 2, T - 3)
        lims = [robot.velocity_limit, robot.acceleration_limit, robot.jerk_limit]
        self.inv_limit = torch.cat([as_t(l).expand(n, -1) for l, n in zip(lims, self.splits)]).reciprocal()  # (3T-6, D)
        self.row_weight = torch.cat([torch.full((n,), w / n, dtype=dtype, device=device) for w, n in zip(
            (config.velocity_weight, config.acceleration_weight, config.jerk_weight), self.splits)])  # (3T-6,)
        self.q_lo = as_t(robot.joint_limits[:, 0] + config.position_margin_rad)
        self.q_hi = as_t(robot.joint_limits[:, 1] - config.position_margin_rad)
        link = robot.sphere_link_index
        checked = set(robot.self_collision_pairs)
        pairs = [(a, b) for a in range(len(link)) for b in range(len(link)) if (int(link[a]), int(link[b])) in checked]
        # Centre differences c_a - c_b of every pair as one matmul with a (K, P) +1/-1 matrix.
        pair_matrix = np.zeros((len(link), len(pairs)))
        for j, (a, b) in enumerate(pairs):
            pair_matrix[a, j], pair_matrix[b, j] = 1.0, -1.0
        self.pair_matrix = as_t(pair_matrix)  # (K, P)
        self.pair_matrix_t = self.pair_matrix.t().contiguous()  # (P, K)
        r = self.kin.radii(device, dtype)
        # Self pairs use the capsule radii: the spheres' overshoot would make neighbouring links touch.
        r_caps = (r - SPHERE_MAX_OVERSHOOT_M).cpu().numpy()
        self.pair_radius = as_t([r_caps[a] + r_caps[b] for a, b in pairs])  # (P,)
        # Shoulder (link 1) spheres whose lowest point is within the activation distance of the table
        # plane at every q (link 1 only turns about z) would add a constant; they are left out.
        z_low = robot.spheres(np.zeros(6))[:, 2] - robot.sphere_radius_m
        keep = np.flatnonzero(np.isin(link, robot.obstacle_links) & ~((link == 1) & (z_low < config.activation_distance_m)))
        contiguous = np.array_equal(keep, np.arange(keep[0], keep[-1] + 1))
        self.obstacle_sphere = slice(int(keep[0]), int(keep[-1]) + 1) if contiguous else torch.as_tensor(keep, device=device)
        self.radius = r[self.obstacle_sphere]
        space = getattr(field, "unknown_space", None)
        self.unknown_fields = [] if space is None else [(f, w) for f, w in (
            (space.unknown, config.unknown_weight), (space.hidden, config.hidden_weight)) if w > 0]  # [(VoxelSdf, weight)]
        self._index_cache: dict[int, torch.Tensor] = {}  # time stride -> the waypoints taken (T is this cost's)
        for stride in {1, config.collision_time_stride, config.particle_time_stride}:
            self._time_index(stride)
        # Compiled only on a field whose shapes do not change from problem to problem (a voxel grid): the true
        # primitives change their count per kind with every problem, and each change would recompile.
        self.compiled = config.compile and getattr(field, "static_shapes", False) and all(
            getattr(f, "static_shapes", False) for f, _ in self.unknown_fields)
        if self.compiled:  # everything a compiled evaluation reads is built here: torch.compile traces no numpy
            for f in [field] + [f for f, _ in self.unknown_fields]:
                if hasattr(f, "prepare"):
                    f.prepare(device, dtype)
        self._capsules: CapsuleGeometry | None = None  # built on the first feasibility estimate

    # -- pieces ---------------------------------------------------------------------------------
    def derivatives(self, q: torch.Tensor) -> torch.Tensor:
        """q: (S, T, D) -> velocity, acceleration, jerk rows divided by their limits, (S, 3T-6, D)."""
        return along_time(self.diff, q) * self.inv_limit

    def _time_index(self, stride: int) -> torch.Tensor:
        """The waypoints (T',) every `stride`-th of this cost's T, and the last. Keyed by the stride alone, so
        a compiled evaluation's guards do not depend on T (a session's plans change length every tick)."""
        if stride not in self._index_cache:
            idx = list(range(0, self.T, stride))
            if idx[-1] != self.T - 1:
                idx.append(self.T - 1)
            self._index_cache[stride] = torch.as_tensor(idx, device=self.device)
        return self._index_cache[stride]

    def _motion(self, q: torch.Tensor, time_stride: int, with_grad: bool, swept: bool | None = None,
                self_every: int = 1) -> dict:
        """Everything collision needs of q (S, T, D) at every time_stride-th waypoint, kept for the backward.

        Self-collision is taken on every self_every-th of those configurations.
        """
        qs = q if time_stride == 1 else q.index_select(1, self._time_index(time_stride))
        c, tape = self.kin.forward(qs)  # (S, T', 3, K)
        co = c[..., self.obstacle_sphere]  # (S, T', 3, K')
        m = {"c": c, "tape": tape, "swept": (self.config.swept_collision if swept is None else swept) and co.shape[1] > 1,
             "self_every": self_every}
        reach = self.radius
        if m["swept"]:
            step = co[:, 1:] - co[:, :-1]  # (S, T'-1, 3, K')
            m["step"] = step
            m["length"] = (step * step).sum(-2).clamp_min(1e-12).sqrt()  # (S, T'-1, K')
            co = co[:, :-1] + 0.5 * step
            reach = reach + 0.5 * m["length"]
        m["reach"] = reach
        sdf, m["sdf_grad"] = _field_value_and_gradient(self.field, co.movedim(-2, 0), with_grad)
        m["d_obs"] = sdf - reach
        m["unknown"] = [(f.value_and_gradient(co.movedim(-2, 0)), w) for f, w in self.unknown_fields]
        gap = c[:, ::self_every] @ self.pair_matrix  # (S, T'', 3, P)
        m["gap"], m["norm"] = gap, (gap * gap).sum(-2).clamp_min(1e-12).sqrt()  # (S, T', P)
        m["d_self"] = m["norm"] - self.pair_radius
        return m

    def sphere_distances(self, q: torch.Tensor):
        """q: (S, T', D) -> obstacle distances (S, T', K') and self distances (S, T', P) [m] at the configurations."""
        with torch.no_grad():
            m = self._motion(q, 1, with_grad=False, swept=False)
        return m["d_obs"], m["d_self"]

    def swept_distances(self, q: torch.Tensor, time_stride: int = 1):
        """q: (S, T, D) -> obstacle distances of the motion (S, T'-1, K') and self distances (S, T', P) [m].

        The configurations are taken every `time_stride` waypoints (the last one always). Between two
        of them a sphere sweeps (to first order) the segment between its centres; the ball around the
        segment's midpoint with radius r + half its length covers it, so the obstacle distance of the
        motion is sdf(midpoint) - r - |c_{i+1} - c_i| / 2 (with `swept_collision` off: sdf(c_i) - r
        at the configurations themselves, (S, T', K')).
        """
        with torch.no_grad():
            m = self._motion(q, time_stride, with_grad=False)
        return m["d_obs"], m["d_self"]

    def _motion_backward(self, m: dict, g_obs: torch.Tensor, g_self: torch.Tensor, extra=()) -> torch.Tensor:
        """Gradients on d_obs and d_self (and on the distances of `extra` fields' (gradient, g) at the
        same points) -> gradient on the strided configurations (S, T', D)."""
        g_co = m["sdf_grad"].movedim(0, -2) * g_obs.unsqueeze(-2)  # (S, n, 3, K'): d/d(query point)
        for grad, g in extra:
            g_co, g_obs = g_co + grad.movedim(0, -2) * g.unsqueeze(-2), g_obs + g
        if m["swept"]:
            half = 0.5 * g_co  # the midpoint moves half as fast as either end
            u = (0.5 * g_obs / m["length"]).unsqueeze(-2) * m["step"]  # -d/d(c_{i+1}) of -|step|/2, times g
            lead = half + u
            g_co = torch.cat([lead, half[:, -1:] - u[:, -1:]], 1)
            g_co[:, 1:-1] += half[:, :-1] - u[:, :-1]
        g_c = torch.zeros_like(m["c"])  # (S, T', 3, K)
        g_c[:, :: m["self_every"]] = (g_self / m["norm"]).unsqueeze(-2) * m["gap"] @ self.pair_matrix_t
        if isinstance(self.obstacle_sphere, slice):
            g_c[..., self.obstacle_sphere] += g_co
        else:
            g_c.index_add_(-1, self.obstacle_sphere, g_co)
        return self.kin.backward(m["tape"], g_c)

    # -- the cost -------------------------------------------------------------------------------
    def evaluate(self, q: torch.Tensor, time_stride: int | None = None, with_grad: bool = False) -> CostEval:
        """q: (S, T, D) [rad] -> total (S,), terms (S,) each, and (with_grad) d total / d q (S, T, D).

        Collision on every time_stride-th waypoint (default `config.collision_time_stride`), swept between them.
        With `config.compile` the same formulas run through torch.compile (`fmlog.optimize.compiled`).
        """
        time_stride = self.config.collision_time_stride if time_stride is None else time_stride
        if self.compiled:
            q = q.detach()
            total, terms, grad = compiled.call(TrajectoryCost._evaluate, self, q, time_stride, with_grad, batch=q)
        else:
            total, terms, grad = self._evaluate(q.detach(), time_stride, with_grad)
        return CostEval(total, terms, grad)

    def _evaluate(self, q: torch.Tensor, time_stride: int, with_grad: bool):
        """`evaluate` as (total, terms, gradient or None): the function torch.compile traces."""
        cfg = self.config
        der = self.derivatives(q)  # (S, 3T-6, D)
        hinge_der = (der.abs() - (1.0 - cfg.limit_margin)).clamp_min(0.0)
        hinge_q = (q - self.q_hi).clamp_min(0.0) - (self.q_lo - q).clamp_min(0.0)  # signed excess
        goal_err = q[:, -1] - self.goal  # (S, D)
        m = self._motion(q, time_stride, with_grad, self_every=cfg.self_collision_every)
        n_obs, n_self = m["d_obs"].shape[1], m["d_self"].shape[1]
        eta, eta_self = cfg.activation_distance_m, cfg.self_activation_distance_m
        act_obs, slope_obs = activation_and_slope(m["d_obs"], eta, with_grad)
        act_self, slope_self = activation_and_slope(m["d_self"], eta_self, with_grad)
        terms = {
            "goal": cfg.goal_weight * (goal_err * goal_err).sum(-1),
            "smoothness": ((der * der).sum(-1) * self.row_weight).sum(-1),
            "collision": cfg.collision_weight / n_obs * act_obs.sum((-1, -2)),
            "self_collision": cfg.self_collision_weight / n_self * act_self.sum((-1, -2)),
            "limits": cfg.limit_weight * ((hinge_der * hinge_der).sum((-1, -2)) + (hinge_q * hinge_q).sum((-1, -2))),
        }
        unknown = [(activation_and_slope(d - m["reach"], eta, with_grad), grad, w) for (d, grad), w in m["unknown"]]
        if unknown:
            terms["unknown"] = sum(w / n_obs * act.sum((-1, -2)) for (act, _), _, w in unknown)
        total = sum(terms.values())
        if not with_grad:
            return total, terms, None
        g_der = 2.0 * (der * self.row_weight.unsqueeze(-1) + cfg.limit_weight * hinge_der * der.sign())
        g_q = along_time(self.diff_t, g_der * self.inv_limit)  # (S, T, D)
        g_q += (2.0 * cfg.limit_weight) * hinge_q
        g_q[:, -1] += (2.0 * cfg.goal_weight) * goal_err
        g_obs = (cfg.collision_weight / n_obs) * slope_obs
        g_self = (cfg.self_collision_weight / n_self) * slope_self
        g_qs = self._motion_backward(m, g_obs, g_self, [(grad, w / n_obs * slope) for (_, slope), grad, w in unknown])
        if time_stride == 1:
            g_q += g_qs
        else:
            g_q.index_add_(1, self._time_index(time_stride), g_qs)
        return total, terms, g_q

    def terms(self, q: torch.Tensor, time_stride: int | None = None) -> dict[str, torch.Tensor]:
        """q: (S, T, D) [rad] -> dict of per-seed cost terms (S,) (no gradient)."""
        return self.evaluate(q, time_stride).terms

    def total(self, q: torch.Tensor, time_stride: int | None = None) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """q: (S, T, D) -> total cost (S,), differentiable in q (hand-derived backward), and its terms (detached)."""
        if not q.requires_grad:
            ev = self.evaluate(q, time_stride)
            return ev.total, ev.terms
        holder = {}
        return _CostFunction.apply(q, self, time_stride, holder), holder["terms"]

    @torch.no_grad()
    def feasibility(self, q: torch.Tensor) -> dict[str, torch.Tensor]:
        """The optimizer's own estimate, per seed (S,) bool, plus its clearances [m] (`fmlog.optimize.feasibility`).

        Collision is judged on the checker's own configurations (the waypoints interpolated at <= 0.01 rad),
        by a bound that never exceeds the capsules' true clearance; `feasibility_tolerance_m` (default 0)
        is the slack it is given.
        """
        if self._capsules is None:
            self._capsules = capsule_geometry(self.robot, self.device, self.dtype)
        der = self.derivatives(q)
        lo, hi = self.q_lo - self.config.position_margin_rad, self.q_hi + self.config.position_margin_rad
        out = {
            "within_limits": ((q >= lo) & (q <= hi)).all(-1).all(-1) & (der.abs() <= 1.0).all(-1).all(-1),
            "goal_reached": (q[:, -1] - self.goal).abs().amax(-1) <= self.config.goal_tolerance_rad,
        }
        skip = ~(out["within_limits"] & out["goal_reached"])  # infeasible anyway: the motion is not interpolated
        has_value = hasattr(self.field, "value")
        field_value = self.field.value if has_value else lambda p: _field_value_and_gradient(self.field, p, False)[0]
        bounds = segment_bounds
        if self.compiled:
            bounds = lambda geo, fv, q_: compiled.call(segment_bounds, geo, fv, q_, batch=q_)  # noqa: E731
        obs, slf = motion_clearance(self._capsules, lambda p: _field_value_and_gradient(self.field, p, True), q,
                                    skip=skip, field_value=field_value, bounds=bounds)
        out["collision_free"] = obs >= -self.config.feasibility_tolerance_m
        out["self_collision_free"] = slf >= 0.0
        out["feasible"] = out["collision_free"] & out["self_collision_free"] & out["within_limits"] & out["goal_reached"]
        out["min_distance_m"] = obs
        out["min_self_distance_m"] = slf
        return out


class _CostFunction(torch.autograd.Function):
    """TrajectoryCost.evaluate as an autograd function: total (S,) with the hand-derived gradient."""

    @staticmethod
    def forward(ctx, q, cost: TrajectoryCost, time_stride, holder):
        ev = cost.evaluate(q, time_stride, with_grad=True)
        holder["terms"] = ev.terms
        ctx.save_for_backward(ev.grad_q)
        return ev.total

    @staticmethod
    def backward(ctx, g_total):
        (g_q,) = ctx.saved_tensors
        return g_total.view(-1, 1, 1) * g_q, None, None, None
