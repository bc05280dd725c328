"""`fmlog train` from recordings (resume, recorded losses) and `fmlog eval` (resumable, read-off budgets)."""

from __future__ import annotations

import json

from fmlog.batch.eval import finished
from fmlog.record.read import read_metrics

from pipeline_cli import fmlog


def test_train_records_losses_and_resumes(smoke_dataset, smoke_checkpoints, tmp_path):
    ck = smoke_checkpoints / "fm"
    m = read_metrics(ck)
    rows = m.filter(m["stage"] == "train")
    assert rows.height == 2 and {"train_loss", "val_seen_loss", "val_unseen_loss"} <= set(rows.columns)
    again = json.loads(fmlog("train", smoke_dataset, "--model", "fm", "--preset", "tiny", "--epochs", "2",
                             "--out", ck, "--no-progress").stdout)
    assert again["epochs"] == 2 and again["final"] == out_of(ck)  # resumed at its end: nothing retrained
    other = fmlog("train", smoke_dataset, "--model", "transformer", "--preset", "tiny", "--epochs", "2",
                  "--out", ck, "--no-progress", check=False)
    assert other.returncode == 2 and "checkpoint.json" in other.stderr  # another model's checkpoint: refused
    longer = fmlog("train", smoke_dataset, "--model", "fm", "--preset", "tiny", "--epochs", "3",
                   "--out", ck, "--no-progress", check=False)
    assert longer.returncode == 2 and "train_config.epochs" in longer.stderr


def out_of(ck) -> dict:
    return json.loads((ck / "PROVENANCE.json").read_text())["final"]


def test_eval_reads_budgets_off_one_run_and_resumes(smoke_dataset, smoke_checkpoints, tmp_path):
    out = tmp_path / "eval"
    args = ["eval", smoke_dataset, "--init", "linear,linear-batch,transformer,fm-1", "--budgets", "0,2,4",
            "--num-seeds", "3", "--limit", "1", "--checkpoints", smoke_checkpoints, "--out", out, "--no-progress"]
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


def test_ship_records_provenance_and_eval_and_tables_carry_it(smoke_dataset, tmp_path):
    import torch

    from fmlog.batch.dataset import content_hash, load_dataset
    from fmlog.record.read import read_metadata, mcap_paths
    from fmlog.seed.checkpoint import checkpoint_provenance, load_checkpoint, read_meta

    train_dir, shipped = tmp_path / "fm", tmp_path / "shipped"
    args = ("train", smoke_dataset, "--model", "fm", "--preset", "tiny", "--epochs", "3", "--out", train_dir,
            "--representation", "bspline", "--residual", "--ship", "--ship-to", shipped, "--no-progress")
    refused = fmlog(*args, check=False)  # 3 tiny epochs do not read the cloud: the gate refuses, nothing shipped
    assert refused.returncode == 2 and "not shipped" in refused.stderr and "the gate is >= 0.5" in refused.stderr
    assert not (shipped / "fm").exists()
    fmlog(*args, "--ship-gate", "0")  # the finished run resumes at its end and ships; the provenance says how
    dataset_hash = content_hash(load_dataset(smoke_dataset))
    history = read_meta(train_dir)["history"]
    best_epoch = 1 + min(range(len(history)), key=lambda k: history[k]["val_seen_loss"])
    prov = json.loads((shipped / "fm" / "PROVENANCE.json").read_text())
    assert prov["dataset_hash"] == dataset_hash and dataset_hash.startswith("sha256:")
    assert prov["shipped_epoch"] == best_epoch and prov["selection"] == "lowest val_seen_loss"
    assert len(prov["git_revision"]) >= 7 and "--ship" in prov["command"]
    assert prov["cloud_sensitivity"]["ship_gate"] == 0.0 and prov["cloud_sensitivity"]["swap_noise_ratio"] < 0.5
    ck = load_checkpoint(shipped / "fm")
    assert ck.meta["weights_dtype"] == "float16" and ck.meta["epoch"] == best_epoch
    assert ck.meta["provenance"]["dataset_hash"] == dataset_hash  # inside checkpoint.json too
    best = load_checkpoint(train_dir / "best")
    assert ck.model.cfg.representation == "bspline" and ck.model.cfg.residual
    # the residual's own normalizer travels with the shipped copy (not the joint normalizer)
    assert torch.equal(ck.target_normalizer.std_rad, best.target_normalizer.std_rad)
    assert not torch.equal(ck.target_normalizer.std_rad, ck.normalizer.std_rad)
    summary = checkpoint_provenance(shipped / "fm")
    assert (summary["shipped_epoch"], summary["dataset_hash"]) == (best_epoch, dataset_hash)
    assert summary["content_hash"].startswith("sha256:") and summary["content_hash"] != \
        checkpoint_provenance(train_dir / "best")["content_hash"]  # float16 copy: other bytes

    bad = fmlog("train", smoke_dataset, "--model", "fm", "--preset", "tiny", "--out", tmp_path / "x",
                "--ship-to", shipped, "--no-progress", check=False)
    assert bad.returncode == 2 and "--ship-to" in bad.stderr and "needs --ship" in bad.stderr

    out = tmp_path / "eval"
    fmlog("eval", smoke_dataset, "--init", "linear,fm-1", "--budgets", "0,2", "--num-seeds", "2", "--limit", "1",
          "--checkpoints", shipped, "--out", out, "--no-progress")
    meta = read_metadata(mcap_paths(out)[0])
    assert meta["dataset_hash"] == dataset_hash and meta["subset_rule"] == "all"
    assert meta["checkpoints"]["fm"]["shipped_epoch"] == best_epoch
    assert meta["checkpoints"]["fm"]["dataset_hash"] == dataset_hash
    tables = fmlog("tables", str(out)).stdout
    assert f"content hash `{dataset_hash}`" in tables and f"shipped epoch {best_epoch}" in tables
    # other checkpoints into the same eval folder would mix rows: refused, nothing lost
    other = tmp_path / "other"
    fmlog("train", smoke_dataset, "--model", "fm", "--preset", "tiny", "--epochs", "1", "--seed", "1",
          "--out", tmp_path / "fm1", "--ship", "--ship-gate", "0", "--ship-to", other, "--no-progress")
    mixed = fmlog("eval", smoke_dataset, "--init", "linear,fm-1", "--budgets", "0,2", "--num-seeds", "2",
                  "--limit", "1", "--checkpoints", other, "--out", out, "--no-progress", check=False)
    assert mixed.returncode == 2 and "checkpoints" in mixed.stderr and "another --out" in mixed.stderr
