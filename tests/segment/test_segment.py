"""Segmentation: back-projection, self-filter vs mask agreement, FPS sample, input errors."""

import math

import numpy as np
import pytest

from fmlog.errors import ConfigError, PerceptionError
from fmlog.render import RenderConfig, render
from fmlog.scene.types import Obstacle, Problem
from fmlog.segment import SegmentConfig, backproject, capsule_clearance, posed_capsules, segment

K = np.array([[100.0, 0, 40.0], [0, 100.0, 29.0], [0, 0, 1]])


def test_backproject_synthetic_plane():
    """Depth of the plane z_cam = 2 tilted into the base frame comes back on that plane."""
    depth = np.full((60, 80), 2.0, np.float32)
    depth[0, :5] = np.nan
    depth[1, :5] = np.inf
    depth[2, :5] = 0.0
    T = np.eye(4)
    c, s = math.cos(0.4), math.sin(0.4)
    T[:3, :3] = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    T[:3, 3] = [0.1, -0.2, 0.3]
    xyz, flat = backproject(depth, K, T)
    assert len(xyz) == 80 * 60 - 15 and len(flat) == len(xyz)
    cam = (xyz - T[:3, 3]) @ T[:3, :3]
    np.testing.assert_allclose(cam[:, 2], 2.0, atol=1e-9)
    v, u = np.divmod(flat, 80)
    np.testing.assert_allclose(cam[:, 0], (u - 40.0) / 100.0 * 2.0, atol=1e-9)


def test_capsule_clearance_matches_brute_force():
    rng = np.random.default_rng(0)
    q = rng.uniform(-2, 2, 6)
    p0, p1, r = posed_capsules(q)
    pts = rng.uniform(-0.8, 0.8, (400, 3))
    t = np.linspace(0, 1, 501)
    seg = p0[:, None] + t[None, :, None] * (p1 - p0)[:, None]  # (C, 501, 3) dense samples
    brute = np.min(np.linalg.norm(pts[:, None, None] - seg[None], axis=-1) - r[None, :, None], axis=(1, 2))
    got = capsule_clearance(pts, p0, p1, r, max_distance_m=0.05)
    near = brute <= 0.05
    np.testing.assert_allclose(got[near], brute[near], atol=1e-3)
    assert np.all(got[~near] > 0.05 - 1e-3)


@pytest.fixture(scope="module")
def views():
    obstacles = (
        Obstacle("box", (2.0, 2.0, 0.05), (0.0, 0.0, -0.025), name="table"),
        Obstacle("box", (0.2, 0.3, 0.4), (0.5, 0.3, 0.2), name="box"),
        Obstacle("sphere", (0.1, 0.0, 0.0), (-0.4, -0.4, 0.4), name="ball"),
    )
    q = np.array([0.3, -1.2, 1.4, -1.0, -1.57, 0.0])
    problem = Problem(1, 0, obstacles, q, q)
    res = render(problem, RenderConfig(width=160, height=120, num_cameras=4), np.random.default_rng(1))
    return q, res.views


def test_self_filter_agrees_with_mask(views):
    """Stated figure: >= 99 % point agreement and robot IoU >= 0.9 at 160x120 with a 1 cm margin."""
    q, vs = views
    for i, v in enumerate(vs):
        r = segment(v.depth_m, v.segmentation, v.K, v.T_base_cam, q, SegmentConfig(), np.random.default_rng(i))
        assert r.agreement >= 0.99, (i, r.agreement)
        assert r.robot_iou >= 0.9, (i, r.robot_iou)


def test_output_cloud(views):
    q, vs = views
    v = vs[0]
    r = segment(v.depth_m, v.segmentation, v.K, v.T_base_cam, q, SegmentConfig(), np.random.default_rng(0))
    assert r.points.shape == (1024, 4) and r.points.dtype == np.float32
    assert set(np.unique(r.points[:, 3])) == {0.0, 1.0}
    assert len(np.unique(r.points[:, :3], axis=0)) == 1024  # FPS picks distinct points
    assert len(r.obstacle_xyz_m) == int((r.labels == 0).sum())
    # FPS spreads points: the sample's covering radius is far below a random subset's
    d_fps = np.min(np.linalg.norm(r.xyz_m[::7, None] - r.points[None, :, :3], axis=-1), axis=1).max()
    rnd = r.xyz_m[np.random.default_rng(0).choice(len(r.xyz_m), 1024, replace=False)]
    d_rnd = np.min(np.linalg.norm(r.xyz_m[::7, None] - rnd[None], axis=-1), axis=1).max()
    assert d_fps < 0.7 * d_rnd
    r2 = segment(v.depth_m, v.segmentation, v.K, v.T_base_cam, q, SegmentConfig(), np.random.default_rng(0))
    np.testing.assert_array_equal(r.points, r2.points)
    m = segment(v.depth_m, v.segmentation, v.K, v.T_base_cam, q, SegmentConfig(label_source="mask"), np.random.default_rng(0))
    np.testing.assert_array_equal(m.labels, m.label_mask)


def test_small_cloud_is_padded(views):
    q, vs = views
    v = vs[0]
    depth = np.full_like(v.depth_m, np.inf)
    rows, cols = np.nonzero(np.isfinite(v.depth_m))
    depth[rows[:40], cols[:40]] = v.depth_m[rows[:40], cols[:40]]
    n = int(np.isfinite(depth).sum())
    cfg = SegmentConfig(num_points=256, min_points=1, crop_min_m=(-9, -9, -9), crop_max_m=(9, 9, 9))
    r = segment(depth, None, v.K, v.T_base_cam, q, cfg, np.random.default_rng(0))
    assert r.points.shape == (256, 4) and len(r.xyz_m) == n and math.isnan(r.agreement)


def _args():
    depth = np.full((60, 80), 1.0, np.float32)
    seg = np.full((60, 80), 2, np.int32)
    T = np.eye(4)
    T[:3, 3] = [0, 0, 0.0]
    return depth, seg, K.copy(), T, np.zeros(6)


@pytest.mark.parametrize(
    "change,match",
    [
        (lambda a: (np.zeros((0, 0), np.float32),) + a[1:], "non-empty"),
        (lambda a: (np.full((60, 80), np.nan, np.float32),) + a[1:], "0 points"),
        (lambda a: (np.where(np.arange(4800).reshape(60, 80) < 5, 1.0, np.inf),) + a[1:], "5 points"),
        (lambda a: (a[0][None],) + a[1:], "depth_m shape"),
        (lambda a: (a[0], a[1][:10]) + a[2:], "segmentation shape"),
        (lambda a: a[:2] + (np.eye(4),) + a[3:], "K shape"),
        (lambda a: a[:3] + (np.eye(3),) + a[4:], "T_base_cam shape"),
        (lambda a: a[:3] + (np.diag([1.0, 1, -1, 1]),) + a[4:], "right-handed"),
        (lambda a: a[:4] + (np.zeros(7),), "q_rad shape"),
    ],
)
def test_bad_inputs_raise(change, match):
    args = change(_args())
    with pytest.raises(PerceptionError, match=match) as e:
        segment(*args, SegmentConfig(), np.random.default_rng(0), camera="cam3")
    assert "cam3" in str(e.value)


@pytest.mark.parametrize("kwargs", [dict(num_points=0), dict(label_source="x"), dict(self_filter_margin_m=-1.0),
                                    dict(crop_min_m=(0, 0, 0), crop_max_m=(1, 1, 0))])
def test_bad_config(kwargs):
    with pytest.raises(ConfigError):
        SegmentConfig(**kwargs)
