"""Ground truth of an executed motion among MOVING obstacles: first contact and minimum clearance (python-fcl).

The checker's counterpart for closed-loop sessions (`fmlog.session`): the robot's executed waypoints
(times_s (M,), q_rad (M, 6)) are judged against the static obstacles and the moving ones as they are at
every instant. Between two waypoints the motion is sampled densely, so that no joint moves more than
`max_step_rad` and no moving obstacle more than `max_move_m` between samples (the obstacles' peak
speed is given); at each sample the robot (linear joint interpolation) meets the moving obstacles at
that sample's time. Contact is fcl's `collide` on the robot's capsules (as `check`); the clearance is
fcl's exact `distance` between capsules and primitives, found best-first: each (sample, capsule,
obstacle) gets a lower bound from the capsule's sphere cover, and fcl is asked in the bounds' order
until no bound is below the best distance found. Only `robot.obstacle_links` count, as in `check`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass

import fcl
import numpy as np

from fmlog.check.checker import collision_world
from fmlog.check.world import CollisionWorld
from fmlog.robot import load_ur5e
from fmlog.scene.types import Obstacle

_CHUNK = 256


@dataclass(frozen=True)
class SweptVerdict:
    """What happened along one executed motion. Times in the session's clock [s].

    first_contact_s / link / obstacle: the earliest sample in contact (None when collision free);
    obstacle "self:<link>" for self contact. min_clearance_m: smallest capsule-obstacle distance over
    every sample (0 at contact), min_clearance_moving_m: the same against the moving obstacles only
    (inf when none was present); clearance_at_s: when the smallest moving clearance occurred."""

    collision_free: bool
    first_contact_s: float | None
    link: str | None
    obstacle: str | None
    min_clearance_m: float
    min_clearance_moving_m: float
    clearance_at_s: float
    num_samples: int
    num_fcl_calls: int
    time_s: float

    def summary(self) -> dict[str, float | int | bool | str]:
        return {k: (-1.0 if v is None and k == "first_contact_s" else "" if v is None else v)
                for k, v in asdict(self).items()}


def dense_samples(times_s: np.ndarray, q_rad: np.ndarray, max_step_rad: float, max_move_m: float,
                  speed_m_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Sample times (N,) and configurations (N, 6) between the waypoints (see the module docstring)."""
    t = np.asarray(times_s, dtype=np.float64)
    q = np.asarray(q_rad, dtype=np.float64)
    if len(t) == 1:
        return t.copy(), q.copy()
    dq = np.abs(np.diff(q, axis=0)).max(axis=1)
    dt = np.diff(t)
    n = np.maximum(1, np.maximum(np.ceil(dq / max_step_rad - 1e-12), np.ceil(speed_m_s * dt / max_move_m - 1e-12))).astype(int)
    seg = np.repeat(np.arange(len(t) - 1), n)
    frac = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    ts = np.concatenate([t[seg] + frac * dt[seg], t[-1:]])
    qs = np.vstack([q[seg] + frac[:, None] * (q[seg + 1] - q[seg]), q[-1:]])
    return ts, qs


def _capsule_lower_bounds(world: CollisionWorld, centres: np.ndarray) -> np.ndarray:
    """centres (M, K, 3) of the cover spheres -> (M, C, O) lower bounds [m] of capsule-obstacle distances
    (np.inf for capsules of links that do not meet obstacles)."""
    geo = world.geo
    O = len(world.obstacles)
    Rflat = world.R.transpose(1, 0, 2).reshape(3, 3 * O)
    local = (centres.reshape(-1, 3) @ Rflat).reshape(*centres.shape[:2], O, 3) - world.Rt_t  # (M, K, O, 3)
    d = world._distance_all(local) - geo.sphere_radius[None, :, None]  # (M, K, O)
    d[:, ~np.isin(geo.sphere_link, geo.obstacle_link_ids)] = np.inf
    starts = np.flatnonzero(np.r_[True, np.diff(geo.sphere_capsule) != 0])  # spheres are grouped by capsule
    out = np.full((len(centres), len(geo.fcl_objects), O), np.inf)
    out[:, geo.sphere_capsule[starts]] = np.minimum.reduceat(d, starts, axis=1)
    return out


