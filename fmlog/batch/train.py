"""`fmlog train`'s library half: train an initializer on a dataset folder of recordings, recorded.

Reads the folder (`fmlog.batch.dataset`), trains (`fmlog.seed.train.train`, which never logs),
records every epoch's losses (train, val seen, val unseen) to `out/train-<model>-<stamp>.mcap/.rrd`,
writes `PROVENANCE.json` (command, dataset path and content hash, seed, git revision, times) and,
with `ship`, installs the best-validation epoch as float16 weights (`fmlog.seed.ship`) once an FM
checkpoint has passed the cloud-sensitivity ship gate (`fmlog.seed.sensitivity.ship_gate`).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Callable


def train_folder(data, model: str, config, out, command: str, ship: bool = False, ship_to=None,
                 ship_gate: float | None = None, ship_guidance: float | None = None, notify: Callable[[str], None] | None = None) -> dict:
    """Train `model` ("fm" | "transformer") with TrainConfig `config` on dataset folder `data` into
    `out` (its checkpoint there resumes an interrupted run); returns the summary the command prints.

    ship: run the ship gate (FM), then install the best epoch (into `ship_to`, default the package's
    checkpoints); ship_gate: the least swap/noise ratio that ships (None: the default,
    `SHIP_MIN_SWAP_NOISE_RATIO`); ship_guidance: the shipped FM's default classifier-free
    guidance weight (the gate then measures `fm-2` as shipped, with it); the gate's one-line verdict goes to `notify` (the command prints it on stderr), its
    summary into the shipped provenance as "cloud_sensitivity"; CheckpointError below the gate."""
    from fmlog.batch.dataset import content_hash, dataset_info, load_dataset
    from fmlog.record import Recorder
    from fmlog.revision import git_revision
    from fmlog.seed.ship import ship_checkpoint
    from fmlog.seed.train import train

    ds = load_dataset(data)
    train_set = ds.training_set("train")
    val_sets = {s: ds.training_set(k) for s, k in (("seen", "val"), ("unseen", "unseen")) if (ds.split == k).any()}
    out = Path(out)
    from fmlog.outputs import folder_lock, write_text

    with folder_lock(out):  # one trainer per folder: a second one into it is refused, naming this pid
        out.mkdir(parents=True, exist_ok=True)
        provenance = {"command": command, "dataset": str(data), "dataset_hash": content_hash(ds),
                      "dataset_info": dataset_info(data),
                      "dataset_problems": {k: int((ds.split == k).sum()) for k in sorted(set(ds.split))},
                      "model": model, "train_config": config.to_dict(), "seed": config.seed,
                      "git_revision": git_revision()}
        meta = {"command": "train", **provenance}
        t0 = time.perf_counter()
        with Recorder(out, name=f"train-{model}-{time.strftime('%Y%m%dT%H%M%S')}", metadata=meta) as rec:
            def on_epoch(epoch: int, metrics: dict) -> None:
                with rec.stage("epoch"):
                    rec.metrics("train", {"model": model, **metrics})

            result = train(model, train_set, val_sets, config, out, on_epoch=on_epoch,
                           provenance={k: provenance[k] for k in ("command", "dataset", "dataset_hash", "git_revision")})
        provenance["this_run_wall_s"] = time.perf_counter() - t0
        provenance["train_time_s"] = sum(h.get("epoch_time_s", 0.0) for h in result.history)  # resumed epochs too
        provenance["epochs_trained"] = len(result.history)
        provenance["final"] = result.history[-1] if result.history else {}
        write_text(out / "PROVENANCE.json", json.dumps(provenance, indent=2) + "\n")
        if ship:
            gate = _ship_gate(out, model, val_sets, notify, ship_gate, ship_guidance)
            if gate is not None:
                provenance["cloud_sensitivity"] = gate
            ship_checkpoint(out, model, provenance, ship_to, guidance=ship_guidance)
    return {"model": model, "epochs": len(result.history), "time_s": round(result.time_s, 1),
            "final": provenance["final"], "out": str(out)}


def _ship_gate(out: Path, kind: str, val_sets: dict, notify: Callable[[str], None] | None,
               minimum: float | None = None, guidance: float | None = None) -> dict | None:
    """FM: the best checkpoint's cloud-swap / noise-redraw ratio on the validation problems, its verdict
    line to `notify`; CheckpointError (nothing shipped) below the gate. None for the Transformer (no noise)."""
    from fmlog.seed import make_initializer
    from fmlog.seed.sensitivity import SHIP_MIN_SWAP_NOISE_RATIO, cases_from_training_set, ship_gate
    from fmlog.seed.train import BEST_DIR

    if kind != "fm":
        return None
    minimum = SHIP_MIN_SWAP_NOISE_RATIO if minimum is None else float(minimum)
    cases = [c for vs in val_sets.values() for c in cases_from_training_set(vs, per_env=6)]
    name = "fm-2" if guidance is None or float(guidance) == 1.0 else f"fm-2-g{float(guidance):g}"  # fm-2 as shipped
    sens = ship_gate(make_initializer(name, out / BEST_DIR), cases, minimum=minimum)
    if notify is not None:
        notify(f"ship gate: {name} cloud-swap / noise-redraw ratio {sens.swap_noise_ratio:.3f} on {len(cases)} validation "
               f"problems (>= {minimum} ships)")
    return {**sens.summary(), "ship_gate": minimum}
