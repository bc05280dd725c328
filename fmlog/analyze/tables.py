"""Eval rows -> the paper's tables as long Polars frames (success rate: Tables I-II; time: Table III).

Input is `load_eval`'s frame (one row per problem x init x budget). A problem counts as solved at a
budget when at least one of its seeds passed the ground-truth check (`success`), as in the paper.
"""

from __future__ import annotations

from dataclasses import dataclass

import polars as pl

from fmlog.analyze.load import paper_sorted, with_groups
from fmlog.analyze.stats import wilson_interval


@dataclass(frozen=True)
class SuccessTable:
    """`long`: group, init, budget, n (problems), successes, success_rate [%], ci_low / ci_high [%]
    (Wilson 95 % interval);
    `wide`: one row per group: group, n, then `<init>@<budget>` success rate [%] columns."""

    long: pl.DataFrame
    wide: pl.DataFrame


def success_table(df: pl.DataFrame) -> SuccessTable:
    """Success rate [%] and count per group ("Env 1".."Env 6", "Seen (Env 1-6)", "Unseen (Env 7)")
    x init x budget."""
    g = with_groups(df)
    long = paper_sorted(g.group_by(["group", "init", "budget"]).agg(
        n=pl.len().cast(pl.Int64),
        successes=pl.col("success").sum().cast(pl.Int64),
        success_rate=100.0 * pl.col("success").mean(),
    ))
    long = with_wilson(long)
    n = g.group_by("group").agg(n=pl.col("problem_id").n_unique().cast(pl.Int64))
    cell = long.with_columns(col=pl.format("{}@{}", pl.col("init"), pl.col("budget")))
    wide = cell.pivot(on="col", index="group", values="success_rate", sort_columns=False)
    wide = paper_sorted(n.join(wide, on="group", how="left"))
    return SuccessTable(long=long, wide=wide)


def with_wilson(long: pl.DataFrame) -> pl.DataFrame:
    """Add ci_low / ci_high [%]: the Wilson 95 % interval of successes / n on each row."""
    bounds = [wilson_interval(k, n) for k, n in long.select("successes", "n").iter_rows()]
    return long.with_columns(ci_low=pl.Series([100.0 * lo for lo, _ in bounds], dtype=pl.Float64),
                             ci_high=pl.Series([100.0 * hi for _, hi in bounds], dtype=pl.Float64))


def time_table(df: pl.DataFrame) -> pl.DataFrame:
    """Planning time per init x budget over every problem (Table III): n, mean and median [s] of
    planning (= seeding + optimization), seeding and optimization, and the mean perception time
    (render -> segment -> reconstruct, once per problem; not part of the paper's planning time)."""
    stats = []
    for col, name in (("planning_s", "planning"), ("seed_s", "seed"), ("optimize_s", "optimize")):
        stats += [pl.col(col).mean().alias(f"{name}_mean_s"), pl.col(col).median().alias(f"{name}_median_s")]
    out = df.group_by(["init", "budget"]).agg(n=pl.len().cast(pl.Int64), *stats,
                                               perception_mean_s=pl.col("perception_s").mean())
    return paper_sorted(out.select("init", "budget", "n", pl.exclude("init", "budget", "n")))
