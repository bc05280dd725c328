"""Moving obstacles: the human arm's capsules are at their waypoints at the given times, the motions round-trip
through the problem format, and scenarios are deterministic per (scenario, seed)."""

import json

import numpy as np
import pytest

from fmlog.check import configs_in_collision
from fmlog.errors import ProblemError
from fmlog.scene.io import problem_from_dict, problem_to_dict
from fmlog.scene.motions import CapsuleChain, DropOnPlan
from fmlog.scene.scenarios import ARM_LENGTHS_M, SCENARIOS, sample_scenario


@pytest.fixture(scope="module")
def reach():
    return sample_scenario("human-reach", 2, in_collision=configs_in_collision)


def test_human_arm_capsules_follow_their_waypoints(reach):
    arm = next(m for m in reach.motions.moving if isinstance(m, CapsuleChain))
    wp = json.loads(json.dumps(problem_to_dict(reach)))["motions"]["moving"][0]["waypoints"]
    assert len(wp) == 5
    for w in wp:  # at each waypoint's time, every capsule spans that waypoint's points
        t, pts = w["t_s"], np.array(w["points_m"])
        obs = {o.name: o for o in arm.obstacles_at(t)}
        for k, seg in enumerate(arm.segments):
            cyl = obs[f"arm/{seg}"]
            assert np.allclose(cyl.position_m, (pts[k] + pts[k + 1]) / 2, atol=1e-12)
            assert np.isclose(cyl.size_m[1], np.linalg.norm(pts[k + 1] - pts[k]))
            assert np.isclose(cyl.size_m[1], ARM_LENGTHS_M[k])  # bone lengths exact at waypoints
            axis = cyl.T_base_obstacle()[:3, 2]
            assert np.allclose(axis, (pts[k + 1] - pts[k]) / np.linalg.norm(pts[k + 1] - pts[k]), atol=1e-9)
            assert np.allclose(obs[f"arm/{seg}/a"].position_m, pts[k]) and np.allclose(obs[f"arm/{seg}/b"].position_m, pts[k + 1])
            assert obs[f"arm/{seg}/a"].size_m[0] == cyl.size_m[0]
    # min-jerk: halfway through a segment every point is halfway (s(1/2) = 1/2); before / after: the ends
    (t1, p1), (t2, p2) = (wp[1]["t_s"], np.array(wp[1]["points_m"])), (wp[2]["t_s"], np.array(wp[2]["points_m"]))
    assert np.allclose(arm.points_at((t1 + t2) / 2), (p1 + p2) / 2, atol=1e-12)
    assert np.allclose(arm.points_at(-1.0), np.array(wp[0]["points_m"])) and np.allclose(arm.points_at(1e3), np.array(wp[-1]["points_m"]))


def test_human_arm_is_plausible(reach):
    arm = reach.motions.moving[0]
    t = np.arange(0.0, arm.times_s[-1], 0.002)
    pts = np.stack([arm.points_at(x) for x in t])  # (N, 4, 3)
    speed = np.linalg.norm(np.diff(pts, axis=0), axis=-1) / 0.002
    assert 0.2 <= speed[:, 3].max() <= 1.5 + 1e-3  # the hand's peak speed
    assert speed.max() <= 1.5 + 1e-3
    tip = np.array(arm.points_m[2][3])  # reach target: inside the workspace
    assert np.hypot(tip[0], tip[1]) <= 0.8 + 0.05 and 0.0 <= tip[2] <= 0.85
    rest = np.array(arm.points_m[0][3])
    assert np.hypot(rest[0], rest[1]) >= 0.9 - 1e-9  # at rest it is outside the reach


@pytest.mark.parametrize("name", SCENARIOS)
def test_scenarios_are_deterministic_and_round_trip(name):
    a = sample_scenario(name, 1, in_collision=configs_in_collision)
    b = sample_scenario(name, 1, in_collision=configs_in_collision)
    d = problem_to_dict(a)
    assert json.dumps(d) == json.dumps(problem_to_dict(b))
    back = problem_from_dict(json.loads(json.dumps(d)), "x.json", in_collision=configs_in_collision)
    assert back.motions == a.motions and back.problem_id == a.problem_id.replace("", "") and name in back.problem_id
    assert not configs_in_collision(a.obstacles + a.motions.obstacles_at(0.0), a.start_rad[None])[0]


def test_drop_on_plan_resolves_onto_the_point():
    drop = DropOnPlan("d", sample_scenario("drop-in", 0, in_collision=configs_in_collision).motions.moving[0].shape,
                      2.0, 1.0, 0.3, 0.3)
    m = drop.resolve([0.4, 0.1, 0.3])
    assert drop.obstacles_at(5.0) == () and m.obstacles_at(1.99) == ()
    assert np.allclose(m.obstacles_at(2.0)[0].position_m, [0.4, 0.1, 0.6])
    assert np.allclose(m.obstacles_at(2.3)[0].position_m, [0.4, 0.1, 0.3]) and np.allclose(m.obstacles_at(9)[0].position_m, [0.4, 0.1, 0.3])


def test_bad_motions_name_the_field(reach):
    d = problem_to_dict(reach)
    d["motions"]["moving"][0]["waypoints"][2]["t_s"] = 0.0
    with pytest.raises(ProblemError, match=r'"motions.moving\[0\].waypoints\[2\].t_s".*increase'):
        problem_from_dict(d, "p.json", in_collision=None)
    d = problem_to_dict(reach)
    d["motions"]["moving"][0]["kind"] = "teleport"
    with pytest.raises(ProblemError, match="motions.moving\\[0\\].kind.*rigid, capsule_chain, drop_on_plan"):
        problem_from_dict(d, "p.json", in_collision=None)
    d = problem_to_dict(reach)
    d["motions"]["moving"][0]["name"] = "table"
    d["motions"]["moving"][0]["segments"] = ["x"] * 3
    with pytest.raises(ProblemError, match="segments"):
        problem_from_dict(d, "p.json", in_collision=None)
