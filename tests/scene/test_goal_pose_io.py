"""goal_pose in the problem format: round trip, goal_rad optional beside it, bad poses named."""

import json

import numpy as np
import pytest

from fmlog.check import configs_in_collision
from fmlog.errors import ProblemError
from fmlog.robot import load_ur5e
from fmlog.scene import load_problem, problem_to_dict, sample_problem, save_problem
from fmlog.rotations import is_unit_quaternion
from fmlog.scene.types import ToolPose

POSE = {"position_m": [0.4, 0.1, 0.3], "quat_wxyz": [0.0, 1.0, 0.0, 0.0]}


@pytest.fixture(scope="module")
def base():
    return problem_to_dict(sample_problem(2, 7, in_collision=configs_in_collision))


def _write(tmp_path, d, name="p.json"):
    path = tmp_path / name
    path.write_text(json.dumps(d))
    return path


def test_pose_problem_round_trip_without_goal_rad(base, tmp_path):
    d = {k: v for k, v in base.items() if k != "goal_rad"}
    d["goal_pose"] = POSE
    p = load_problem(_write(tmp_path, d), in_collision=configs_in_collision)
    assert p.goal_rad is None and p.goal_pose == ToolPose((0.4, 0.1, 0.3), (0.0, 1.0, 0.0, 0.0))
    assert p.problem_id == "env2-seed7-pose"
    out = save_problem(p, tmp_path / "q.json")
    assert list(json.loads(out.read_text())) == ["format_version", "env", "seed", "start_rad", "goal_pose", "obstacles"]
    assert save_problem(load_problem(out, in_collision=configs_in_collision), tmp_path / "r.json").read_bytes() == out.read_bytes()


def test_pose_beside_goal_rad_keeps_both(base, tmp_path):
    p = load_problem(_write(tmp_path, {**base, "goal_pose": POSE}), in_collision=configs_in_collision)
    assert p.goal_rad is not None and p.goal_pose is not None


@pytest.mark.parametrize("pose, needle", [
    ({"position_m": [0.4, 0.1, 0.3], "quat_wxyz": [1.0, 0.2, 0.0, 0.0]}, '"goal_pose.quat_wxyz": norm 1.0198 is not 1'),
    ({"position_m": [0.4, 0.1], "quat_wxyz": [1.0, 0.0, 0.0, 0.0]}, '"goal_pose.position_m": must be a list of 3'),
    ({"position_m": [0.4, 0.1, 0.3]}, '"goal_pose": must be an object with exactly position_m, quat_wxyz'),
])
def test_bad_goal_pose_is_named(base, tmp_path, pose, needle):
    with pytest.raises(ProblemError) as info:
        load_problem(_write(tmp_path, {**base, "goal_pose": pose}, "bad.json"), in_collision=configs_in_collision)
    assert str(info.value).startswith("bad.json: ") and needle in str(info.value), str(info.value)


def test_neither_goal_is_an_error(base, tmp_path):
    d = {k: v for k, v in base.items() if k != "goal_rad"}
    with pytest.raises(ProblemError, match='"goal_rad": missing \\(give goal_rad, goal_pose or both\\)'):
        load_problem(_write(tmp_path, d), in_collision=configs_in_collision)


def test_tool_pose_matrix_matches_fk_quaternions():
    T = load_ur5e().fk(np.array([0.3, -1.0, 1.2, -0.5, 0.8, 2.0]))
    R = T[:3, :3]
    w = 0.5 * np.sqrt(1.0 + np.trace(R))
    q = np.array([w, (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), (R[1, 0] - R[0, 1]) / (4 * w)])
    assert is_unit_quaternion(q) and not is_unit_quaternion(2 * q)
    np.testing.assert_allclose(ToolPose(tuple(T[:3, 3]), tuple(q)).T_base_tool(), T, atol=1e-12)
