"""Markdown tables in the paper's layout, each cell "ours (paper)" (the end of `analyze`).

Table I: Transformer, Transformer-batch, Linear Interpolation, Linear Interpolation-batch;
Table II: FM 1-step, FM 2-step, Transformer-batch; both per env + seen + unseen with the number of
test cases per row. Table III: mean planning time per method, then our split into seeding and
optimization with medians. Inputs are the joined frames of `with_paper`.
"""

from __future__ import annotations

import polars as pl

from fmlog.analyze.load import PAPER_METHOD, group_order
from fmlog.analyze.ordering import OrderingResult

TABLE_I = ("transformer", "transformer-batch", "linear", "linear-batch")
TABLE_II = ("fm-1", "fm-2", "transformer-batch")
DASH = "–"


def _budget_label(b: int) -> str:
    return "Init." if b == 0 else f"{b} it."


def _rate(x) -> str:
    return DASH if x is None else f"{x:.1f}%"


def _interval(lo, hi) -> str:
    return "" if lo is None or hi is None else f" [{lo:.1f}–{hi:.1f}]"


def _p(x) -> str:
    return DASH if x is None else (f"{x:.2g}" if x < 0.001 else f"{x:.3f}")


def _secs(x) -> str:
    return DASH if x is None else f"{x:.4g}"


def _row(cells) -> str:
    return "| " + " | ".join(cells) + " |"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    return [_row(header), _row(["---"] * len(header)), *(_row(r) for r in rows)]


def success_markdown(joined: pl.DataFrame, inits, title: str) -> list[str]:
    """One success-rate table: rows = groups, columns = init x budget, cells "ours [Wilson 95 %] (paper)"."""
    budgets = sorted(set(joined["budget"].to_list()))
    cols = ["group", "init", "budget", "success_rate", "paper_success_rate", "ci_low", "ci_high"]
    cell = {(g, i, b): (r, p, lo, hi) for g, i, b, r, p, lo, hi in joined.select(cols).iter_rows()}
    ours_n = dict(joined.filter(pl.col("n").is_not_null()).group_by("group").agg(pl.col("n").max()).iter_rows())
    paper_n = dict(joined.filter(pl.col("paper_test_cases").is_not_null())
                   .group_by("group").agg(pl.col("paper_test_cases").max()).iter_rows())
    header = ["Env ID", "# Test Cases"] + [f"{PAPER_METHOD.get(i, i)}: {_budget_label(b)}"
                                          for i in inits for b in budgets]
    rows = []
    for g in group_order(joined["group"].unique().to_list()):
        n = f"{ours_n.get(g, 0)} ({paper_n[g]})" if g in paper_n else str(ours_n.get(g, 0))
        vals = []
        for i in inits:
            for b in budgets:
                ours, paper, lo, hi = cell.get((g, i, b), (None, None, None, None))
                text = _rate(ours) + _interval(lo, hi)
                vals.append(text if paper is None else f"{text} ({_rate(paper)})")
        rows.append([g, n] + vals)
    return [f"### {title}", "", *_table(header, rows), ""]


