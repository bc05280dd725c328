"""Paired comparisons of initializers on the same problems: exact McNemar at every budget.

Sits between `load_eval` and the Markdown report. Two initializers evaluated on the same problems
at the same budget form pairs (solved / not solved each); only the discordant pairs carry
evidence, and `fmlog.analyze.stats.mcnemar_exact` turns them into a two-sided p-value. The
issue's comparisons: FM-1 and FM-2 against Transformer-batch and against Linear-batch.
"""

from __future__ import annotations

import polars as pl

from fmlog.analyze.load import SEEN_GROUP, UNSEEN_GROUP
from fmlog.analyze.stats import mcnemar_exact, verdict

LEFTS = ("fm-1", "fm-2")
RIGHTS = ("transformer-batch", "linear-batch")
PAIRED_SCHEMA = {
    "group": pl.String, "budget": pl.Int64, "left": pl.String, "right": pl.String, "n": pl.Int64,
    "left_rate": pl.Float64, "right_rate": pl.Float64, "both": pl.Int64, "left_only": pl.Int64,
    "right_only": pl.Int64, "neither": pl.Int64, "p_value": pl.Float64, "verdict": pl.String,
}


def _split_group(df: pl.DataFrame) -> pl.DataFrame:
    return df.with_columns(
        group=pl.when(pl.col("split") == "seen").then(pl.lit(SEEN_GROUP)).otherwise(pl.lit(UNSEEN_GROUP)))


def paired_test(df: pl.DataFrame, left: str, right: str) -> pl.DataFrame:
    """`left` vs `right` per split group and budget on the problems both were evaluated on.

    df: eval rows (`load_eval`). -> PAIRED_SCHEMA rows: counts of the 2x2 table, rates [%] on the
    paired problems, the exact McNemar p-value and the verdict of "left > right".
    """
    keep = ["problem_id", "split", "budget", "success"]
    a = df.filter(pl.col("init") == left).select(keep).rename({"success": "l"})
    b = df.filter(pl.col("init") == right).select(keep).rename({"success": "r"})
    pairs = _split_group(a.join(b, on=["problem_id", "split", "budget"], how="inner"))
    rows = []
    for (group, budget), g in sorted(pairs.group_by(["group", "budget"]), key=lambda kv: (kv[0][0], kv[0][1])):
        l, r = g["l"], g["r"]
        lo, ro = int((l & ~r).sum()), int((~l & r).sum())
        n = g.height
        lr, rr = 100.0 * float(l.sum()) / n, 100.0 * float(r.sum()) / n
        p = mcnemar_exact(lo, ro)
        rows.append({"group": group, "budget": int(budget), "left": left, "right": right, "n": n,
                     "left_rate": lr, "right_rate": rr, "both": int((l & r).sum()), "left_only": lo,
                     "right_only": ro, "neither": int((~l & ~r).sum()), "p_value": p,
                     "verdict": verdict(lr, rr, p, ">")})
    return pl.DataFrame(rows, schema=PAIRED_SCHEMA)


def paired_tests(df: pl.DataFrame, lefts=LEFTS, rights=RIGHTS) -> pl.DataFrame:
    """Every left x right comparison that both sides were evaluated for (PAIRED_SCHEMA rows),
    seen before unseen, then by left, right, budget."""
    inits = set(df["init"].unique().to_list())
    parts = [paired_test(df, a, b) for a in lefts for b in rights if a in inits and b in inits and a != b]
    if not parts:
        return pl.DataFrame(schema=PAIRED_SCHEMA)
    order = {SEEN_GROUP: 0, UNSEEN_GROUP: 1}
    out = pl.concat(parts)
    return (out.with_columns(_g=pl.col("group").replace_strict(order, default=2, return_dtype=pl.Int32))
               .sort(["_g", "left", "right", "budget"]).drop("_g"))