def _exact_min(world: CollisionWorld, T: np.ndarray, bounds: np.ndarray, best: float) -> tuple[float, int, int]:
    """Best-first exact minimum distance over (m, capsule, obstacle) triples below `best`: (distance, m, calls)."""
    flat = bounds.ravel()
    order = np.argsort(flat, kind="stable")
    calls, best_m = 0, -1
    C, O = bounds.shape[1:]
    for idx in order:
        if flat[idx] >= best or best <= 0.0:
            break
        m, rest = divmod(int(idx), C * O)
        cap, o = divmod(rest, O)
        a = world.geo.fcl_objects[cap]
        a.setTransform(world.geo.capsule_transform(T, m, cap))
        d = fcl.distance(a, world.fcl_objects[o], fcl.DistanceRequest(), fcl.DistanceResult())
        calls += 1
        d = max(float(d), 0.0)
        if d < best:
            best, best_m = d, m
    return best, best_m, calls


def _clearance(world: CollisionWorld, q: np.ndarray, best: float = math.inf) -> tuple[float, int, int]:
    """(min capsule-obstacle distance over configurations q (M, 6), the configuration's index, fcl calls)."""
    calls, best_m = 0, -1
    if not world.obstacles:
        return best, best_m, 0
    for lo in range(0, len(q), _CHUNK):
        T = world.geo.link_poses(q[lo: lo + _CHUNK])
        d, m, c = _exact_min(world, T, _capsule_lower_bounds(world, world.geo.sphere_centres(T)), best)
        calls += c
        if m >= 0:
            best, best_m = d, lo + m
    return best, best_m, calls


def _describe(world: CollisionWorld, hit) -> tuple[str, str]:
    robot = load_ur5e()
    link = robot.link_names[robot.capsules[hit.capsule].link]
    if hit.obstacle >= 0:
        o = world.obstacles[hit.obstacle]
        return link, o.name or f"obstacle{hit.obstacle}"
    return link, f"self:{robot.link_names[robot.capsules[hit.other_capsule].link]}"


_KIND = {"box": 0, "cylinder": 1, "sphere": 2}


def _moving_bounds(geo, obstacle_sets: list[tuple[Obstacle, ...]], centres: np.ndarray) -> np.ndarray:
    """Sphere-cover lower bounds (N, C, O) of N samples against their obstacles (each set: the same kinds in
    the same order, sizes and poses free); centres (N, K, 3)."""
    N, O = len(obstacle_sets), len(obstacle_sets[0])
    R, t, half = np.zeros((N, O, 3, 3)), np.zeros((N, O, 3)), np.zeros((N, O, 3))
    for n, obs in enumerate(obstacle_sets):
        for o, ob in enumerate(obs):
            T = ob.T_base_obstacle()
            R[n, o], t[n, o] = T[:3, :3], T[:3, 3]
            sz = np.asarray(ob.size_m, float)
            half[n, o] = sz / 2 if ob.kind == "box" else (sz[0], sz[1] / 2, 0.0) if ob.kind == "cylinder" else (sz[0], 0, 0)
    local = np.einsum("nkoj,noji->nkoi", centres[:, :, None, :] - t[:, None], R)  # (N, K, O, 3)
    d = np.empty(local.shape[:-1])
    kinds = np.array([_KIND[ob.kind] for ob in obstacle_sets[0]])
    for code in np.unique(kinds):
        idx = np.flatnonzero(kinds == code)
        d[..., idx] = CollisionWorld._kind_distance(int(code), local[..., idx, :], half[:, None, idx, :])
    d -= geo.sphere_radius[None, :, None]
    d[:, ~np.isin(geo.sphere_link, geo.obstacle_link_ids)] = np.inf
    starts = np.flatnonzero(np.r_[True, np.diff(geo.sphere_capsule) != 0])
    out = np.full((N, len(geo.fcl_objects), O), np.inf)
    out[:, geo.sphere_capsule[starts]] = np.minimum.reduceat(d, starts, axis=1)
    return out


