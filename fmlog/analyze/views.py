"""One view against several: the success of two evaluations of the same problems, paired.

Sits beside the paper's tables (`fmlog tables EVAL_DIR --views EVAL_DIR_K`): EVAL_DIR is the paper's
setting (one camera), EVAL_DIR_K the same problems evaluated with `fmlog eval --cameras K`. Per split
group x initializer x budget: the success rate of each with its Wilson 95 % interval, on the
problems both hold, and the exact McNemar p-value of the pairs. K is read from the recordings (the
reconstruct rows' `views`).
"""

from __future__ import annotations

import polars as pl

from fmlog.analyze.load import SEEN_GROUP, UNSEEN_GROUP, init_order
from fmlog.analyze.stats import mcnemar_exact, wilson_interval

VIEWS_SCHEMA = {
    "group": pl.String, "init": pl.String, "budget": pl.Int64, "n": pl.Int64, "one_view_rate": pl.Float64,
    "one_view_low": pl.Float64, "one_view_high": pl.Float64, "views_rate": pl.Float64, "views_low": pl.Float64,
    "views_high": pl.Float64, "one_view_only": pl.Int64, "views_only": pl.Int64, "p_value": pl.Float64,
}


def recorded_views(paths_or_dir) -> list[int]:
    """The distinct numbers of fused views in the reconstruct rows of the recordings (sorted)."""
    from fmlog.record.read import read_metrics

    df = read_metrics(paths_or_dir)
    if "views" not in df.columns:
        return []
    return sorted(int(v) for v in df.filter(pl.col("stage") == "reconstruct")["views"].drop_nulls().unique())


def views_table(one: pl.DataFrame, many: pl.DataFrame) -> pl.DataFrame:
    """`load_eval` frames of the one-view and the K-view evaluation -> VIEWS_SCHEMA rows (rates and
    intervals [%]) on the (problem, init, budget) both hold; seen before unseen, paper init order."""
    keys = ["problem_id", "split", "init", "budget"]
    pairs = one.select(*keys, a=pl.col("success")).join(many.select(*keys, b=pl.col("success")), on=keys)
    pairs = pairs.with_columns(group=pl.when(pl.col("split") == "seen").then(pl.lit(SEEN_GROUP))
                               .otherwise(pl.lit(UNSEEN_GROUP)))
    order = {name: i for i, name in enumerate(init_order(pairs["init"].unique().to_list()))}
    rows = []
    for (group, init, budget), g in sorted(pairs.group_by(["group", "init", "budget"]),
                                           key=lambda kv: (kv[0][0] != SEEN_GROUP, order[kv[0][1]], kv[0][2])):
        a, b, n = g["a"], g["b"], g.height
        (al, ah), (bl, bh) = wilson_interval(int(a.sum()), n), wilson_interval(int(b.sum()), n)
        a_only, b_only = int((a & ~b).sum()), int((~a & b).sum())
        rows.append({"group": group, "init": init, "budget": int(budget), "n": n,
                     "one_view_rate": 100.0 * float(a.mean()), "one_view_low": 100.0 * al, "one_view_high": 100.0 * ah,
                     "views_rate": 100.0 * float(b.mean()), "views_low": 100.0 * bl, "views_high": 100.0 * bh,
                     "one_view_only": a_only, "views_only": b_only, "p_value": mcnemar_exact(a_only, b_only)})
    return pl.DataFrame(rows, schema=VIEWS_SCHEMA)


def views_markdown(table: pl.DataFrame, views: int) -> str:
    """The Markdown section: one row per group x init x budget, the one-view and the `views` column."""
    if table.height == 0:
        return ""
    lines = [f"## One view vs {views} views (the same problems, paired)", "",
             f"| group | init | iters | n | 1 view [%] | {views} views [%] | 1-only / {views}-only | McNemar p |",
             "|---|---|---|---|---|---|---|---|"]
    for r in table.iter_rows(named=True):
        lines.append(f"| {r['group']} | {r['init']} | {r['budget']} | {r['n']} | {r['one_view_rate']:.1f} "
                     f"[{r['one_view_low']:.1f}, {r['one_view_high']:.1f}] | {r['views_rate']:.1f} "
                     f"[{r['views_low']:.1f}, {r['views_high']:.1f}] | {r['one_view_only']} / {r['views_only']} "
                     f"| {r['p_value']:.3g} |")
    return "\n".join(lines)
