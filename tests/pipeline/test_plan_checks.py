"""The check stage of a plan: every budget's verdicts are the checker's, and a trajectory that recurs is checked once."""

import dataclasses

import numpy as np

import fmlog.plan.plan as plan_module
from fmlog.check import check, configs_in_collision
from fmlog.plan.plan import PlanConfig, perceive, seed_and_optimize
from fmlog.plan.rng import StageSeeds
from fmlog.record import NullRecorder
from fmlog.render import RenderConfig
from fmlog.scene import load_problem

DEMO = "fmlog/scene/builtin/demo_problem.json"


def test_each_distinct_trajectory_is_checked_once_and_every_verdict_is_the_checkers(monkeypatch):
    problem = load_problem(DEMO, in_collision=configs_in_collision)
    config = PlanConfig(init="linear-batch", num_seeds=4, iterations=5,
                        render=RenderConfig(width=80, height=60, num_cameras=1))
    seeds = StageSeeds.derive(0)
    perception = perceive(problem, config, NullRecorder(), seeds)
    checked = []

    def counted(problem_, traj, cfg, goal_rad=None):
        checked.append(traj.copy())
        return check(problem_, traj, cfg, goal_rad=goal_rad)

    monkeypatch.setattr(plan_module, "check", counted)
    out = seed_and_optimize(problem, perception, config, NullRecorder(), seeds, budgets=(0, 5))
    trajectories = {0: out.seeds_rad, 5: out.trajectories_rad}
    distinct = {np.asarray(t, dtype=np.float64).tobytes() for b in (0, 5) for t in trajectories[b]}
    assert len(checked) == len(distinct) < 2 * config.num_seeds  # linear-batch's 4 seeds are one trajectory
    for b in (0, 5):
        for traj, verdict in zip(trajectories[b], out.by_budget[b].verdicts):
            fresh = check(problem, np.asarray(traj, dtype=np.float64), config.check, goal_rad=problem.goal_rad)
            same = {k: v for k, v in dataclasses.asdict(verdict).items() if k != "time_s"}  # the wall time differs
            assert same == {k: v for k, v in dataclasses.asdict(fresh).items() if k != "time_s"}
