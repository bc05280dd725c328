"""The fixed subset rule of `fmlog eval --max-per-split N`: the first N of each split by
sha256(problem_id), independent of order and nested as N grows."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from fmlog.errors import ConfigError
from fmlog.batch.dataset import ExpertDataset
from fmlog.batch.eval import EvalConfig, select_problems


def _dataset(order: np.ndarray) -> ExpertDataset:
    env = np.array([1 + i % 3 for i in range(30)] + [7] * 10)[order]
    seed = np.arange(40)[order]
    split = np.array(["val"] * 30 + ["unseen"] * 10)[order]
    pid = np.array([f"env{e}-seed{s}" for e, s in zip(env, seed)])
    m = len(pid)
    return ExpertDataset(pid, env, seed, split, np.zeros((m, 2, 6), np.float32), np.zeros((m, 6)), np.zeros((m, 6)),
                         np.zeros((m, 1, 1, 4), np.float32), [{"id": p} for p in pid])


def _ids(ds, n: int) -> dict[str, set]:
    items = select_problems(ds, EvalConfig(max_per_split=n))
    out: dict[str, set] = {}
    for it in items:
        out.setdefault(it["split"], set()).add(it["problem_id"])
    return out


def test_subset_is_the_first_n_by_sha256_whatever_the_order():
    ds = _dataset(np.arange(40))
    got = _ids(ds, 7)
    seen = sorted((f"env{1 + i % 3}-seed{i}" for i in range(30)), key=lambda p: hashlib.sha256(p.encode()).hexdigest())
    assert got["seen"] == set(seen[:7]) and len(got["unseen"]) == 7
    shuffled = _dataset(np.random.default_rng(3).permutation(40))
    assert _ids(shuffled, 7) == got
    bigger = _ids(ds, 12)
    assert got["seen"] <= bigger["seen"] and got["unseen"] <= bigger["unseen"]  # nested
    assert {k: len(v) for k, v in _ids(ds, 0).items()} == {"seen": 30, "unseen": 10}
    assert {k: len(v) for k, v in _ids(ds, 100).items()} == {"seen": 30, "unseen": 10}


def test_subset_rejects_negative():
    with pytest.raises(ConfigError, match="EvalConfig.max_per_split"):  # the command maps it to --max-per-split
        EvalConfig(max_per_split=-1)
