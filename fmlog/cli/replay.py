"""`fmlog replay recordings/<run>/ [--view]`: re-run a recorded plan and report whether it is identical."""

from __future__ import annotations

import json
import sys


def add_arguments(p) -> None:
    p.add_argument("run_dir", metavar="RUN_DIR", help="a folder written by `fmlog plan --out` (or fmlog.Plan.save), or by `fmlog session --out` (the session is re-run)")
    p.add_argument("--view", action="store_true", help="open the run's .rrd in the Rerun viewer afterwards")


def run(args) -> int:
    from fmlog.plan.replay import replay
    from fmlog.plan.run_dir import recording_path

    from fmlog.session.run_dir import is_session_dir

    if is_session_dir(args.run_dir):  # a closed-loop session: re-run it and compare every tick
        from fmlog.session.replay import replay_session

        result = replay_session(args.run_dir)
    else:
        result = replay(args.run_dir)
    json.dump(result.summary(), sys.stdout, indent=2)
    print()
    if getattr(result, "warning", ""):
        print(f"fmlog replay: warning: {result.warning}", file=sys.stderr)
    if args.view:
        _open_viewer(recording_path(args.run_dir, ".rrd"))
    return 0


def _open_viewer(rrd) -> None:
    """Start the Rerun viewer (the `rerun` executable installed with rerun-sdk) on the file."""
    import shutil
    import subprocess
    from pathlib import Path

    from fmlog.errors import FmlogError

    exe = Path(sys.executable).parent / "rerun"
    exe = str(exe) if exe.exists() else shutil.which("rerun")
    if exe is None:
        raise FmlogError(f"no `rerun` viewer executable found; install rerun-sdk, then run: rerun {rrd}")
    subprocess.Popen([exe, str(rrd)])
