"""The verbs of the ground-truth checker: `check`, `check_configuration`, `configs_in_collision`.

Last stage of the data flow: given a problem and a trajectory it says, with python-fcl on the
true primitives, whether the trajectory is feasible - start and goal matched, joint position /
velocity / acceleration / jerk limits respected (finite differences at `dt_s`), and no contact
with an obstacle or between `robot.self_collision_pairs` anywhere along the motion (dense linear
interpolation between waypoints at <= `max_step_rad` per joint).
"""

from __future__ import annotations

import time
from collections import OrderedDict
from collections.abc import Sequence

import numpy as np

from fmlog.check.config import CheckConfig
from fmlog.check.verdict import ConfigurationVerdict, Verdict
from fmlog.check.world import CollisionWorld, Hit
from fmlog.errors import ProblemError
from fmlog.robot import load_ur5e
from fmlog.scene.types import Obstacle, Problem

_WORLDS: OrderedDict[tuple, CollisionWorld] = OrderedDict()


def collision_world(obstacles: Sequence[Obstacle]) -> CollisionWorld:
    """The (cached) `CollisionWorld` of an obstacle set."""
    key = tuple(obstacles)
    world = _WORLDS.get(key)
    if world is None:
        world = CollisionWorld(key)
        _WORLDS[key] = world
        if len(_WORLDS) > 16:
            _WORLDS.popitem(last=False)
    _WORLDS.move_to_end(key)
    return world


def densify(traj_rad: np.ndarray, max_step_rad: float) -> tuple[np.ndarray, np.ndarray]:
    """Linear interpolation at <= max_step_rad per joint.

    traj_rad: (T, 6) -> configurations (M, 6) [rad] and their waypoint index (M,) float.
    """
    T = len(traj_rad)
    if T == 1:
        return traj_rad.copy(), np.zeros(1)
    step = np.abs(np.diff(traj_rad, axis=0)).max(axis=1)  # (T-1,)
    n = np.maximum(1, np.ceil(step / max_step_rad - 1e-12).astype(int))
    seg = np.repeat(np.arange(T - 1), n)
    frac = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
    frac = frac / np.repeat(n, n)
    q = traj_rad[seg] + frac[:, None] * (traj_rad[seg + 1] - traj_rad[seg])
    return np.vstack([q, traj_rad[-1:]]), np.concatenate([seg + frac, [T - 1.0]])


def _describe(world: CollisionWorld, hit: Hit) -> tuple[str, str, str]:
    robot = load_ur5e()
    cap = robot.capsules[hit.capsule]
    link = robot.link_names[cap.link]
    if hit.obstacle >= 0:
        o = world.obstacles[hit.obstacle]
        name = o.name or f"obstacle{hit.obstacle}"
        return link, name, f"collision: capsule {cap.name} of {link} touches {o.kind} {name}"
    other = robot.capsules[hit.other_capsule]
    olink = robot.link_names[other.link]
    return link, f"self:{olink}", f"self-collision: capsule {cap.name} of {link} touches {other.name} of {olink}"


def _as_trajectory(traj_rad) -> np.ndarray:
    q = np.asarray(traj_rad, dtype=np.float64)
    if q.ndim != 2 or q.shape[1] != 6 or q.shape[0] < 1:
        raise ProblemError(f"trajectory: shape {q.shape} is not (T, 6) with T >= 1")
    if not np.all(np.isfinite(q)):
        raise ProblemError("trajectory: contains NaN or infinite values")
    return q


def _derivative_limits(q: np.ndarray, cfg: CheckConfig):
    """Max |finite difference| per order (1, 2, 3) and the first waypoint index violating it."""
    robot = load_ur5e()
    limits = (robot.velocity_limit, robot.acceleration_limit, robot.jerk_limit)
    out = []
    d = q
    for order, lim in enumerate(limits, start=1):
        d = np.diff(d, axis=0) / cfg.dt_s
        if len(d) == 0:
            out.append((0.0, None))
            continue
        ratio = np.abs(d) / lim
        bad = np.flatnonzero(ratio.max(axis=1) > 1 + cfg.limit_tol)
        out.append((float(np.abs(d).max()), float(bad[0]) if bad.size else None))
    return out


def _goal_error(problem: Problem, q_last: np.ndarray, config: CheckConfig,
                goal_rad: np.ndarray | None = None) -> tuple[float, bool, str]:
    """(error, reached, message) of the last waypoint (6,). `goal_rad` given, or a joint-goal problem: the
    joint distance to that goal [rad]; a goal_pose problem: tool0 against the pose (error = the rotation
    angle [rad]; any IK solution counts)."""
    if goal_rad is not None or problem.goal_pose is None:
        err = float(np.abs(q_last - np.asarray(problem.goal_rad if goal_rad is None else goal_rad)).max())
        return err, err <= config.goal_tol_rad, f"last waypoint is {err:.4g} rad from the goal"
    T, G = load_ur5e().fk(q_last), problem.goal_pose.T_base_tool()
    dp = float(np.linalg.norm(T[:3, 3] - G[:3, 3]))
    angle = float(np.arccos(np.clip((np.trace(T[:3, :3].T @ G[:3, :3]) - 1.0) / 2.0, -1.0, 1.0)))
    ok = dp <= config.goal_position_tol_m and angle <= config.goal_rotation_tol_rad
    return angle, ok, f"last waypoint's tool0 is {dp:.4g} m / {angle:.4g} rad from the goal pose"


