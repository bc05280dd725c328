"""The shipped checkpoints earn their place on held-out problems: a guard against shipping an
untrained or wrong checkpoint.

Fixture `data/shipped_fixture.npz`: 14 expert problems (2 per env 1..7) made at the generator of
issue 23 by `fmlog generate --env 1..7 --preset cpu --problems 2 --seed 5000 --workers 1 --rrd none`
then `scripts/make_shipped_fixture.py` (dataset content hash sha256:af37d8e3...1ade0; problem seeds
>= 5000, outside every training set, whose seeds start at 0 and stop below 4 x 630), each with
camera 0's 1,024-point labelled cloud (float16), start, goal and the expert's smoothed trajectory (128 x 6). Distance: mean over waypoints of the joint-space
Euclidean distance to the expert [rad].
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from fmlog.seed import make_initializer
from fmlog.seed.checkpoint import build_network, checkpoint_provenance, load_checkpoint
from fmlog.seed.initializers import LearnedInitializer, linear_trajectory
from fmlog.seed.factory import CHECKPOINT_ROOT
from fmlog.seed.interface import SeedCondition

FIXTURE = Path(__file__).parent / "data" / "shipped_fixture.npz"


@pytest.fixture(scope="module")
def problems():
    f = np.load(FIXTURE)
    assert len(f["problem_id"]) == 14 and sorted(set(f["env"].tolist())) == list(range(1, 8))
    out = []
    for i in range(len(f["problem_id"])):
        cond = SeedCondition(f["start_rad"][i], f["goal_rad"][i], f["points"][i].astype(np.float32))
        out.append((str(f["problem_id"][i]), cond, torch.from_numpy(f["expert_rad"][i])))
    return out


def distance_rad(q: torch.Tensor, expert: torch.Tensor) -> torch.Tensor:
    """q: (S, T, D), expert: (T, D) [rad] -> (S,) mean over T of the joint-space distance [rad]."""
    return (q - expert).norm(dim=-1).mean(dim=-1)


def ratios(initializer, problems, seed: int = 0) -> np.ndarray:
    """Per problem: median seed distance to the expert / linear interpolation's distance."""
    out = []
    for _, cond, expert in problems:
        q = initializer.sample(cond, 10, torch.Generator().manual_seed(seed)).trajectories_rad
        line = linear_trajectory(cond.start_rad, cond.goal_rad).unsqueeze(0)
        out.append(float(distance_rad(q, expert).median() / distance_rad(line, expert)[0]))
    return np.array(out)


@pytest.mark.parametrize("name, closer", [("fm-1", 14), ("fm-2", 14), ("transformer-batch", 13)])
def test_shipped_seeds_lie_closer_to_the_expert_than_linear(name, closer, problems):
    r = ratios(make_initializer(name), problems)
    # measured with the shipped cpu checkpoints of issue 23 (median seed / linear, 14 of 14 closer for each):
    # fm-1 0.44-0.87, mean 0.67; fm-2 (guidance 2) 0.48-0.90, mean 0.70 (fm-2-g1 mean 0.70);
    # transformer-batch 0.41-0.83, mean 0.66
    assert int((r < 1.0).sum()) >= closer, dict(zip([p for p, _, _ in problems], r.round(3)))
    assert r.mean() < 0.85, r.round(3)


def test_an_untrained_fm_network_fails_the_same_check(problems):
    ck = load_checkpoint(CHECKPOINT_ROOT / "fm", expect_kind="fm")
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(0)
        untrained = build_network("fm", ck.model.cfg).eval()
    r = ratios(LearnedInitializer("fm-1", untrained, ck.normalizer, num_steps=1, replicate=True), problems)
    assert r.mean() >= 0.85, r.round(3)  # measured 2.1-5.5, mean 3.5: the check tells trained from untrained


@pytest.mark.parametrize("kind", ["fm", "transformer"])
def test_shipped_checkpoints_name_their_origin(kind):
    p = checkpoint_provenance(CHECKPOINT_ROOT / kind)
    assert p["model_kind"] == kind and p["dataset"] and len(p["git_revision"]) == 40 and "--ship" in p["command"]
