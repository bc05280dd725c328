"""`fmlog eval` / `fmlog generate --rrd all|failures|none`: the .rrd shards hold every problem, only
the failed ones, or do not exist; the MCAP rows are the same whatever the choice."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from fmlog.batch.generate import scan
from fmlog.record.read import read_metrics
from fmlog.seed.registry import initializer_spec

from pipeline_cli import fmlog

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "record"))
from rrd_rows import rrd_problem_ids  # noqa: E402  (the helper of tests/record)

# at 16 iterations the smoke dataset's env 1 problem is solved (4 of 4 seeds) and its env 7 one is not
EVAL = ["--init", "linear-batch", "--budgets", "0,16", "--num-seeds", "4", "--limit", "1", "--no-progress"]
KEYS = ["problem_id", "init", "budget", "success", "num_feasible", "num_seeds"]


def _rrd_ids(folder: Path) -> list[str]:
    return sorted(i for p in folder.glob("*.rrd") for i in rrd_problem_ids(p))


def _eval_rows(folder: Path):
    m = read_metrics(folder)
    return m.filter(m["stage"] == "eval").select(KEYS).sort(["problem_id", "init", "budget"])


@pytest.fixture(scope="module")
def evals(smoke_dataset, tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("rrd")
    for choice in ("all", "failures", "none"):
        fmlog("eval", smoke_dataset, *EVAL, "--rrd", choice, "--out", root / choice)
    return {c: root / c for c in ("all", "failures", "none")}


def test_eval_rrd_choice_changes_the_rrd_only(evals):
    rows = _eval_rows(evals["all"])
    top = rows.filter(rows["budget"] == 16)
    failed = sorted(set(top.filter(~top["success"])["problem_id"].to_list()))
    every = sorted(set(rows["problem_id"].to_list()))
    assert 0 < len(failed) < len(every), f"the smoke eval needs solved and failed problems; failed {failed} of {every}"
    assert _rrd_ids(evals["all"]) == every
    assert _rrd_ids(evals["failures"]) == failed
    assert list(evals["none"].glob("*.rrd")) == [] and len(list(evals["none"].glob("*.mcap"))) == 1
    for choice in ("failures", "none"):
        assert _eval_rows(evals[choice]).equals(rows), choice  # the system of record is the same


def test_folders_without_or_with_partial_rrd_verify_and_tabulate(evals):
    for choice in ("failures", "none"):
        out = fmlog("recordings", "verify", evals[choice], "--json")
        files = json.loads(out.stdout)["files"]
        assert {f["format"] for f in files} == ({"mcap", "rrd"} if choice == "failures" else {"mcap"})
        assert all(f["state"] == "complete" for f in files)
        assert initializer_spec("linear-batch").paper_label in fmlog("tables", evals[choice]).stdout


def test_eval_resume_with_another_choice_works_and_says_so(smoke_dataset, evals):
    again = fmlog("eval", smoke_dataset, *EVAL, "--rrd", "none", "--out", evals["all"])
    assert json.loads(again.stdout)["evaluated"] == 0
    assert "recorded with --rrd all; the shards of this run use --rrd none" in again.stderr


def test_generate_failures_rrd_holds_the_problems_not_kept(tmp_path):
    args = ["generate", "--env", "4", "--preset", "smoke", "--problems", "2", "--no-progress"]
    fmlog(*args, "--rrd", "failures", "--out", tmp_path / "failures")
    fmlog(*args, "--rrd", "none", "--out", tmp_path / "none")
    done = scan(tmp_path / "failures")
    failed = sorted(f"env{e}-seed{s}" for (e, s), kept in done.items() if not kept)
    assert failed and len(failed) < len(done), f"env 4's smoke problems need kept and failed ones: {done}"
    assert _rrd_ids(tmp_path / "failures") == failed
    assert list((tmp_path / "none").glob("*.rrd")) == [] and scan(tmp_path / "none") == done


@pytest.mark.parametrize("command", ["eval", "generate"])
def test_a_bad_rrd_choice_exits_2_and_writes_nothing(command, smoke_dataset, tmp_path):
    extra = [smoke_dataset] if command == "eval" else []
    out = fmlog(command, *extra, "--rrd", "some", "--out", tmp_path / "x", check=False)
    assert out.returncode == 2 and "argument --rrd: invalid choice: 'some'" in out.stderr
    assert all(c in out.stderr.splitlines()[-1] for c in ("all", "failures", "none"))
    assert not (tmp_path / "x").exists()
