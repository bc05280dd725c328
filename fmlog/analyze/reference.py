"""The paper's Tables I-III as Polars frames in our keys, and the join that puts them beside ours.

The numbers ship with the package (`fmlog/analyze/reference/paper_success_rates.csv`,
`paper_planning_times.csv`). Their method labels map to our initializer names through
`PAPER_METHOD`, and the "init" iteration column to budget 0.
"""

from __future__ import annotations

from pathlib import Path

import polars as pl

from fmlog.analyze.load import PAPER_METHOD, paper_sorted
from fmlog.errors import ConfigError

REFERENCE_DIR = Path(__file__).parent / "reference"
SUCCESS_CSV = REFERENCE_DIR / "paper_success_rates.csv"
TIMES_CSV = REFERENCE_DIR / "paper_planning_times.csv"
_INIT_OF = {v: k for k, v in PAPER_METHOD.items()}


def _keys(df: pl.DataFrame, path: Path) -> pl.DataFrame:
    unknown = sorted(set(df["method"].to_list()) - set(_INIT_OF))
    if unknown:
        raise ConfigError(f"{path}: method {unknown} has no fmlog initializer; known {sorted(_INIT_OF)}")
    return df.with_columns(
        init=pl.col("method").replace_strict(_INIT_OF, return_dtype=pl.String),
        budget=pl.when(pl.col("iterations") == "init").then(pl.lit("0")).otherwise(pl.col("iterations"))
                 .cast(pl.Int64),
    )


def paper_success(path=SUCCESS_CSV) -> pl.DataFrame:
    """Tables I-II: group, init, budget, paper_method, paper_test_cases, paper_success_rate [%]."""
    df = _keys(pl.read_csv(path, schema_overrides={"iterations": pl.String}), Path(path))
    return df.select(group="env", init="init", budget="budget", paper_method="method",
                     paper_test_cases=pl.col("test_cases").cast(pl.Int64),
                     paper_success_rate=pl.col("success_rate_percent").cast(pl.Float64))


def paper_times(path=TIMES_CSV) -> pl.DataFrame:
    """Table III: init, budget, paper_method, paper_planning_s (mean [s])."""
    df = _keys(pl.read_csv(path, schema_overrides={"iterations": pl.String}), Path(path))
    return df.select("init", "budget", paper_method="method",
                     paper_planning_s=pl.col("planning_time_s").cast(pl.Float64))


def with_paper(table: pl.DataFrame, how: str = "full") -> pl.DataFrame:
    """Our success long table (keys group, init, budget) or time table (keys init, budget) with the
    paper's numbers beside ours. how="full" keeps paper cells we did not run (ours null) and ours
    the paper lacks; "left" keeps only our rows."""
    if {"group", "init", "budget"} <= set(table.columns):
        paper, keys = paper_success(), ["group", "init", "budget"]
    elif {"init", "budget"} <= set(table.columns):
        paper, keys = paper_times(), ["init", "budget"]
    else:
        raise ConfigError(f"with_paper: table has columns {table.columns}; need (group, init, budget) "
                          f"from success_table(...).long or (init, budget) from time_table(...)")
    if how not in ("full", "left"):
        raise ConfigError(f"with_paper: how={how!r}; allowed 'full', 'left'")
    return paper_sorted(table.join(paper, on=keys, how=how, coalesce=True))
