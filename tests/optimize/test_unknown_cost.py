"""The optimizer's soft cost of never-seen space (`unknown` term): gradient, and no effect without one."""

import numpy as np
import pytest
import torch

from fmlog.errors import ConfigError
from fmlog.field import PrimitiveSdf, UnknownSpace, VoxelSdf, from_primitives_grid
from fmlog.optimize import OptimizeConfig, TrajectoryCost
from fmlog.robot import load_ur5e
from fmlog.scene.types import Obstacle

START = torch.tensor([0.0, -1.2, 1.4, -1.77, -1.57, 0.0])
GOAL = torch.tensor([2.0, -1.2, 1.4, -1.77, -1.57, 0.0])
TABLE = Obstacle("box", (2.0, 2.0, 0.1), (0.0, 0.0, -0.05), name="table")
UNSEEN = Obstacle("box", (0.5, 0.4, 0.6), (-0.3, -0.55, 0.3), name="unseen")  # on the straight line
HIDDEN = Obstacle("box", (0.2, 0.2, 0.3), (-0.3, -0.55, 0.35), name="hidden")
GRID = dict(origin_m=(-0.96, -0.96, -0.06), voxel_m=0.06, shape=(32, 32, 20))


def field_with_unknown() -> VoxelSdf:
    """The table as the collision field, the two boxes as never-seen and hidden space (baked distances)."""
    base = from_primitives_grid([TABLE], origin_m=(-0.96, -0.96, -0.06), voxel_m=0.03, shape=(64, 64, 40))
    unknown = from_primitives_grid([UNSEEN], **GRID)
    hidden = from_primitives_grid([HIDDEN], **GRID)
    return VoxelSdf(base.origin_m, base.voxel_m, base.sdf_m, unknown_space=UnknownSpace(unknown, hidden))


def linear(T):
    return (START + (GOAL - START) * torch.linspace(0, 1, T)[:, None])[None].clone()


@pytest.mark.parametrize("swept", [True, False])
def test_unknown_term_gradient_matches_finite_differences(swept):
    cfg = OptimizeConfig(dtype="float64", unknown_weight=200.0, hidden_weight=800.0, swept_collision=swept,
                         collision_time_stride=1)
    cost = TrajectoryCost(load_ur5e(), field_with_unknown(), START, GOAL, cfg, 9, torch.device("cpu"), torch.float64)
    gen = torch.Generator().manual_seed(5)
    q = (linear(9).double() + 0.03 * torch.randn(1, 9, 6, generator=gen, dtype=torch.float64)).requires_grad_(True)
    terms = cost.total(q)[1]
    assert terms["unknown"].item() > 0
    assert torch.autograd.gradcheck(lambda x: cost.total(x)[0], (q,), eps=1e-6, atol=1e-3, rtol=1e-4)


def test_unknown_term_is_the_collision_activation_with_its_weights():
    """With unknown space equal to the obstacle field, the term is collision * unknown_weight / collision_weight."""
    field = field_with_unknown()
    same = VoxelSdf(field.origin_m, field.voxel_m, field.sdf_m,
                    unknown_space=UnknownSpace(VoxelSdf(field.origin_m, field.voxel_m, field.sdf_m),
                                               VoxelSdf(field.origin_m, field.voxel_m, field.sdf_m)))
    cfg = OptimizeConfig(unknown_weight=300.0, hidden_weight=100.0)
    q = linear(32).float()
    q[:, 8:20, 1] = -0.2  # the arm down into the table
    terms = TrajectoryCost(load_ur5e(), same, START, GOAL, cfg, 32, torch.device("cpu"), torch.float32).terms(q)
    assert terms["collision"].item() > 0
    torch.testing.assert_close(terms["unknown"], terms["collision"] * (400.0 / cfg.collision_weight))


def test_no_unknown_space_no_term_and_the_same_cost():
    """The true primitives (no unknown space), or weights 0: no `unknown` term and the cost of before."""
    q = linear(32).float()
    q[:, 10:20] += 0.2
    for field in (PrimitiveSdf([TABLE, UNSEEN]), field_with_unknown()):
        on = TrajectoryCost(load_ur5e(), field, START, GOAL, OptimizeConfig(unknown_weight=200.0, hidden_weight=800.0)
                            if isinstance(field, PrimitiveSdf) else OptimizeConfig(), 32, torch.device("cpu"),
                            torch.float32).evaluate(q, with_grad=True)
        bare = field if isinstance(field, PrimitiveSdf) else VoxelSdf(field.origin_m, field.voxel_m, field.sdf_m)
        off = TrajectoryCost(load_ur5e(), bare, START, GOAL, OptimizeConfig(), 32, torch.device("cpu"),
                             torch.float32).evaluate(q, with_grad=True)
        assert "unknown" not in on.terms
        assert torch.equal(on.total, off.total) and torch.equal(on.grad_q, off.grad_q)


def test_unknown_weights_must_stay_below_the_obstacle_weight():
    with pytest.raises(ConfigError, match="hidden_weight.*never-seen space costs less than an obstacle"):
        OptimizeConfig(hidden_weight=5000.0)
    with pytest.raises(ConfigError, match="unknown_weight"):
        OptimizeConfig(unknown_weight=-1.0)
