"""A session's perception keeps an obstacle beside the goal: the final approach is judged on it.

static seed 1 (`fmlog scene --scenario static --seed 1`): the goal clears the box `clutter1` by 0.7 mm.
Freeing the robot's volume at the goal 3 cm beyond its spheres (the clearance the current
configuration needs, for the robot points the self-filter leaves) freed clutter1's near face, so a
final approach through it looked free to the optimizer and to the keep test, and every initializer's
session touched clutter1 at 8.6-9.4 s. Independent answer: python-fcl on the true boxes says the
approach configuration below (from such a session, 9.6 s) is in contact."""

import numpy as np
import pytest

from fmlog.check import configs_in_collision
from fmlog.plan.rng import StageSeeds
from fmlog.scene.scenarios import sample_scenario
from fmlog.session.config import SessionConfig
from fmlog.session.motion import min_jerk
from fmlog.session.loop import perceived_free, tick_seed
from fmlog.session.perceive import choose_camera, perceive_tick

# The robot at 9.2 s and at 9.6 s of the linear-batch session on static seed 1 before the fix.
Q_NOW = np.array([-0.6808098554611206, -1.5118606090545654, 2.2420685291290283, 3.0249977111816406,
                  -1.1234331130981445, 3.085202932357788])
Q_HIT = np.array([-0.6753052819985896, -1.2670257987920195, 2.4063139245845377, 3.105863946955651,
                  -1.2639091827441007, 2.975237073376775])


@pytest.fixture(scope="module")
def scene():
    problem = sample_scenario("static", 1, in_collision=configs_in_collision)
    config = SessionConfig(init="linear-batch")
    seeds = StageSeeds.derive(config.run_seed)
    camera = choose_camera(problem, problem.obstacles, config.render, seeds.numpy("render"))
    return problem, config, seeds, camera


def _approach(goal: np.ndarray) -> np.ndarray:
    """(41, 6) from rest at Q_HIT to rest at the goal in 2 s, min-jerk along the straight joint line."""
    return Q_HIT + min_jerk(np.linspace(0.0, 1.0, 41))[:, None] * (goal - Q_HIT)


def _perception(scene, goal_clearance_m):
    problem, config, seeds, camera = scene
    return perceive_tick(problem.obstacles, Q_NOW, np.asarray(problem.goal_rad), camera, config.segment,
                         config.reconstruct, np.random.default_rng(tick_seed(seeds.segment, 46)), goal_clearance_m)


def test_the_approach_configuration_truly_touches_clutter1(scene):
    problem = scene[0]
    assert [o.name for o in problem.obstacles].count("clutter1") == 1
    assert configs_in_collision(problem.obstacles, Q_HIT[None], self_collision=False)[0]
    assert not configs_in_collision(problem.obstacles, np.asarray(problem.goal_rad)[None], self_collision=False)[0]


def test_the_session_perception_sees_the_obstacle_beside_the_goal(scene):
    problem, config = scene[0], scene[1]
    goal = np.asarray(problem.goal_rad)
    perception = _perception(scene, config.goal_clearance_m)
    assert not perceived_free(perception, _approach(goal), goal, config)
    assert perceived_free(perception, np.repeat(goal[None], 4, axis=0), goal, config)  # the goal itself stays free


def test_a_goal_freed_as_wide_as_the_current_configuration_hides_it(scene):
    """The cause, kept visible: with the current configuration's 3 cm at the goal the approach looks free."""
    problem, config = scene[0], scene[1]
    perception = _perception(scene, config.reconstruct.robot_clearance_m)
    assert perceived_free(perception, _approach(np.asarray(problem.goal_rad)), np.asarray(problem.goal_rad), config)


def test_a_session_recorded_before_goal_clearance_replays_with_what_it_was_perceived_with(tmp_path):
    """config.json without goal_clearance_m (recorded before it existed) loads with the 3 cm the goal was then
    freed with, so its replay perceives as it did; a new config keeps its own value."""
    import json

    from fmlog.check import configs_in_collision
    from fmlog.configs import to_dict
    from fmlog.scene import save_problem
    from fmlog.scene.scenarios import sample_scenario
    from fmlog.session.config import SessionConfig
    from fmlog.session.run_dir import CONFIG_FILE, LEGACY_GOAL_CLEARANCE_M, PROBLEM_FILE, load_session_dir

    save_problem(sample_scenario("static", 1, in_collision=configs_in_collision), tmp_path / PROBLEM_FILE)
    old = to_dict(SessionConfig())
    del old["goal_clearance_m"]
    (tmp_path / CONFIG_FILE).write_text(json.dumps(old))
    assert load_session_dir(tmp_path)[1].goal_clearance_m == LEGACY_GOAL_CLEARANCE_M == 0.03
    (tmp_path / CONFIG_FILE).write_text(json.dumps(to_dict(SessionConfig())))
    assert load_session_dir(tmp_path)[1].goal_clearance_m == 0.01
