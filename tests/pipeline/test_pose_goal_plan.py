"""`fmlog plan --goal-pose`: IK goals planned to, recorded (/ik/*, MCAP and Rerun), replayed; bad poses refused."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fmlog.record.read import read_arrays, read_metrics
from fmlog.robot import load_ur5e

from pipeline_cli import fmlog

DEMO = "fmlog/scene/builtin/demo_problem.json"
DOWN = "0,1,0,0"  # tool z pointing down (a half turn about x)


def test_plan_to_a_pose_records_ik_and_replays(tmp_path):
    run = tmp_path / "run"
    proc = fmlog("plan", DEMO, "--goal-pose", f"0.35,0.35,0.35,{DOWN}", "--goals", "2",
                 "--num-seeds", "4", "--iters", "3", "--out", run)
    out = json.loads(proc.stdout)
    assert out["problem_id"].endswith("-pose") and out["goal_pose"] == [0.35, 0.35, 0.35, 0.0, 1.0, 0.0, 0.0]
    assert out["seed_counts"] == [2, 2] and len(out["goals_rad"]) == 2 and out["reached_goal"] in (-1, 0, 1)
    assert out["reached_goal"] >= 0 or not out["success"]
    (ik,) = read_arrays(run / "run.mcap", "/ik/result")
    q, goals = ik.arrays["q_rad"], ik.arrays["goal_index"]
    assert q.shape[1] == 6 and len(q) >= 2 and len(goals) == 2
    np.testing.assert_allclose(q[goals], out["goals_rad"], atol=1e-5)
    T = load_ur5e().fk(q)  # every recorded solution reaches the pose
    assert np.abs(T[:, :3, 3] - [0.35, 0.35, 0.35]).max() <= 1e-3 and (T[:, 2, 2] < -0.99).all()
    (inputs,) = read_arrays(run / "run.mcap", "/plan/inputs")
    assert inputs.arrays["seed_goal"].tolist() == [0, 0, 1, 1]
    saved = json.loads((run / "problem.json").read_text())
    assert "goal_rad" not in saved and saved["goal_pose"]["position_m"] == [0.35, 0.35, 0.35]

    from rerun.chunk import RrdReader

    reader = RrdReader(run / "run.rrd")
    (store,) = reader.recordings()
    paths = {str(c.entity_path) for c in reader.stream(store=store)}
    assert "/ik/solutions/target" in paths and "/scene/goal/pose" in paths
    assert sum(p.startswith("/ik/solutions/goal_") for p in paths) == 2
    assert sum(p.startswith("/ik/solutions/") for p in paths) == len(q) + 1
    ik_rows = [r for r in read_metrics(run / "run.mcap").iter_rows(named=True) if r["stage"] == "ik"]
    assert len(ik_rows) == 1 and ik_rows[0]["goals"] == 2 and ik_rows[0]["solutions"] == len(q)
    assert not [k for k, v in ik_rows[0].items() if v is not None and k.startswith("ik_")]  # one key style
    replay = json.loads(fmlog("replay", run).stdout)
    assert replay["identical"] is True and replay["seeds_identical"] is True


@pytest.mark.parametrize("pose, needle", [
    (f"0.35,0.35,0.35,1,0.2,0,0", "quaternion (qw, qx, qy, qz) has norm 1.0198"),
    ("0.35,0.35,0.35", "expected 7 finite comma-separated numbers"),
    (f"2.0,0,0.5,{DOWN}", "is unreachable: none of 64 IK restarts came within"),
    (f"0.4,0.2,-0.03,{DOWN}", "distinct IK solutions are in collision"),  # tool inside the table
])
def test_bad_pose_one_line_and_exit_2(tmp_path, pose, needle):
    proc = fmlog("plan", DEMO, "--goal-pose", pose, "--num-seeds", "2", "--iters", "1",
                 "--out", tmp_path / "r", check=False)
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("fmlog")]  # pybullet prints a banner
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr[-2000:]
    assert needle in lines[0] and "Traceback" not in proc.stderr, lines[0]
