"""`fmlog train recordings/<dataset>/ --model fm|transformer --preset cpu --out DIR [--ship]`.

Trains through the dataset loader; every epoch's losses (train, val seen, val unseen) are recorded
to `DIR/train-<stamp>.mcap/.rrd`; the checkpoint in DIR resumes an interrupted run. `--ship` also
writes a float16 copy (no optimizer state) into the package's checkpoint folder with a
`PROVENANCE.json` naming the command, dataset (path and content hash), seed, git revision, the
epoch shipped and the selection rule (lowest seen-validation loss); `--ship-to DIR` ships into DIR
instead (what `pipelines/reproduce.sh smoke` does, so the package's checkpoints stay untouched).
Every checkpoint written carries the same provenance in its checkpoint.json.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import sys
import time
import uuid
from pathlib import Path


MAX_NUM_POINTS = 4_096  # cloud points the encoder sees (the paper's model takes 1,024)


def add_arguments(p) -> None:
    from fmlog.cliargs import positional_with_alias

    positional_with_alias(p, "data", "--data", "DATA", "dataset folder written by `fmlog generate`")
    p.add_argument("--model", required=True, choices=("fm", "transformer"), help="which initializer network to train")
    p.add_argument("--preset", default="cpu", help="tiny, cpu or paper")
    p.add_argument("--epochs", type=int, default=None, help="override the preset's epochs")
    p.add_argument("--seed", type=int, default=0, help="training seed (initial weights, batches, noise)")
    p.add_argument("--representation", choices=("waypoints", "bspline"), default=None,
                   help="what the network generates: 128 waypoints (paper) or 16 B-spline control points")
    p.add_argument("--residual", action="store_true", default=None,
                   help="generate the deviation from linear interpolation (in that space)")
    p.add_argument("--cross-attention", action="store_true", default=None,
                   help="trajectory tokens cross-attend to the level-1 PointNet++ tokens (local scene)")
    p.add_argument("--num-points", type=int, default=0, help=f"cloud points the encoder sees, 1..{MAX_NUM_POINTS:,} (default: the preset's)")
    p.add_argument("--num-layers", type=int, default=0, help="SE blocks of the FM net, odd (default: the preset's)")
    p.add_argument("--dropout", type=float, default=None, help="Transformer dropout (default: the preset's)")
    p.add_argument("--weight-decay", type=float, default=None, help="AdamW weight decay (default: the preset's)")
    p.add_argument("--patience", type=int, default=None,
                   help="early stopping: epochs without a lower seen-validation loss (default: the preset's; 0 = off)")
    p.add_argument("--encoder", choices=("v1", "v2"), default=None,
                   help="PointNet++ variant: v1 (raw metre offsets, before issue 23) or v2 (unit offsets, absolute "
                        "positions, embedded label); default: the preset's")
    p.add_argument("--sa-norm", choices=("layer", "none"), default=None, help="v2's per-point normalization (default: the preset's)")
    p.add_argument("--per-token-target", action="store_true", default=None,
                   help="normalize the generated objects per token and joint (default: per joint)")
    p.add_argument("--ema", type=float, default=None, metavar="DECAY",
                   help="EMA of the weights per step (e.g. 0.999; validated, kept as best and shipped; default: the preset's)")
    p.add_argument("--rotate-aug", action="store_true", default=None,
                   help="turn each sample about the base z axis, the turn added to joint 0 (exact augmentation)")
    p.add_argument("--cloud-dropout", type=float, default=None,
                   help="share of samples trained without their cloud (enables classifier-free guidance, fm-K-gW)")
    p.add_argument("--device", default=None, help="cpu, cuda or auto (default: the preset's)")
    p.add_argument("--out", required=True, help="checkpoint + recording folder")
    p.add_argument("--ship", action="store_true", help="also install a float16 copy as the shipped checkpoint")
    p.add_argument("--ship-to", default=None, metavar="ROOT",
                   help="with --ship: install into ROOT/<model>/ instead of the package's checkpoint folder")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args) -> int:
    from fmlog.errors import ConfigError
    from fmlog.pipeline.dataset import content_hash, dataset_info, load_dataset
    from fmlog.record import Recorder
    from fmlog.revision import git_revision
    from fmlog.seed.train import TRAIN_PRESETS, train

    if args.preset not in TRAIN_PRESETS:
        raise ConfigError(f"--preset {args.preset!r}: allowed {sorted(TRAIN_PRESETS)}")
    if args.ship_to is not None and not args.ship:
        raise ConfigError(f"--ship-to {args.ship_to}: needs --ship")
    from fmlog.pipeline import preflight as pf
    from fmlog.pipeline.run_dir import check_out_dir

    if args.epochs is not None:
        pf.check_int(args.epochs, "--epochs", 1, pf.MAX_EPOCHS)
    pf.check_seed(args.seed)
    if args.device is not None:
        pf.check_device(args.device)
    check_out_dir(args.out)
    if args.ship_to is not None:
        check_out_dir(args.ship_to, "--ship-to")
    if args.ship:
        ship_destination(args.model, args.ship_to)  # refused now, not after the training
    changes = {"seed": args.seed, "progress": not args.no_progress}
    if args.epochs is not None:
        changes["epochs"] = args.epochs
    if args.device is not None:
        changes["device"] = args.device
    for flag in ("representation", "residual", "cross_attention", "dropout", "weight_decay", "patience", "encoder",
                 "sa_norm", "per_token_target", "rotate_aug", "cloud_dropout"):
        if getattr(args, flag) is not None:
            changes[flag] = getattr(args, flag)
    if args.ema is not None:
        changes["ema_decay"] = args.ema
    if args.num_points:
        changes["num_points"] = pf.check_int(args.num_points, "--num-points", 1, MAX_NUM_POINTS)
    if args.num_layers:
        changes["num_layers"] = args.num_layers
    config = dataclasses.replace(TRAIN_PRESETS[args.preset], **changes)
    ds = load_dataset(args.data)
    train_set = ds.training_set("train")
    val_sets = {s: ds.training_set(k) for s, k in (("seen", "val"), ("unseen", "unseen")) if (ds.split == k).any()}
    out = Path(args.out)
    from fmlog.outputs import folder_lock, write_text

    with folder_lock(out):  # one trainer per folder: a second one into it is refused, naming this pid
        out.mkdir(parents=True, exist_ok=True)
        provenance = {"command": "fmlog " + " ".join(sys.argv[1:]) if sys.argv and "fmlog" in sys.argv[0] else
                      f"fmlog train {args.data} --model {args.model} --preset {args.preset} --seed {args.seed} "
                      f"--out {args.out}", "dataset": str(args.data), "dataset_hash": content_hash(ds),
                      "dataset_info": dataset_info(args.data),
                      "dataset_problems": {k: int((ds.split == k).sum()) for k in sorted(set(ds.split))},
                      "model": args.model, "train_config": config.to_dict(), "seed": args.seed, "git_revision": git_revision()}
        meta = {"command": "train", **provenance}
        t0 = time.perf_counter()
        with Recorder(out, name=f"train-{args.model}-{time.strftime('%Y%m%dT%H%M%S')}", metadata=meta) as rec:
            def on_epoch(epoch: int, metrics: dict) -> None:
                with rec.stage("epoch"):
                    rec.metrics("train", {"model": args.model, **metrics})

            result = train(args.model, train_set, val_sets, config, out, on_epoch=on_epoch,
                           provenance={k: provenance[k] for k in ("command", "dataset", "dataset_hash", "git_revision")})
        provenance["this_run_wall_s"] = time.perf_counter() - t0
        provenance["train_time_s"] = sum(h.get("epoch_time_s", 0.0) for h in result.history)  # all epochs, resumed ones too
        provenance["epochs_trained"] = len(result.history)
        provenance["final"] = result.history[-1] if result.history else {}
        write_text(out / "PROVENANCE.json", json.dumps(provenance, indent=2) + "\n")
        if args.ship:
            gate = _ship_gate(out, args.model, val_sets)
            if gate is not None:
                provenance["cloud_sensitivity"] = gate
            _ship(out, args.model, provenance, args.ship_to)
    json.dump({"model": args.model, "epochs": len(result.history), "time_s": round(result.time_s, 1),
               "final": provenance["final"], "out": str(out)}, sys.stdout, indent=2)
    print()
    return 0


def _ship_gate(out: Path, kind: str, val_sets: dict) -> dict | None:
    """FM: the best checkpoint's cloud-swap / noise-redraw ratio on the validation problems, printed
    on stderr; CheckpointError (nothing shipped) below the gate. None for the Transformer (no noise)."""
    from fmlog.seed import make_initializer
    from fmlog.seed.sensitivity import SHIP_MIN_SWAP_NOISE_RATIO, cases_from_training_set, ship_gate
    from fmlog.seed.train import BEST_DIR

    if kind != "fm":
        return None
    cases = [c for vs in val_sets.values() for c in cases_from_training_set(vs, per_env=6)]
    sens = ship_gate(make_initializer("fm-2", out / BEST_DIR), cases)
    print(f"ship gate: fm-2 cloud-swap / noise-redraw ratio {sens.swap_noise_ratio:.3f} on {len(cases)} validation "
          f"problems (>= {SHIP_MIN_SWAP_NOISE_RATIO} ships)", file=sys.stderr)
    return sens.summary()


def _ship(out: Path, kind: str, provenance: dict, root=None) -> Path:
    """Float16 weights + metadata (no optimizer state) of the best-validation epoch into
    ROOT/<kind>/ (default: fmlog/seed/checkpoints/<kind>/), with PROVENANCE.json."""
    from fmlog.errors import CheckpointError
    from fmlog.seed.checkpoint import load_checkpoint
    from fmlog.seed.train import BEST_DIR, SELECTION_RULE

    best = out / BEST_DIR
    if not (best / "checkpoint.json").exists():
        raise CheckpointError(f"{best}: no best-validation checkpoint to ship (the run has no seen validation "
                              f"split?); ship only what the selection rule '{SELECTION_RULE}' picked")
    ck = load_checkpoint(best, expect_kind=kind)
    provenance = {**provenance, "shipped_epoch": int(ck.meta["epoch"]), "selection": SELECTION_RULE,
                  "shipped_from": str(best)}
    dest = ship_destination(kind, root)
    stage = dest.with_name(f".{dest.name}.ship-{os.getpid()}-{uuid.uuid4().hex[:6]}")
    try:
        _write_shipped(stage, ck, provenance)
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
    empty, or a checkpoint folder (checkpoint.json and only checkpoint files), which --ship replaces."""
    from fmlog.errors import CheckpointError
    from fmlog.outputs import checked_out_path, shown
    from fmlog.seed.checkpoint import META_FILE, OPTIM_FILE, PROVENANCE_FILE, WEIGHTS_FILE
    from fmlog.seed.interface import CHECKPOINT_ROOT

    dest = checked_out_path((CHECKPOINT_ROOT if root is None else Path(root)) / kind, "--ship-to")
    if dest.exists():
        names = {p.name for p in dest.iterdir()} if dest.is_dir() else {"<a file>"}
        other = sorted(names - {META_FILE, WEIGHTS_FILE, OPTIM_FILE, PROVENANCE_FILE})
        if names and (META_FILE not in names or other):
            raise CheckpointError(f"--ship-to {shown(dest.parent)}: {shown(dest)} is not a checkpoint folder "
                                  f"(it holds {shown(', '.join(other or sorted(names)), 120)}); --ship replaces only "
                                  f"a checkpoint folder or an empty one")
    return dest


def _write_shipped(dest: Path, ck, provenance: dict) -> None:
    from fmlog.outputs import write_text
    from fmlog.seed.checkpoint import PROVENANCE_FILE, save_checkpoint

    save_checkpoint(dest, ck.model, ck.normalizer, train_config=ck.meta["train_config"], epoch=int(ck.meta["epoch"]),
                    history=ck.meta["history"], optimizer=None, weights_dtype="float16",
                    target_normalizer=ck.target_normalizer,
                    provenance={k: provenance[k] for k in ("command", "dataset", "dataset_hash", "git_revision",
                                                           "shipped_epoch", "selection")})
    write_text(dest / PROVENANCE_FILE, json.dumps(provenance, indent=2) + "\n")
