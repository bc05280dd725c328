"""`fmlog <command>`: the console entry point.

Each command is a module `fmlog.cli.<command>` exposing `add_arguments(parser)` and
`run(args) -> int`, which parses, checks and calls one library function (and, optionally, `FLAGS`: config field -> flag, so
an error about `PlanConfig.num_seeds` also names `--num-seeds`). The conventions every command
follows (help with defaults, one naming scheme, deprecated spellings, `--json`) are in
`fmlog.cli.conventions`; this file adds `--version`, the examples and `--json` to every command. This file only dispatches, imports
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
    "scene": ("fmlog.cli.scene", "sample one planning problem of a scene family to JSON"),
    "check": ("fmlog.cli.check", "ground-truth feasibility of a trajectory (python-fcl)"),
    "plan": ("fmlog.cli.plan", "render -> segment -> reconstruct -> seed -> optimize -> check, recorded"),
    "replay": ("fmlog.cli.replay", "re-run a recorded plan from its inputs and compare"),
    "generate": ("fmlog.cli.generate", "expert dataset as recordings (resumable, parallel)"),
    "dataset": ("fmlog.cli.dataset", "extract a dataset folder of recordings to Parquet"),
    "train": ("fmlog.cli.train", "train the fm or transformer initializer from recordings"),
    "eval": ("fmlog.cli.eval", "plan every validation problem with every initializer, recorded"),
    "tables": ("fmlog.cli.tables", "success-rate and planning-time tables from eval (or sessions) recordings"),
    "recordings": ("fmlog.cli.recordings", "inspect (info), verify or salvage recordings"),
    "demo": ("fmlog.cli.demo", "plan the built-in scene with fm-2 and linear-batch (what `make demo` runs)"),
    "session": ("fmlog.cli.session", "one closed-loop replanning session among moving obstacles, recorded"),
    "sessions": ("fmlog.cli.sessions", "scenarios x seeds x initializers of sessions as shards (parallel)"),
}


DESCRIPTION = """\
Motion planning for a UR5e in clutter: a point-cloud-conditioned Flow Matching model seeds a batched
trajectory optimizer; every stage is recorded to MCAP (Foxglove) and Rerun (.rrd)."""

EPILOG = """\
examples:
  fmlog demo                                            plan the built-in scene with fm-2 and linear-batch
  fmlog plan fmlog/scene/builtin/demo_problem.json --init fm-2 --out recordings/run1
  rerun recordings/run1/run.rrd                         watch the robot move along its plan
  fmlog recordings info recordings/run1                 topics, message counts, time span, config
  fmlog scene --env 3 --seed 7 --out p.json             sample a problem (families 1-7)
  fmlog generate --env 1..7 --preset smoke --out recordings/data
  fmlog train recordings/data --model fm --preset tiny --out recordings/train/fm
  fmlog eval recordings/data --max-per-split 20 --out recordings/eval/run1
  fmlog tables recordings/eval/run1                     success tables with Wilson intervals

`fmlog COMMAND --help` shows a command's flags and their defaults. Docs: README.md and docs/."""


def build_parser(selected: str | None = None) -> argparse.ArgumentParser:
    from fmlog import __version__
    from fmlog.cli.conventions import HelpFormatter, add_json

    parser = argparse.ArgumentParser(prog="fmlog", description=DESCRIPTION, epilog=EPILOG, formatter_class=HelpFormatter)
    parser.add_argument("--version", action="version", version=f"fmlog {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    parser.commands = {}  # name -> its subparser (argparse keeps no public map)
    for name, (module, help_text) in COMMANDS.items():
        p = parser.commands[name] = sub.add_parser(name, help=help_text, description=help_text,
                                                   formatter_class=HelpFormatter)
        if name == selected:
            mod = importlib.import_module(module)
            mod.add_arguments(p)
            if getattr(mod, "JSON", True):  # a module with JSON = False adds --json per action itself
                add_json(p)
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
    from fmlog.cli.conventions import resolve_aliases

    resolve_aliases(parser.commands[args.command], args)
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
