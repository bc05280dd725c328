"""Shipping a trained checkpoint: the best-validation epoch of a training folder, as float16 weights
with its metadata (no optimizer state), into the folder `make_initializer` loads from (default: the
package's `fmlog/seed/checkpoints/<kind>/`), with a `PROVENANCE.json` saying where it came from.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from fmlog.errors import CheckpointError
from fmlog.seed.checkpoint import PROVENANCE_FILE, load_checkpoint, save_checkpoint
from fmlog.seed.factory import CHECKPOINT_ROOT
from fmlog.seed.train import BEST_DIR, SELECTION_RULE


def ship_checkpoint(out: Path, kind: str, provenance: dict, root=None) -> Path:
    """Float16 weights + metadata (no optimizer state) of the best-validation epoch into
    ROOT/<kind>/ (default: fmlog/seed/checkpoints/<kind>/), with PROVENANCE.json."""
    best = out / BEST_DIR
    if not (best / "checkpoint.json").exists():
        raise CheckpointError(f"{best}: no best-validation checkpoint to ship (the run has no seen validation "
                              f"split?); ship only what the selection rule '{SELECTION_RULE}' picked")
    ck = load_checkpoint(best, expect_kind=kind)
    provenance = {**provenance, "shipped_epoch": int(ck.meta["epoch"]), "selection": SELECTION_RULE,
                  "shipped_from": str(best)}
    dest = (CHECKPOINT_ROOT if root is None else Path(root)) / kind
    if dest.exists():
        shutil.rmtree(dest)
    save_checkpoint(dest, ck.model, ck.normalizer, train_config=ck.meta["train_config"], epoch=int(ck.meta["epoch"]),
                    history=ck.meta["history"], optimizer=None, weights_dtype="float16",
                    target_normalizer=ck.target_normalizer,
                    provenance={k: provenance[k] for k in ("command", "dataset", "dataset_hash", "git_revision",
                                                           "shipped_epoch", "selection")})
    (dest / PROVENANCE_FILE).write_text(json.dumps(provenance, indent=2) + "\n")
    return dest
