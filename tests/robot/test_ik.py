"""Batched IK: solutions checked on pytorch-kinematics' URDF chain, the collision filter, dedup, bad poses."""

import math

import numpy as np
import pytest
import torch

from fmlog.errors import ConfigError
from fmlog.robot import load_ur5e
from fmlog.robot.ik import IkConfig, pose_error, solve_ik, wrap_into_limits
from fmlog.robot.reference import urdf_link_poses

CFG = IkConfig(num_restarts=16, max_iterations=40)


def _targets(n: int, seed: int) -> np.ndarray:
    lim = load_ur5e().joint_limits
    q = np.random.default_rng(seed).uniform(lim[:, 0], lim[:, 1], (n, 6))
    return load_ur5e().fk(q)


def _reached_errors(q: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Errors measured on the URDF chain (independent of the DH kernel the solver ran on)."""
    reached = urdf_link_poses(torch.from_numpy(q))[:, 6].numpy()
    pos = np.linalg.norm(reached[:, :3, 3] - T[:, :3, 3], axis=-1)
    cos = (np.einsum("mij,mij->m", reached[:, :3, :3], T[:, :3, :3]) - 1.0) / 2.0
    return pos, np.arccos(np.clip(cos, -1.0, 1.0))


def test_solutions_reach_the_poses_within_limits_and_are_distinct():
    T = _targets(4, 0)
    res = solve_ik(T, CFG, torch.Generator().manual_seed(0))
    assert res.solved.all()
    pos, rot = _reached_errors(res.q_rad, T[res.pose_index])
    assert pos.max() <= 1e-3 and rot.max() <= 1e-2
    np.testing.assert_allclose(pos, res.position_error_m, atol=1e-7)
    assert load_ur5e().within_limits(res.q_rad).all()
    for p in range(4):
        sol = res.solutions(p)
        gaps = np.abs(sol[:, None] - sol[None]).max(-1) + np.eye(len(sol)) * 1e9
        assert gaps.min() > CFG.distinct_rad
    assert (res.num_distinct <= res.num_converged).all() and res.num_converged.max() <= 16
    summary = res.summary()
    assert summary["poses"] == 4 and summary["solutions"] == len(res.q_rad)


def test_same_generator_seed_same_solutions():
    T = _targets(2, 1)
    a = solve_ik(T, CFG, torch.Generator().manual_seed(3))
    b = solve_ik(T, CFG, torch.Generator().manual_seed(3))
    np.testing.assert_array_equal(a.q_rad, b.q_rad)


def test_collision_filter_rejects_and_counts():
    T = _targets(1, 2)
    free = solve_ik(T, CFG, torch.Generator().manual_seed(0))
    elbow_down_only = solve_ik(T, CFG, torch.Generator().manual_seed(0), is_valid=lambda q: q[:, 2] < 0)
    assert (elbow_down_only.q_rad[:, 2] < 0).all()
    assert elbow_down_only.num_in_collision[0] == int((free.q_rad[:, 2] >= 0).sum())
    assert elbow_down_only.num_distinct[0] == free.num_distinct[0]
    none = solve_ik(T, CFG, torch.Generator().manual_seed(0), is_valid=lambda q: np.zeros(len(q), bool))
    assert not none.solved[0] and none.num_in_collision[0] == free.num_distinct[0] > 0


def test_unreachable_pose_has_no_solution_and_says_how_far():
    T = np.eye(4)
    T[:3, 3] = [2.0, 0.0, 0.5]  # the arm reaches about 0.95 m
    res = solve_ik(T, CFG, torch.Generator().manual_seed(0))
    assert not res.solved[0] and res.num_converged[0] == 0
    assert res.best_position_error_m[0] > 0.9


def test_urdf_kinematics_gives_the_same_kind_of_solutions():
    T = _targets(1, 4)
    res = solve_ik(T, IkConfig(num_restarts=8, kinematics="urdf"), torch.Generator().manual_seed(0))
    assert res.solved[0]
    pos, rot = _reached_errors(res.q_rad, T[res.pose_index])
    assert pos.max() <= 1e-3 and rot.max() <= 1e-2


def test_pose_error_is_the_log_map():
    for angle in (1e-7, 0.3, 2.5, math.pi - 1e-4):
        axis = np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
        K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        R = np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K  # Rodrigues
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, [0.1, 0.2, 0.3]
        e = pose_error(torch.eye(4, dtype=torch.float64), torch.from_numpy(T)).numpy()
        np.testing.assert_allclose(e[:3], [0.1, 0.2, 0.3])
        np.testing.assert_allclose(e[3:], angle * axis, rtol=1e-6, atol=1e-12)


def test_wrap_into_limits_by_whole_turns():
    lim = torch.as_tensor(load_ur5e().joint_limits)
    q = torch.tensor([[7.0, -7.0, 3.5, 0.1, -13.0, 6.0]], dtype=torch.float64)
    w = wrap_into_limits(q, lim)
    assert load_ur5e().within_limits(w.numpy()).all()
    turns = ((w - q) / (2 * math.pi)).numpy()
    np.testing.assert_allclose(turns, np.round(turns), atol=1e-12)
    np.testing.assert_array_equal(w[0, [3, 5]].numpy(), [0.1, 6.0])  # inside: untouched


@pytest.mark.parametrize("field, value", [("num_restarts", 0), ("kinematics", "mujoco"), ("distinct_rad", 0.0),
                                          ("dtype", "float16")])
def test_config_rejects_bad_values(field, value):
    with pytest.raises(ConfigError, match=field):
        IkConfig(**{field: value})
