"""The ground-truth checker on trajectories built to hit and to miss, and against brute-force fcl."""

import json
import math

import fcl
import numpy as np
import pytest

from fmlog.check import CheckConfig, check, check_configuration, collision_world, configs_in_collision
from fmlog.errors import ConfigError, ProblemError
from fmlog.robot import load_ur5e
from fmlog.scene.families import table
from fmlog.scene.sampler import sample_problem
from fmlog.scene.types import Obstacle, Problem

HOME = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0])


def with_pan(q, pan):
    q = np.array(q, float)
    q[0] = pan
    return q


def tool_position(q):
    return load_ur5e().fk(q)[:3, 3]


def box_at_tool(size=0.1):
    p = tool_position(HOME)  # pan 0
    return Obstacle("box", (size, size, size), tuple(p), name="box")


def line(a, b, n=128):
    return np.linspace(a, b, n)


def test_trajectory_through_box_collides():
    obs = (table(), box_at_tool())
    start, goal = with_pan(HOME, -1.0), with_pan(HOME, 1.0)
    assert check_configuration(obs, start).free and check_configuration(obs, goal).free
    v = check(Problem(1, 0, obs, start, goal), line(start, goal))
    assert not v.feasible and not v.collision_free
    assert v.within_limits and v.goal_reached and v.starts_at_start
    assert v.obstacle == "box" and v.link is not None and "collision" in v.reason
    assert 0 < v.first_bad_index < 63.5  # enters before the midpoint (pan 0), where the tool is inside
    assert not check_configuration(obs, HOME).free


def test_clip_between_waypoints_caught_only_by_dense_check():
    p = tool_position(HOME)
    ball = Obstacle("sphere", (0.01, 0.0, 0.0), tuple(p), name="ball")
    obs = (table(), ball)
    traj = np.stack([with_pan(HOME, -0.3), with_pan(HOME, 0.3)])
    assert not configs_in_collision(obs, traj).any()  # every waypoint is free
    prob = Problem(1, 0, obs, traj[0], traj[-1])
    slow = CheckConfig(dt_s=60.0)  # keep the limits out of the way: this test is about collision
    dense = check(prob, traj, slow)
    assert not dense.collision_free and dense.obstacle == "ball"
    assert 0 < dense.first_bad_index < 1 and dense.first_bad_index != int(dense.first_bad_index)
    sparse = check(prob, traj, CheckConfig(dt_s=60.0, max_step_rad=10.0))  # no interpolation: waypoints only
    assert sparse.collision_free and sparse.feasible


def test_velocity_limit_exceeded():
    obs = (table(),)
    traj = np.repeat(HOME[None], 128, axis=0)
    traj[:20, 5] = np.linspace(0.0, 6.0, 20)  # 0.316 rad per 0.05 s step on wrist 3 = 6.3 rad/s
    traj[20:, 5] = 6.0
    v = check(Problem(1, 0, obs, traj[0], traj[-1]), traj)
    assert not v.feasible and not v.velocity_ok and not v.within_limits
    assert v.collision_free and v.position_ok
    assert v.max_velocity_rad_s == pytest.approx(6.0 / 19 / 0.05)
    assert "velocity" in v.reason and v.first_bad_index == 0.0
    slow = check(Problem(1, 0, obs, traj[0], traj[-1]), traj, CheckConfig(dt_s=0.5))
    assert slow.velocity_ok


def test_clearly_free_trajectory_is_feasible():
    obs = (table(), box_at_tool())
    start, goal = HOME + np.array([2.0, 0.1, -0.1, 0.1, 0.1, 0.1]), HOME + np.array([2.6, -0.1, 0.1, -0.1, -0.1, -0.1])
    v = check(Problem(1, 0, obs, start, goal), line(start, goal))
    assert v.feasible and v.collision_free and v.within_limits and v.goal_reached
    assert v.first_bad_index is None and v.reason == "feasible"
    s = v.summary()
    assert s["feasible"] is True and s["first_bad_index"] == -1.0
    assert all(isinstance(x, (bool, int, float, str)) for x in s.values())
    assert json.loads(v.to_json())["feasible"] is True


def test_goal_not_reached_and_start_mismatch():
    obs = (table(),)
    start, goal = HOME, HOME + 0.2
    v = check(Problem(1, 0, obs, start, goal), line(start, goal - 0.05))
    assert not v.goal_reached and not v.feasible and v.first_bad_index == 127.0 and "goal" in v.reason
    w = check(Problem(1, 0, obs, start, goal), line(start + 0.05, goal))
    assert not w.starts_at_start and w.first_bad_index == 0.0


