"""`fmlog plan` through the whole chain, `fmlog replay` bit-identical, bad input refused, demo."""

from __future__ import annotations

import json

import polars as pl

from fmlog.analyze.load import polars_schema
from fmlog.plan.rows import CheckRow, PlanRow
from fmlog.reconstruct import load_mesh
from fmlog.record.read import read_arrays, read_metrics

from pipeline_cli import fmlog

TINY = ["--num-seeds", "3", "--iters", "4"]


def test_plan_records_every_stage_and_replays_identically(tmp_path, smoke_checkpoints):
    problem = tmp_path / "p.json"
    fmlog("scene", "--env", "2", "--seed", "5", "--out", problem)
    run = tmp_path / "run"
    proc = fmlog("plan", problem, "--init", "fm-2", *TINY, "--out", run, "--checkpoints", smoke_checkpoints)
    result = json.loads(proc.stdout)
    assert isinstance(result["success"], bool) and 0 <= result["best_seed"] < 3
    assert set(result["times_s"]) >= {"render", "segment", "reconstruct", "seed", "optimize", "check"}
    df = read_metrics(run / "run.mcap")
    stages = df["stage"].to_list()
    for stage in ("render", "segment", "reconstruct", "seed", "optimize", "plan"):
        assert stages.count(stage) == 1, stage  # one row per stage: its summary, timed once
    assert stages.count("check") == 1  # one CheckRow per budget; `fmlog plan` checks its one budget
    for stage, row in zip(stages, df.iter_rows(named=True)):  # one key style: no stage prefix, `init`
        keys = [k for k, v in row.items() if v is not None]
        assert not [k for k in keys if k.startswith(f"{stage}_")] and "initializer" not in keys, (stage, keys)
    for row_type in (CheckRow, PlanRow):
        rows = df.filter(pl.col("stage") == row_type.STAGE)
        for col, dtype in polars_schema(row_type).items():
            assert rows.schema[col] == dtype and rows[col].null_count() == 0, col
    assert len(read_arrays(run / "run.mcap", "/optimize/iterate")) == 5  # iterations 0..4
    mesh = load_mesh(run / "mesh.ply")  # the reconstructed surface beside the recording, as recorded
    assert result["mesh"] == str(run / "mesh.ply") and len(mesh.faces) > 0
    replay = json.loads(fmlog("replay", run).stdout)
    assert replay["identical"] is True and replay["seeds_identical"] is True


def test_plan_refuses_invalid_problem_with_one_line(tmp_path):
    bad = tmp_path / "bad.json"
    fmlog("scene", "--env", "1", "--seed", "0", "--out", bad)
    data = json.loads(bad.read_text())
    data["goal_rad"][2] = 3.5  # elbow limit is +-pi
    bad.write_text(json.dumps(data))
    proc = fmlog("plan", bad, "--out", tmp_path / "r", check=False)
    assert proc.returncode == 2
    lines = [ln for ln in proc.stderr.strip().splitlines() if ln.startswith("fmlog")]
    assert len(lines) == 1 and "goal_rad" in lines[0]


def test_demo_runs_on_given_checkpoints(tmp_path, smoke_checkpoints):
    proc = fmlog("demo", "--out", tmp_path / "demo", "--checkpoints", smoke_checkpoints, *TINY)
    out = json.loads(proc.stdout)
    assert [r["init"] for r in out["results"]] == ["fm-2", "linear-batch"]
    assert (tmp_path / "demo" / "fm-2" / "run.rrd").stat().st_size > 0
    assert "rerun" in proc.stderr and "Foxglove" in proc.stderr
