"""load_eval schema and dedup; success/time tables against answers computed independently; paper join;
ordering check."""

import statistics

import polars as pl
import pytest

from fmlog.analyze import (load_eval, ordering_check, paper_success, paper_times, success_table, time_table,
                           with_paper)
from fmlog.analyze.load import EVAL_SCHEMA
from fmlog.errors import RecordingError
from fmlog.record import Recorder

from conftest import BUDGETS, INITS, problems, row, write_rows  # this folder's conftest (imported at collection)


@pytest.fixture(scope="module")
def df(eval_dir):
    return load_eval(eval_dir)


def test_load_eval_schema_and_rows(df, spec):
    assert dict(df.schema) == EVAL_SCHEMA
    assert df.height == len(spec.problems()) * len(spec.INITS) * len(spec.BUDGETS)  # stale row dropped
    assert set(df["stage"].unique()) == {"eval"}
    assert df.select(["problem_id", "init", "budget"]).is_unique().all()


def test_dedup_keeps_the_resumed_row(df, eval_dir):
    from fmlog.record.read import read_metrics

    raw = read_metrics(eval_dir).filter(pl.col("stage") == "eval")
    key = (pl.col("problem_id") == "env1-seed0") & (pl.col("init") == "linear") & (pl.col("budget") == 0)
    assert raw.filter(key)["success"].to_list() == [False, True]  # stale, then resumed
    assert df.filter(key)["success"].to_list() == [True]


def _cell(table, group, init, budget):
    r = table.filter((pl.col("group") == group) & (pl.col("init") == init) & (pl.col("budget") == budget))
    assert r.height == 1, (group, init, budget)
    return r.row(0, named=True)


def test_success_rates_known_answers(df):
    long = success_table(df).long
    # hand-computed from the fixture rule (quota = BASE + BUMP; unseen quota // 3)
    assert _cell(long, "Seen (Env 1-6)", "linear", 0)["success_rate"] == pytest.approx(100 * 2 / 12)
    assert _cell(long, "Seen (Env 1-6)", "fm-2", 25)["success_rate"] == pytest.approx(100 * 11 / 12)
    assert _cell(long, "Env 1", "linear", 0)["success_rate"] == 100.0
    assert _cell(long, "Env 2", "linear", 0)["success_rate"] == 0.0
    assert _cell(long, "Env 6", "fm-2", 25)["success_rate"] == 50.0
    c = _cell(long, "Unseen (Env 7)", "fm-2", 25)
    assert (c["n"], c["successes"], c["success_rate"]) == (4, 3, 75.0)
    assert _cell(long, "Unseen (Env 7)", "linear", 0)["success_rate"] == 0.0


def test_success_rates_match_a_plain_python_count(df, spec):
    long = success_table(df).long
    groups = {}
    for item in spec.problems():
        names = [f"Env {item['env']}", "Seen (Env 1-6)"] if item["split"] == "seen" else ["Unseen (Env 7)"]
        for g in names:
            groups.setdefault(g, []).append(item)
    assert long.height == len(groups) * len(spec.INITS) * len(spec.BUDGETS)
    for g, items in groups.items():
        for init in spec.INITS:
            for b in spec.BUDGETS:
                wins = sum(spec.solved(it, init, b) for it in items)
                c = _cell(long, g, init, b)
                assert (c["n"], c["successes"]) == (len(items), wins)
                assert c["success_rate"] == pytest.approx(100 * wins / len(items))


def test_wide_table_layout(df):
    wide = success_table(df).wide
    assert wide["group"].to_list() == [f"Env {e}" for e in range(1, 7)] + ["Seen (Env 1-6)", "Unseen (Env 7)"]
    assert wide["n"].to_list() == [2] * 6 + [12, 4]
    assert wide.filter(pl.col("group") == "Seen (Env 1-6)")["fm-2@25"].item() == pytest.approx(100 * 11 / 12)


def test_time_table_mean_median_split(df, spec):
    t = time_table(df)
    assert t.height == len(spec.INITS) * len(spec.BUDGETS)
    rows = [spec.row(it, "fm-1", 25) for it in spec.problems()]
    r = t.filter((pl.col("init") == "fm-1") & (pl.col("budget") == 25)).row(0, named=True)
    assert r["n"] == len(rows)
    for key, col in (("planning", "planning_s"), ("seed", "seed_s"), ("optimize", "optimize_s")):
        assert r[f"{key}_mean_s"] == pytest.approx(statistics.mean(x[col] for x in rows))
        assert r[f"{key}_median_s"] == pytest.approx(statistics.median(x[col] for x in rows))
    assert r["planning_mean_s"] == pytest.approx(r["seed_mean_s"] + r["optimize_mean_s"])


