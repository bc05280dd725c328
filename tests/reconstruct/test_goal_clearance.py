"""`ReconstructConfig.goal_clearance_m`: the planner frees its goals by that clearance and its start by
`robot_clearance_m` (the camera sees the robot only at the start). None keeps one clearance for all."""

import dataclasses
from pathlib import Path

import numpy as np

from fmlog.check import configs_in_collision
from fmlog.plan.plan import PlanConfig, perceive
from fmlog.plan.rng import StageSeeds
from fmlog.reconstruct import ReconstructConfig
from fmlog.record import NullRecorder
from fmlog.scene import load_problem


DEMO_PROBLEM = Path(__file__).resolve().parents[2] / "fmlog" / "scene" / "builtin" / "demo_problem.json"


def _perceived(goal_clearance_m):
    problem = load_problem(DEMO_PROBLEM, in_collision=configs_in_collision)
    config = PlanConfig(init="linear-batch")
    config = dataclasses.replace(config, reconstruct=dataclasses.replace(config.reconstruct,
                                                                         goal_clearance_m=goal_clearance_m))
    return perceive(problem, config, NullRecorder(), StageSeeds.derive(0))


def test_goal_clearance_is_passed_per_configuration():
    same = _perceived(ReconstructConfig().robot_clearance_m)  # the start's clearance at the goal too
    default = _perceived(None)
    assert np.array_equal(same.sdf.sdf_m, default.sdf.sdf_m)
    tight = _perceived(0.0)  # the goal's own spheres only: no more is freed there, and less is
    assert np.all(tight.sdf.sdf_m <= default.sdf.sdf_m + 1e-12) and not np.array_equal(tight.sdf.sdf_m, default.sdf.sdf_m)
