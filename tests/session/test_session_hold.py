"""A session whose goal sits millimetres from an obstacle used to hold at its start for all 60 ticks:
46 of the first 162 sessions of the 50-per-cell batch never took a plan.

Static seed 6 (env 1) is such a session. At the goal, the optimizer's spheres overshoot the perceived
surface by 1.6 cm when the goal is freed by 1 cm, so no plan there can ever meet the cost. The plans
it found from rest also broke a limit where they left rest, and every tick started again from scratch.

Two fixes, each checked here:
- the first tick grows the goal's clearance until the spheres at the goal are clear of the perceived
  field (`goal_clearance_max_m`);
- a tick whose plan was not taken hands that plan to the next tick's batch (`carry_attempt`).

The independent answers:
- the spheres' clearance at the goal in the perceived field, measured here;
- the ground truth of the executed motion (python-fcl against the true obstacles): it reaches the goal.

The old behaviour is kept for session folders recorded before these fields existed."""

import json

import numpy as np
import pytest

from fmlog.check import configs_in_collision
from fmlog.record.session_recorder import NullSessionRecorder
from fmlog.scene.scenarios import sample_scenario
from fmlog.session.config import SessionConfig
from fmlog.session.loop import goal_sphere_clearance_m, run_session


@pytest.fixture(scope="module")
def problem():
    return sample_scenario("static", 6, in_collision=configs_in_collision)


def test_the_goal_is_freed_until_its_spheres_clear_the_perceived_field(problem):
    from fmlog.plan.rng import StageSeeds
    from fmlog.session.perceive import choose_camera, perceive_tick

    config = SessionConfig(init="linear-batch")
    goal = np.asarray(problem.goal_rad, float)
    camera = choose_camera(problem, problem.obstacles, config.render, StageSeeds.derive(config.run_seed).numpy("render"))
    clearance = {}
    for g in (0.01, 0.02, 0.03):
        perception = perceive_tick(problem.obstacles, np.asarray(problem.start_rad, float), goal, camera, config.segment,
                                   config.reconstruct, np.random.default_rng(0), g)
        clearance[g] = goal_sphere_clearance_m(perception, goal, config)
    assert clearance[0.01] < 0 and clearance[0.02] < 0 <= clearance[0.03], clearance


def test_a_session_that_used_to_hold_forever_reaches_its_goal(problem):
    """Whether its approach then touches the board the goal sits next to is not pinned here: with the
    optimizer's products summed in another order (issue 28) the same session reaches its goal with a
    contact (wrist 3 on shelf_board2 at 8.1 s, clearance 0) where it had none. Contacts are measured
    over the 50-per-cell batch (docs/sessions.md), not on one chaotic trajectory."""
    row = run_session(problem, SessionConfig(init="linear-batch"), NullSessionRecorder()).row
    assert row.reached_goal and row.replans > 0 and row.failed_replans < row.ticks // 2, row
    old = SessionConfig(init="linear-batch", carry_attempt=False, goal_clearance_max_m=0.01, duration_s=3.0)
    held = run_session(problem, old, NullSessionRecorder()).row
    assert held.replans == 0 and held.failed_replans == held.ticks and not held.reached_goal, held


def test_a_folder_recorded_before_the_fixes_replays_with_the_old_behaviour(tmp_path, problem):
    from fmlog.configs import to_dict
    from fmlog.scene import save_problem
    from fmlog.session.run_dir import CONFIG_FILE, PROBLEM_FILE, load_session_dir

    save_problem(problem, tmp_path / PROBLEM_FILE)
    old = to_dict(SessionConfig())
    del old["carry_attempt"], old["goal_clearance_max_m"]
    (tmp_path / CONFIG_FILE).write_text(json.dumps(old))
    config = load_session_dir(tmp_path)[1]
    assert config.carry_attempt is False and config.goal_clearance_max_m == config.goal_clearance_m == 0.01
    (tmp_path / CONFIG_FILE).write_text(json.dumps(to_dict(SessionConfig())))
    config = load_session_dir(tmp_path)[1]
    assert config.carry_attempt is True and config.goal_clearance_max_m == 0.03


def test_the_goal_clearance_grows_on_one_view(problem, monkeypatch):
    """The first tick's growing goal clearance reconstructs the same rendered view again: one render, and the
    field it ends with equals a fresh perception at the final clearance (3 cm for this session)."""
    from fmlog.plan.rng import StageSeeds
    from fmlog.session import loop, perceive
    from fmlog.session.perceive import choose_camera, perceive_tick

    config = SessionConfig(init="linear-batch")
    goal = np.asarray(problem.goal_rad, float)
    camera = choose_camera(problem, problem.obstacles, config.render, StageSeeds.derive(config.run_seed).numpy("render"))
    renders = []
    real_capture = perceive.capture
    monkeypatch.setattr(perceive, "capture", lambda *a: renders.append(1) or real_capture(*a))
    st = loop._State(problem.start_rad, config.goal_clearance_m)
    got = loop._perceive(problem.obstacles, np.asarray(problem.start_rad, float), goal, camera, config, st, 7, True)
    assert len(renders) == 1 and st.goal_clearance_m == pytest.approx(0.03)
    ref = perceive_tick(problem.obstacles, np.asarray(problem.start_rad, float), goal, camera, config.segment,
                        config.reconstruct, np.random.default_rng(7), 0.03)
    assert np.array_equal(got.sdf.sdf_m, ref.sdf.sdf_m) and np.array_equal(got.points, ref.points)
