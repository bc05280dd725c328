"""Pose-goal evaluation rows -> how often the planner's reached goal differs from the sampler's pick.

A pose-goal problem (`fmlog scene --goal-kind pose`, `fmlog generate --goal-kind pose`) names a tool
pose and, as `goal_rad`, the IK solution the scene sampler picked. The planner solves IK itself and
plans to up to G goals; `fmlog eval` writes one `PoseGoalRow` (stage "pose_goal") per problem x
initializer x budget. Among the solved problems, this table counts those whose reached goal
configuration is not the sampler's, with a 95 % Wilson interval.
"""

from __future__ import annotations

import polars as pl

from fmlog.analyze.stats import wilson_interval
from fmlog.plan.rows import PoseGoalRow


def pose_goal_rows(metrics: pl.DataFrame) -> pl.DataFrame:
    """The pose-goal rows of a /metrics frame (read_metrics), last per (problem_id, init, budget)."""
    if "stage" not in metrics.columns:
        return pl.DataFrame()
    df = metrics.filter(pl.col("stage") == PoseGoalRow.STAGE)
    if df.height == 0:
        return df
    return (df.sort("log_time_ns", maintain_order=True)
              .unique(subset=["problem_id", "init", "budget"], keep="last", maintain_order=True))


def pose_goal_table(metrics: pl.DataFrame) -> pl.DataFrame:
    """init, budget, problems, solved, differs (of solved), differs_rate, low/high (Wilson 95 %), and
    other_branch (of solved: not even the sampler's IK branch), other_branch_low/high."""
    df = pose_goal_rows(metrics)
    if df.height == 0:
        return pl.DataFrame()
    g = (df.group_by(["init", "budget"], maintain_order=True)
           .agg(pl.len().alias("problems"), pl.col("compared").cast(pl.Int64).sum().alias("solved"),
                pl.col("differs_from_sampler").cast(pl.Int64).sum().alias("differs"),
                (pl.col("other_branch_than_sampler").cast(pl.Int64).sum() if "other_branch_than_sampler" in df.columns
                 else pl.lit(None, dtype=pl.Int64)).alias("other_branch"))
           .sort(["init", "budget"]))
    rows = []
    for r in g.iter_rows(named=True):
        low, high = wilson_interval(int(r["differs"]), int(r["solved"]))
        rate = r["differs"] / r["solved"] if r["solved"] else float("nan")
        b_low, b_high = wilson_interval(int(r["other_branch"] or 0), int(r["solved"]))
        rows.append({**r, "differs_rate": rate, "low": low, "high": high,
                     "other_branch_low": b_low, "other_branch_high": b_high})
    return pl.DataFrame(rows)


def pose_goal_markdown(table: pl.DataFrame) -> str:
    """The table as Markdown (empty string when there are no pose-goal rows)."""
    if table.height == 0:
        return ""
    lines = ["## Pose goals: the reached goal configuration vs the scene sampler's pick", "",
             "Of the solved problems: the reached goal is another configuration than the sampler's pick (other "
             "IK branch, or the same branch with some joint a whole turn away), and how many are another IK branch.",
             "", "| init | budget | problems | solved | reached goal is not the sampler's | 95 % Wilson | "
             "another IK branch | 95 % Wilson |", "|---|---|---|---|---|---|---|---|"]
    for r in table.iter_rows(named=True):
        n = r["solved"]
        rate = "-" if n == 0 else f"{r['differs']}/{n} = {100 * r['differs_rate']:.1f} %"
        other = r["other_branch"]
        branch = "-" if n == 0 or other is None else f"{other}/{n} = {100 * other / n:.1f} %"
        lines.append(f"| {r['init']} | {r['budget']} | {r['problems']} | {n} | {rate} | "
                     f"[{100 * r['low']:.1f}, {100 * r['high']:.1f}] % | {branch} | "
                     f"[{100 * r['other_branch_low']:.1f}, {100 * r['other_branch_high']:.1f}] % |")
    return "\n".join(lines)
