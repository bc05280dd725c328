"""The session table: closed-loop sessions per scenario and initializer, with intervals and paired tests.

Reads the `/metrics` rows of stage "session" (`fmlog.session.result.SessionRow`) that `fmlog sessions`
writes to its shards (or `fmlog session` to its folder). Per scenario x initializer (x clock x rate):
success without contact and collision rate with 95 % Wilson intervals, time to goal of the sessions
that reached it (mean and a t interval), replans, stops, deadline misses and per-tick latency. Paired
exact McNemar tests of FM-1 / FM-2 against each baseline (linear-batch, transformer-batch, previous)
on the same sessions: the same scenario and seed (and clock and rate), on success without contact.
With sessions at several rates (a folder holding e.g. `--rate 5` and `--rate 10` runs), the same
sessions at each two rates, paired: what the rate costs in success (`rate_pairs`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import polars as pl
from scipy import stats

from fmlog.analyze.stats import mcnemar_exact, verdict, wilson_interval

FM = ("fm-1", "fm-2")
BASELINES = ("linear-batch", "transformer-batch", "previous")
ORDER = ("linear-batch", "transformer-batch", "fm-1", "fm-2", "previous")
GROUP = ["scenario", "init", "clock", "rate_hz"]
PAIR_KEY = ["scenario", "seed", "clock", "rate_hz"]


def session_files(folder) -> list[Path]:
    """A `fmlog sessions` folder's shards (its per-session folders repeat the rows), else every recording."""
    from fmlog.record.files import recording_files

    folder = Path(folder)
    shards = [p for p in recording_files(folder) if p.parent == folder and p.name.startswith("sessions-")]
    return shards or [p for p in recording_files(folder) if p.suffix == ".mcap"]


def load_sessions(folder) -> pl.DataFrame:
    """One row per session (the last of duplicates by scenario, seed, init, clock, rate)."""
    from fmlog.record.read import read_metrics

    df = read_metrics(session_files(folder))
    if df.height == 0 or "scenario" not in df.columns:
        return pl.DataFrame()
    from fmlog.scene.scenarios import is_moving_obstacle

    df = df.filter(pl.col("stage") == "session")
    df = df.with_columns(moving_contact=pl.col("first_contact_obstacle").map_elements(
        lambda n: bool(n) and is_moving_obstacle(n), return_dtype=pl.Boolean))
    return df.sort("log_time_ns").unique(subset=["scenario", "seed", "init", "clock", "rate_hz"], keep="last")


def _order(init: str) -> int:
    return ORDER.index(init) if init in ORDER else len(ORDER)


def session_table(df: pl.DataFrame) -> pl.DataFrame:
    """Per scenario (and "all") x init x clock x rate: counts, rates [%] with Wilson intervals, times."""
    rows = []
    both = pl.concat([df, df.with_columns(scenario=pl.lit("all"))]) if df.height else df
    for key, g in both.group_by(GROUP):
        scenario, init, clock, rate = key
        n = g.height
        k_ok, k_col = int(g["success"].sum()), int(g["collision"].sum())
        k_mov = int(g["moving_contact"].sum()) if "moving_contact" in g.columns else 0
        lo, hi = wilson_interval(k_ok, n)
        clo, chi = wilson_interval(k_col, n)
        t = g.filter(pl.col("reached_goal"))["time_to_goal_s"].to_numpy()
        half = float(stats.t.ppf(0.975, len(t) - 1) * t.std(ddof=1) / np.sqrt(len(t))) if len(t) > 1 else float("nan")
        rows.append({"scenario": scenario, "init": init, "clock": clock, "rate_hz": float(rate), "n": n,
                     "success": k_ok, "success_rate": 100.0 * k_ok / n, "success_low": 100.0 * lo, "success_high": 100.0 * hi,
                     "collisions": k_col, "collision_rate": 100.0 * k_col / n, "collision_low": 100.0 * clo,
                     "collision_high": 100.0 * chi, "moving_contacts": k_mov, "moving_contact_rate": 100.0 * k_mov / n,
                     "reached": int(g["reached_goal"].sum()),
                     "time_to_goal_s": float(t.mean()) if len(t) else float("nan"), "time_to_goal_half_s": half,
                     "replans_mean": float(g["replans"].mean()), "failed_replans_mean": float(g["failed_replans"].mean()),
                     "stops_mean": float(g["stops"].mean()), "deadline_misses_mean": float(g["deadline_misses"].mean()),
                     "min_clearance_moving_m": float(g["min_clearance_moving_m"].median()),
                     "latency_mean_s": float(g["latency_mean_s"].mean()), "latency_p95_s": float(g["latency_p95_s"].max()),
                     "perception_mean_s": float(g["perception_mean_s"].mean()), "seed_mean_s": float(g["seed_mean_s"].mean()),
                     "optimize_mean_s": float(g["optimize_mean_s"].mean())})
    if not rows:
        return pl.DataFrame()
    out = pl.DataFrame(rows)
    return out.with_columns(o=pl.col("init").map_elements(_order, return_dtype=pl.Int64),
                            s=pl.col("scenario") == "all").sort(["s", "scenario", "clock", "rate_hz", "o"]).drop("o", "s")


