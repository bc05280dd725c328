"""The point-cloud encoder carries geometry: a synthetic task whose right answer is only in the cloud.

A pillar stands left or right of the straight line (`synthetic.pillar_problem`); the expert detours
on the free side. A tiny FM trained for a few hundred steps must put its held-out seeds on the free
side in >= 90 % of cases, and must fall to chance when the held-out clouds are replaced by zeros
(so it is the cloud, not start or goal, that carries the answer).
"""

import dataclasses

import numpy as np
import pytest
import torch

import fmlog.seed.config as model_config
from fmlog.seed import SeedCondition, make_initializer
from fmlog.seed.train import TrainConfig, train

from .synthetic import BUMP_RAD, pillar_set


def _free_side_share(init, data, sides, gen) -> float:
    """Share of seeds whose detour (projected on the bump direction) is on the side without the pillar."""
    bump, s = torch.tensor(BUMP_RAD, dtype=torch.float32), torch.linspace(0, 1, 128)[:, None]
    hits = []
    for i in range(len(data)):
        q = init.sample(SeedCondition(data.start_rad[i], data.goal_rad[i], data.clouds[i, 0]), 10, gen).trajectories_rad
        line = (1 - s) * data.start_rad[i] + s * data.goal_rad[i]
        hits += (torch.sign(((q - line) * bump).sum(-1).mean(-1)) == -float(sides[i])).tolist()
    return float(np.mean(hits))


@pytest.fixture(scope="module")
def pillar_run(tmp_path_factory, monkeypatch_module):
    torch.set_num_threads(1)
    # the shipped encoder at the tiny size
    monkeypatch_module.setitem(model_config.MODEL_PRESETS, "pillar", dataclasses.replace(
        model_config.MODEL_PRESETS["tiny"], preset="pillar"))
    train_set, _ = pillar_set(256, seed=1)
    cfg = TrainConfig(preset="pillar", epochs=40, batch_size=32, lr=3e-3, warmup_epochs=2, weight_decay=0.0,
                      progress=False, representation="bspline", residual=True)  # 320 steps
    out = tmp_path_factory.mktemp("pillar") / "fm"
    train("fm", train_set, {}, cfg, out)
    return out


@pytest.fixture(scope="module")
def monkeypatch_module():
    mp = pytest.MonkeyPatch()
    yield mp
    mp.undo()


def test_fm_seeds_take_the_free_side_of_a_pillar_only_the_cloud_shows(pillar_run):
    test_set, sides = pillar_set(48, seed=2)
    init = make_initializer("fm-2", pillar_run)
    assert _free_side_share(init, test_set, sides, torch.Generator().manual_seed(0)) >= 0.9
    test_set.clouds.zero_()  # the same problems with no cloud: the answer is gone
    assert 0.3 <= _free_side_share(init, test_set, sides, torch.Generator().manual_seed(0)) <= 0.7
