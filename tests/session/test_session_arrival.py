"""A replan never moves the goal back: it plans for the time the current plan reaches the goal, not
for the time its command comes to rest there (`motion.arrive` appends a braking tail to a plan that
ends moving, and a tail per replan used to push the arrival back by that tail every tick: static seed
1 at 5 Hz never arrived in 12 s).

Independent answers: the plan's length before `motion.arrive` (known here, not inferred), and in a
session the first plan's own arrival time plus the braking tails measured on the executed plans."""

import numpy as np
import pytest

from fmlog.scene.families import table
from fmlog.scene.types import Problem
from fmlog.session import motion as mo
from fmlog.session.config import SessionConfig
from fmlog.session.loop import arrival_waypoints, due_waypoints, plan_waypoints, warm_start

DT = 0.05
START = np.array([-0.8, -1.3, 1.5, -1.8, -1.57, 0.0])
GOAL = np.array([0.8, -1.3, 1.5, -1.8, -1.57, 0.0])


def _plan_ending_moving(n: int = 30) -> np.ndarray:
    """(n, 6) from rest at START to GOAL along the joint line, reaching it at ~1.7 rad/s (no braking)."""
    s = 1.0 - np.cos(0.5 * np.pi * np.linspace(0.0, 1.0, n))[:, None]
    return START + s * (GOAL - START)


def test_a_remainder_with_a_braking_tail_is_planned_for_its_plan_arrival():
    plan = _plan_ending_moving()
    command, ok = mo.arrive(plan, DT, margin=0.02)
    tail = len(command) - len(plan)
    assert ok and tail >= 2  # the arrival came to rest `tail` waypoints after the plan reached the goal
    config = SessionConfig(init="linear-batch")
    for executed in (0, 4, 8):
        R = command[executed:]
        due = len(plan) - executed
        assert arrival_waypoints(R, GOAL, config.goal_tol_rad) > due  # R comes to rest after its plan's arrival
        assert due_waypoints(R, GOAL, config.goal_tol_rad, due) == due
        assert plan_waypoints(R, GOAL, config, due=due) == due
        assert plan_waypoints(R, GOAL, config) == arrival_waypoints(R, GOAL, config.goal_tol_rad)  # unknown due: at rest
        seed = warm_start(R, GOAL, config.goal_tol_rad, due)
        assert seed.shape == (due, 6) and np.array_equal(seed[0], R[0]) and np.allclose(seed[-1], GOAL)
    # only the tail left: the final approach (1 waypoint, below MIN_PLAN_WAYPOINTS), not a replan
    assert due_waypoints(command[len(plan) + 1:], GOAL, config.goal_tol_rad, -1) == 1


@pytest.fixture(scope="module")
def session():
    """The table only and the free joint line; linear-batch with 3 optimizer iterations, so late plans end
    moving and get braking tails (before the fix this session arrived at 6.55 s, its first plan at 6.35 s)."""
    from fmlog.record.session_recorder import NullSessionRecorder
    from fmlog.session.loop import run_session

    problem = Problem(2, 0, (table(),), START, GOAL)
    config = SessionConfig(init="linear-batch", rate_hz=5.0, num_seeds=4, iterations=3, first_iterations=3)
    return run_session(problem, config, NullSessionRecorder())


def test_replans_never_move_the_arrival_back(session):
    replans = [t for t in session.ticks if t.event == "replan"]
    T = np.array([t.seeds_rad.shape[1] for t in replans])  # each plan's waypoints up to the goal
    tails = np.array([len(t.plan_rad) for t in replans]) - T  # what motion.arrive appended
    assert (tails > 0).sum() >= 2  # the case at hand: several taken plans ended moving
    due_s = np.array([t.plan_start_s for t in replans]) + (T - 1) * DT
    assert np.all(np.diff(due_s) <= 1e-9), due_s  # no replan reaches the goal later than the one before
    row = session.row
    assert row.reached_goal and not row.collision
    # the robot is at the goal by the first plan's arrival plus one braking tail (not one per replan)
    assert row.time_to_goal_s <= due_s[0] + tails.max() * DT + 1e-9
    assert np.abs(session.executed_rad[-1] - GOAL).max() <= 0.01
