"""fmlog eval's live per-initializer success summary beside its progress bar."""

import io

from fmlog.batch.eval import success_summary
from fmlog.batch.shards import ProgressBar


def test_success_summary_counts_each_initializer():
    rows = [{"solved_fm-2": True, "solved_linear": False}, {"solved_fm-2": True, "solved_linear": True},
            {"solved_fm-2": False, "solved_linear": False}, {"solved_fm-2": True, "solved_linear": False}]
    assert success_summary(rows, ("fm-2", "linear"), 25) == "fm-2 3/4 75% | linear 1/4 25% (at 25 it.)"


def test_the_bar_shows_the_summary_as_problems_arrive():
    out = io.StringIO()
    with ProgressBar(lambda seen: f"{len(seen)} seen", total=3, file=out, mininterval=0, desc="eval") as bar:
        for k in range(3):
            bar.record({"k": k})
    text = out.getvalue()
    assert "3/3" in text and "3 seen" in text
