import numpy as np
import pytest
import torch

from fmlog.errors import CheckpointError, ConfigError, PlanningError
from fmlog.seed import SeedCondition, SeedResult, make_initializer
from fmlog.seed.interface import Initializer


def cond(n=64, seed=0):
    rng = np.random.default_rng(seed)
    pts = np.column_stack([rng.normal(size=(n, 3)), rng.integers(0, 2, n)]).astype(np.float32)
    return SeedCondition(rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6), pts)


@pytest.mark.parametrize("field,value,msg", [
    ("start_rad", np.zeros(5), "start_rad has shape (5,)"),
    ("goal_rad", np.array([0, 0, 0, np.nan, 0, 0.0]), "goal_rad contains NaN"),
    ("points", np.zeros((10, 3)), "points has shape (10, 3); expected (N, 4)"),
    ("points", np.zeros((0, 4)), "empty"),
    ("points", np.column_stack([np.zeros((3, 3)), [0, 1, 2]]), "label 2.0"),
    ("start_rad", [0.0] * 6, "numpy array or torch tensor"),
])
def test_condition_validation(field, value, msg):
    kw = {"start_rad": np.zeros(6), "goal_rad": np.zeros(6), "points": np.zeros((4, 4))} | {field: value}
    with pytest.raises(PlanningError, match=msg.replace("(", r"\(").replace(")", r"\)")):
        SeedCondition(**kw)


def test_condition_accepts_torch_and_numpy():
    c = SeedCondition(torch.zeros(6, dtype=torch.float64), np.ones(6), torch.zeros(5, 4))
    assert c.start_rad.dtype == torch.float32 and c.goal_rad.shape == (6,) and c.points.shape == (5, 4)


def test_linear_is_exact_interpolation():
    c = cond()
    res = make_initializer("linear").sample(c, num_seeds=10)
    assert isinstance(res, SeedResult) and res.trajectories_rad.shape == (1, 128, 6)
    q = res.trajectories_rad[0].double()
    assert torch.equal(res.trajectories_rad[0, 0], c.start_rad) and torch.equal(res.trajectories_rad[0, -1], c.goal_rad)
    k = 37
    expected = c.start_rad.double() + (c.goal_rad.double() - c.start_rad.double()) * k / 127
    assert torch.allclose(q[k], expected, atol=1e-6)
    steps = q.diff(dim=0)
    assert torch.allclose(steps, steps[0].expand_as(steps), atol=1e-6)  # constant velocity


def test_linear_batch_replicates():
    c = cond()
    res = make_initializer("linear-batch").sample(c, num_seeds=7)
    single = make_initializer("linear").sample(c, 1).trajectories_rad
    assert res.trajectories_rad.shape == (7, 128, 6) and torch.equal(res.trajectories_rad, single.expand(7, -1, -1))
    s = res.summary()
    assert s["init"] == "linear-batch" and s["num_seeds"] == 7 and s["spread_rad"] == 0.0
    assert isinstance(make_initializer("linear"), Initializer)


@pytest.mark.parametrize("bad", [0, -1, 2.5, True])
def test_num_seeds_validated(bad):
    with pytest.raises(PlanningError, match="num_seeds"):
        make_initializer("linear-batch").sample(cond(), bad)


@pytest.mark.parametrize("name", ["fm", "fm-0", "cubic", "transformer-3"])
def test_unknown_name_lists_valid(name):
    with pytest.raises(ConfigError, match="valid: linear, linear-batch, transformer, transformer-batch, fm-1, fm-2"):
        make_initializer(name)


@pytest.mark.parametrize("name", ["fm-1", "transformer"])
def test_missing_checkpoint_says_how_to_train(name, tmp_path):
    with pytest.raises(CheckpointError, match="fmlog train"):
        make_initializer(name, checkpoint_dir=tmp_path)
