"""`fmlog eval recordings/<dataset>/ --splits seen,unseen --init ... --budgets 0,5,25,100 --out recordings/eval/<run>/
[--rrd all|failures|none]` (old spellings --data, --inits, --iters, --seeds warn and still work)."""

from __future__ import annotations

import json
import sys


# EvalConfig field -> the flag that sets it (the CLI names the flag in a ConfigError about the field)
FLAGS = {"EvalConfig.splits": "--splits", "EvalConfig.budgets": "--budgets", "EvalConfig.inits": "--init",
         "EvalConfig.num_seeds": "--num-seeds", "EvalConfig.max_per_split": "--max-per-split",
         "EvalConfig.limit_per_env": "--limit"}


def add_arguments(p) -> None:
    from fmlog.scene.types import SEEN_ENVS, UNSEEN_ENVS
    from fmlog.seed.registry import INITIALIZER_NAMES, NAMES_HELP

    from fmlog.cli.conventions import deprecated_alias, positional_with_alias

    positional_with_alias(p, "data", "--data", "DATA", "dataset folder written by `fmlog generate`")
    p.add_argument("--splits", default="seen,unseen",
                   help=f"seen (val of envs {','.join(map(str, SEEN_ENVS))}) and/or unseen (env {','.join(map(str, UNSEEN_ENVS))})")
    p.add_argument("--init", default=",".join(INITIALIZER_NAMES), help=f"comma list of {NAMES_HELP}")
    deprecated_alias(p, "--inits", "init", "--init")
    p.add_argument("--budgets", default="0,5,25,100", help="iteration budgets, read off one optimization per initializer")
    deprecated_alias(p, "--iters", "budgets", "--budgets")
    p.add_argument("--num-seeds", type=int, default=10, help="seeds per batched initializer")
    deprecated_alias(p, "--seeds", "num_seeds", "--num-seeds", type=int)
    p.add_argument("--limit", type=int, default=0, help="at most this many problems per env and split (0 = all)")
    p.add_argument("--max-per-split", type=int, default=0,
                   help="at most N problems per split, the first N by sha256(problem_id) (0 = all)")
    p.add_argument("--checkpoints", default=None, help="folder with fm/ and transformer/ (default: shipped)")
    p.add_argument("--out", required=True, help="evaluation folder, e.g. recordings/eval/<run>/")
    p.add_argument("--cameras", type=int, default=1,
                   help="views fused by the reconstruction, 1..6 (1 is the paper's setting)")
    p.add_argument("--workers", type=int, default=1, help="worker processes (or Ray actors)")
    p.add_argument("--compile", action="store_true",
                   help="torch.compile the optimizer (~1.8x per plan on CPU after a warm-up of about a minute per "
                        "worker, cached on disk; results equal within float tolerance, not bit for bit)")
    from fmlog.cli.batch_flags import add_backend_arguments, add_rrd_argument

    add_backend_arguments(p)
    add_rrd_argument(p, "failures: the problems some initializer fails at the largest budget")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (nor its live success summary)")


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

    pf.check_int(args.num_seeds, "--num-seeds", 1, pf.MAX_SEEDS)
    pf.check_int(args.workers, "--workers", 1, pf.MAX_WORKERS)
    pf.check_int(args.cameras, "--cameras", 1, 6)
    for budget in _ints(args.budgets, "--budgets"):
        pf.check_int(budget, "--budgets", 0, pf.MAX_ITERATIONS)
    pf.check_int(args.limit, "--limit", 0, pf.MAX_PROBLEMS_PER_ENV)
    pf.check_int(args.max_per_split, "--max-per-split", 0, pf.MAX_PROBLEMS_PER_ENV)
    pf.check_checkpoint_dir(args.checkpoints)
    check_out_dir(args.out)
    config = EvalConfig(inits=tuple(x.strip() for x in args.init.split(",") if x.strip()),
                        budgets=_ints(args.budgets, "--budgets"), splits=tuple(x.strip() for x in args.splits.split(",")),
                        num_seeds=args.num_seeds, limit_per_env=args.limit, max_per_split=args.max_per_split,
                        checkpoint_dir=args.checkpoints, render=dataset_render(args.data), cameras=args.cameras,
                        compile=args.compile)
    report = evaluate_folder(args.data, config, args.out, workers=args.workers, progress=not args.no_progress,
                             backend=args.backend, address=args.address, rrd=args.rrd,
                             notify=lambda line: print(line, file=sys.stderr))
    json.dump({k: v for k, v in report.items() if k != "config"}, sys.stdout, indent=2)
    print()
    print(f"tables: fmlog tables {args.out}", file=sys.stderr)
    return 0
