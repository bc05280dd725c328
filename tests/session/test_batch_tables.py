"""`fmlog sessions` rows -> the session table: resumable shards, Wilson intervals and paired McNemar
checked against scipy's own binomial figures on hand-made rows."""

import dataclasses
import math

import polars as pl
from scipy import stats

from fmlog.analyze.sessions import load_sessions, session_markdown, session_pairs, session_table
from fmlog.session.config import SessionConfig
from fmlog.session.result import SessionRow


def _row(init, seed, success, scenario="human-reach"):
    return SessionRow(f"env2-seed{seed}-{scenario}", scenario, seed, 2, init, "lockstep", 5.0, 6, success, success,
                      not success, -1.0, "", "", 0.01, 0.1, 6.5 if success else math.nan, 7.0, 35, 30, 2, 0, 0, 10,
                      0.2, 0.01, 0.3, 0.5, 0.8, 1.0, 20.0).summary()


def test_session_table_intervals_and_paired_test_against_scipy():
    fm = [True] * 8 + [False] * 2
    lin = [False] * 6 + [True, True, True, False]  # fm only: 6 sessions, linear only: 1
    df = pl.DataFrame([_row("fm-2", s, fm[s]) for s in range(10)] + [_row("linear-batch", s, lin[s]) for s in range(10)])
    df = df.with_columns(moving_contact=pl.lit(False))
    df = df.with_columns(stage=pl.lit("session"), log_time_ns=pl.lit(0))
    table = session_table(df)
    r = table.filter((pl.col("scenario") == "human-reach") & (pl.col("init") == "fm-2")).row(0, named=True)
    ci = stats.binomtest(8, 10).proportion_ci(confidence_level=0.95, method="wilson")
    assert r["n"] == 10 and r["success_rate"] == 80.0
    assert math.isclose(r["success_low"], 100 * ci.low, rel_tol=1e-9) and math.isclose(r["success_high"], 100 * ci.high, rel_tol=1e-9)
    assert r["collision_rate"] == 20.0 and r["time_to_goal_s"] == 6.5
    pairs = session_pairs(df)
    p = pairs.filter((pl.col("scenario") == "human-reach") & (pl.col("left") == "fm-2")
                     & (pl.col("right") == "linear-batch")).row(0, named=True)
    assert (p["n"], p["left_only"], p["right_only"]) == (10, 6, 1)
    assert math.isclose(p["p_value"], stats.binomtest(1, 7, 0.5).pvalue, rel_tol=1e-12)  # = 0.125
    assert p["verdict"] == "undecided"
    other = df.with_columns(scenario=pl.lit("sliding-box"))  # a second scenario on the same seeds
    allp = session_pairs(pl.concat([df, other])).filter((pl.col("scenario") == "all") & (pl.col("left") == "fm-2")
                                                        & (pl.col("right") == "linear-batch")).row(0, named=True)
    assert (allp["n"], allp["left_only"], allp["right_only"]) == (20, 12, 2)  # pairs never cross scenarios
    assert "| human-reach | fm-2 | lockstep | 5 | 10 | 80.0 [" in session_markdown(table, pairs)
    assert r["moving_contact_rate"] == 0.0


def test_sessions_write_resumable_shards_that_the_table_reads(tmp_path):
    from fmlog.record import Recorder
    from fmlog.batch.sessions import SessionsConfig, _setup, _work, finished, items

    config = SessionsConfig(("static",), (0,), ("linear-batch", "previous"),
                            SessionConfig(rate_hz=2.5, num_seeds=2, iterations=3, first_iterations=3, duration_s=0.4))
    state = _setup(config)
    with Recorder(tmp_path, name="sessions-test-w0", rrd="none") as rec:
        for item in items(config):
            _work(item, rec, state, config, str(tmp_path))
    assert finished(tmp_path) == {"static-s0-linear-batch", "static-s0-previous"}
    df = load_sessions(tmp_path)
    assert df.height == 2 and set(df["init"]) == {"linear-batch", "previous"} and (df["ticks"] == 1).all()
    table = session_table(df)
    assert table.filter(pl.col("scenario") == "all").height == 2
    assert dataclasses.asdict(config.session)["duration_s"] == 0.4


def test_rate_pairs_pair_the_same_sessions_at_two_rates_against_scipy():
    """What the rate costs: the same (scenario, seed, init, clock) at 5 and 10 Hz; McNemar's counts and p
    against scipy's binomial test, and no pair across initializers or scenarios."""
    from fmlog.analyze.sessions import rate_pairs

    at5 = [True] * 7 + [False] * 3
    at10 = [True] * 3 + [False] * 6 + [True]  # low only: 4, high only: 1
    rows = [dict(_row("fm-2", s, at5[s]), rate_hz=5.0) for s in range(10)]
    rows += [dict(_row("fm-2", s, at10[s]), rate_hz=10.0) for s in range(10)]
    rows += [dict(_row("linear-batch", s, True), rate_hz=10.0) for s in range(10)]  # no 5 Hz partner: no pair
    df = pl.DataFrame(rows).with_columns(moving_contact=pl.lit(False), stage=pl.lit("session"), log_time_ns=pl.lit(0))
    rates = rate_pairs(df)
    r = rates.filter((pl.col("scenario") == "human-reach") & (pl.col("init") == "fm-2")).row(0, named=True)
    assert (r["n"], r["low_only"], r["high_only"]) == (10, 4, 1)
    assert (r["success_low_rate"], r["success_high_rate"]) == (70.0, 40.0)
    assert math.isclose(r["p_value"], stats.binomtest(1, 5, 0.5).pvalue, rel_tol=1e-12)
    assert rates.filter(pl.col("init") == "linear-batch").height == 0
    md = session_markdown(session_table(df), session_pairs(df), rates=rates)
    assert "| human-reach | fm-2 | lockstep | 5 / 10 | 10 | 70.0 / 40.0 |" in md
