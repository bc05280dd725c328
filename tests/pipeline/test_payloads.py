"""`PlanInputs`: the one definition of the plan-inputs message, written by a real Recorder and read back."""

from __future__ import annotations

import numpy as np
import pytest

from fmlog.errors import RecordingError
from fmlog.plan.payloads import PlanInputs
from fmlog.record import Recorder
from fmlog.record import topics as tp
from fmlog.record.read import read_arrays


def _inputs(rng) -> PlanInputs:
    goals = rng.uniform(-1, 1, (2, 6))
    return PlanInputs("fm-2", {"seed": 11, "optimize": 12}, (2, 1), rng.uniform(-1, 1, 6), goals,
                      np.array([0, 0, 1]), rng.normal(size=(40, 4)).astype(np.float32),
                      rng.normal(size=(3, 8, 6)).astype(np.float32))


def test_plan_inputs_round_trip_through_a_recording(tmp_path):
    want = _inputs(np.random.default_rng(0))
    with Recorder(tmp_path, name="p", rrd="none") as rec, rec.set_problem("e1-s0"):
        rec.arrays(tp.PLAN_INPUTS, want.attrs(), **want.arrays())
    (b,) = read_arrays(tmp_path / "p.mcap", tp.PLAN_INPUTS)
    got = PlanInputs.from_bundle(b.attrs, b.arrays)
    assert (got.init, got.stage_seeds, got.seed_counts) == ("fm-2", {"seed": 11, "optimize": 12}, (2, 1))
    for name in ("start_rad", "goals_rad", "seed_goal", "points", "seeds_rad"):
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name))
    np.testing.assert_array_equal(b.arrays["goal_rad"], want.goals_rad[0])  # what older readers take
    assert got.counts(num_seeds=9) == [2, 1]


def test_plan_inputs_of_a_recording_before_pose_goals():
    """No goals_rad / seed_goal / seed_counts: one goal, every seed aimed at it, num_seeds seeds."""
    a = _inputs(np.random.default_rng(1)).arrays()
    old = {k: a[k] for k in ("start_rad", "goal_rad", "points", "seeds_rad")}
    got = PlanInputs.from_bundle({"init": "linear", "stage_seeds": {"seed": 1}}, old)
    np.testing.assert_array_equal(got.goals_rad, a["goal_rad"][None])
    assert got.seed_goal.tolist() == [0, 0, 0] and got.seed_counts is None and got.counts(num_seeds=3) == [3]
    with pytest.raises(RecordingError, match=r"run\.mcap: the /plan/inputs message lacks \['seeds_rad'\]"):
        PlanInputs.from_bundle({"init": "linear", "stage_seeds": {}}, {k: old[k] for k in old if k != "seeds_rad"},
                               where="run.mcap")
