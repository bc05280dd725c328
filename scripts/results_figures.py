"""Redraw docs/img/success_vs_iterations.png and planning_time.png from the tables in docs/results.md.

`fmlog tables EVAL` draws these two figures from the evaluation recordings; the docs keep a copy.
When the recordings are not at hand, this script reads the numbers the results page states (ours
with n per split, the paper's in brackets) and draws them with the same functions
(`fmlog.analyze.plots`), the Wilson bands recomputed from successes = round(rate x n).
Usage: .venv/bin/python scripts/results_figures.py [docs/results.md] [docs/img]
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import polars as pl

from fmlog.analyze.load import PAPER_METHOD, SEEN_GROUP, UNSEEN_GROUP
from fmlog.analyze.plots import success_plot, time_plot
from fmlog.analyze.reference import with_paper
from fmlog.analyze.tables import with_wilson

BUDGETS = (0, 5, 25, 100)
LABEL = {"Linear": "linear", "Linear-batch": "linear-batch", "Transformer": "transformer",
         "Transformer-batch": "transformer-batch", "FM 1-step": "fm-1", "FM 2-step": "fm-2"}


def _rows(text: str, heading: str) -> list[list[str]]:
    block = text.split(heading, 1)[1].split("\n\n", 2)[1]
    return [[c.strip() for c in line.strip("|").split("|")] for line in block.splitlines()[2:] if line.startswith("|")]


def success_long(text: str) -> pl.DataFrame:
    rows = []
    for group, heading in ((SEEN_GROUP, "Seen (Env 1-6), "), (UNSEEN_GROUP, "Unseen (Env 7), ")):
        n = int(re.search(re.escape(heading) + r"([\d,]+) problems", text).group(1).replace(",", ""))
        for cells in _rows(text, heading):
            for b, cell in zip(BUDGETS, cells[1:]):
                rate = float(cell.split("%")[0])
                rows.append({"group": group, "init": LABEL[cells[0]], "budget": b, "n": n,
                             "successes": round(rate * n / 100), "success_rate": rate})
    return with_wilson(pl.DataFrame(rows))


def time_long(text: str) -> pl.DataFrame:
    rows = []
    for cells in _rows(text, "Planning time (seeding + optimization"):
        seed_s = float(cells[1].split(" ms")[0]) / 1e3
        for b, cell in zip(BUDGETS, cells[1:]):
            total = float(cell.split(" ms")[0]) / 1e3
            rows.append({"init": LABEL[cells[0]], "budget": b, "seed_mean_s": seed_s,
                         "optimize_mean_s": total - seed_s, "planning_mean_s": total})
    return pl.DataFrame(rows)


def main(argv: list[str]) -> None:
    src = Path(argv[0] if argv else "docs/results.md")
    out = Path(argv[1] if len(argv) > 1 else "docs/img")
    text = src.read_text()
    assert set(LABEL.values()) <= set(PAPER_METHOD)
    print(success_plot(with_paper(success_long(text), how="left"), out / "success_vs_iterations.png"))
    print(time_plot(with_paper(time_long(text), how="left"), out / "planning_time.png"))


if __name__ == "__main__":
    main(sys.argv[1:])
