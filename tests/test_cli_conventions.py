"""The command line's conventions (fmlog.cli.conventions): --version, help with examples and a help text on
every flag, deprecated spellings that warn and still work, --json on every command."""

import argparse
import json

import pytest

from fmlog import __version__
from fmlog.cli import COMMANDS, build_parser, main


def _actions(name):
    parser = build_parser(name).commands[name]
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    parsers = [parser] + [p for s in subs for p in s.choices.values()]
    return [(p.prog, a) for p in parsers for a in p._actions if not isinstance(a, argparse._SubParsersAction)]


def test_version_and_top_level_help(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0 and capsys.readouterr().out.strip() == f"fmlog {__version__}"
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    assert "examples:" in out and "fmlog plan fmlog/scene/builtin/demo_problem.json" in out
    assert "console entry point" not in out  # no developer docstring


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_every_flag_has_help_and_every_command_json(name):
    actions = _actions(name)
    missing = [f"{prog} {a.option_strings or a.dest}" for prog, a in actions
               if a.help is None or (a.help != argparse.SUPPRESS and not a.help.strip())]
    assert not missing, missing
    progs = {prog for prog, _ in actions if not prog.endswith(" recordings")}
    with_json = {prog for prog, a in actions if "--json" in a.option_strings}
    assert progs <= with_json, progs - with_json
    typed = [a.help for _, a in actions if a.help and "(default " in a.help]
    assert not typed, typed  # defaults come from the formatter, not typed into help strings


def test_defaults_are_shown_by_the_formatter(capsys):
    with pytest.raises(SystemExit):
        main(["plan", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "number of seeds S (default: 10)" in out and "(default: None)" not in out
    assert "particles (default: 0)" in out  # a default of 0 is shown (0 == False must not hide it)


def test_deprecated_spellings_warn_and_still_work(capsys):
    parser = build_parser("eval")
    args = parser.parse_args(["eval", "--data", "D", "--inits", "fm-2", "--iters", "0,5", "--seeds", "3", "--out", "o"])
    from fmlog.cli.conventions import resolve_aliases

    resolve_aliases(parser.commands["eval"], args)
    assert (args.data, args.init, args.budgets, args.num_seeds) == ("D", "fm-2", "0,5", 3)
    err = capsys.readouterr().err
    for old, new in (("--data", "DATA"), ("--inits", "--init"), ("--iters", "--budgets"), ("--seeds", "--num-seeds")):
        assert f"warning: {old} is deprecated" in err and new in err



def test_session_commands_follow_the_same_scheme(capsys):
    from fmlog.cli.conventions import resolve_aliases

    for name, argv, want in (
            ("session", ["session", "P", "--num-seeds", "3", "--out", "o"], ("P", 3, "fm-2")),
            ("session", ["session", "--problem", "P", "--seeds", "3", "--out", "o"], ("P", 3, "fm-2")),
            ("sessions", ["sessions", "--seeds", "0..2", "--inits", "fm-2", "--new-seeds", "2", "--out", "o"],
             (None, 2, "fm-2"))):
        parser = build_parser(name)
        args = parser.parse_args(argv)
        resolve_aliases(parser.commands[name], args)
        assert (getattr(args, "problem", None), args.num_seeds, args.init) == want
    assert args.scenario_seeds == "0..2"
    err = capsys.readouterr().err
    for old in ("--problem", "--seeds", "--inits", "--new-seeds"):
        assert f"warning: {old} is deprecated" in err

@pytest.mark.parametrize("argv,message", [
    (["train", "--model", "fm", "--out", "o"], "required: DATA"),
    (["plan", "p.json", "--problem", "q.json", "--out", "o"], "PROBLEM given twice"),
])
def test_positional_given_twice_or_never_is_bad_input(argv, message, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2 and message in capsys.readouterr().err


def test_recordings_info_reads_a_recording(tmp_path, capsys):
    from fmlog.record import Recorder
    from fmlog.scene.types import Obstacle, Problem
    import numpy as np

    p = Problem(1, 5, (Obstacle("box", (2.0, 2.0, 0.1), (0.0, 0.0, -0.05), name="table"),), np.zeros(6), np.full(6, 0.5))
    with Recorder(tmp_path, "run", metadata={"command": "plan", "config": {"init": "fm-2"}}) as rec:
        with rec.set_problem(p.problem_id):
            rec.scene(p)
            rec.metrics("check", {"success": True})
    assert main(["recordings", "info", str(tmp_path), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    mcap = next(f for f in report["files"] if f["format"] == "mcap")
    assert mcap["problems"] == ["env1-seed5"] and mcap["config"] == {"init": "fm-2"}
    assert mcap["topics"]["/metrics"]["messages"] == 1 and mcap["run"]["command"] == "plan"
    assert mcap["run"]["git_revision"] and mcap["duration_s"] >= 0
    assert any(f["format"] == "rrd" and f["chunks"] > 0 for f in report["files"])
    assert main(["recordings", "info", str(tmp_path)]) == 0
    assert "problems   1: env1-seed5" in capsys.readouterr().out