def session_pairs(df: pl.DataFrame, lefts=FM, rights=BASELINES) -> pl.DataFrame:
    """FM vs each baseline per scenario (and "all") x clock x rate on the same sessions: exact McNemar."""
    rows = []
    if not df.height:
        return pl.DataFrame()
    for left in lefts:
        for right in rights:
            a = df.filter(pl.col("init") == left).select(PAIR_KEY + ["success"]).rename({"success": "l"})
            b = df.filter(pl.col("init") == right).select(PAIR_KEY + ["success"]).rename({"success": "r"})
            pairs = a.join(b, on=PAIR_KEY, how="inner")  # the same session (scenario, seed, clock, rate)
            pairs = pl.concat([pairs, pairs.with_columns(scenario=pl.lit("all"))])
            for (scenario, clock, rate), g in pairs.group_by(["scenario", "clock", "rate_hz"]):
                l, r = g["l"], g["r"]
                lo, ro = int((l & ~r).sum()), int((~l & r).sum())
                n = g.height
                lr, rr = 100.0 * float(l.sum()) / n, 100.0 * float(r.sum()) / n
                p = mcnemar_exact(lo, ro)
                rows.append({"scenario": scenario, "clock": clock, "rate_hz": float(rate), "left": left, "right": right,
                             "n": n, "left_rate": lr, "right_rate": rr, "left_only": lo, "right_only": ro,
                             "p_value": p, "verdict": verdict(lr, rr, p, ">")})
    if not rows:
        return pl.DataFrame()
    return pl.DataFrame(rows).with_columns(s=pl.col("scenario") == "all").sort(
        ["s", "scenario", "clock", "rate_hz", "left", "right"]).drop("s")


RATE_KEY = ["scenario", "seed", "init", "clock"]


def rate_pairs(df: pl.DataFrame) -> pl.DataFrame:
    """What the replanning rate costs: every two rates of one initializer and clock on the same sessions
    (scenario, seed), per scenario and "all": success and collision at each, exact McNemar on success."""
    rows = []
    if not df.height:
        return pl.DataFrame()
    rates = sorted(float(r) for r in df["rate_hz"].unique())
    for i, lo_hz in enumerate(rates):
        for hi_hz in rates[i + 1:]:
            cols = RATE_KEY + ["success", "collision", "deadline_misses"]
            a = df.filter(pl.col("rate_hz") == lo_hz).select(cols)
            b = df.filter(pl.col("rate_hz") == hi_hz).select(cols)
            pairs = a.join(b, on=RATE_KEY, how="inner", suffix="_hi")  # the same session at both rates
            pairs = pl.concat([pairs, pairs.with_columns(scenario=pl.lit("all"))])
            for (scenario, init, clock), g in pairs.group_by(["scenario", "init", "clock"]):
                l, h = g["success"], g["success_hi"]
                lo_only, hi_only = int((l & ~h).sum()), int((~l & h).sum())
                n = g.height
                p = mcnemar_exact(lo_only, hi_only)
                rows.append({"scenario": scenario, "init": init, "clock": clock, "rate_low_hz": lo_hz,
                             "rate_high_hz": hi_hz, "n": n, "success_low_rate": 100.0 * float(l.sum()) / n,
                             "success_high_rate": 100.0 * float(h.sum()) / n,
                             "collision_low_rate": 100.0 * float(g["collision"].sum()) / n,
                             "collision_high_rate": 100.0 * float(g["collision_hi"].sum()) / n,
                             "deadline_misses_low": float(g["deadline_misses"].mean()),
                             "deadline_misses_high": float(g["deadline_misses_hi"].mean()),
                             "low_only": lo_only, "high_only": hi_only, "p_value": p,
                             "verdict": verdict(100.0 * float(l.sum()) / n, 100.0 * float(h.sum()) / n, p, ">")})
    if not rows:
        return pl.DataFrame()
    return pl.DataFrame(rows).with_columns(s=pl.col("scenario") == "all", o=pl.col("init").map_elements(
        _order, return_dtype=pl.Int64)).sort(["s", "scenario", "clock", "o", "rate_low_hz", "rate_high_hz"]).drop("s", "o")


def _f(x, digits=1) -> str:
    return "-" if x is None or (isinstance(x, float) and not np.isfinite(x)) else f"{x:.{digits}f}"


