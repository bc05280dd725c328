"""`fmlog recordings info PATH | verify TARGET | salvage TARGET [--out OUT]`: inspect, check and repair recordings.

`info` (`fmlog.record.info`): problems, topics and message counts, time span, config and revision.

Exit codes: 0 = every file complete (verify) / a copy was written or none was needed (salvage);
3 = some file truncated or unfinished, none corrupt (verify); 4 = some file corrupt (verify) /
nothing recoverable from some file (salvage); 2 = bad input (no such folder, no recordings).
"""

from __future__ import annotations

import json

JSON = False  # --json belongs to each action (fmlog.cli adds it to the other commands)


def add_arguments(parser) -> None:
    from fmlog.cli.conventions import HelpFormatter, add_json

    sub = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    i = sub.add_parser("info", formatter_class=HelpFormatter,
                       help="what a recording holds: problems, topics and message counts, time span, config, revision",
                       description="what a recording holds (like mcap info / rerun rrd stats): problems, topics "
                                   "and message counts, time span, config and git revision")
    i.add_argument("target", metavar="PATH", help="a recording file or a folder of them")
    add_json(i, "the report")
    v = sub.add_parser("verify", formatter_class=HelpFormatter, help="decode every .mcap/.rrd under TARGET: complete, truncated, corrupt or "
                                      "unfinished, with readable and lost counts (exit 0 only if all complete; "
                                      "3 truncated/unfinished; 4 corrupt)")
    v.add_argument("target", metavar="TARGET", help="a recording file or a folder of them")
    add_json(v, "the report")
    s = sub.add_parser("salvage", formatter_class=HelpFormatter, help="write every intact message of a damaged recording to X.salvaged.mcap "
                                       "(.rrd: X.salvaged.rrd), which readers and replay then use in its place "
                                       "(exit 4 if nothing was recoverable)")
    s.add_argument("target", metavar="TARGET", help="a recording file, or a folder: every damaged recording in it")
    s.add_argument("--out", default=None, help="a new output file for a single TARGET (never an existing file or a "
                                               "link; default: X.salvaged.<fmt> beside it, replacing an earlier copy)")
    add_json(s, "what was kept and lost")


def run(args) -> int:
    from fmlog.record import repair

    if args.action == "info":
        from fmlog.record.info import recordings_info

        infos = recordings_info(args.target)
        if args.json:
            print(json.dumps({"target": args.target, "files": [i.as_dict() for i in infos]}, indent=2, default=str))
        else:
            print("\n\n".join(i.describe() for i in infos))
        return 0
    if args.action == "salvage":
        if args.out is not None:
            _check_new_file(args.out)
        results = repair.salvage(args.target, args.out)
        if args.json:
            print(json.dumps([{"source": r.source.as_dict(), "out": str(r.out) if r.out else None,
                               "describe": r.describe()} for r in results], indent=2, default=str))
        for r in results:
            if not args.json:
                print(r.describe())
        nothing = any(not r.out and r.source.state != "complete" for r in results)
        return repair.EXIT_CORRUPT if nothing else repair.EXIT_OK
    states = repair.verify(args.target)
    report = {"target": args.target, "exit_code": repair.exit_code(states), "files": [s.as_dict() for s in states]}
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        width = max(len(s.path) for s in states)
        print(f"{'file':<{width}}  state")
        for s in states:
            print(f"{s.path:<{width}}  {s.describe()}")
    return report["exit_code"]


def _check_new_file(path) -> None:
    """salvage --out: a new file (not an existing one, not a link), in a folder that exists."""
    from pathlib import Path

    from fmlog.errors import RecordingError
    from fmlog.outputs import checked_out_path, shown

    out = checked_out_path(path)
    if out.exists() and not out.is_dir():
        raise RecordingError(f"--out {shown(out)}: exists; salvage --out writes a new file and replaces nothing "
                             f"(give another name, or leave --out out to write X.salvaged.<fmt> beside the source)")
    if not Path(out).parent.is_dir():
        raise RecordingError(f"--out {shown(out)}: folder {shown(out.parent)} does not exist")
