"""`fmlog <command>`: the console entry point.

Each command lives in the stage (or pipeline) module that owns it, as a module exposing
`add_arguments(parser)` and `run(args) -> int` (and, optionally, `FLAGS`: config field -> flag, so
an error about `PlanConfig.num_seeds` also names `--seeds`). This file only dispatches, imports
lazily (so `fmlog --help` stays fast), and turns an `FmlogError` into one clear line and exit code 2.
`python -m fmlog` runs the same `main` (fmlog/__main__.py).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from fmlog.errors import FmlogError

# command -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "scene": ("fmlog.scene.command", "sample one planning problem of a scene family to JSON"),
    "check": ("fmlog.check.command", "ground-truth feasibility of a trajectory (python-fcl)"),
    "plan": ("fmlog.pipeline.plan_command", "render -> segment -> reconstruct -> seed -> optimize -> check, recorded"),
    "replay": ("fmlog.pipeline.replay_command", "re-run a recorded plan from its inputs and compare"),
    "generate": ("fmlog.pipeline.generate_command", "expert dataset as recordings (resumable, parallel)"),
    "dataset": ("fmlog.pipeline.dataset_command", "extract a dataset folder of recordings to Parquet"),
    "train": ("fmlog.pipeline.train_command", "train the fm or transformer initializer from recordings"),
    "eval": ("fmlog.pipeline.eval_command", "plan every validation problem with every initializer, recorded"),
    "tables": ("fmlog.analyze.command", "success-rate and planning-time tables from eval recordings"),
    "recordings": ("fmlog.record.command", "verify or salvage recordings"),
    "demo": ("fmlog.pipeline.demo_command", "the README's main job on the shipped checkpoints"),
    "session": ("fmlog.session.command", "one closed-loop replanning session among moving obstacles, recorded"),
    "sessions": ("fmlog.session.batch_command", "scenarios x seeds x initializers of sessions as shards (parallel)"),
}


def build_parser(selected: str | None = None) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="fmlog", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if name == selected:
            importlib.import_module(module).add_arguments(p)
    return parser


def flag_of(module, err: FmlogError) -> str:
    """"--seeds: " when `err` is a ConfigError about a config field the command maps to a flag
    (the command module's `FLAGS`: {"PlanConfig.num_seeds": "--seeds", ...}), else ""."""
    flag = getattr(module, "FLAGS", {}).get(getattr(err, "field", None))
    return f"{flag}: " if flag else ""


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    selected = next((a for a in argv if not a.startswith("-")), None)
    selected = selected if selected in COMMANDS else None
    parser = build_parser(selected)
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    module = importlib.import_module(COMMANDS[args.command][0])
    try:
        return int(module.run(args) or 0)
    except FmlogError as err:
        print(_one_line(f"fmlog {args.command}: error: {flag_of(module, err)}{err}"), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"fmlog {args.command}: interrupted", file=sys.stderr)
        return 130
    except OSError as err:  # a path given on the command line that cannot be read or written
        where = f"{err.filename}: " if err.filename else ""
        print(_one_line(f"fmlog {args.command}: error: {where}{err.strerror or err}"), file=sys.stderr)
        return 2


MAX_LINE = 1_000  # characters of an error line; each quoted value is already cut to ~200 (`fmlog.outputs.shown`)


def _one_line(text: str) -> str:
    """An error as one line of at most MAX_LINE characters (newlines and lone surrogates escaped)."""
    text = text.replace("\r", "\\r").replace("\n", "\\n").encode("utf-8", "backslashreplace").decode("utf-8")
    return text if len(text) <= MAX_LINE else f"{text[:MAX_LINE - 40]}... ({len(text):,} characters in all)"


if __name__ == "__main__":
    sys.exit(main())