def time_markdown(joined: pl.DataFrame) -> list[str]:
    """Table III (mean planning time [s], "ours (paper)") and our seeding/optimization split."""
    budgets = sorted(set(joined["budget"].to_list()))
    inits = list(dict.fromkeys(joined["init"].to_list()))
    by = {(r["init"], r["budget"]): r for r in joined.iter_rows(named=True)}
    header = ["Method"] + [_budget_label(b) for b in budgets]
    rows = []
    for i in inits:
        cells = []
        for b in budgets:
            r = by.get((i, b), {})
            ours, paper = r.get("planning_mean_s"), r.get("paper_planning_s")
            cells.append(_secs(ours) if paper is None else f"{_secs(ours)} ({_secs(paper)})")
        rows.append([PAPER_METHOD.get(i, i)] + cells)
    out = ["### Table III: planning time [s], mean over problems, ours (paper)", "", *_table(header, rows), ""]
    header = ["Method", "Iterations", "n", "planning mean", "planning median", "seeding mean", "seeding median",
              "optimization mean", "optimization median"]
    split = []
    for r in joined.filter(pl.col("n").is_not_null()).iter_rows(named=True):
        split.append([PAPER_METHOD.get(r["init"], r["init"]), _budget_label(r["budget"]), str(r["n"])]
                     + [_secs(r[f"{k}_{s}_s"]) for k in ("planning", "seed", "optimize") for s in ("mean", "median")])
    out += ["### Table III (ours): planning = seeding + optimization [s]", "", *_table(header, split), ""]
    perception = joined["perception_mean_s"].drop_nulls()
    if perception.len():
        out += [f"Perception (render → segment → reconstruct, once per problem, not in planning time): "
                f"mean {perception.mean():.4g} s.", ""]
    return out


def paired_markdown(paired: pl.DataFrame) -> list[str]:
    """The McNemar table: one row per split group x comparison x budget."""
    if paired.height == 0:
        return []
    header = ["Group", "Comparison", "Iterations", "n (paired)", "left", "right", "left only", "right only",
              "p (exact McNemar)", "left > right"]
    rows = [[r["group"], f"{PAPER_METHOD.get(r['left'], r['left'])} vs {PAPER_METHOD.get(r['right'], r['right'])}",
             _budget_label(r["budget"]), str(r["n"]), _rate(r["left_rate"]), _rate(r["right_rate"]),
             str(r["left_only"]), str(r["right_only"]), _p(r["p_value"]), r["verdict"]]
            for r in paired.iter_rows(named=True)]
    return ["### Paired tests: exact McNemar (two-sided) on the problems both initializers were evaluated on", "",
            "Only discordant problems (one solves, the other does not) carry evidence; \"undecided\" = p ≥ 0.05.",
            "", *_table(header, rows), ""]


def ordering_markdown(ours: list[OrderingResult], paper: list[OrderingResult] | None = None) -> list[str]:
    """The target-ordering check as a bullet list (ours, then the paper's for reference)."""
    if not ours:
        return []
    out = [f"### Target ordering at {ours[0].budget} iterations", "",
           "Ours: each comparison decided by exact McNemar on paired problems (holds / fails at p < 0.05, "
           "else undecided). Paper: raw published rates (no per-problem data).", ""]
    out += [f"- ours, {r.describe()}" for r in ours]
    out += [f"- paper, {r.describe()}" for r in paper or []]
    return out + [""]


def render(success_joined: pl.DataFrame, times_joined: pl.DataFrame, ordering: list[OrderingResult],
           paper_ordering: list[OrderingResult] | None = None, source: str = "",
           paired: pl.DataFrame | None = None, provenance: list[str] | None = None) -> str:
    """The whole report: heading, Tables I-III, ordering check."""
    ran = sorted(set(success_joined.filter(pl.col("n").is_not_null())["init"].to_list()))
    missing = [i for i in PAPER_METHOD if i not in ran]
    lines = ["# fmlog evaluation vs. the paper", ""]
    if source:
        lines += [f"Recordings: `{source}`.", ""]
    lines += provenance or []
    lines += ["Each cell is ours [Wilson 95 % interval] (paper); `–` = not evaluated. A problem is solved when "
              "at least one seed is feasible on the ground-truth obstacles.", ""]
    if missing:
        lines += [f"Not evaluated here: {', '.join(missing)}.", ""]
    lines += success_markdown(success_joined, TABLE_I, "Table I: success rate with batched optimization")
    lines += success_markdown(success_joined, TABLE_II, "Table II: success rate with the learned initializer")
    lines += paired_markdown(paired if paired is not None else pl.DataFrame())
    lines += time_markdown(times_joined)
    lines += ordering_markdown(ordering, paper_ordering)
    return "\n".join(lines)
