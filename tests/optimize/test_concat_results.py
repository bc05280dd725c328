"""concat_results: two optimizer runs over seed groups read as one run of all their seeds."""

import torch

from fmlog.field import PrimitiveSdf
from fmlog.optimize import OptimizeConfig, optimize
from fmlog.optimize.result import concat_results
from fmlog.scene.types import Obstacle

START = torch.tensor([0.0, -1.2, 1.4, -1.77, -1.57, 0.0])
GOALS = (torch.tensor([1.5, -1.2, 1.4, -1.77, -1.57, 0.0]), torch.tensor([-1.5, -1.0, 1.2, -1.77, -1.57, 0.5]))


def test_concat_keeps_every_seed_and_its_goal():
    field = PrimitiveSdf([Obstacle("box", (2.0, 2.0, 0.1), (0.0, 0.0, -0.05), name="table")])
    cfg = OptimizeConfig(iterations=4, particle_iterations=1, snapshot_iterations=(2,), record_stride=1)
    runs = []
    for k, (goal, s) in enumerate(zip(GOALS, (2, 1))):
        seeds = (START + (goal - START) * torch.linspace(0, 1, 32)[:, None]).expand(s, 32, 6).clone()
        runs.append(optimize(seeds, START, goal, field, cfg, torch.Generator().manual_seed(k)))
    both = concat_results(runs)
    assert both.trajectories_rad.shape == (3, 32, 6)
    torch.testing.assert_close(both.trajectories_rad[2], runs[1].trajectories_rad[0])
    torch.testing.assert_close(both.trajectories_rad[:2, -1], GOALS[0].expand(2, 6))
    assert both.history[-1].cost.shape == (3,) and both.history.iterations == runs[0].history.iterations
    torch.testing.assert_close(both.history.cost[:, 2], runs[1].history.cost[:, 0])
    assert both.snapshots[2].trajectories_rad.shape == (3, 32, 6)
    assert both.time_s == runs[0].time_s + runs[1].time_s
    assert both.best_index == int(torch.argmin(torch.where(both.feasible, both.cost, both.cost + 1e9)))
    assert concat_results(runs[:1]) is runs[0]
