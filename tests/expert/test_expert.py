"""The expert: sphere validity vs fcl, RRT-Connect through OMPL, B-spline smoothing."""

import numpy as np

from fmlog.check import check, configs_in_collision
from fmlog.expert import ExpertConfig, plan_expert, smooth_path
from fmlog.expert.validity import SphereValidity
from fmlog.robot import load_ur5e
from fmlog.scene import sample_problem
from fmlog.scene.types import Obstacle, Problem


def test_full_sphere_validity_is_conservative_against_fcl():
    problem = sample_problem(1, 3, in_collision=configs_in_collision)
    v = SphereValidity(problem.obstacles, margin_m=0.0)  # spheres cover the capsules
    q = np.random.default_rng(0).uniform(-np.pi, np.pi, (1500, 6))
    ok = v.valid(q)
    assert ok.any()
    obstacle_hit = configs_in_collision(problem.obstacles, q[ok], self_collision=False)
    assert not obstacle_hit.any()  # what the spheres call free is free for fcl (obstacles and table)
    np.testing.assert_array_equal(ok[:50], [v(x) for x in q[:50]])  # batched == one at a time


START = np.array([0.0, -1.2, 1.2, -1.5, -1.57, 0.0])  # the arm points along -x at pan 0
TABLE = Obstacle("box", (2.0, 2.0, 0.05), (0.0, 0.0, -0.025), name="table")
# A thin radial wall half-way (pan 0.8 rad) through a pan of 1.6 rad.
_TH = 0.8
WALL = Obstacle("box", (0.02, 0.6, 1.0), (-0.6 * np.cos(_TH), -0.6 * np.sin(_TH), 0.5),
                (np.cos((_TH + np.pi / 2) / 2), 0.0, 0.0, np.sin((_TH + np.pi / 2) / 2)), name="wall")


def _goal():
    g = START.copy()
    g[0] = 1.6
    return g


def test_edge_validation_rejects_a_motion_through_a_wall():
    v = SphereValidity((TABLE, WALL))
    a, b = START, _goal()
    assert v(a) and v(b)
    assert not v.motion_valid(a, b, 0.05)


def test_rrt_connect_plus_smoothing_solves_a_problem_that_the_straight_line_cannot():
    robot = load_ur5e()
    start, goal = START, _goal()
    problem = Problem(env=1, seed=0, obstacles=(TABLE, WALL), start_rad=start, goal_rad=goal)
    line = start + np.linspace(0, 1, 128)[:, None] * (goal - start)
    assert not check(problem, line).collision_free
    v = SphereValidity(problem.obstacles, margin_m=0.005)
    res = plan_expert(start, goal, robot.joint_limits, v, ExpertConfig(), seed=1,
                      motion_valid=lambda a, b: v.motion_valid(a, b, 0.05))
    assert res.solved and len(res.path_rad) >= 2
    traj = smooth_path(res.path_rad)
    assert traj.shape == (128, 6)
    np.testing.assert_array_equal(traj[0], start)
    np.testing.assert_array_equal(traj[-1], goal)
    verdict = check(problem, traj)
    assert verdict.within_limits, verdict.reason
    assert verdict.collision_free, verdict.reason  # the smoothed trajectory, not only the RRT path, clears the wall
    assert verdict.feasible, verdict.reason
