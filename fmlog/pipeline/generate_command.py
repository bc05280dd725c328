"""`fmlog generate --env 1..7 --problems N --seed S --out recordings/<dataset>/ --workers W --preset paper|cpu|smoke
[--backend ray [--address ADDR]] [--rrd all|failures|none]`."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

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
    add_backend_arguments(p)
    add_rrd_argument(p, "failures: the problems not kept (expert failed, infeasible or perception failed)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def add_rrd_argument(p, failures: str) -> None:
    """--rrd all|failures|none (shared by generate and eval; `failures` says what fails there)."""
    from fmlog.record.rrd_filter import RRD_CHOICES, RRD_HELP

    p.add_argument("--rrd", default="all", choices=RRD_CHOICES, help=f"{RRD_HELP}; {failures}")


def rrd_resume_note(out, command: str, rrd: str) -> str | None:
    """A line for stderr when `out` already holds `command` shards recorded with another --rrd: a resume
    works (the MCAP holds every problem whatever the choice; each shard's metadata says its own), but the
    folder's .rrd files then follow more than one rule."""
    from fmlog.record.read import command_metadata

    if not Path(out).exists():
        return None
    old = sorted({str(meta.get("rrd", "all")) for _, meta in command_metadata(out, command)} - {rrd})
    if not old:
        return None
    return (f"note: {out} holds shards recorded with --rrd {', '.join(old)}; the shards of this run use --rrd {rrd} "
            "(the MCAP holds every problem either way)")


def add_backend_arguments(p) -> None:
    """--backend local|ray and --address (shared by generate and eval)."""
    p.add_argument("--backend", default="local", choices=("local", "ray"),
                   help="local worker processes or Ray actors")
    p.add_argument("--address", default=None,
                   help="Ray cluster to join (host:6379, ray://host:10001 or auto); default: a local Ray instance "
                        "of --workers CPUs")


def run(args) -> int:
    from fmlog.pipeline.generate import DATASET_FILE, generate
    from fmlog.pipeline.presets import generate_preset
    from fmlog.pipeline.run_dir import write_json

    from fmlog.pipeline import preflight as pf
    from fmlog.pipeline.run_dir import check_out_dir

    envs = parse_envs(args.env)
    preset = generate_preset(args.preset)
    if args.problems is not None:
        pf.check_int(args.problems, "--problems", 1, pf.MAX_PROBLEMS_PER_ENV)
        preset = dataclasses.replace(preset, seen_per_env=args.problems, unseen=args.problems)
    preset = dataclasses.replace(preset, goal_kind=args.goal_kind)
    pf.check_int(args.workers, "--workers", 1, pf.MAX_WORKERS)
    pf.check_seed(args.seed)
    out = check_out_dir(args.out)
    if args.address is not None and args.backend != "ray":
        raise ConfigError(f"--address {args.address!r} needs --backend ray")
    from fmlog.outputs import folder_lock
    from fmlog.pipeline.dataset import dataset_info

    with folder_lock(out):  # one writer per dataset folder: a second generate into it is refused, naming this pid
        out.mkdir(parents=True, exist_ok=True)
        meta = {"command": "generate", "preset": dataclasses.asdict(preset), "envs": envs, "base_seed": args.seed}
        info = out / DATASET_FILE
        if info.exists():
            old = dataset_info(out).get("preset")
            old = old if isinstance(old, dict) else {}
            if old.get("name") != preset.name:
                raise ConfigError(f"{info}: this folder holds preset {_shown(old.get('name'))}, "
                                  f"not {preset.name!r}; use another --out or the same preset")
            if old.get("goal_kind", "joint") != preset.goal_kind:
                raise ConfigError(f"{info}: this folder holds {_shown(old.get('goal_kind', 'joint'))} goals, "
                                  f"not {preset.goal_kind}; use another --out or the same --goal-kind")
        write_json(info, meta)
        note = rrd_resume_note(out, "generate", args.rrd)
        if note:
            print(note, file=sys.stderr)
        report = generate(envs, preset, out, base_seed=args.seed, workers=args.workers,
                          progress=not args.no_progress, metadata=meta, backend=args.backend, address=args.address,
                          rrd=args.rrd)
    summary = report.summary()
    if summary["kept"]:
        from fmlog.pipeline.dataset import content_hash, load_dataset

        summary["content_hash"] = content_hash(load_dataset(out))  # what training and evaluation record
    json.dump(summary, sys.stdout, indent=2)
    print()
    return 0
