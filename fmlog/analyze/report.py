"""Eval rows -> every table and figure on disk: tables.md, success/times/paired Parquet + CSV, two PNGs.

`write_report` is what `fmlog tables` runs; it only writes files and returns what it wrote.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import polars as pl

from fmlog.analyze.markdown import render
from fmlog.analyze.ordering import ordering_check
from fmlog.analyze.paired import paired_tests
from fmlog.analyze.plots import success_plot, time_plot
from fmlog.analyze.reference import paper_success, with_paper
from fmlog.analyze.tables import success_table, time_table


@dataclass(frozen=True)
class Report:
    """`markdown`: the text of tables.md; `paths`: {name: written file}; the joined long tables and
    the paired McNemar tests."""

    markdown: str
    success: pl.DataFrame
    times: pl.DataFrame
    paired: pl.DataFrame
    paths: dict[str, Path] = field(default_factory=dict)


def build_report(df: pl.DataFrame, source: str = "", ordering_budget: int = 25,
                 provenance: list[str] | None = None) -> Report:
    """Tables I-III joined with the paper (Wilson intervals), the paired McNemar tests, the ordering
    checks (ours paired, the paper's raw) and the Markdown; `provenance`: Markdown lines to head it."""
    success = with_paper(success_table(df).long)
    times = with_paper(time_table(df))
    paired = paired_tests(df)
    paper = paper_success().rename({"paper_success_rate": "success_rate"})
    md = render(success, times, ordering_check(df, ordering_budget), ordering_check(paper, ordering_budget),
                source=source, paired=paired, provenance=provenance)
    return Report(markdown=md, success=success, times=times, paired=paired)


def write_report(report: Report, out_dir) -> Report:
    """Write tables.md, success / times / paired .{parquet,csv}, success_vs_iterations.png,
    planning_time.png under `out_dir`; returns the report with `paths` filled in."""
    from fmlog.outputs import replacing, write_text

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"tables.md": write_text(out / "tables.md", report.markdown + "\n")}
    for name, table in (("success", report.success), ("times", report.times), ("paired", report.paired)):
        paths[f"{name}.parquet"] = out / f"{name}.parquet"
        paths[f"{name}.csv"] = out / f"{name}.csv"
        with replacing(paths[f"{name}.parquet"]) as tmp:  # each file whole or not at all
            table.write_parquet(tmp)
        with replacing(paths[f"{name}.csv"]) as tmp:
            table.write_csv(tmp)
    for name, plot, table in (("success_vs_iterations.png", success_plot, report.success),
                              ("planning_time.png", time_plot, report.times)):
        with replacing(out / name, keep_suffix=True) as tmp:
            plot(table, tmp)
        paths[name] = out / name
    return Report(report.markdown, report.success, report.times, report.paired, paths)
