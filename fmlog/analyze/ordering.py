"""The issue's target ordering of initializers, checked on our success rates (or the paper's).

At one budget, for the seen and the unseen split: FM-2 >= FM-1 > Transformer-batch > Transformer,
and Linear-batch > Linear. A comparison whose initializer was not evaluated is `None` (unknown).
"""

from __future__ import annotations

from dataclasses import dataclass

import polars as pl

from fmlog.analyze.load import PAPER_METHOD, SEEN_GROUP, UNSEEN_GROUP

TARGET = (("fm-2", ">=", "fm-1"), ("fm-1", ">", "transformer-batch"),
          ("transformer-batch", ">", "transformer"), ("linear-batch", ">", "linear"))


@dataclass(frozen=True)
class Comparison:
    left: str
    op: str  # ">" or ">="
    right: str
    left_rate: float | None  # [%]
    right_rate: float | None
    holds: bool | None  # None: one side was not evaluated

    def describe(self) -> str:
        def side(name, rate):
            return f"{PAPER_METHOD.get(name, name)} {'–' if rate is None else f'{rate:.1f}%'}"

        mark = {True: "yes", False: "NO", None: "n/a"}[self.holds]
        return f"{side(self.left, self.left_rate)} {'≥' if self.op == '>=' else '>'} " \
               f"{side(self.right, self.right_rate)}: {mark}"


@dataclass(frozen=True)
class OrderingResult:
    group: str  # "Seen (Env 1-6)" | "Unseen (Env 7)"
    budget: int
    comparisons: tuple[Comparison, ...]

    @property
    def holds(self) -> bool | None:
        """True when every comparison holds; False when one fails; None when none fails but some are unknown."""
        values = [c.holds for c in self.comparisons]
        return False if False in values else (None if None in values else True)

    def describe(self) -> str:
        verdict = {True: "holds", False: "does not hold", None: "cannot be checked fully"}[self.holds]
        return f"{self.group} @ {self.budget} it.: {verdict} — " + "; ".join(c.describe() for c in self.comparisons)


def ordering_check(df: pl.DataFrame, budget: int = 25) -> list[OrderingResult]:
    """Target ordering at `budget` for the seen and unseen groups. `df`: eval rows (`load_eval`) or a
    table with group, init, budget, success_rate [%] (e.g. `success_table(...).long`, `paper_success()`
    with `paper_success_rate` renamed)."""
    if "success_rate" not in df.columns:
        from fmlog.analyze.tables import success_table

        df = success_table(df).long
    at = df.filter((pl.col("budget") == budget) & pl.col("success_rate").is_not_null())
    out = []
    for group in (SEEN_GROUP, UNSEEN_GROUP):
        rates = dict(at.filter(pl.col("group") == group).select("init", "success_rate").iter_rows())
        comps = []
        for left, op, right in TARGET:
            a, b = rates.get(left), rates.get(right)
            holds = None if a is None or b is None else bool(a >= b if op == ">=" else a > b)
            comps.append(Comparison(left, op, right, a, b, holds))
        out.append(OrderingResult(group, budget, tuple(comps)))
    return out
