"""The never-seen space (`ReconstructConfig.unknown_space`) against scenes whose answer is known by hand."""

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from fmlog.reconstruct import ReconstructConfig, reconstruct
from fmlog.reconstruct.unknown import coarse_grid, unknown_masks
from fmlog.robot import load_ur5e

sys.path.insert(0, str(Path(__file__).parent))
from test_reconstruct import ARM_AWAY, BOX, EYE, TABLE, _robot_in_front_of_a_wall, observe  # noqa: E402

# The hand-made view: camera at the origin looking along +x (half-angle 26.6 deg), a wall 1.2 m away,
# a robot patch 0.6 m away covering y, z within +-0.15 * x.
SEEN = [(0.45, 0.0, 0.0), (0.51, 0.0, 0.0), (0.81, 0.27, 0.0), (0.99, 0.0, 0.33)]  # in front of a return
HIDDEN = [(0.75, 0.0, 0.0), (0.87, 0.03, -0.03), (1.11, 0.0, 0.0)]  # behind the robot patch
UNSEEN = [(1.35, 0.27, 0.0), (1.41, 0.0, 0.33),  # behind the wall
          (0.33, 0.39, 0.0), (0.27, 0.0, -0.39)]  # outside the image


def _at(mask, origin, voxel, point):
    return bool(mask[tuple(int((p - o) // voxel) for p, o in zip(point, origin))])


@pytest.mark.parametrize("stride", [1, 2])
def test_seen_unknown_and_hidden_voxels_of_a_hand_made_view(stride):
    view, config = _robot_in_front_of_a_wall()
    origin, voxel, shape = coarse_grid(config.origin_m, config.voxel_m, config.shape, stride)
    unknown, hidden = unknown_masks([view], None, origin, voxel, shape, 0.03)
    for p in SEEN:
        assert not _at(unknown, origin, voxel, p), p
    for p in HIDDEN:
        assert _at(unknown, origin, voxel, p) and _at(hidden, origin, voxel, p), p
    for p in UNSEEN:
        assert _at(unknown, origin, voxel, p) and not _at(hidden, origin, voxel, p), p
    assert not (hidden & ~unknown).any()


def test_a_second_view_that_sees_the_hidden_space_makes_it_seen():
    view, config = _robot_in_front_of_a_wall()
    side = dataclasses.replace(view, depth_m=np.full_like(view.depth_m, np.inf), name="side")  # no return at all
    T = side.T_base_cam.copy()
    T[:3, 3] = [0.9, -1.0, 0.0]  # 1 m to the side of the hidden space, looking along +y
    T[:3, :3] = [[1, 0, 0], [0, 0, 1], [0, -1, 0]]
    side = dataclasses.replace(side, T_base_cam=T)
    origin, voxel, shape = coarse_grid(config.origin_m, config.voxel_m, config.shape, 2)
    unknown, hidden = unknown_masks([view, side], None, origin, voxel, shape, 0.03)
    for p in HIDDEN[1:]:
        assert not _at(unknown, origin, voxel, p) and not _at(hidden, origin, voxel, p), p


def test_the_field_carries_it_and_the_robot_at_start_stands_clear_of_it():
    """reconstruct(unknown_space=True): the field holds the two distances; the robot's spheres at the
    configurations it is known to occupy lie outside the never-seen space; the collision field is
    the one without it, bit for bit."""
    view = observe([TABLE, BOX], EYE, BOX.position_m)
    cfg = ReconstructConfig(unknown_space=True, mesh_method="none")
    r = reconstruct([view], cfg, robot_q_rad=ARM_AWAY[None])
    space = r.sdf.unknown_space
    assert space is not None and space.unknown.voxel_m == 2 * cfg.voxel_m
    sph = load_ur5e().spheres(ARM_AWAY.astype(np.float64))
    d = space.unknown.query(torch.as_tensor(sph[:, :3])).numpy() - sph[:, 3]
    assert d.min() >= -1e-6
    behind_box = torch.tensor([[BOX.position_m[0] - 0.1, BOX.position_m[1], 0.1]])  # the box's far half
    assert space.unknown.query(behind_box).item() < 0.0
    between = torch.tensor([[(EYE[0] + 0.75) / 2, (EYE[1] + 0.05) / 2, (EYE[2] + 0.32) / 2]])
    assert space.unknown.query(between).item() > 0.0  # between the camera and the box: seen free
    plain = reconstruct([view], dataclasses.replace(cfg, unknown_space=False), robot_q_rad=ARM_AWAY[None])
    assert plain.sdf.unknown_space is None
    np.testing.assert_array_equal(r.sdf.sdf_m, plain.sdf.sdf_m)


def test_a_plan_with_the_unknown_cost_replays_identically(tmp_path):
    """The recording holds the never-seen space, so a replay optimizes on the same field and cost."""
    from fmlog.check import configs_in_collision
    from fmlog.optimize import OptimizeConfig
    from fmlog.plan.plan import PlanConfig
    from fmlog.plan.plan_run import plan_to_dir
    from fmlog.plan.replay import replay
    from fmlog.render import RenderConfig
    from fmlog.scene import sample_problem

    problem = sample_problem(1, 3, in_collision=configs_in_collision)
    cfg = PlanConfig(init="linear-batch", num_seeds=3, iterations=6, render=RenderConfig(width=80, height=60, num_cameras=1),
                     reconstruct=ReconstructConfig(unknown_space=True, mesh_method="none"),
                     optimize=OptimizeConfig(unknown_weight=200.0, hidden_weight=800.0))
    plan_to_dir(problem, cfg, tmp_path / "run", writer="inline")
    again = replay(tmp_path / "run")
    assert again.trajectories_identical, again.summary()
    from fmlog.record.read import read_arrays

    (sdf,) = read_arrays(tmp_path / "run", "/perception/sdf")
    assert sdf.arrays["unknown_m"].shape == (32, 32, 20) and (sdf.arrays["hidden_m"] < 0).any()


def _robot_volume_per_sphere(spheres, clearance_m, origin_m, voxel_m, shape):
    """The per-sphere loop `carve.robot_volume` replaced (each sphere's own box of voxels)."""
    out = np.zeros(shape, dtype=bool)
    origin, dims = np.asarray(origin_m, dtype=np.float64), np.asarray(shape)
    for c, r in zip(spheres[:, :3], spheres[:, 3] + clearance_m):
        lo = np.clip(np.floor((c - r - origin) / voxel_m).astype(int), 0, dims)
        hi = np.clip(np.ceil((c + r - origin) / voxel_m).astype(int) + 1, 0, dims)
        if np.any(hi <= lo):
            continue
        axes = [origin[i] + (np.arange(lo[i], hi[i]) + 0.5) * voxel_m - c[i] for i in range(3)]
        d2 = axes[0][:, None, None] ** 2 + axes[1][None, :, None] ** 2 + axes[2][None, None, :] ** 2
        out[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]] |= d2 <= r * r
    return out


def test_robot_volume_equals_the_per_sphere_loop():
    from fmlog.reconstruct.carve import robot_volume

    rng = np.random.default_rng(0)
    for trial in range(6):
        sph = load_ur5e().spheres(rng.uniform(-3, 3, (2, 6))).reshape(-1, 4)
        sph[:2, :3] += 1.2 * trial  # some partly or wholly outside the grid
        for voxel, shape, clearance in ((0.03, (64, 64, 40), 0.03), (0.06, (32, 32, 20), 0.06)):
            want = _robot_volume_per_sphere(sph, clearance, (-0.96, -0.96, -0.06), voxel, shape)
            np.testing.assert_array_equal(robot_volume(sph, clearance, (-0.96, -0.96, -0.06), voxel, shape), want)
    assert not robot_volume(np.zeros((0, 4)), 0.03, (0, 0, 0), 0.03, (4, 4, 4)).any()
