"""Markdown layout, written files (Parquet, CSV, PNG) and the `fmlog tables` exit codes."""

import polars as pl
import pytest

from fmlog.analyze import build_report, load_eval, write_report
from fmlog.cli import main
from fmlog.record import Recorder

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def report(eval_dir):
    return build_report(load_eval(eval_dir), source=str(eval_dir))


def test_markdown_headers_and_cells(report):
    md = report.markdown
    for heading in ("### Table I", "### Table II", "### Table III", "### Target ordering at 25 iterations"):
        assert heading in md
    assert "| Env ID | # Test Cases | Transformer: Init. | Transformer: 5 it." in md
    assert "| Env ID | # Test Cases | FM 1-step: Init." in md
    assert "| Seen (Env 1-6) | 12 (758) |" in md and "| Unseen (Env 7) | 4 (634) |" in md
    assert "| Env 1 | 2 (113) |" in md
    assert "91.7% [64.6–98.5] (86.7%)" in md  # FM 2-step, seen, 25 iterations: ours [Wilson] (paper)
    assert "75.0% [30.1–95.4] (89.1%)" in md  # FM 2-step, unseen, 25 iterations
    assert "| Method | Init. | 5 it. | 25 it. | 100 it. |" in md
    assert "(0.2963)" in md  # Table III, FM 2-step at 100 iterations
    assert "ours, Unseen (Env 7) @ 25 it.: undecided" in md
    assert "### Paired tests: exact McNemar" in md
    assert "paper, Seen (Env 1-6) @ 25 it.: holds" in md


def test_markdown_rows_have_one_cell_per_column(report):
    lines = report.markdown.splitlines()
    width, checked = None, 0
    for k, line in enumerate(lines):
        if not line.startswith("| "):
            width = None
        elif width is None:  # a table's header: the next line is its separator
            assert lines[k + 1].startswith("| ---"), line
            width = line.count("|")
        else:
            assert line.count("|") == width, line
            checked += 1
    assert checked > 8 * 2 + 24


def test_write_report_files(report, tmp_path):
    written = write_report(report, tmp_path / "tables")
    names = {"tables.md", "success.parquet", "success.csv", "times.parquet", "times.csv", "paired.parquet", "paired.csv",
             "success_vs_iterations.png", "planning_time.png"}
    assert set(written.paths) == names
    for name in ("success_vs_iterations.png", "planning_time.png"):
        data = written.paths[name].read_bytes()
        assert data[:8] == PNG and len(data) > 10_000
    s = pl.read_parquet(written.paths["success.parquet"])
    assert {"group", "init", "budget", "n", "successes", "success_rate", "paper_success_rate"} <= set(s.columns)
    assert s.height == 8 * 6 * 4
    assert pl.read_csv(written.paths["times.csv"]).height == 6 * 4
    assert written.paths["tables.md"].read_text().startswith("# fmlog evaluation vs. the paper")


def test_cli_tables(eval_dir, tmp_path, capsys):
    out = tmp_path / "t"
    assert main(["tables", str(eval_dir), "--out", str(out)]) == 0
    assert "### Table II" in capsys.readouterr().out
    assert (out / "planning_time.png").stat().st_size > 0 and (out / "tables.md").exists()


def test_cli_default_out_is_under_eval_dir(tmp_path, eval_dir, capsys):
    import shutil

    d = tmp_path / "copy"
    shutil.copytree(eval_dir, d)
    assert main(["tables", str(d)]) == 0
    assert (d / "tables" / "success.csv").exists()


def test_cli_empty_folder_exit_2(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert main(["tables", str(tmp_path / "empty")]) == 2
    err = capsys.readouterr().err
    assert "fmlog tables: error:" in err and "fmlog eval" in err
    assert main(["tables", str(tmp_path / "nowhere")]) == 2


def test_cli_folder_without_eval_rows_exit_2(tmp_path, capsys):
    with Recorder(tmp_path, name="plan", rerun=False) as rec:
        rec.metrics("plan", {"time_s": 1.0})
    assert main(["tables", str(tmp_path)]) == 2
    assert "no evaluation rows" in capsys.readouterr().err