def check(problem: Problem, traj_rad, config: CheckConfig = CheckConfig(), goal_rad=None) -> Verdict:
    """Ground-truth feasibility of a trajectory.

    problem: start/goal (6,) [rad] (or goal_pose) and obstacles; traj_rad: (T, 6) [rad], waypoints dt_s apart.
    goal_rad: (6,) [rad], the joint goal this trajectory must reach instead of the problem's goal
    (goal_rad or goal_pose): a pose-goal plan checks each seed against the IK solution it aimed at.
    """
    t0 = time.perf_counter()
    q = _as_trajectory(traj_rad)
    if goal_rad is not None:
        goal_rad = np.asarray(goal_rad, dtype=np.float64)
        if goal_rad.shape != (q.shape[1],) or not np.isfinite(goal_rad).all():
            raise ProblemError(f"check: goal_rad has shape {goal_rad.shape} (finite: {bool(np.isfinite(goal_rad).all())}); "
                                f"expected ({q.shape[1]},) finite joint angles [rad]")
    robot = load_ur5e()
    world = collision_world(problem.obstacles)
    calls0 = world.num_fcl_calls
    start_err = float(np.abs(q[0] - np.asarray(problem.start_rad)).max())
    goal_err, goal_ok, goal_msg = _goal_error(problem, q[-1], config, goal_rad)
    inside = robot.within_limits(q)
    (v_max, v_bad), (a_max, a_bad), (j_max, j_bad) = _derivative_limits(q, config)
    dense, index = densify(q, config.max_step_rad)
    hit = world.first_hit(dense, config.check_self_collision)

    problems: list[tuple[float, str | None, str | None, str]] = []  # (index, link, obstacle, reason)
    if start_err > config.start_tol_rad:
        problems.append((0.0, None, None, f"first waypoint is {start_err:.4g} rad from the start"))
    if hit is not None:
        link, obstacle, reason = _describe(world, hit)
        problems.append((float(index[hit.config]), link, obstacle, reason))
    if not inside.all():
        i = int(np.flatnonzero(~inside)[0])
        j = _first_bad_joint(q[i])
        lo, hi = robot.joint_limits[j]
        problems.append((float(i), None, None, f"joint {j + 1} ({robot.joint_names[j]}) = {q[i, j]:.4f} rad outside [{lo:.4f}, {hi:.4f}]"))
    for bad, what, val, unit in ((v_bad, "velocity", v_max, "rad/s"), (a_bad, "acceleration", a_max, "rad/s^2"), (j_bad, "jerk", j_max, "rad/s^3")):
        if bad is not None:
            problems.append((bad, None, None, f"{what} limit exceeded (max {val:.4g} {unit})"))
    if not goal_ok:
        problems.append((float(len(q) - 1), None, None, goal_msg))
    problems.sort(key=lambda p: p[0])
    first = problems[0] if problems else (None, None, None, "feasible")
    within = bool(inside.all()) and v_bad is None and a_bad is None and j_bad is None
    return Verdict(
        feasible=not problems,
        starts_at_start=start_err <= config.start_tol_rad,
        goal_reached=goal_ok,
        collision_free=hit is None,
        within_limits=within,
        position_ok=bool(inside.all()),
        velocity_ok=v_bad is None,
        acceleration_ok=a_bad is None,
        jerk_ok=j_bad is None,
        max_start_error_rad=start_err,
        max_goal_error_rad=goal_err,
        max_velocity_rad_s=v_max,
        max_acceleration_rad_s2=a_max,
        max_jerk_rad_s3=j_max,
        first_bad_index=first[0],
        link=first[1],
        obstacle=first[2],
        reason=first[3],
        num_waypoints=len(q),
        num_checked_configs=int(hit.config + 1) if hit is not None else len(dense),
        num_fcl_calls=world.num_fcl_calls - calls0,
        time_s=time.perf_counter() - t0,
    )


def _first_bad_joint(q: np.ndarray) -> int:
    lim = load_ur5e().joint_limits
    return int(np.flatnonzero((q < lim[:, 0] - 1e-9) | (q > lim[:, 1] + 1e-9))[0])


def _obstacles_of(problem_or_obstacles) -> tuple[Obstacle, ...]:
    if isinstance(problem_or_obstacles, Problem):
        return problem_or_obstacles.obstacles
    return tuple(problem_or_obstacles)


def check_configuration(problem_or_obstacles, q_rad, self_collision: bool = True) -> ConfigurationVerdict:
    """One configuration q_rad (6,) [rad] against a problem's (or a list of) obstacles."""
    q = np.asarray(q_rad, dtype=np.float64).reshape(6)
    robot = load_ur5e()
    world = collision_world(_obstacles_of(problem_or_obstacles))
    inside = bool(robot.within_limits(q))
    hit = world.first_hit(q[None], self_collision)
    link = obstacle = None
    reason = "free"
    if hit is not None:
        link, obstacle, reason = _describe(world, hit)
    elif not inside:
        j = _first_bad_joint(q)
        lo, hi = robot.joint_limits[j]
        reason = f"joint {j + 1} ({robot.joint_names[j]}) = {q[j]:.4f} rad outside [{lo:.4f}, {hi:.4f}]"
    return ConfigurationVerdict(inside and hit is None, inside, hit is None, link, obstacle, reason)


def configs_in_collision(obstacles: Sequence[Obstacle], q_rad, self_collision: bool = True) -> np.ndarray:
    """Batched collision test. q_rad: (M, 6) [rad] -> (M,) bool (True = obstacle or self contact)."""
    return collision_world(_obstacles_of(obstacles)).in_collision(np.asarray(q_rad, np.float64), self_collision)
