"""The optimizer's own feasibility estimate: conservative against the checker, on the checker's own motion.

`TrajectoryCost.feasibility` calls `estimate`. The checker (`fmlog.check`) judges the configurations
of the trajectory interpolated linearly at <= 0.01 rad per joint. The estimate first bounds every
motion segment (waypoint i to i+1) as a whole: a sphere sweeps the chord between its centres plus at
most a sagitta of rho (sum_j |dq_j|)^2 / 8 (rho: its distance bound to the joint axes); a capsule pair's
distance changes by at most its relative reach times the joint steps between their links. Segments
these bounds do not prove clear are interpolated as the checker does (`densify`) and judged there:

- obstacles, in two stages: the sphere model covers the capsules (`fmlog.robot.spheres`), so a
  configuration whose spheres are all clear of the field is free. A sphere that is not is replaced
  by the piece of capsule it stands for: its axis cut into pieces of <= `piece_m`, each judged by the
  first-order bound sdf(x) - r - (h / 2) |grad sdf(x) . a| (x the piece's midpoint, h its length, a
  the axis, r the capsule radius). The bound is exact for a plane and a lower bound for any convex
  obstacle (a convex function lies above its tangent), so the tight goals of the bins, whose
  capsules clear a wall by a fraction of a millimetre while their spheres overshoot it by 2 cm, are
  judged as the checker judges them;
- self-collision: the exact distance between the capsule axes of every checked pair, minus the radii;
- limits and the goal as before (positions, the derivative limits at dt, the goal tolerance).

No slack is given anywhere: the estimate says "feasible" only where every checked configuration is
clear by its bound.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from fmlog.robot.geometry import DH_A_M, DH_D_M
from fmlog.optimize.sphere_fk import LinkPoints
from fmlog.robot.kinematics import frames_3x4

CHECK_STEP_RAD = 0.01  # the checker's interpolation step (`fmlog.check.CheckConfig.max_step_rad`)


def densify(q: torch.Tensor, max_step_rad: float = CHECK_STEP_RAD) -> tuple[torch.Tensor, torch.Tensor]:
    """The checker's interpolation, batched: q (S, T, D) -> configurations (M, D) and their seed (M,).

    Segment i of a seed gets n_i = max(1, ceil(max_j |q_{i+1} - q_i|_j / step)) configurations
    q_i + k / n_i (q_{i+1} - q_i), k < n_i; the last waypoint closes each seed (as `fmlog.check.densify`).
    """
    S, T, D = q.shape
    dq = q[:, 1:] - q[:, :-1]  # (S, T-1, D)
    n = (dq.abs().amax(-1) / max_step_rad - 1e-6).ceil().clamp_min(1).long()  # (S, T-1)
    counts = n.reshape(-1)
    seg = torch.repeat_interleave(torch.arange(S * (T - 1), device=q.device), counts)  # (M',)
    first = torch.cumsum(counts, 0) - counts
    frac = (torch.arange(int(counts.sum()), device=q.device) - first[seg]).to(q.dtype) / counts[seg].to(q.dtype)
    base = q[:, :-1].reshape(-1, D)
    dense = base[seg] + frac.unsqueeze(-1) * dq.reshape(-1, D)[seg]
    seed = seg // (T - 1)
    dense = torch.cat([dense, q[:, -1]])
    seed = torch.cat([seed, torch.arange(S, device=q.device)])
    return dense, seed


class CapsuleGeometry:
    """Per device/dtype tensors of the robot's capsules for the estimate (built once per cost)."""

    def __init__(self, robot, device, dtype, piece_m: float = 0.005):
        caps = robot.capsules
        link = np.asarray(robot.sphere_link_index)
        centres, radius = np.asarray(robot.sphere_centre_link_m), np.asarray(robot.sphere_radius_m)
        obstacle = np.isin(link, robot.obstacle_links)
        self.sphere = np.flatnonzero(obstacle)  # spheres judged against the field (K1,)
        # Each sphere stands for a piece of one capsule's axis: find it (centres lie on the axes, in order).
        pieces, owner = [], []
        for k in self.sphere:
            cap_i = _capsule_of(caps, link[k], centres[k])
            cap = caps[cap_i]
            p0, p1 = np.asarray(cap.p0_m), np.asarray(cap.p1_m)
            L = float(np.linalg.norm(p1 - p0))
            on_cap = [j for j in np.flatnonzero(link == link[k]) if _capsule_of(caps, link[j], centres[j]) == cap_i]
            n = len(on_cap)
            t_k = 0.5 if n == 1 or L == 0 else float(np.dot(centres[k] - p0, p1 - p0) / L**2)
            half = 0.5 / (n - 1) if n > 1 else 0.5
            lo, hi = max(0.0, t_k - half), min(1.0, t_k + half)
            m = max(1, math.ceil((hi - lo) * L / piece_m - 1e-9))
            edges = np.linspace(lo, hi, m + 1)
            mid = 0.5 * (edges[1:] + edges[:-1])
            a = (p1 - p0) / L if L > 0 else np.array([0.0, 0.0, 1.0])
            pieces.append([(p0 + t * (p1 - p0), 0.5 * (hi - lo) * L / m, a, cap.radius_m) for t in mid])
            owner.append(cap_i)
        J = max(len(p) for p in pieces)
        K1 = len(self.sphere)
        mid_l, half_l, axis_l, rad = np.zeros((K1, J, 3)), np.zeros((K1, J)), np.zeros((K1, J, 3)), np.zeros((K1, J))
        valid = np.zeros((K1, J), bool)
        for i, p in enumerate(pieces):
            for j, (x, h, a, r) in enumerate(p):
                mid_l[i, j], half_l[i, j], axis_l[i, j], rad[i, j], valid[i, j] = x, h, a, r, True
            for j in range(len(p), J):  # padding repeats the last piece (same verdict)
                mid_l[i, j], half_l[i, j], axis_l[i, j], rad[i, j] = mid_l[i, len(p) - 1], half_l[i, len(p) - 1], \
                    axis_l[i, len(p) - 1], rad[i, len(p) - 1]
        t = lambda a, dt=dtype: torch.as_tensor(a, dtype=dt, device=device)  # noqa: E731
        self.sphere_t = torch.as_tensor(self.sphere, device=device)
        self.sphere_link = torch.as_tensor(link[self.sphere], device=device)  # (K1,)
        self.sphere_centre = t(centres[self.sphere])  # (K1, 3) in the link frame
        self.sphere_points = LinkPoints(self.sphere_link, self.sphere_centre)
        self.sphere_radius = t(radius[self.sphere])  # (K1,)
        self.piece_mid, self.piece_half, self.piece_axis, self.piece_radius = t(mid_l), t(half_l), t(axis_l), t(rad)
        # Self pairs: capsule axes in their link frames, the pairs whose links are checked.
        self.cap_link = torch.as_tensor([c.link for c in caps], device=device)
        self.cap_p0, self.cap_p1 = t([c.p0_m for c in caps]), t([c.p1_m for c in caps])  # (C, 3)
        self.cap_points = LinkPoints(torch.cat([self.cap_link, self.cap_link]), torch.cat([self.cap_p0, self.cap_p1]))
        checked = set(robot.self_collision_pairs) | {(b, a) for a, b in robot.self_collision_pairs}
        pairs = [(a, b) for a in range(len(caps)) for b in range(a + 1, len(caps)) if (caps[a].link, caps[b].link) in checked]
        self.pair_a = torch.as_tensor([a for a, _ in pairs], device=device)
        self.pair_b = torch.as_tensor([b for _, b in pairs], device=device)
        self.pair_radius = t([caps[a].radius_m + caps[b].radius_m for a, b in pairs])
        # Reach bounds: a point p of link l is at most rho_j(p) = sum_{i=j..l} (|a_i| + |d_i|) + |p in F_l| from joint j's axis.
        step = np.abs(DH_A_M) + np.abs(DH_D_M)  # (6,) translation of F_{i-1} -> F_i, i = 1..6

        def rho(j: int, l: int, p_local) -> float:  # joint j (1-based), point of link l
            return float(step[j - 1:l].sum() + np.linalg.norm(p_local))

        self.sphere_reach = t([rho(1, link[k], centres[k]) if link[k] >= 1 else 0.0 for k in self.sphere])  # (K1,)
        coef = np.zeros((len(pairs), 6))
        for i, (a, b) in enumerate(pairs):
            la, lb = caps[a].link, caps[b].link
            if la > lb:
                a, b, la, lb = b, a, lb, la
            for j in range(la + 1, lb + 1):
                coef[i, j - 1] = max(rho(j, lb, caps[b].p0_m), rho(j, lb, caps[b].p1_m))
        self.pair_reach = t(coef)  # (P, 6): relative speed bound of the pair per joint [m/rad]