def test_self_collision_named():
    rng = np.random.default_rng(0)
    q = rng.uniform(-math.pi, math.pi, (400, 6))
    bad = configs_in_collision((), q)
    assert bad.any() and not bad.all()
    v = check_configuration((), q[np.flatnonzero(bad)[0]])
    assert not v.free and v.obstacle.startswith("self:")


def _brute_force(obstacles, q):
    """Every capsule pair through fcl, no broad phase."""
    robot, world = load_ur5e(), collision_world(obstacles)
    geo = world.geo
    T = geo.link_poses(q)
    pairs = {tuple(sorted(p)) for p in robot.self_collision_pairs}
    req = fcl.CollisionRequest()
    out = np.zeros(len(q), bool)
    for m in range(len(q)):
        tf = [geo.capsule_transform(T, m, i) for i in range(len(robot.capsules))]
        shapes = [fcl.Capsule(c.radius_m, float(np.linalg.norm(np.subtract(c.p1_m, c.p0_m)))) for c in robot.capsules]
        objs = [fcl.CollisionObject(s, t) for s, t in zip(shapes, tf)]
        for i, c in enumerate(robot.capsules):
            for oi, o in enumerate(obstacles):
                if c.link in robot.obstacle_links and not (c.link == 1 and o.name == "table"):
                    out[m] |= fcl.collide(objs[i], world.fcl_objects[oi], req, fcl.CollisionResult()) > 0
            for j, c2 in enumerate(robot.capsules):
                if (c.link, c2.link) in pairs:
                    out[m] |= fcl.collide(objs[i], objs[j], req, fcl.CollisionResult()) > 0
    return out


@pytest.mark.parametrize("env", [1, 4])
def test_batched_matches_brute_force_fcl(env):
    obstacles = sample_problem(env, 0, in_collision=configs_in_collision).obstacles
    rng = np.random.default_rng(env)
    q = rng.uniform([-math.pi, -math.pi, -math.pi, -math.pi, -math.pi, -math.pi], [math.pi, 0, math.pi, math.pi, math.pi, math.pi], (250, 6))
    ours = configs_in_collision(obstacles, q)
    ref = _brute_force(obstacles, q)
    assert 0 < ref.sum() < len(q)
    assert np.array_equal(ours, ref)


def test_bad_inputs():
    prob = Problem(1, 0, (table(),), HOME, HOME)
    with pytest.raises(ProblemError, match="shape"):
        check(prob, np.zeros((128, 5)))
    with pytest.raises(ProblemError, match="NaN"):
        check(prob, np.full((4, 6), np.nan))
    with pytest.raises(ConfigError, match="dt_s"):
        CheckConfig(dt_s=0.0)


def test_segment_distance_matches_dense_sampling():
    """The self-collision cull's axis distance against a brute-force minimum over sampled points."""
    from fmlog.check.world import segment_distance

    rng = np.random.default_rng(3)
    p0, p1, q0, q1 = (rng.normal(size=(200, 3)) for _ in range(4))
    p1[:20] = p0[:20]  # degenerate (point) segments
    q1[20:40] = q0[20:40] + 1e-3 * (p1[20:40] - p0[20:40])  # near-parallel
    ours = segment_distance(p0, p1, q0, q1)
    s = np.linspace(0, 1, 401)
    a = p0[:, None] + s[None, :, None] * (p1 - p0)[:, None]  # (N, 401, 3)
    b = q0[:, None] + s[None, :, None] * (q1 - q0)[:, None]
    ref = np.linalg.norm(a[:, :, None] - b[:, None, :], axis=-1).min((1, 2))
    assert np.all(ours <= ref + 1e-12)  # never above a sampled distance
    assert np.all(ref - ours <= 2.6e-3 * np.linalg.norm(np.stack([p1 - p0, q1 - q0]), axis=-1).max(0) + 1e-9)


def test_self_collision_first_hit_matches_brute_force_fcl():
    """No obstacles: which configurations self-collide, and the first hit's pair, as fcl finds them on every pair."""
    rng = np.random.default_rng(11)
    q = rng.uniform(-math.pi, math.pi, (600, 6))
    ours = configs_in_collision((), q)
    ref = _brute_force((), q)
    assert 0 < ref.sum() < len(q)
    assert np.array_equal(ours, ref)
    world = collision_world(())
    first = int(np.flatnonzero(ref)[0])
    hit = world.first_hit(q)
    assert hit is not None and hit.config == first and hit.obstacle == -1
