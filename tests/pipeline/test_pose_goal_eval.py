"""Evaluation of pose-goal problems: a PoseGoalRow per init x budget, and the "differs from the sampler" table."""

from __future__ import annotations

import polars as pl

from fmlog.analyze.pose_goals import pose_goal_markdown, pose_goal_table
from fmlog.analyze.stats import wilson_interval
from fmlog.check import configs_in_collision
from fmlog.batch.eval import EvalConfig, evaluate_problem, load_initializers
from fmlog.record import Recorder
from fmlog.record.read import read_metrics
from fmlog.scene import SceneConfig, problem_to_dict, sample_problem


def test_pose_problem_evaluates_into_pose_goal_rows(tmp_path):
    p = sample_problem(6, 0, in_collision=configs_in_collision, config=SceneConfig(goal_kind="pose", ik_restarts=16))
    item = {"problem": problem_to_dict(p), "env": 6, "seed": 0, "split": "seen", "problem_id": p.problem_id}
    config = EvalConfig(inits=("linear-batch",), budgets=(0, 3), num_seeds=2)
    with Recorder(tmp_path, name="eval") as rec:
        evaluate_problem(item, rec, load_initializers(config), config)
    metrics = read_metrics(tmp_path)
    rows = metrics.filter(pl.col("stage") == "pose_goal")
    assert rows.height == 2 and sorted(rows["budget"].to_list()) == [0, 3]
    for r in rows.iter_rows(named=True):
        assert r["problem_id"] == "env6-seed0-pose" and 1 <= r["goals"] <= r["ik_solutions"]
        assert r["compared"] == r["success"] and (r["reached_goal"] >= 0) == r["success"]
        assert not r["differs_from_sampler"] or r["compared"]
        assert not r["other_branch_than_sampler"] or r["differs_from_sampler"]
    assert metrics.filter(pl.col("stage") == "eval").height == 2  # the ordinary eval rows are still there
    table = pose_goal_table(metrics)
    assert table["problems"].to_list() == [1, 1]


def test_pose_goal_table_counts_and_wilson():
    rows = [{"stage": "pose_goal", "problem_id": f"p{i}", "init": "fm-2", "budget": 25, "log_time_ns": i,
             "compared": i < 7, "differs_from_sampler": i < 3, "other_branch_than_sampler": i < 1} for i in range(10)]
    rows.append({**rows[0], "log_time_ns": 99, "differs_from_sampler": False,
                 "other_branch_than_sampler": False})  # a resumed run's later row wins
    table = pose_goal_table(pl.DataFrame(rows))
    (r,) = table.iter_rows(named=True)
    assert (r["problems"], r["solved"], r["differs"]) == (10, 7, 2)
    assert (r["low"], r["high"]) == wilson_interval(2, 7)
    assert "2/7 = 28.6 %" in pose_goal_markdown(table) and r["other_branch"] == 0  # row 0's later copy wins
    assert (r["other_branch_low"], r["other_branch_high"]) == wilson_interval(0, 7)
    assert pose_goal_table(pl.DataFrame([{"stage": "eval", "log_time_ns": 0}])).height == 0


def test_generate_one_with_pose_goals_records_the_pose(tmp_path):
    import dataclasses

    import pytest

    from fmlog.errors import ConfigError
    from fmlog.batch.expert_problem import generate_one
    from fmlog.batch.presets import generate_preset
    from fmlog.record.read import iter_bundles, mcap_paths

    preset = dataclasses.replace(generate_preset("smoke"), goal_kind="pose")
    with Recorder(tmp_path, name="gen") as rec:
        summary = generate_one(6, 0, preset, rec)
    assert summary["env"] == 6
    (bundle,) = [b for topic in ("/dataset/expert", "/dataset/failure") for b in iter_bundles(mcap_paths(tmp_path), topic)]
    assert bundle.attrs["problem_id"] == "env6-seed0-pose" and "goal_pose" in bundle.attrs["problem"]
    with pytest.raises(ConfigError, match="goal_kind"):
        dataclasses.replace(preset, goal_kind="poses")


def test_a_pose_the_planner_cannot_reach_counts_as_failed_for_every_init(tmp_path):
    p = sample_problem(6, 0, in_collision=configs_in_collision, config=SceneConfig(goal_kind="pose", ik_restarts=16))
    d = problem_to_dict(p)
    d["goal_pose"]["position_m"] = [2.0, 0.0, 0.5]  # out of reach (the sampler's goal_rad stays valid)
    item = {"problem": d, "env": 6, "seed": 0, "split": "seen", "problem_id": p.problem_id}
    config = EvalConfig(inits=("linear-batch", "linear"), budgets=(0, 3), num_seeds=2)
    with Recorder(tmp_path, name="eval") as rec:
        out = evaluate_problem(item, rec, load_initializers(config), config)
    assert out["solved_linear-batch"] is False and out["solved_linear"] is False
    metrics = read_metrics(tmp_path)
    evals = metrics.filter(pl.col("stage") == "eval")
    assert evals.height == 4 and not evals["success"].any()
    assert metrics.filter(pl.col("stage") == "pose_goal")["reached_goal"].to_list() == [-1] * 4
    assert metrics.filter(pl.col("stage") == "render").height == 0  # nothing planned