_GEOMETRY: dict[tuple, tuple] = {}


def capsule_geometry(robot, device, dtype) -> CapsuleGeometry:
    """The robot's `CapsuleGeometry` on a device/dtype, built once per process (it costs ~20 ms, an
    eighth of a 25-iteration plan, and depends on nothing else)."""
    key = (id(robot), str(device), dtype)
    if key not in _GEOMETRY or _GEOMETRY[key][0] is not robot:
        _GEOMETRY[key] = (robot, CapsuleGeometry(robot, device, dtype))
    return _GEOMETRY[key][1]


def _capsule_of(caps, link: int, centre: np.ndarray) -> int:
    """The capsule of `link` whose axis passes closest to a sphere centre (the sphere model's owner)."""
    best, dist = -1, np.inf
    for i, c in enumerate(caps):
        if c.link != link:
            continue
        p0, p1 = np.asarray(c.p0_m), np.asarray(c.p1_m)
        d = p1 - p0
        s = 0.0 if not d.any() else float(np.clip(np.dot(centre - p0, d) / np.dot(d, d), 0, 1))
        e = float(np.linalg.norm(p0 + s * d - centre))
        if e < dist:
            best, dist = i, e
    return best


def obstacle_clearance(geo: CapsuleGeometry, field_value_and_gradient, F: torch.Tensor, field_value=None) -> torch.Tensor:
    """(M,) conservative clearance [m] of the capsules from the field at configurations with frames F (M, 7, 3, 4).

    Stage 1 (every sphere): sdf(centre) - radius; where that is negative, stage 2 (that sphere's pieces).
    `field_value` (no gradient) serves stage 1 when given."""
    c = geo.sphere_points.in_base(F)  # (M, K1, 3)
    d1 = (field_value(c.movedim(-1, 0)) if field_value is not None else field_value_and_gradient(c.movedim(-1, 0))[0])
    d1 = d1 - geo.sphere_radius  # (M, K1)
    m, k = torch.nonzero(d1 < 0, as_tuple=True)
    if m.numel():
        Fl = F[m, geo.sphere_link[k]]  # (n, 3, 4): the frame of each failing sphere's link
        R, o = Fl[..., :3], Fl[..., 3]
        x = (R.unsqueeze(1) @ geo.piece_mid[k].unsqueeze(-1)).squeeze(-1) + o.unsqueeze(1)  # (n, J, 3)
        a = (R.unsqueeze(1) @ geo.piece_axis[k].unsqueeze(-1)).squeeze(-1)  # (n, J, 3)
        d, g = field_value_and_gradient(x.movedim(-1, 0))  # (n, J), (3, n, J)
        bound = d - geo.piece_radius[k] - geo.piece_half[k] * (g.movedim(0, -1) * a).sum(-1).abs()
        d1 = d1.index_put((m, k), bound.amin(-1))
    return d1.amin(-1)