def test_paper_reference_in_our_keys():
    ps, pt = paper_success(), paper_times()
    assert ps.height == 6 * 8 * 4 and pt.height == 6 * 4
    assert set(ps["init"]) == {"linear", "linear-batch", "transformer", "transformer-batch", "fm-1", "fm-2"}
    assert sorted(set(ps["budget"])) == [0, 5, 25, 100]


def test_with_paper_joins_known_values(df):
    j = with_paper(success_table(df).long)
    c = _cell(j, "Env 1", "transformer", 0)  # the paper's "init" column is budget 0
    assert (c["paper_success_rate"], c["paper_test_cases"], c["paper_method"]) == (50.4, 113, "Transformer")
    c = _cell(j, "Unseen (Env 7)", "fm-2", 25)
    assert (c["success_rate"], c["paper_success_rate"], c["paper_test_cases"]) == (75.0, 89.1, 634)
    assert _cell(j, "Seen (Env 1-6)", "linear-batch", 100)["paper_success_rate"] == 67.5
    t = with_paper(time_table(df))
    r = t.filter((pl.col("init") == "fm-2") & (pl.col("budget") == 100)).row(0, named=True)
    assert r["paper_planning_s"] == pytest.approx(0.2963) and r["n"] == 16


def test_with_paper_keeps_paper_cells_we_did_not_run(df):
    ours = success_table(df.filter(pl.col("budget") < 100)).long
    j = with_paper(ours)
    c = _cell(j, "Env 3", "fm-1", 100)
    assert c["success_rate"] is None and c["paper_success_rate"] == 91.1
    assert with_paper(ours, how="left")["budget"].max() == 25


def test_ordering_check_on_the_small_fixture_is_undecided(df):
    # 12 seen / 4 unseen problems, quotas one or two apart: no comparison reaches p < 0.05
    seen, unseen = ordering_check(df, budget=25)
    assert seen.group == "Seen (Env 1-6)" and seen.verdict == "undecided"
    assert [c.verdict for c in seen.comparisons] == ["undecided"] * 4
    fm2_fm1 = seen.comparisons[0]  # fm-2 solves p < 11, fm-1 p < 10: one discordant problem
    assert (fm2_fm1.left_rate, fm2_fm1.right_rate, fm2_fm1.p_value) == (pytest.approx(100 * 11 / 12),
                                                                         pytest.approx(100 * 10 / 12), 1.0)
    assert unseen.verdict == "undecided"
    paper = paper_success().rename({"paper_success_rate": "success_rate"})
    assert [r.verdict for r in ordering_check(paper, 25)] == ["holds", "holds"]  # raw rates, no p-value
    assert all(c.p_value is None for r in ordering_check(paper, 25) for c in r.comparisons)


def test_ordering_not_evaluated_when_an_init_is_missing(df):
    seen, _ = ordering_check(df.filter(pl.col("init") != "fm-1"), budget=25)
    assert seen.verdict == "undecided"
    assert [c.verdict for c in seen.comparisons] == ["n/a", "n/a", "undecided", "undecided"]


