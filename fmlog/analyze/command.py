"""`fmlog tables EVAL_DIR [--out DIR]`: the paper's tables from `fmlog eval` recordings.

Given the folder of `fmlog sessions` (or `fmlog session`) recordings instead, it writes the session
table (`fmlog.analyze.sessions`: sessions.md, sessions.csv, session_pairs.csv).

Prints the Markdown tables (ours beside the paper's) and writes tables.md, success.parquet/.csv,
times.parquet/.csv, success_vs_iterations.png and planning_time.png (default EVAL_DIR/tables).
"""

from __future__ import annotations

import sys
from pathlib import Path


def add_arguments(p) -> None:
    p.add_argument("eval_dir", metavar="EVAL_DIR", help="folder written by `fmlog eval --out EVAL_DIR`")
    p.add_argument("--out", default=None, help="output folder (default EVAL_DIR/tables)")
    p.add_argument("--budget", type=int, default=25, help="iterations at which to check the target ordering")


def run(args) -> int:
    from fmlog.analyze.load import load_eval
    from fmlog.analyze.provenance import eval_provenance, provenance_markdown
    from fmlog.analyze.report import build_report, write_report
    from fmlog.errors import RecordingError

    eval_dir = Path(args.eval_dir)
    if not eval_dir.exists():
        raise RecordingError(f"{eval_dir}: no such folder; run `fmlog eval ... --out {eval_dir}` first")
    from fmlog.pipeline.run_dir import check_out_dir

    if not eval_dir.is_dir():
        raise RecordingError(f"{eval_dir}: is a file; give the folder written by `fmlog eval --out`")
    out = check_out_dir(Path(args.out) if args.out else eval_dir / "tables")
    from fmlog.analyze.sessions import load_sessions, write_session_report

    if load_sessions(eval_dir).height:  # `fmlog sessions` shards: the session table
        md, paths = write_session_report(eval_dir, out)
        print(md)
        print(f"wrote {', '.join(sorted(paths))} to {out}", file=sys.stderr)
        return 0
    df = load_eval(eval_dir)
    lines = provenance_markdown(eval_provenance(eval_dir))
    report = write_report(build_report(df, source=str(eval_dir), ordering_budget=args.budget, provenance=lines), out)
    print(report.markdown)
    pose_md = _pose_goal_section(eval_dir, out)
    if pose_md:
        from fmlog.outputs import write_text

        print("\n" + pose_md)
        write_text(report.paths["tables.md"], report.markdown + "\n" + "\n" + pose_md + "\n")
    print(f"wrote {', '.join(sorted(report.paths))} to {out}", file=sys.stderr)
    return 0


def _pose_goal_section(eval_dir: Path, out: Path) -> str:
    """Markdown + pose_goals.csv of the pose-goal rows (empty when the evaluation had no pose goals)."""
    from fmlog.analyze.pose_goals import pose_goal_markdown, pose_goal_table
    from fmlog.record.read import read_metrics

    table = pose_goal_table(read_metrics(eval_dir))
    if table.height:
        from fmlog.outputs import replacing

        with replacing(out / "pose_goals.csv") as tmp:
            table.write_csv(tmp)
    return pose_goal_markdown(table)