def _moving(moving_at, ts: np.ndarray, qs: np.ndarray, contact, self_collision: bool):
    """Against the moving obstacles of each sample: (min clearance, its time, (fcl calls, first contact or None)).

    The sphere-cover bounds of every sample come first (vectorized); fcl collides only samples whose
    bound reaches 0 (in time order, up to the first contact), and measures distances best-first over
    all samples."""
    geo = collision_world(()).geo
    sets = [tuple(moving_at(float(t))) for t in ts]
    present = [k for k, s in enumerate(sets) if s]
    if not present:
        return math.inf, float(ts[0]), (0, None)
    T_all = geo.link_poses(qs)
    centres = geo.sphere_centres(T_all)
    groups: dict[tuple, list[int]] = {}
    for k in present:
        groups.setdefault(tuple(o.kind for o in sets[k]), []).append(k)
    worlds: dict[int, CollisionWorld] = {}

    def world(k: int) -> CollisionWorld:
        if k not in worlds:
            worlds[k] = CollisionWorld(sets[k])
        return worlds[k]

    first, calls = None, 0
    best, best_k = math.inf, -1
    limit = contact[0] if contact is not None else math.inf
    for ks in groups.values():
        ks = np.array(ks)
        b = _moving_bounds(geo, [sets[k] for k in ks], centres[ks])  # (n, C, O)
        for j in np.flatnonzero(b.reshape(len(ks), -1).min(1) <= 1e-6):
            k = int(ks[j])
            if ts[k] >= limit or (first is not None and ts[k] >= first[0]):
                break
            w = world(k)
            h = w.first_hit(qs[k: k + 1], self_collision=False)
            calls += 1
            if h is not None:
                first = (float(ts[k]), *_describe(w, h))
        flat = b.ravel()
        C, O = b.shape[1:]
        for idx in np.argsort(flat, kind="stable"):
            if flat[idx] >= best or best <= 0.0:
                break
            j, rest = divmod(int(idx), C * O)
            cap, o = divmod(rest, O)
            k = int(ks[j])
            a = geo.fcl_objects[cap]
            a.setTransform(geo.capsule_transform(T_all, k, cap))
            d = max(float(fcl.distance(a, world(k).fcl_objects[o], fcl.DistanceRequest(), fcl.DistanceResult())), 0.0)
            calls += 1
            if d < best:
                best, best_k = d, k
    return best, float(ts[best_k]) if best_k >= 0 else float(ts[0]), (calls, first)


def check_swept(static_obstacles: Sequence[Obstacle], moving_at: Callable[[float], Sequence[Obstacle]],
                times_s, q_rad, speed_m_s: float, max_step_rad: float = 0.01, max_move_m: float = 0.01,
                self_collision: bool = True) -> SweptVerdict:
    """Judge the executed motion q_rad (M, 6) [rad] at times_s (M,) [s] (see the module docstring).

    moving_at(t_s) -> the moving obstacles at t_s; speed_m_s: their peak speed (sets the sampling)."""
    t0 = time.perf_counter()
    ts, qs = dense_samples(times_s, q_rad, max_step_rad, max_move_m, speed_m_s)
    static = collision_world(tuple(static_obstacles))
    calls0 = static.num_fcl_calls
    contact: tuple[float, str, str] | None = None
    hit = static.first_hit(qs, self_collision)
    if hit is not None:
        contact = (float(ts[hit.config]), *_describe(static, hit))
    calls = static.num_fcl_calls - calls0
    clear, _, c = _clearance(static, qs)
    calls += c
    clear_moving, clear_at, c = _moving(moving_at, ts, qs, contact, self_collision)
    calls += c[0]
    if c[1] is not None and (contact is None or c[1][0] < contact[0]):
        contact = c[1]
    return SweptVerdict(contact is None, None if contact is None else contact[0],
                        None if contact is None else contact[1], None if contact is None else contact[2],
                        0.0 if contact is not None else min(clear, clear_moving), clear_moving, clear_at, len(ts), calls,
                        time.perf_counter() - t0)
