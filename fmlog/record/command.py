"""`fmlog recordings verify DIR | salvage FILE [--out OUT]`: check and repair recordings."""

from __future__ import annotations

import json


def add_arguments(parser) -> None:
    sub = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    v = sub.add_parser("verify", help="state of every .mcap/.rrd in DIR (ok, truncated, corrupt, unfinished)")
    v.add_argument("dir")
    v.add_argument("--json", action="store_true", help="print only the JSON dict")
    s = sub.add_parser("salvage", help="write a valid, indexed copy of what FILE still holds")
    s.add_argument("file")
    s.add_argument("--out", default=None, help="output .mcap (default: <name>.salvaged.mcap next to FILE)")


def _describe(st) -> str:
    if st.state in ("truncated", "unfinished") and st.lost_bytes:
        return f"{st.state} ({st.messages} messages readable, ~{st.lost_estimate} lost)"
    if st.state == "ok" and st.messages:
        return f"ok ({st.messages} messages)"
    return st.state + (f" ({st.detail})" if st.detail and st.state != "ok" else "")


def run(args) -> int:
    from fmlog.record import repair

    if args.action == "salvage":
        st = repair.salvage(args.file, args.out)
        print(f"{args.file}: {_describe(st)}; {st.detail}")
        return 0
    states = repair.verify(args.dir)
    report = {"dir": args.dir, "files": [s.as_dict() for s in states]}
    if not args.json:
        width = max([len(s.path) for s in states] + [4])
        print(f"{'file':<{width}}  state")
        for s in states:
            print(f"{s.path:<{width}}  {_describe(s)}")
    print(json.dumps(report, indent=None if not args.json else 2))
    return 0