def self_clearance(geo: CapsuleGeometry, F: torch.Tensor, per_pair: bool = False) -> torch.Tensor:
    """(M,) exact smallest distance [m] between the checked capsule pairs at frames F (M, 7, 3, 4); (M, P) per pair."""
    p0, p1 = geo.cap_points.in_base(F).chunk(2, dim=1)  # (M, C, 3) each
    d = segment_distance(p0[:, geo.pair_a], p1[:, geo.pair_a], p0[:, geo.pair_b], p1[:, geo.pair_b])
    d = d - geo.pair_radius
    return d if per_pair else d.amin(-1)


def segment_distance(p0, p1, q0, q1) -> torch.Tensor:
    """Distance (...) between the segments p0-p1 and q0-q1 (..., 3) [m]: the closest points of Ericson's
    Real-Time Collision Detection, 5.1.9 (s from the unclamped solution, t from s, s again where t was clamped)."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, f = (d1 * d1).sum(-1), (d2 * d2).sum(-1), (d2 * r).sum(-1)
    b, c = (d1 * d2).sum(-1), (d1 * r).sum(-1)
    a_, e_ = a.clamp_min(1e-18), e.clamp_min(1e-18)
    den = a * e - b * b
    s = torch.where(den > 1e-18 * a_ * e_, (b * f - c * e) / den.clamp_min(1e-30), torch.zeros_like(den)).clamp(0.0, 1.0)
    t_free = (b * s + f) / e_
    t = t_free.clamp(0.0, 1.0)
    s = torch.where(t_free == t, s, ((b * t - c) / a_).clamp(0.0, 1.0))
    return (p0 + s.unsqueeze(-1) * d1 - q0 - t.unsqueeze(-1) * d2).norm(dim=-1)


def segment_bounds(geo: CapsuleGeometry, field_value, q: torch.Tensor):
    """The whole-segment bounds of q (S, T, D), fixed-shape tensor work only (what `OptimizeConfig.compile`
    compiles): obstacle bound per segment (S, T-1), self bound per segment (S, T-1) [m], and, per seed,
    an upper bound of the true obstacle clearance at the waypoints (the inscribed ball: the capsule's own
    radius at each sphere centre) and the smallest exact self distance at a waypoint (S,) [m]."""
    S, T, D = q.shape
    Fw = frames_3x4(q)  # (S, T, 7, 3, 4)
    dq = (q[:, 1:] - q[:, :-1]).abs()  # (S, T-1, D)
    c = geo.sphere_points.in_base(Fw.reshape(-1, 7, 3, 4)).reshape(S, T, -1, 3)  # (S, T, K1, 3)
    chord = c[:, 1:] - c[:, :-1]
    sag = geo.sphere_reach * (dq.sum(-1, keepdim=True) ** 2 / 8.0)  # (S, T-1, K1)
    # One field query for the waypoints and the segment midpoints.
    d_both = field_value(torch.cat([c, c[:, :-1] + 0.5 * chord], 1).movedim(-1, 0))
    d_way_obs, d_mid = d_both[:, :T], d_both[:, T:]
    seg_obs = (d_mid - geo.sphere_radius - 0.5 * chord.norm(dim=-1) - sag).amin(-1)  # (S, T-1)
    d_way = self_clearance(geo, Fw.reshape(-1, 7, 3, 4), per_pair=True).reshape(S, T, -1)  # (S, T, P) exact
    seg_self = (torch.minimum(d_way[:, 1:], d_way[:, :-1]) - 0.5 * dq @ geo.pair_reach.t()).amin(-1)  # (S, T-1)
    inside = (d_way_obs - geo.piece_radius[:, 0]).amin(-1).amin(-1)  # (S,) >= the true clearance
    return seg_obs, seg_self, inside, d_way.amin(-1).amin(-1)


def motion_clearance(geo: CapsuleGeometry, field_value_and_gradient, q: torch.Tensor, max_step_rad: float = CHECK_STEP_RAD,
                     skip: torch.Tensor | None = None, field_value=None, bounds=segment_bounds):
    """q (S, T, D) -> smallest obstacle and self clearance bounds [m] per seed (S,) along the whole motion.

    Segments the whole-segment bounds prove clear are not interpolated; the others are judged at the
    checker's configurations (both ends included). Seeds known infeasible (`skip` (S,) bool, or in
    collision at a waypoint for sure) are not interpolated either: their bounds are only upper ones.
    `field_value(points (3, ...))` (default: the value of `field_value_and_gradient`) serves the queries
    that need no gradient; `bounds` is `segment_bounds` or its compiled form."""
    S, T, D = q.shape
    if field_value is None:
        field_value = lambda p: field_value_and_gradient(p)[0]  # noqa: E731
    seg_obs, seg_self, inside, self_way = bounds(geo, field_value, q)
    dq = (q[:, 1:] - q[:, :-1]).abs()  # (S, T-1, D)
    # A seed with a waypoint whose inscribed ball is inside an obstacle, or whose capsules intersect, is
    # in collision for sure: its motion is not interpolated.
    certain = (inside < 0) | (self_way < 0)
    if skip is not None:
        certain = certain | skip
    suspect = ((seg_obs < 0) | (seg_self < 0)) & ~certain.unsqueeze(-1)
    obs = torch.where(certain, torch.minimum(inside, seg_obs.amin(-1)), seg_obs.amin(-1))
    slf = seg_self.amin(-1)
    if bool(suspect.any()):
        s_idx, i_idx = torch.nonzero(suspect, as_tuple=True)
        n = (dq[s_idx, i_idx].amax(-1) / max_step_rad - 1e-6).ceil().clamp_min(1).long()  # configurations per segment
        seg = torch.repeat_interleave(torch.arange(len(n), device=q.device), n + 1)
        first = torch.cumsum(n + 1, 0) - (n + 1)
        frac = (torch.arange(int((n + 1).sum()), device=q.device) - first[seg]).to(q.dtype) / n[seg].to(q.dtype)
        qa = q[s_idx, i_idx]
        dense = qa[seg] + frac.unsqueeze(-1) * (q[s_idx, i_idx + 1] - qa)[seg]  # (M, D), both ends of each segment
        F = frames_3x4(dense)
        seed = s_idx[seg]
        inf = torch.full((S,), math.inf, dtype=q.dtype, device=q.device)
        clear_obs = inf.scatter_reduce(0, seed, obstacle_clearance(geo, field_value_and_gradient, F, field_value), "amin")
        clear_self = inf.clone().scatter_reduce(0, seed, self_clearance(geo, F), "amin")
        keep = torch.full_like(seg_obs, math.inf)
        obs = torch.where(certain, obs, torch.minimum(torch.where(suspect, keep, seg_obs).amin(-1), clear_obs))
        slf = torch.where(certain, slf, torch.minimum(torch.where(suspect, keep, seg_self).amin(-1), clear_self))
    return obs, slf
