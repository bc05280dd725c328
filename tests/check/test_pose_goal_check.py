"""The checker on a goal_pose problem: any IK solution of the pose reaches the goal, another configuration not."""

import dataclasses

import numpy as np
import torch

from fmlog.check import check, configs_in_collision
from fmlog.robot import load_ur5e
from fmlog.robot.ik import IkConfig, solve_ik
from fmlog.scene import sample_problem
from fmlog.scene.types import ToolPose


def _pose_of(q):
    T = load_ur5e().fk(q)
    R = T[:3, :3]
    w = 0.5 * np.sqrt(1.0 + np.trace(R))
    quat = (w, (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), (R[1, 0] - R[0, 1]) / (4 * w))
    return ToolPose(tuple(T[:3, 3]), tuple(float(v) for v in quat)), T


def test_any_ik_solution_reaches_a_pose_goal():
    base = sample_problem(2, 7, in_collision=configs_in_collision)
    pose, T = _pose_of(base.goal_rad)
    problem = dataclasses.replace(base, goal_rad=None, goal_pose=pose)
    sol = solve_ik(T, IkConfig(num_restarts=16), torch.Generator().manual_seed(0)).solutions(0)
    other = sol[np.abs(sol - base.goal_rad).max(axis=1) > 0.5][0]  # another solution than the original goal
    for end in (base.goal_rad, other):
        traj = np.repeat(end[None], 128, axis=0)  # stands still at the end (start check fails, goal judged alone)
        v = check(problem, traj)
        assert v.goal_reached and v.max_goal_error_rad < 1e-2
    v = check(problem, np.repeat((base.goal_rad + 0.05)[None], 128, axis=0))
    assert not v.goal_reached and v.max_goal_error_rad > 1e-2 and not v.feasible


def test_goal_rad_judges_against_that_joint_goal_not_the_pose():
    """check(problem, traj, goal_rad=g) is the check of the problem with joint goal g (what the planner
    asks of each seed of a pose goal: the IK solution it aimed at), not "any solution of the pose"."""
    import pytest

    from fmlog.errors import ProblemError

    base = sample_problem(2, 7, in_collision=configs_in_collision)
    pose, T = _pose_of(base.goal_rad)
    problem = dataclasses.replace(base, goal_rad=None, goal_pose=pose)
    sol = solve_ik(T, IkConfig(num_restarts=16), torch.Generator().manual_seed(0)).solutions(0)
    other = sol[np.abs(sol - base.goal_rad).max(axis=1) > 0.5][0]
    traj = np.repeat(other[None], 128, axis=0)
    assert check(problem, traj).goal_reached  # the pose is reached ...
    v = check(problem, traj, goal_rad=base.goal_rad)  # ... but not the joint goal named
    assert not v.goal_reached and v.max_goal_error_rad > 0.5
    joint_problem = dataclasses.replace(base, goal_pose=None)
    for end in (base.goal_rad, other):
        traj = np.repeat(end[None], 128, axis=0)
        a, b = (dataclasses.replace(v, time_s=0.0) for v in (check(problem, traj, goal_rad=base.goal_rad),
                                                              check(joint_problem, traj)))
        assert a == b
    with pytest.raises(ProblemError, match="goal_rad has shape"):
        check(problem, traj, goal_rad=np.zeros(5))
