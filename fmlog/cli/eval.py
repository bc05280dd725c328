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
    from fmlog.cli.batch_flags import add_backend_arguments, add_rrd_argument

    add_backend_arguments(p)
    add_rrd_argument(p, "failures: the problems some initializer fails at the largest budget")
    p.add_argument("--no-progress", action="store_true")


def _ints(text: str, flag: str) -> tuple[int, ...]:
    from fmlog.errors import ConfigError

    try:
        return tuple(sorted({int(x) for x in text.split(",") if x.strip()}))
    except ValueError:
        raise ConfigError(f"{flag} {text!r}: expected comma-separated integers like 0,5,25,100") from None


def run(args) -> int:
    from fmlog.batch.dataset import dataset_render
    from fmlog.batch.eval import EvalConfig, evaluate_folder
    from fmlog.cli import preflight as pf
    from fmlog.cli.out_paths import check_out_dir

    pf.check_int(args.seeds, "--seeds", 1, pf.MAX_SEEDS)
    pf.check_int(args.workers, "--workers", 1, pf.MAX_WORKERS)
    pf.check_int(args.cameras, "--cameras", 1, 6)
    for budget in _ints(args.iters, "--iters"):
        pf.check_int(budget, "--iters", 0, pf.MAX_ITERATIONS)
    pf.check_int(args.limit, "--limit", 0, pf.MAX_PROBLEMS_PER_ENV)
    pf.check_int(args.max_per_split, "--max-per-split", 0, pf.MAX_PROBLEMS_PER_ENV)
    pf.check_checkpoint_dir(args.checkpoints)
    check_out_dir(args.out)
    config = EvalConfig(inits=tuple(x.strip() for x in args.inits.split(",") if x.strip()),
                        budgets=_ints(args.iters, "--iters"), splits=tuple(x.strip() for x in args.splits.split(",")),
                        num_seeds=args.seeds, limit_per_env=args.limit, max_per_split=args.max_per_split,
                        checkpoint_dir=args.checkpoints, render=dataset_render(args.data), cameras=args.cameras)
    report = evaluate_folder(args.data, config, args.out, workers=args.workers, progress=not args.no_progress,
                             backend=args.backend, address=args.address, rrd=args.rrd,
                             notify=lambda line: print(line, file=sys.stderr))
    json.dump({k: v for k, v in report.items() if k != "config"}, sys.stdout, indent=2)
    print()
    print(f"tables: fmlog tables {args.out}", file=sys.stderr)
    return 0
