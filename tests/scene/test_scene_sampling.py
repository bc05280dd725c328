"""Scene families: determinism in (env, seed), valid starts/goals, clearance around the base."""

import math
import subprocess
import sys

import numpy as np
import pytest

from fmlog.check import check, check_configuration, configs_in_collision
from fmlog.errors import ConfigError, ProblemError
from fmlog.robot import load_ur5e
from fmlog.scene import SceneConfig, sample_problem
from fmlog.scene.families import BASE_CLEARANCE_M, FAMILY_NAMES

ENVS = sorted(FAMILY_NAMES)


def _same(a, b):
    return (a.env, a.seed, a.obstacles) == (b.env, b.seed, b.obstacles) and np.array_equal(a.start_rad, b.start_rad) and np.array_equal(a.goal_rad, b.goal_rad)


def _axis_distance(o, z):
    """Distance from points (0, 0, z) of the base axis to obstacle o."""
    T = o.T_base_obstacle()
    p = np.stack([np.zeros_like(z), np.zeros_like(z), z], 1)
    local = (p - T[:3, 3]) @ T[:3, :3]
    s = np.asarray(o.size_m)
    if o.kind == "box":
        return np.linalg.norm(np.maximum(np.abs(local) - s / 2, 0), axis=1)
    if o.kind == "cylinder":
        radial = np.maximum(np.linalg.norm(local[:, :2], axis=1) - s[0], 0)
        return np.hypot(radial, np.maximum(np.abs(local[:, 2]) - s[1] / 2, 0))
    return np.maximum(np.linalg.norm(local, axis=1) - s[0], 0)


@pytest.mark.parametrize("env", ENVS)
def test_family_problem_is_valid_and_deterministic(env):
    robot = load_ur5e()
    a, b, c = (sample_problem(env, s, in_collision=configs_in_collision) for s in (3, 3, 4))
    assert _same(a, b)
    assert not _same(a, c)
    assert a.problem_id == f"env{env}-seed3"
    assert a.obstacles[0].name == "table" and len(a.obstacles) >= 6
    assert len({o.name for o in a.obstacles}) == len(a.obstacles)
    for q in (a.start_rad, a.goal_rad):
        assert q.shape == (6,) and robot.within_limits(q)
        assert check_configuration(a, q).free
    assert np.abs(a.start_rad - a.goal_rad).max() > 0.1
    z = np.linspace(0.0, 1.3, 131)
    for o in a.obstacles[1:]:
        assert _axis_distance(o, z).min() >= BASE_CLEARANCE_M, o.name
    reach = np.linalg.norm(robot.fk(a.goal_rad)[:3, 3])
    assert reach < 1.0


def test_straight_lines_mostly_collide():
    """On a few seeds per family the ground truth finds most straight start->goal lines colliding."""
    hits = []
    for env in ENVS:
        for seed in range(3):
            p = sample_problem(env, seed, in_collision=configs_in_collision)
            hits.append(not check(p, np.linspace(p.start_rad, p.goal_rad, 128)).collision_free)
    assert np.mean(hits) >= 0.5


def test_bad_env_and_seed():
    with pytest.raises(ConfigError, match="env"):
        sample_problem(8, 0, in_collision=configs_in_collision)
    with pytest.raises(ConfigError, match="seed"):
        sample_problem(1, -1, in_collision=configs_in_collision)


def test_scene_works_without_loading_fcl_or_the_checker():
    code = ("import sys, numpy as np, fmlog.scene as sc\n"
            "p = sc.sample_problem(2, 0, in_collision=lambda obs, q: np.zeros(len(q), bool))\n"
            "sc.problem_from_dict(sc.problem_to_dict(p), in_collision=None)\n"
            "bad = [m for m in ('fcl', 'fmlog.check', 'pybullet') if m in sys.modules]\n"
            "print(bad); sys.exit(1 if bad else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr


def test_the_scene_asks_the_predicate_it_is_given():
    calls = []

    def nothing_is_free(obstacles, q):
        calls.append(q.shape)
        return np.ones(len(q), dtype=bool)

    with pytest.raises(ProblemError, match="no free start and goal"):
        sample_problem(1, 0, in_collision=nothing_is_free, config=SceneConfig(batch=64, rounds=1, scene_attempts=1))
    assert calls and all(s[1] == 6 for s in calls)