def _decisive(n: int = 30) -> pl.DataFrame:
    """Seen: fm-2 solves all n, fm-1 2n/3, transformer-batch n/3, transformer 0, linear-batch n/3,
    linear 0. Unseen: the same with fm-1 and transformer-batch swapped."""
    quota = {"fm-2": n, "fm-1": 2 * n // 3, "transformer-batch": n // 3, "transformer": 0,
             "linear-batch": n // 3, "linear": 0}
    swap = {"fm-1": "transformer-batch", "transformer-batch": "fm-1"}
    rows = []
    for split in ("seen", "unseen"):
        for p in range(n):
            for init, q in quota.items():
                q = quota[swap.get(init, init)] if split == "unseen" else q
                rows.append({"problem_id": f"{split}-{p}", "split": split, "env": 7 if split == "unseen" else 1,
                             "init": init, "budget": 25, "success": p < q})
    return pl.DataFrame(rows)


def test_ordering_holds_and_fails_on_decisive_pairs():
    seen, unseen = ordering_check(_decisive(), budget=25)
    # every comparison: n/3 = 10 discordant problems all one way -> p = 2 / 2**10
    assert seen.verdict == "holds"
    assert [c.p_value for c in seen.comparisons] == [pytest.approx(2 / 1024)] * 4
    assert unseen.verdict == "fails"
    # unseen: fm-1 solves 10, transformer-batch 20 -> FM-1 > Transformer-batch fails (10 against, p = 2 / 2**10)
    assert [c.verdict for c in unseen.comparisons] == ["holds", "fails", "holds", "holds"]
    assert [c.p_value for c in unseen.comparisons] == [pytest.approx(2 / 2**20), pytest.approx(2 / 1024),
                                                       pytest.approx(2 / 2**20), pytest.approx(2 / 1024)]


def test_paired_tests_counts_and_p_values():
    from fmlog.analyze import paired_tests

    t = paired_tests(_decisive())
    assert t.height == 2 * 2 * 2  # seen/unseen x (fm-1, fm-2) x (transformer-batch, linear-batch), one budget
    r = t.filter((pl.col("group") == "Unseen (Env 7)") & (pl.col("left") == "fm-1")
                 & (pl.col("right") == "transformer-batch")).row(0, named=True)
    # unseen: fm-1 solves p < 10, transformer-batch p < 20 -> 10 right-only, p = 2 / 2**10
    assert (r["n"], r["both"], r["left_only"], r["right_only"], r["neither"]) == (30, 10, 0, 10, 10)
    assert r["p_value"] == pytest.approx(2 / 1024) and r["verdict"] == "fails"
    r = t.filter((pl.col("group") == "Seen (Env 1-6)") & (pl.col("left") == "fm-2")
                 & (pl.col("right") == "linear-batch")).row(0, named=True)
    assert (r["left_only"], r["right_only"], r["verdict"]) == (20, 0, "holds")
    assert r["p_value"] == pytest.approx(2 / 2**20)


def test_paired_tests_use_only_problems_both_ran():
    from fmlog.analyze import paired_test

    d = _decisive()
    d = d.filter(~((pl.col("init") == "fm-1") & (pl.col("problem_id") == "seen-0")))
    r = paired_test(d, "fm-1", "linear-batch").filter(pl.col("group") == "Seen (Env 1-6)").row(0, named=True)
    assert r["n"] == 29 and r["both"] == 9


def test_success_table_has_wilson_intervals(df):
    from fmlog.analyze import wilson_interval

    long = success_table(df).long
    c = _cell(long, "Seen (Env 1-6)", "fm-2", 25)  # 11 of 12
    lo, hi = wilson_interval(11, 12)
    assert (c["ci_low"], c["ci_high"]) == (pytest.approx(100 * lo), pytest.approx(100 * hi))
    assert c["ci_low"] < c["success_rate"] < c["ci_high"]
    assert _cell(long, "Env 2", "linear", 0)["ci_low"] == 0.0  # 0 of 2


def test_load_eval_errors(tmp_path):
    with Recorder(tmp_path, name="other", rerun=False) as rec:
        rec.metrics("render", {"render_time_s": 0.1})
    with pytest.raises(RecordingError, match="fmlog eval"):
        load_eval(tmp_path)
    with pytest.raises(RecordingError, match="no such recording"):
        load_eval(tmp_path / "missing")


def test_common_keeps_the_problems_every_initializer_ran(tmp_path):
    """An evaluation stopped part-way for one initializer (fm-2 ran 9 of the 16 problems, and one of those
    only at budget 0): `fmlog tables --common` tables the 8 problems every initializer finished, and says so."""
    from fmlog.analyze.load import common_problems, load_eval
    from fmlog.cli import main

    items = problems()
    full = [i for i in INITS if i != "fm-2"]
    with Recorder(tmp_path, name="eval-rest", rerun=False) as rec:
        write_rows(rec, items, lambda it: [row(it, i, b) for i in full for b in BUDGETS])
    with Recorder(tmp_path, name="eval-fm", rerun=False) as rec:
        write_rows(rec, items[:9], lambda it: [row(it, "fm-2", b) for b in (BUDGETS if it["p"] != 8 else (0,))])
    df = load_eval(tmp_path)
    kept = common_problems(df)
    want = {it["problem_id"] for it in items[:8]}
    assert set(kept["problem_id"].to_list()) == want
    assert kept.height == len(want) * len(INITS) * len(BUDGETS)
    out = tmp_path / "tables"
    assert main(["tables", str(tmp_path), "--common", "--out", str(out)]) == 0
    md = (out / "tables.md").read_text()
    assert "the 8 of 16 problems that every initializer" in md
    assert main(["tables", str(tmp_path), "--out", str(tmp_path / "all")]) == 0
    assert "problems that every initializer" not in (tmp_path / "all" / "tables.md").read_text()
