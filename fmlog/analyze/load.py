"""Evaluation recordings -> one tidy Polars frame (the entry of `analyze`).

`fmlog eval` writes one `/metrics` row of stage "eval" per problem x initializer x budget. This
module reads those rows (through `fmlog.record.read.read_metrics`, which salvages truncated files),
checks and casts the columns the tables need, and keeps the last row of a (problem, init, budget)
that a resumed run wrote twice.
"""

from __future__ import annotations

import dataclasses
import typing

import os
import warnings

import polars as pl

from fmlog.errors import RecordingError
from fmlog.plan.rows import EvalRow, Row
from fmlog.scene.types import SEEN_ENVS, UNSEEN_ENVS
from fmlog.seed.registry import INITIALIZER_NAMES, INITIALIZERS


def polars_schema(row_type: type[Row]) -> dict:
    """{column: polars dtype} of a row dataclass (str -> String, int -> Int64, float -> Float64, bool -> Boolean)."""
    import polars as pl

    dtypes = {str: pl.String, int: pl.Int64, float: pl.Float64, bool: pl.Boolean}
    hints = typing.get_type_hints(row_type)
    return {f.name: dtypes[hints[f.name]] for f in dataclasses.fields(row_type)}

# column -> dtype of an eval row: the /metrics columns + the fields of the typed row the pipeline records
EVAL_SCHEMA: dict[str, pl.DataType] = {
    "run": pl.String, "stage": pl.String, "problem_id": pl.String, "log_time_ns": pl.Int64,
    **polars_schema(EvalRow),
}
KEY = ("problem_id", "init", "budget")
SPLITS = ("seen", "unseen")

# our initializer name -> the paper's method label (from the registry, in the paper's order)
PAPER_METHOD = {name: spec.paper_label for name, spec in INITIALIZERS.items()}
INITS = INITIALIZER_NAMES


def _envs_label(envs: tuple[int, ...]) -> str:
    """(1, ..., 6) -> "Env 1-6"; (7,) -> "Env 7" (the paper's group labels)."""
    return f"Env {envs[0]}" if len(envs) == 1 else f"Env {envs[0]}-{envs[-1]}"


SEEN_GROUP, UNSEEN_GROUP = f"Seen ({_envs_label(SEEN_ENVS)})", f"Unseen ({_envs_label(UNSEEN_ENVS)})"
GROUPS = tuple(f"Env {e}" for e in SEEN_ENVS) + (SEEN_GROUP, UNSEEN_GROUP)


def load_eval(paths_or_dir, quiet_salvage: bool = False) -> pl.DataFrame:
    """Eval rows of recordings (files or folders) -> pl.DataFrame with `EVAL_SCHEMA`, one row per
    (problem_id, init, budget) (the latest by log time). Raises RecordingError when there are none.

    quiet_salvage: silence read_metrics' warnings about truncated files (their complete chunks still load).
    """
    from fmlog.record.read import read_metrics

    with warnings.catch_warnings():
        if quiet_salvage:
            warnings.simplefilter("ignore")
        df = read_metrics(paths_or_dir)
    df = df.filter(pl.col("stage") == EvalRow.STAGE)
    where = _where(paths_or_dir)
    if df.height == 0:
        raise RecordingError(f"{where}: no evaluation rows (stage 'eval' in /metrics); "
                             f"run `fmlog eval ... --out DIR` first and point at DIR")
    missing = [c for c in EVAL_SCHEMA if c not in df.columns]
    if missing:
        raise RecordingError(f"{where}: eval rows lack columns {missing}; expected {list(EVAL_SCHEMA)} "
                             f"(recorded by an older fmlog eval?)")
    df = df.select([pl.col(c).cast(t) for c, t in EVAL_SCHEMA.items()])
    bad = sorted(set(df["split"].unique().to_list()) - set(SPLITS), key=str)
    if bad:
        raise RecordingError(f"{where}: eval rows have split {bad}; allowed {list(SPLITS)}")
    return dedup(df)


def common_problems(df: pl.DataFrame) -> pl.DataFrame:
    """The rows of the problems that every initializer of `df` was evaluated on at every budget of `df`
    (an evaluation split over folders, or stopped part-way, compares methods on one problem set)."""
    need = df["init"].n_unique() * df["budget"].n_unique()
    full = df.group_by("problem_id").agg(pl.struct("init", "budget").n_unique().alias("cells"))
    keep = full.filter(pl.col("cells") == need)["problem_id"]
    return df.filter(pl.col("problem_id").is_in(keep.implode()))


def _where(paths) -> str:
    return str(paths) if isinstance(paths, (str, os.PathLike)) else ", ".join(map(str, paths))


def dedup(df: pl.DataFrame) -> pl.DataFrame:
    """One row per (problem_id, init, budget): the one logged last (a resumed run may repeat a problem)."""
    return (df.sort("log_time_ns", maintain_order=True)
              .unique(subset=list(KEY), keep="last", maintain_order=True)
              .sort(["split", "env", "problem_id", "init", "budget"]))


def with_groups(df: pl.DataFrame) -> pl.DataFrame:
    """Each eval row once per table group it belongs to: "Env k" (seen split only), and
    "Seen (Env 1-6)" or "Unseen (Env 7)"; adds a `group` column."""
    per_env = df.filter(pl.col("split") == "seen").with_columns(
        group=pl.format("Env {}", pl.col("env")))
    per_split = df.with_columns(
        group=pl.when(pl.col("split") == "seen").then(pl.lit(SEEN_GROUP)).otherwise(pl.lit(UNSEEN_GROUP)))
    return pl.concat([per_env, per_split])


def group_order(groups) -> list[str]:
    """Paper order (Env 1..6, Seen, Unseen); other labels (e.g. Env 8) after the env rows."""
    extra = sorted(g for g in set(groups) if g not in GROUPS)
    known = [g for g in GROUPS if g in set(groups)]
    envs = [g for g in known if g.startswith("Env ")]
    return envs + extra + [g for g in known if not g.startswith("Env ")]


def init_order(inits) -> list[str]:
    """Paper order of initializers, then any unknown names alphabetically."""
    s = set(inits)
    return [i for i in INITS if i in s] + sorted(s - set(INITS))


def paper_sorted(df: pl.DataFrame) -> pl.DataFrame:
    """Sort by the paper's group and initializer order, then budget."""
    keys, exprs = [], []
    for col, order in (("group", group_order), ("init", init_order)):
        if col in df.columns:
            values = order(df[col].unique().to_list())
            rank = pl.col(col).replace_strict(values, list(range(len(values))), return_dtype=pl.Int32)
            exprs.append(rank.alias(f"_{col}"))
            keys.append(f"_{col}")
    if "budget" in df.columns:
        keys.append("budget")
    return df.with_columns(exprs).sort(keys).drop([k for k in keys if k.startswith("_")])
