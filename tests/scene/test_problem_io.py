"""Problem JSON: round trip, byte-identical CLI output, and every validation error."""

import copy
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from fmlog.check import configs_in_collision
from fmlog.errors import ProblemError
from fmlog.scene import load_problem, problem_to_dict, sample_problem, save_problem


@pytest.fixture(scope="module")
def problem():
    return sample_problem(2, 7, in_collision=configs_in_collision)


def test_round_trip(problem, tmp_path):
    path = save_problem(problem, tmp_path / "p.json")
    back = load_problem(path, in_collision=configs_in_collision)
    assert back.obstacles == problem.obstacles
    assert np.array_equal(back.start_rad, problem.start_rad) and np.array_equal(back.goal_rad, problem.goal_rad)
    assert (back.env, back.seed, back.version) == (problem.env, problem.seed, problem.version)
    assert save_problem(back, tmp_path / "q.json").read_bytes() == path.read_bytes()
    assert list(json.loads(path.read_text())) == ["format_version", "env", "seed", "start_rad", "goal_rad", "obstacles"]


def test_scene_command_byte_identical(tmp_path):
    """A fresh process writes the same bytes as sampling and saving here."""
    r = subprocess.run([sys.executable, "-m", "fmlog.cli", "scene", "--env", "5", "--seed", "11", "--out", str(tmp_path / "a.json")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    here = save_problem(sample_problem(5, 11, in_collision=configs_in_collision), tmp_path / "b.json")
    assert (tmp_path / "a.json").read_bytes() == here.read_bytes()
    assert load_problem(tmp_path / "a.json", in_collision=configs_in_collision).problem_id == "env5-seed11"


def _edit(d, fn):
    d = copy.deepcopy(d)
    fn(d)
    return d


def _set(path, value):
    def fn(d):
        target = d
        for k in path[:-1]:
            target = target[k]
        target[path[-1]] = value
    return fn


def _case_list(problem):
    d = problem_to_dict(problem)
    bin0 = next(i for i, o in enumerate(d["obstacles"]) if o["name"] != "table")
    goal_hit = list(d["goal_rad"])
    blocker = {"name": "blocker", "kind": "sphere", "size_m": [0.3, 0, 0], "position_m": [0, 0, 0.6], "quat_wxyz": [1, 0, 0, 0]}
    return [
        (_set(["colour"], "red"), '"colour": unknown field'),
        (lambda d: d.pop("seed"), '"seed": missing'),
        (_set(["env"], "two"), '"env"'),
        (_set(["start_rad"], [0.0] * 5), '"start_rad": must be a list of 6'),
        (_set(["goal_rad", 2], 3.5), 'field "goal_rad": joint 3 (elbow_joint) = 3.5 rad is outside [-3.1416, 3.1416]'),
        (_set(["goal_rad", 0], "x"), '"goal_rad": entry 0'),
        (_set(["obstacles", bin0, "kind"], "cone"), f'"obstacles[{bin0}].kind": "cone" is not one of box, cylinder, sphere'),
        (_set(["obstacles", bin0, "quat_wxyz"], [1.0, 0.1, 0, 0]), f'"obstacles[{bin0}].quat_wxyz": norm'),
        (_set(["obstacles", bin0, "size_m"], [0.1, -0.2, 0.1] if d["obstacles"][bin0]["kind"] == "box" else [-0.1, 0.2, 0]), f'"obstacles[{bin0}].size_m"'),
        (_set(["obstacles", bin0, "position_m"], [0, 0]), f'"obstacles[{bin0}].position_m"'),
        (lambda d: d["obstacles"][bin0].pop("name"), f'"obstacles[{bin0}].name": missing'),
        (_set(["format_version"], 99), '"format_version"'),
        (lambda d: d["obstacles"].append(blocker), '"start_rad": configuration is in collision'),
    ]


def test_each_validation_error(problem, tmp_path):
    base = problem_to_dict(problem)
    for i, (fn, needle) in enumerate(_case_list(problem)):
        path = tmp_path / f"bad{i}.json"
        path.write_text(json.dumps(_edit(base, fn)))
        with pytest.raises(ProblemError) as info:
            load_problem(path, in_collision=configs_in_collision)
        msg = str(info.value)
        assert msg.startswith(f"bad{i}.json: "), msg
        assert needle in msg, (needle, msg)


def test_file_errors(tmp_path):
    with pytest.raises(ProblemError, match="no such file"):
        load_problem(tmp_path / "missing.json", in_collision=configs_in_collision)
    (tmp_path / "broken.json").write_text('{"env": 1,')
    with pytest.raises(ProblemError, match="broken.json: malformed JSON at line 1"):
        load_problem(tmp_path / "broken.json", in_collision=configs_in_collision)
    (tmp_path / "list.json").write_text("[]")
    with pytest.raises(ProblemError, match="top level"):
        load_problem(tmp_path / "list.json", in_collision=configs_in_collision)
