"""One view against K views (`fmlog tables --views`): the paired table against a plain count."""

import polars as pl
import pytest

from fmlog.analyze import load_eval
from fmlog.analyze.stats import mcnemar_exact
from fmlog.analyze.views import recorded_views, views_markdown, views_table
from fmlog.record import Recorder

import conftest as spec


@pytest.fixture(scope="module")
def three_views(tmp_path_factory):
    """The fixture's problems evaluated 'with 3 views': solved iff p < quota + 2 (seen) / quota // 3 + 1
    (unseen), except seen problem 0 with linear, which 3 views lose; every problem's reconstruct row says 3 views."""
    d = tmp_path_factory.mktemp("eval3")

    def rule(item, init, b):
        q = spec.BASE[init] + spec.BUMP[b]
        ok = item["p"] < (q + 2 if item["split"] == "seen" else q // 3 + 1)
        return ok and not (item["p"] == 0 and init == "linear")

    with Recorder(d, name="eval-3", rerun=False) as rec:
        for item in spec.problems():
            with rec.set_problem(item["problem_id"]):
                rec.metrics("reconstruct", {"views": 3, "time_s": 0.05})
                for init in spec.INITS:
                    for b in spec.BUDGETS:
                        rec.metrics("eval", spec.row(item, init, b, success=rule(item, init, b)))
    return d, rule


def test_views_table_against_a_plain_count(eval_dir, three_views):
    d3, rule = three_views
    table = views_table(load_eval(eval_dir), load_eval(d3))
    assert recorded_views(d3) == [3]
    for init in ("linear", "fm-2"):
        for b in (0, 25):
            seen = [it for it in spec.problems() if it["split"] == "seen"]
            one = [spec.solved(it, init, b) for it in seen]
            many = [rule(it, init, b) for it in seen]
            r = table.filter((pl.col("group") == "Seen (Env 1-6)") & (pl.col("init") == init)
                             & (pl.col("budget") == b)).row(0, named=True)
            a_only = sum(x and not y for x, y in zip(one, many))
            b_only = sum(y and not x for x, y in zip(one, many))
            assert r["n"] == 12
            assert r["one_view_rate"] == pytest.approx(100 * sum(one) / 12)
            assert r["views_rate"] == pytest.approx(100 * sum(many) / 12)
            assert (r["one_view_only"], r["views_only"]) == (a_only, b_only)
            assert r["p_value"] == pytest.approx(mcnemar_exact(a_only, b_only))
            assert r["one_view_low"] <= r["one_view_rate"] <= r["one_view_high"]
    lin = table.filter((pl.col("init") == "linear") & (pl.col("budget") == 25) & (pl.col("group") == "Seen (Env 1-6)"))
    assert lin["one_view_only"].item() == 1  # problem 0, lost with 3 views
    md = views_markdown(table, 3)
    assert "| 1 view [%] | 3 views [%] |" in md and md.count("\n| Seen") == len(spec.INITS) * len(spec.BUDGETS)
