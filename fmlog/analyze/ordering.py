"""The issue's target ordering of initializers, decided by paired tests (or the paper's raw rates).

At one budget, for the seen and the unseen split: FM-2 >= FM-1 > Transformer-batch > Transformer,
and Linear-batch > Linear. On our eval rows each comparison is an exact McNemar test on the problems
both initializers solved or not: "holds" (left ahead, p < 0.05), "fails" (right ahead, p < 0.05),
"undecided" (p >= 0.05). The paper publishes only rates, so its ordering is read off the raw numbers.
A comparison whose initializer was not evaluated is "n/a".
"""

from __future__ import annotations

from dataclasses import dataclass

import polars as pl

from fmlog.analyze.load import PAPER_METHOD, SEEN_GROUP, UNSEEN_GROUP
from fmlog.analyze.paired import paired_test
from fmlog.analyze.stats import ALPHA, verdict

TARGET = (("fm-2", ">=", "fm-1"), ("fm-1", ">", "transformer-batch"),
          ("transformer-batch", ">", "transformer"), ("linear-batch", ">", "linear"))
VERDICTS = ("holds", "fails", "undecided", "n/a")


@dataclass(frozen=True)
class Comparison:
    left: str
    op: str  # ">" or ">="
    right: str
    left_rate: float | None  # [%] on the paired problems (ours) or the published rate (paper)
    right_rate: float | None
    p_value: float | None  # exact McNemar; None for the paper's rates or a side not evaluated
    verdict: str  # one of VERDICTS

    def describe(self) -> str:
        def side(name, rate):
            return f"{PAPER_METHOD.get(name, name)} {'–' if rate is None else f'{rate:.1f}%'}"

        p = "" if self.p_value is None else f", p = {self.p_value:.3g}"
        return f"{side(self.left, self.left_rate)} {'≥' if self.op == '>=' else '>'} " \
               f"{side(self.right, self.right_rate)}: {self.verdict}{p}"


@dataclass(frozen=True)
class OrderingResult:
    group: str  # "Seen (Env 1-6)" | "Unseen (Env 7)"
    budget: int
    comparisons: tuple[Comparison, ...]

    @property
    def verdict(self) -> str:
        """"fails" if one comparison fails, else "undecided" if one is undecided, else "n/a" if one
        is not evaluated, else "holds"."""
        values = {c.verdict for c in self.comparisons}
        for v in ("fails", "undecided", "n/a"):
            if v in values:
                return v
        return "holds"

    def describe(self) -> str:
        return f"{self.group} @ {self.budget} it.: {self.verdict} — " + "; ".join(c.describe() for c in self.comparisons)


def _paired(df: pl.DataFrame, group: str, left: str, right: str, budget: int) -> tuple:
    t = paired_test(df.filter(pl.col("budget") == budget), left, right).filter(pl.col("group") == group)
    if t.height == 0:
        return None, None, None
    r = t.row(0, named=True)
    return r["left_rate"], r["right_rate"], r["p_value"]


def ordering_check(df: pl.DataFrame, budget: int = 25, alpha: float = ALPHA) -> list[OrderingResult]:
    """Target ordering at `budget` for the seen and unseen groups.

    df: eval rows (`load_eval`: paired McNemar per comparison) or a rate table with group, init,
    budget, success_rate [%] (e.g. `paper_success()` with `paper_success_rate` renamed: raw rates).
    """
    per_problem = "problem_id" in df.columns and "success" in df.columns
    rates = None
    if not per_problem:
        rates = df.filter((pl.col("budget") == budget) & pl.col("success_rate").is_not_null())
    out = []
    for group in (SEEN_GROUP, UNSEEN_GROUP):
        comps = []
        for left, op, right in TARGET:
            if per_problem:
                a, b, p = _paired(df, group, left, right, budget)
            else:
                r = dict(rates.filter(pl.col("group") == group).select("init", "success_rate").iter_rows())
                a, b, p = r.get(left), r.get(right), None
            comps.append(Comparison(left, op, right, a, b, p, verdict(a, b, p, op, alpha)))
        out.append(OrderingResult(group, budget, tuple(comps)))
    return out