def _md_table(header: list[str], rows) -> list[str]:
    """Markdown lines of a table: the header, its rule, and one line per row of cells."""
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + ["| " + " | ".join(r) + " |" for r in rows]


def session_markdown(table: pl.DataFrame, pairs: pl.DataFrame, source: str = "", rates: pl.DataFrame | None = None) -> str:
    lines = [f"## Closed-loop sessions{f' ({source})' if source else ''}", "",
             "Success = reached the goal without any contact (python-fcl over the executed swept motion against the "
             "true moving obstacles); [95 % Wilson interval]. First contact moving: the first contact was with a moving obstacle "
             "(else a static one the single view missed). Time to goal: sessions that reached it, mean ± 95 % t "
             "half-width. Latency: perception (segment + reconstruct) + seeding + optimization + decision per tick.", ""]
    lines += _md_table(
        ["scenario", "init", "clock", "Hz", "n", "success %", "collision %", "first contact moving %", "reached %",
         "time to goal s", "replans", "failed", "stops", "deadline misses", "latency mean / p95 s"],
        ([r["scenario"], r["init"], r["clock"], f"{r['rate_hz']:g}", str(r["n"]),
          f"{_f(r['success_rate'])} [{_f(r['success_low'])}, {_f(r['success_high'])}]",
          f"{_f(r['collision_rate'])} [{_f(r['collision_low'])}, {_f(r['collision_high'])}]",
          _f(r["moving_contact_rate"]), _f(100.0 * r["reached"] / r["n"]),
          f"{_f(r['time_to_goal_s'], 2)} ± {_f(r['time_to_goal_half_s'], 2)}", _f(r["replans_mean"]),
          _f(r["failed_replans_mean"]), _f(r["stops_mean"], 2), _f(r["deadline_misses_mean"], 1),
          f"{_f(r['latency_mean_s'], 3)} / {_f(r['latency_p95_s'], 3)}"] for r in table.iter_rows(named=True)))
    if pairs.height:
        lines += ["", "Paired exact McNemar, success, FM vs baseline on the same sessions (scenario, seed):", ""]
        lines += _md_table(
            ["scenario", "clock", "Hz", "FM", "baseline", "n", "FM %", "baseline %", "FM only", "baseline only", "p",
             "FM > baseline"],
            ([r["scenario"], r["clock"], f"{r['rate_hz']:g}", r["left"], r["right"], str(r["n"]), _f(r["left_rate"]),
              _f(r["right_rate"]), str(r["left_only"]), str(r["right_only"]), f"{r['p_value']:.3g}", r["verdict"]]
             for r in pairs.iter_rows(named=True)))
    if rates is not None and rates.height:
        lines += ["", "What the rate costs: the same sessions (scenario, seed, init, clock) at two replanning rates; "
                  "exact McNemar on success (\"low > high\": the lower rate succeeds more often):", ""]
        lines += _md_table(
            ["scenario", "init", "clock", "Hz low / high", "n", "success % low / high", "collision % low / high",
             "deadline misses low / high", "low only", "high only", "p", "low > high"],
            ([r["scenario"], r["init"], r["clock"], f"{r['rate_low_hz']:g} / {r['rate_high_hz']:g}", str(r["n"]),
              f"{_f(r['success_low_rate'])} / {_f(r['success_high_rate'])}",
              f"{_f(r['collision_low_rate'])} / {_f(r['collision_high_rate'])}",
              f"{_f(r['deadline_misses_low'])} / {_f(r['deadline_misses_high'])}", str(r["low_only"]),
              str(r["high_only"]), f"{r['p_value']:.3g}", r["verdict"]] for r in rates.iter_rows(named=True)))
    return "\n".join(lines) + "\n"


def write_session_report(folder, out) -> tuple[str, dict]:
    """sessions.md, sessions.csv, session_pairs.csv in `out`; returns (markdown, paths)."""
    df = load_sessions(folder)
    table, pairs, rates = session_table(df), session_pairs(df), rate_pairs(df)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    md = session_markdown(table, pairs, source=str(folder), rates=rates)
    paths = {"sessions.md": out / "sessions.md", "sessions.csv": out / "sessions.csv",
             "session_pairs.csv": out / "session_pairs.csv"}
    paths["sessions.md"].write_text(md)
    table.write_csv(paths["sessions.csv"])
    if pairs.height:
        pairs.write_csv(paths["session_pairs.csv"])
    else:
        paths.pop("session_pairs.csv")
    if rates.height:
        paths["session_rates.csv"] = out / "session_rates.csv"
        rates.write_csv(paths["session_rates.csv"])
    df.write_csv(out / "session_rows.csv")
    paths["session_rows.csv"] = out / "session_rows.csv"
    return md, paths
