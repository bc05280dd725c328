"""`fmlog generate --env 1..7 --problems N --seed S --out recordings/<dataset>/ --workers W --preset paper|cpu|smoke
[--backend ray [--address ADDR]] [--rrd all|failures|none]`."""

from __future__ import annotations

import dataclasses
import json
import sys

from fmlog.errors import ConfigError
from fmlog.scene.types import ENV_IDS


# config field -> the flag that sets it (the CLI names the flag in a ConfigError about the field)
FLAGS = {"GeneratePreset.name": "--preset", "GeneratePreset.goal_kind": "--goal-kind"}


def parse_envs(text: str) -> list[int]:
    """"3", "1..7", "1-6", "1,2,7" -> sorted env ids; each must be in 1..7."""
    envs: set[int] = set()
    for part in text.split(","):
        part = part.strip()
        for sep in ("..", "-"):
            if sep in part:
                a, b = part.split(sep, 1)
                break
        else:
            a = b = part
        a, b = a.strip(), b.strip()
        if not (a.isascii() and a.isdigit() and b.isascii() and b.isdigit()):
            raise ConfigError(f"--env {_shown(text)}: expected a family 1..7, a range like 1..7 or a list like 1,2,7")
        if len(a) > 3 or len(b) > 3 or not {int(a), int(b)} <= set(ENV_IDS):  # bounds first, then the range
            raise ConfigError(f"--env {_shown(text)}: families are {ENV_IDS[0]}..{ENV_IDS[-1]}")
        envs.update(range(int(a), int(b) + 1))
    if not envs:
        raise ConfigError(f"--env {_shown(text)}: families are {ENV_IDS[0]}..{ENV_IDS[-1]}")
    return sorted(envs)


def _shown(text: str) -> str:
    from fmlog.outputs import shown

    return shown(repr(text))


def add_arguments(p) -> None:
    p.add_argument("--env", default="1..7", help="family, range or list")
    p.add_argument("--preset", default="cpu", help="smoke, cpu or paper")
    p.add_argument("--problems", type=int, default=None,
                   help="kept problems per env (overrides the preset's per-env count, env 7 included)")
    p.add_argument("--seed", type=int, default=0, help="first problem seed of every env")
    p.add_argument("--out", required=True, help="dataset folder, e.g. recordings/<dataset>/")
    p.add_argument("--goal-kind", default="joint",
                   help="joint or pose: goals as tool poses in the families' target regions (shelf "
                        "cell with an approach direction, drawer, bin, ...), goal_rad = the sampler's IK pick")
    p.add_argument("--workers", type=int, default=1, help="worker processes (or Ray actors)")
    from fmlog.cli.batch_flags import add_backend_arguments, add_rrd_argument

    add_backend_arguments(p)
    add_rrd_argument(p, "failures: the problems not kept (expert failed, infeasible or perception failed)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args) -> int:
    from fmlog.batch.generate import generate_folder
    from fmlog.batch.presets import generate_preset
    from fmlog.cli import preflight as pf
    from fmlog.cli.out_paths import check_out_dir

    envs = parse_envs(args.env)
    preset = generate_preset(args.preset)
    if args.problems is not None:
        pf.check_int(args.problems, "--problems", 1, pf.MAX_PROBLEMS_PER_ENV)
        preset = dataclasses.replace(preset, seen_per_env=args.problems, unseen=args.problems)
    preset = dataclasses.replace(preset, goal_kind=args.goal_kind)
    pf.check_int(args.workers, "--workers", 1, pf.MAX_WORKERS)
    pf.check_seed(args.seed)
    out = check_out_dir(args.out)
    meta = {"command": "generate", "preset": dataclasses.asdict(preset), "envs": envs, "base_seed": args.seed}
    summary = generate_folder(envs, preset, out, base_seed=args.seed, workers=args.workers,
                              progress=not args.no_progress, metadata=meta, backend=args.backend,
                              address=args.address, rrd=args.rrd, notify=lambda line: print(line, file=sys.stderr))
    json.dump(summary, sys.stdout, indent=2)
    print()
    return 0
