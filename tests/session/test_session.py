"""Closed-loop sessions end to end: a box moving onto the straight-line plan is avoided (lockstep,
linear-batch), a lockstep session replays bit for bit (and a changed one does not), and the recording
holds the clock and a session_time timeline.

Independent answers: python-fcl on the executed motion against the true moving box (and on the plans
the robot would have followed without replanning, which do hit it)."""

import json

import numpy as np
import pytest

from fmlog.check.swept import check_swept
from fmlog.record import topics as tp
from fmlog.robot import load_ur5e
from fmlog.scene.families import table
from fmlog.scene.motions import Motions, RigidMotion, Shape
from fmlog.scene.types import Problem
from fmlog.session.config import SessionConfig

START = np.array([-0.8, -1.3, 1.5, -1.8, -1.57, 0.0])
GOAL = np.array([0.8, -1.3, 1.5, -1.8, -1.57, 0.0])
FAST = dict(init="linear-batch", rate_hz=2.5, num_seeds=4, iterations=8)


def box_onto_the_line() -> Problem:
    """A 15 cm box slides (0.5 m in 1.5 s) onto the straight-line plan's midpoint and stays there."""
    line = START + np.linspace(0, 1, 128)[:, None] * (GOAL - START)
    mid = load_ur5e().tool_positions(line[64])
    out = np.r_[mid[:2] / np.linalg.norm(mid[:2]), 0.0]
    box = RigidMotion("box", Shape("box", (0.15, 0.15, 0.15)), (0.5, 2.0), (tuple(mid + 0.5 * out), tuple(mid)),
                      ((1.0, 0.0, 0.0, 0.0),) * 2, "linear")
    return Problem(2, 0, (table(),), START, GOAL, motions=Motions("box-onto-line", 9.0, (box,)))


@pytest.fixture(scope="module")
def avoided():
    from fmlog.record.session_recorder import NullSessionRecorder
    from fmlog.session.loop import run_session

    problem = box_onto_the_line()
    return problem, run_session(problem, SessionConfig(**FAST), NullSessionRecorder())


def test_a_box_moving_onto_a_straight_line_plan_is_avoided(avoided):
    problem, result = avoided
    m = problem.motions
    line = START + np.linspace(0, 1, 128)[:, None] * (GOAL - START)
    blind = check_swept(problem.obstacles, m.obstacles_at, np.arange(128) * 0.05, line, m.max_speed_m_s())
    assert not blind.collision_free and blind.obstacle == "box"  # the straight line hits it
    first = result.ticks[0].command_rad  # the first plan, followed without replanning, hits it too
    v0 = check_swept(problem.obstacles, m.obstacles_at, np.arange(len(first)) * 0.05, first, m.max_speed_m_s())
    assert not v0.collision_free and v0.obstacle == "box"
    truth = check_swept(problem.obstacles, m.obstacles_at, result.times_s, result.executed_rad, m.max_speed_m_s())
    assert truth.collision_free and truth.min_clearance_moving_m > 0.0
    row = result.row
    assert row.success and row.reached_goal and not row.collision and row.replans >= 3
    assert np.abs(result.executed_rad[-1] - GOAL).max() <= 0.01 and np.isfinite(row.time_to_goal_s)
    # what was executed is continuous and within the limits (finite differences at 0.05 s)
    robot, d = load_ur5e(), result.executed_rad
    for lim in (robot.velocity_limit, robot.acceleration_limit, robot.jerk_limit):
        d = np.diff(d, axis=0) / 0.05
        assert (np.abs(d) <= lim * (1 + 1e-6)).all()


def test_lockstep_replay_is_bit_identical_and_a_change_is_seen(tmp_path):
    from fmlog.plan.run_dir import CONFIG_FILE
    from fmlog.record import read_arrays
    from fmlog.record.read import read_metadata
    from fmlog.session.replay import replay_session
    from fmlog.session.run_dir import session_to_dir

    problem = box_onto_the_line()
    out = tmp_path / "s"
    result = session_to_dir(problem, SessionConfig(**FAST, duration_s=1.2), out, rrd=True)
    assert (out / "session.mcap").is_file() and (out / "session.rrd").is_file()
    meta = read_metadata(out / "session.mcap")
    assert meta["config"]["clock"] == "lockstep" and meta["command"] == "session"
    ticks = read_arrays([out / "session.mcap"], tp.SESSION_TICK)
    assert len(ticks) == len(result.ticks) == 3
    rep = replay_session(out)
    assert rep.identical and rep.ticks_identical == 3 and rep.max_abs_diff_rad == 0.0
    cfg = json.loads((out / CONFIG_FILE).read_text())
    cfg["run_seed"] = 1  # another camera, other seeds: the replay must notice
    (out / CONFIG_FILE).write_text(json.dumps(cfg))
    assert not replay_session(out).identical
