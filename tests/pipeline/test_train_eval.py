"""`fmlog train` from recordings (resume, recorded losses) and `fmlog eval` (resumable, read-off budgets)."""

from __future__ import annotations

import json

from fmlog.pipeline.eval import finished
from fmlog.record.read import read_metrics

from pipeline_cli import fmlog


def test_train_records_losses_and_resumes(smoke_dataset, smoke_checkpoints, tmp_path):
    ck = smoke_checkpoints / "fm"
    m = read_metrics(ck)
    rows = m.filter(m["stage"] == "train")
    assert rows.height == 2 and {"train_loss", "val_seen_loss", "val_unseen_loss"} <= set(rows.columns)
    again = json.loads(fmlog("train", "--data", smoke_dataset, "--model", "fm", "--preset", "tiny", "--epochs", "2",
                             "--out", ck, "--no-progress").stdout)
    assert again["epochs"] == 2 and again["final"] == out_of(ck)  # resumed at its end: nothing retrained
    other = fmlog("train", "--data", smoke_dataset, "--model", "transformer", "--preset", "tiny", "--epochs", "2",
                  "--out", ck, "--no-progress", check=False)
    assert other.returncode == 2 and "checkpoint.json" in other.stderr  # another model's checkpoint: refused
    longer = fmlog("train", "--data", smoke_dataset, "--model", "fm", "--preset", "tiny", "--epochs", "3",
                   "--out", ck, "--no-progress", check=False)
    assert longer.returncode == 2 and "train_config.epochs" in longer.stderr


def out_of(ck) -> dict:
    return json.loads((ck / "PROVENANCE.json").read_text())["final"]


def test_eval_reads_budgets_off_one_run_and_resumes(smoke_dataset, smoke_checkpoints, tmp_path):
    out = tmp_path / "eval"
    args = ["eval", "--data", smoke_dataset, "--inits", "linear,linear-batch,transformer,fm-1", "--iters", "0,2,4",
            "--seeds", "3", "--limit", "1", "--checkpoints", smoke_checkpoints, "--out", out, "--no-progress"]
    first = json.loads(fmlog(*args).stdout)
    assert first["evaluated"] == first["problems"] == 2  # one seen (env 1 val), one unseen (env 7)
    m = read_metrics(out)
    ev = m.filter(m["stage"] == "eval")
    assert ev.height == 2 * 4 * 3
    assert set(ev["budget"].to_list()) == {0, 2, 4}
    assert (ev.filter(ev["init"] == "linear")["num_seeds"] == 1).all()
    assert len(finished(out)) == 2
    again = json.loads(fmlog(*args).stdout)
    assert again["evaluated"] == 0 and again["already_done"] == 2
