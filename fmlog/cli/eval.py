"""`fmlog eval --data recordings/<dataset>/ --splits seen,unseen --inits ... --iters 0,5,25,100 --out recordings/eval/<run>/
[--rrd all|failures|none]`."""

from __future__ import annotations

import json
import sys


# EvalConfig field -> the flag that sets it (the CLI names the flag in a ConfigError about the field)
FLAGS = {"EvalConfig.splits": "--splits", "EvalConfig.budgets": "--iters", "EvalConfig.inits": "--inits",
         "EvalConfig.num_seeds": "--seeds", "EvalConfig.max_per_split": "--max-per-split",
         "EvalConfig.limit_per_env": "--limit"}


def add_arguments(p) -> None:
    from fmlog.scene.types import SEEN_ENVS, UNSEEN_ENVS
    from fmlog.seed.registry import INITIALIZER_NAMES, NAMES_HELP

    p.add_argument("--data", required=True, help="dataset folder written by `fmlog generate`")
    p.add_argument("--splits", default="seen,unseen",
                   help=f"seen (val of envs {','.join(map(str, SEEN_ENVS))}) and/or unseen (env {','.join(map(str, UNSEEN_ENVS))})")
    p.add_argument("--inits", default=",".join(INITIALIZER_NAMES),
                   help=f"comma list of {NAMES_HELP} (default {','.join(INITIALIZER_NAMES)})")
    p.add_argument("--iters", default="0,5,25,100", help="iteration budgets, read off one run (default 0,5,25,100)")
    p.add_argument("--seeds", type=int, default=10, help="seeds per batched initializer (default 10)")
    p.add_argument("--limit", type=int, default=0, help="at most this many problems per env and split (0 = all)")
    p.add_argument("--max-per-split", type=int, default=0,
                   help="at most N problems per split, the first N by sha256(problem_id) (0 = all)")
    p.add_argument("--checkpoints", default=None, help="folder with fm/ and transformer/ (default: shipped)")
    p.add_argument("--out", required=True, help="evaluation folder, e.g. recordings/eval/<run>/")
    p.add_argument("--cameras", type=int, default=1,
                   help="views fused by the reconstruction, 1..6 (default 1, the paper's setting)")
    p.add_argument("--workers", type=int, default=1)
    from fmlog.cli.generate import add_backend_arguments, add_rrd_argument

    add_backend_arguments(p)
    add_rrd_argument(p, "failures: the problems some initializer fails at the largest budget")
    p.add_argument("--no-progress", action="store_true")


def _ints(text: str, flag: str) -> tuple[int, ...]:
    from fmlog.errors import ConfigError

    try:
        return tuple(sorted({int(x) for x in text.split(",") if x.strip()}))
    except ValueError:
        raise ConfigError(f"{flag} {text!r}: expected comma-separated integers like 0,5,25,100") from None


def used_checkpoints(config) -> dict:
    """{model kind: checkpoint_provenance} of the checkpoints the configured learned initializers load."""
    from fmlog.seed.checkpoint import checkpoint_provenance
    from fmlog.seed.interface import checkpoint_folder

    kinds = {"fm" if i.startswith("fm-") else "transformer" for i in config.inits if i.startswith(("fm-", "transformer"))}
    return {k: checkpoint_provenance(checkpoint_folder(k, config.checkpoint_dir)) for k in sorted(kinds)}


def _pathless(v):
    """Checkpoint summaries without their folder path (the same checkpoint may be named from elsewhere)."""
    return {k: {kk: vv for kk, vv in s.items() if kk != "path"} for k, s in v.items()} if isinstance(v, dict) else v


def check_resume(out_dir, meta: dict) -> None:
    """ConfigError if `out_dir` already holds eval recordings made from another dataset (content
    hash) or other checkpoints: their rows would mix into one table."""
    from pathlib import Path

    from fmlog.errors import ConfigError
    from fmlog.record.read import command_metadata

    if not Path(out_dir).exists():
        return
    for path, old in command_metadata(out_dir, "eval"):
        for key in ("dataset_hash", "checkpoints"):
            if key in old and _pathless(old[key]) != _pathless(meta[key]):
                raise ConfigError(f"{path}: recorded {key} {json.dumps(old[key])[:200]} differs from this run's "
                                  f"{json.dumps(meta[key])[:200]}; evaluate into another --out")


def run(args) -> int:
    from fmlog.errors import ConfigError
    from fmlog.batch.dataset import content_hash, dataset_info, load_dataset
    from fmlog.batch.eval import SUBSET_RULE, EvalConfig, evaluate
    from fmlog.render import RenderConfig

    from fmlog.cli import preflight as pf
    from fmlog.plan.run_dir import check_out_dir

    pf.check_int(args.seeds, "--seeds", 1, pf.MAX_SEEDS)
    pf.check_int(args.workers, "--workers", 1, pf.MAX_WORKERS)
    pf.check_int(args.cameras, "--cameras", 1, 6)
    for budget in _ints(args.iters, "--iters"):
        pf.check_int(budget, "--iters", 0, pf.MAX_ITERATIONS)
    pf.check_int(args.limit, "--limit", 0, pf.MAX_PROBLEMS_PER_ENV)
    pf.check_int(args.max_per_split, "--max-per-split", 0, pf.MAX_PROBLEMS_PER_ENV)
    pf.check_checkpoint_dir(args.checkpoints)
    check_out_dir(args.out)
    info = dataset_info(args.data)
    r = info.get("preset", {}).get("render", {})
    render = RenderConfig(width=int(r.get("width", 160)), height=int(r.get("height", 120)), num_cameras=1)
    config = EvalConfig(inits=tuple(x.strip() for x in args.inits.split(",") if x.strip()),
                        budgets=_ints(args.iters, "--iters"), splits=tuple(x.strip() for x in args.splits.split(",")),
                        num_seeds=args.seeds, limit_per_env=args.limit, max_per_split=args.max_per_split,
                        checkpoint_dir=args.checkpoints, render=render, cameras=args.cameras)
    from fmlog.batch.eval import load_initializers

    load_initializers(config)  # fail fast (unknown initializer, missing checkpoint) before any worker starts
    ds = load_dataset(args.data)
    meta = {"command": "eval", "data": str(args.data), "dataset": info, "dataset_hash": content_hash(ds),
            "checkpoints": used_checkpoints(config), "subset_rule": SUBSET_RULE if config.max_per_split else "all"}
    check_resume(args.out, meta)
    if args.address is not None and args.backend != "ray":
        raise ConfigError(f"--address {args.address!r} needs --backend ray")
    from fmlog.cli.generate import rrd_resume_note

    note = rrd_resume_note(args.out, "eval", args.rrd)
    if note:
        print(note, file=sys.stderr)
    report = evaluate(ds, config, args.out, workers=args.workers, progress=not args.no_progress, metadata=meta,
                      backend=args.backend, address=args.address, rrd=args.rrd)
    json.dump({k: v for k, v in report.items() if k != "config"}, sys.stdout, indent=2)
    print()
    print(f"tables: fmlog tables {args.out}", file=sys.stderr)
    return 0
