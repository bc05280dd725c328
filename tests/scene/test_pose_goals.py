"""Pose goals of the scene sampler: approach quaternions, and a sampled pose the sampler's pick reaches."""

import math

import numpy as np

from fmlog.check import configs_in_collision
from fmlog.robot import load_ur5e
from fmlog.robot.ik import IkConfig
from fmlog.scene.families import build_scene
from fmlog.scene.pose_goals import approach_quat_wxyz, sample_pose_goal
from fmlog.rotations import rotation_from_quat_wxyz


def test_approach_quaternion_points_tool_z_along_the_approach():
    for a in ([0, 0, -1.0], [0, 0, 1.0], [1.0, 0, 0], [0.3, -0.4, 0.2]):
        for roll in (0.0, 1.0, -2.5):
            q = approach_quat_wxyz(a, roll)
            R = rotation_from_quat_wxyz(q)
            np.testing.assert_allclose(R[:, 2], np.asarray(a) / np.linalg.norm(a), atol=1e-12)
            np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    # roll turns the tool x axis about the approach axis
    x0 = rotation_from_quat_wxyz(approach_quat_wxyz([0, 0, -1.0], 0.0))[:, 0]
    x1 = rotation_from_quat_wxyz(approach_quat_wxyz([0, 0, -1.0], math.pi / 2))[:, 0]
    assert abs(x0 @ x1) < 1e-12


def test_sampled_pose_goal_in_a_bin_is_reached_by_the_samplers_pick():
    rng = np.random.default_rng(0)
    obstacles, regions = build_scene(6, rng)  # bins: approach from above
    in_collision = configs_in_collision
    for region in regions:
        out = sample_pose_goal(obstacles, region, rng, 8, IkConfig(num_restarts=16), in_collision)
        if out is not None:
            break
    assert out is not None
    pose, q = out
    T = load_ur5e().fk(q)
    np.testing.assert_allclose(T[:3, 3], pose.position_m, atol=1e-3)
    assert region.contains(np.asarray([pose.position_m]))[0]
    assert T[2, 2] < -0.999  # tool z points down into the bin
    assert not configs_in_collision(obstacles, q[None])[0] and load_ur5e().within_limits(q)


def test_pose_goal_problems_are_deterministic_and_the_pick_reaches_the_pose():
    from fmlog.scene import SceneConfig, sample_problem

    cfg = SceneConfig(goal_kind="pose", ik_restarts=16)
    for env in (1, 3, 6):  # a shelf cell (horizontal approach), a drawer, a bin (from above)
        p = sample_problem(env, 0, in_collision=configs_in_collision, config=cfg)
        assert p.goal_pose is not None and p.problem_id == f"env{env}-seed0-pose"
        T = load_ur5e().fk(p.goal_rad)
        np.testing.assert_allclose(T, p.goal_pose.T_base_tool(), atol=2e-3)
        again = sample_problem(env, 0, in_collision=configs_in_collision, config=cfg)
        assert again.goal_pose == p.goal_pose and np.array_equal(again.goal_rad, p.goal_rad)
    joint = sample_problem(1, 0, in_collision=configs_in_collision)
    assert joint.goal_pose is None  # the default stays joint goals, unchanged
