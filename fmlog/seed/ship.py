"""Shipping a trained checkpoint: the best-validation epoch of a training folder, as float16 weights
with its metadata (no optimizer state), into the folder `make_initializer` loads from (default: the
package's `fmlog/seed/checkpoints/<kind>/`), with a `PROVENANCE.json` saying where it came from.
"""

from __future__ import annotations

import json
import os
import shutil
import uuid
from pathlib import Path

from fmlog.errors import CheckpointError
from fmlog.outputs import checked_out_path, shown, write_text
from fmlog.seed.checkpoint import META_FILE, OPTIM_FILE, PROVENANCE_FILE, WEIGHTS_FILE, load_checkpoint, save_checkpoint
from fmlog.seed.factory import CHECKPOINT_ROOT
from fmlog.seed.train import BEST_DIR, SELECTION_RULE


def ship_checkpoint(out: Path, kind: str, provenance: dict, root=None, guidance: float | None = None) -> Path:
    """Float16 weights + metadata (no optimizer state) of the best-validation epoch into
    ROOT/<kind>/ (default: fmlog/seed/checkpoints/<kind>/), with PROVENANCE.json. guidance: the
    classifier-free guidance weight the shipped FM samples with by default (`fm-K`; None or 1: none)."""
    best = out / BEST_DIR
    if not (best / "checkpoint.json").exists():
        raise CheckpointError(f"{best}: no best-validation checkpoint to ship (the run has no seen validation "
                              f"split?); ship only what the selection rule '{SELECTION_RULE}' picked")
    ck = load_checkpoint(best, expect_kind=kind)
    provenance = {**provenance, "shipped_epoch": int(ck.meta["epoch"]), "selection": SELECTION_RULE,
                  "shipped_from": str(best)}
    sampling = None
    if guidance is not None and float(guidance) != 1.0:
        if kind != "fm" or not ck.model.cfg.null_cloud:
            raise CheckpointError(f"--ship-guidance {guidance}: needs an FM trained with cloud dropout "
                                  f"(--cloud-dropout); {best} is a {kind} with null_cloud={ck.model.cfg.null_cloud}")
        sampling = {"guidance": float(guidance)}
        provenance["sampling_guidance"] = float(guidance)
    dest = ship_destination(kind, root)
    stage = dest.with_name(f".{dest.name}.ship-{os.getpid()}-{uuid.uuid4().hex[:6]}")
    try:
        _write_shipped(stage, ck, provenance, sampling)
        old = dest.with_name(f".{dest.name}.old-{uuid.uuid4().hex[:6]}")
        if dest.exists():
            dest.rename(old)
        stage.rename(dest)  # the shipped checkpoint is the old one or the new one, whole, at every moment
        shutil.rmtree(old, ignore_errors=True)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return dest


def ship_destination(kind: str, root=None) -> Path:
    """ROOT/<kind>/ (default: the package's checkpoint folder), checked before any training: absent,
    empty, or a checkpoint folder (checkpoint.json and only checkpoint files), which shipping replaces."""
    dest = checked_out_path((CHECKPOINT_ROOT if root is None else Path(root)) / kind, "--ship-to")
    if dest.exists():
        names = {p.name for p in dest.iterdir()} if dest.is_dir() else {"<a file>"}
        other = sorted(names - {META_FILE, WEIGHTS_FILE, OPTIM_FILE, PROVENANCE_FILE})
        if names and (META_FILE not in names or other):
            raise CheckpointError(f"--ship-to {shown(dest.parent)}: {shown(dest)} is not a checkpoint folder "
                                  f"(it holds {shown(', '.join(other or sorted(names)), 120)}); --ship replaces only "
                                  f"a checkpoint folder or an empty one")
    return dest


def _write_shipped(dest: Path, ck, provenance: dict, sampling: dict | None = None) -> None:
    save_checkpoint(dest, ck.model, ck.normalizer, train_config=ck.meta["train_config"], epoch=int(ck.meta["epoch"]),
                    history=ck.meta["history"], optimizer=None, weights_dtype="float16",
                    target_normalizer=ck.target_normalizer, sampling=sampling,
                    provenance={k: provenance[k] for k in ("command", "dataset", "dataset_hash", "git_revision",
                                                           "shipped_epoch", "selection")})
    write_text(dest / PROVENANCE_FILE, json.dumps(provenance, indent=2) + "\n")
