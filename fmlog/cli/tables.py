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
    p.add_argument("eval_dir", metavar="EVAL_DIR", help="folder written by `fmlog eval --out EVAL_DIR` (or by `fmlog sessions --out`: the session table)")
    p.add_argument("--out", default=None, help="output folder (default: EVAL_DIR/tables)")
    p.add_argument("--budget", type=int, default=25, help="iterations at which to check the target ordering")
    p.add_argument("--common", action="store_true",
                   help="only the problems every initializer was evaluated on at every budget (an evaluation "
                        "in several folders, or one stopped part-way; the tables say how many)")
    p.add_argument("--views", default=None, metavar="EVAL_DIR_K",
                   help="the same problems evaluated with `fmlog eval --cameras K`: adds the K-views column beside "
                        "the one view (paired, views.csv)")


def run(args) -> int:
    from fmlog.analyze.load import load_eval
    from fmlog.analyze.provenance import eval_provenance, provenance_markdown
    from fmlog.analyze.report import build_report, write_report
    from fmlog.errors import RecordingError

    eval_dir = Path(args.eval_dir)
    if not eval_dir.exists():
        raise RecordingError(f"{eval_dir}: no such folder; run `fmlog eval ... --out {eval_dir}` first")
    from fmlog.cli.out_paths import check_out_dir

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
    if args.common:
        from fmlog.analyze.load import common_problems

        total = df["problem_id"].n_unique()
        df = common_problems(df)
        if df.height == 0:
            raise RecordingError(f"{eval_dir}: no problem was evaluated by every initializer at every budget; "
                                 "drop --common, or finish the evaluations (`fmlog eval` resumes)")
        lines = lines + [f"- `--common`: the {df['problem_id'].n_unique()} of {total} problems that every "
                         f"initializer ({', '.join(sorted(df['init'].unique().to_list()))}) was evaluated on"]
    report = write_report(build_report(df, source=str(eval_dir), ordering_budget=args.budget, provenance=lines), out)
    if not args.json:
        print(report.markdown)
    from fmlog.outputs import write_text

    markdown = report.markdown
    pose_md = _pose_goal_section(eval_dir, out)
    if pose_md:
        markdown += "\n\n" + pose_md
    if args.views:
        markdown += "\n\n" + _views_section(df, Path(args.views), out)
    if markdown != report.markdown:
        write_text(report.paths["tables.md"], markdown + "\n")
        if not args.json:
            print(markdown[len(report.markdown):])
    if args.json:
        import json

        print(json.dumps({"out": str(out), "files": {k: str(v) for k, v in sorted(report.paths.items())},
                          "markdown": markdown}, indent=2))
        return 0
    print(f"wrote {', '.join(sorted(report.paths))} to {out}", file=sys.stderr)
    return 0


def _views_section(df, views_dir: Path, out: Path) -> str:
    """Markdown + views.csv: the one-view evaluation `df` against the K-view one in views_dir."""
    from fmlog.analyze.load import load_eval
    from fmlog.analyze.views import recorded_views, views_markdown, views_table
    from fmlog.errors import RecordingError

    if not views_dir.is_dir():
        raise RecordingError(f"--views {views_dir}: no such folder; give the folder of `fmlog eval --cameras K --out`")
    table = views_table(df, load_eval(views_dir))
    if table.height == 0:
        raise RecordingError(f"--views {views_dir}: no (problem, init, budget) in common with the one-view evaluation")
    from fmlog.outputs import replacing

    with replacing(out / "views.csv") as tmp:
        table.write_csv(tmp)
    k = recorded_views(views_dir)
    return views_markdown(table, k[0] if len(k) == 1 else "/".join(map(str, k)) or "K")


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
