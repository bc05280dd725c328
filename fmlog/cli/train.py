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
import sys


MAX_NUM_POINTS = 4_096  # cloud points the encoder sees (the paper's model takes 1,024)


def add_arguments(p) -> None:
    from fmlog.cli.conventions import positional_with_alias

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
    p.add_argument("--ship-gate", type=float, default=None, metavar="R",
                   help="with --ship: the least FM cloud-swap / noise-redraw ratio that ships (default: "
                        "fmlog.seed.sensitivity.SHIP_MIN_SWAP_NOISE_RATIO, 0.5); 0 ships whatever it measures, "
                        "and the provenance says so")
    p.add_argument("--ship-guidance", type=float, default=None, metavar="W",
                   help="with --ship (FM trained with --cloud-dropout): the classifier-free guidance weight the "
                        "shipped fm-K samples with by default (fm-K-g1 still samples without); the gate measures it")
    p.add_argument("--ship-to", default=None, metavar="ROOT",
                   help="with --ship: install into ROOT/<model>/ instead of the package's checkpoint folder")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args) -> int:
    from fmlog.errors import ConfigError
    from fmlog.batch.train import train_folder
    from fmlog.seed.train import TRAIN_PRESETS

    if args.preset not in TRAIN_PRESETS:
        raise ConfigError(f"--preset {args.preset!r}: allowed {sorted(TRAIN_PRESETS)}")
    if args.ship_to is not None and not args.ship:
        raise ConfigError(f"--ship-to {args.ship_to}: needs --ship")
    if args.ship_gate is not None and not (args.ship and 0.0 <= args.ship_gate <= 10.0):
        raise ConfigError(f"--ship-gate {args.ship_gate}: needs --ship and a ratio in [0, 10]")
    if args.ship_guidance is not None and not (args.ship and args.model == "fm" and 0.0 <= args.ship_guidance <= 20.0):
        raise ConfigError(f"--ship-guidance {args.ship_guidance}: needs --ship, --model fm and a weight in [0, 20]")
    from fmlog.cli import preflight as pf
    from fmlog.cli.out_paths import check_out_dir

    if args.epochs is not None:
        pf.check_int(args.epochs, "--epochs", 1, pf.MAX_EPOCHS)
    pf.check_seed(args.seed)
    if args.device is not None:
        pf.check_device(args.device)
    check_out_dir(args.out)
    if args.ship_to is not None:
        check_out_dir(args.ship_to, "--ship-to")
    if args.ship:
        from fmlog.seed.ship import ship_destination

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
    command = ("fmlog " + " ".join(sys.argv[1:]) if sys.argv and "fmlog" in sys.argv[0] else
               f"fmlog train --data {args.data} --model {args.model} --preset {args.preset} --seed {args.seed} "
               f"--out {args.out}")
    result = train_folder(args.data, args.model, config, args.out, command=command, ship=args.ship,
                          ship_to=args.ship_to, ship_gate=args.ship_gate, ship_guidance=args.ship_guidance, notify=lambda line: print(line, file=sys.stderr))
    json.dump(result, sys.stdout, indent=2)
    print()
    return 0
