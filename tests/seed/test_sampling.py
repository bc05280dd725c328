"""Seeds from the learned initializers: shape, start, limits, diversity, determinism."""

import pytest
import torch

from fmlog.errors import PlanningError
from fmlog.robot.geometry import JOINT_LIMITS_RAD
from fmlog.seed import SeedCondition, make_initializer


@pytest.fixture
def cond(overfit_data):
    d = overfit_data
    return SeedCondition(d.start_rad[0], d.goal_rad[0], d.clouds[0, 0])


@pytest.mark.parametrize("name", ["fm-1", "fm-2", "fm-3"])
def test_fm_seeds_shape_start_limits_diversity(name, fm_run, cond):
    res = make_initializer(name, fm_run.out_dir).sample(cond, 10, torch.Generator().manual_seed(3))
    q = res.trajectories_rad
    assert q.shape == (10, 128, 6) and q.dtype == torch.float32 and res.name == name
    assert torch.equal(q[:, 0], cond.start_rad.expand(10, -1))
    lim = torch.as_tensor(JOINT_LIMITS_RAD, dtype=torch.float32)
    assert bool(((q >= lim[:, 0]) & (q <= lim[:, 1])).all())
    pairwise = torch.cdist(q.flatten(1), q.flatten(1))  # (S, S)
    assert float(pairwise[~torch.eye(10, dtype=torch.bool)].min()) > 1e-3
    assert res.summary()["spread_rad"] > 1e-3 and res.summary()["time_s"] > 0


def test_fm_is_deterministic_given_the_generator(fm_run, cond):
    init = make_initializer("fm-2", fm_run.out_dir)
    a = init.sample(cond, 4, torch.Generator().manual_seed(9)).trajectories_rad
    b = init.sample(cond, 4, torch.Generator().manual_seed(9)).trajectories_rad
    c = init.sample(cond, 4, torch.Generator().manual_seed(10)).trajectories_rad
    assert torch.equal(a, b) and not torch.equal(a, c)


def test_fm_needs_a_generator(fm_run, cond):
    with pytest.raises(PlanningError, match="torch.Generator"):
        make_initializer("fm-1", fm_run.out_dir).sample(cond, 2)


def test_seeds_are_clipped_to_joint_limits(fm_run, overfit_data):
    d = overfit_data
    far = torch.full((6,), 6.0)  # beyond every limit (|q| <= 2 pi, joint 3 <= pi)
    cond = SeedCondition(d.start_rad[0], far, d.clouds[0, 0])
    q = make_initializer("fm-1", fm_run.out_dir).sample(cond, 5, torch.Generator().manual_seed(0)).trajectories_rad
    lim = torch.as_tensor(JOINT_LIMITS_RAD, dtype=torch.float32)
    assert bool(((q >= lim[:, 0]) & (q <= lim[:, 1])).all())


def test_transformer_is_one_seed_and_batch_replicates(tf_run, cond):
    one = make_initializer("transformer", tf_run.out_dir).sample(cond, 10)
    many = make_initializer("transformer-batch", tf_run.out_dir).sample(cond, 10)
    assert one.trajectories_rad.shape == (1, 128, 6) and many.trajectories_rad.shape == (10, 128, 6)
    assert torch.equal(many.trajectories_rad, one.trajectories_rad.expand(10, -1, -1))
    assert torch.equal(one.trajectories_rad[0, 0], cond.start_rad)


def test_fewer_points_than_the_encoder_expects_still_work(fm_run, overfit_data):
    d = overfit_data
    cond = SeedCondition(d.start_rad[0], d.goal_rad[0], d.clouds[0, 0, :20])
    q = make_initializer("fm-1", fm_run.out_dir).sample(cond, 2, torch.Generator().manual_seed(0)).trajectories_rad
    assert q.shape == (2, 128, 6) and bool(torch.isfinite(q).all())
